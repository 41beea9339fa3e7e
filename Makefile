# dray: two commands do all the set-up on a fresh machine (see README):
#   make demo   -- create .venv, install, run the main job on built-in defaults
#   make test   -- create .venv, install, run the test suite
# (make test-fast: without the tests marked slow)
PYTHON ?= python3
# test processes (pytest-xdist, one test file per process)
TEST_WORKERS ?= 2
VENV   ?= .venv
PY      = $(VENV)/bin/python
DRAY    = $(VENV)/bin/dray
STAMP   = $(VENV)/.installed

.PHONY: demo test test-fast test-validation test-generic-cpu install lint bench docs clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e ".[dev]"
	touch $(STAMP)

install: $(STAMP)

demo: $(STAMP)
	mkdir -p out
	$(DRAY) simulate examples/savannah_port_to_i16_warehouse.geojson --truck electric \
		--payload-kg 12000 --temp-c 10 --plot out/savannah_electric.png
	$(DRAY) simulate examples/savannah_port_to_i16_warehouse.geojson --truck diesel \
		--payload-kg 12000 --temp-c 10 --plot out/savannah_diesel.png
	$(DRAY) performance
	rm -rf out/dataset out/holdout out/report out/models out/fleet
	$(DRAY) dataset build --out out/dataset
	$(DRAY) dataset build --spec holdout --out out/holdout
	$(DRAY) dataset report out/dataset --out out/report
	$(DRAY) surrogate train --data out/dataset --holdout out/holdout --out out/models
	$(DRAY) surrogate validate out/models --data out/holdout
	$(DRAY) predict examples/savannah_port_to_i16_warehouse.geojson --model out/models \
		--payload-kg 12000 --temp-c 10 --compare-physics
	$(DRAY) predict examples/tacoma_port_to_plateau_dc.geojson --truck diesel --model out/models \
		--payload-kg 12000 --port seattle_tacoma --month 1 --day-type cold --compare-physics
	$(DRAY) surrogate export out/models --lookup-table out/lookup_electric.xlsx \
		--service-workbook out/service_trips.xlsx
	$(DRAY) fleet --port savannah --trucks 40 --annual-miles 60000 --model out/models \
		--check 10 --out out/fleet

test: $(STAMP)
	$(PY) -m pytest -q -n $(TEST_WORKERS) --dist loadfile -m "not validation"

test-fast: $(STAMP)
	$(PY) -m pytest -q -n $(TEST_WORKERS) --dist loadfile -m "not slow and not validation"

# the validation tier (CI runs it): the shipped models on the whole hold-out design rebuilt
# from its spec and on the hand-made router routes, the leave-one-truck-out training
test-validation: $(STAMP)
	$(PY) -m pytest -q -n $(TEST_WORKERS) --dist loadfile -m validation

# the golden traces with every kernel built for a generic CPU: numba's code for a plain
# x86-64 / generic target (in a cache of its own) and OpenBLAS's most basic kernel, so that
# a result that holds only on the CPU that wrote the golden files fails here too; numba's
# bounds checking is on, so an index past an array in the compiled loops is an IndexError
GENERIC_BLAS = $(if $(filter x86_64,$(shell uname -m)),Prescott,$(if $(filter aarch64,$(shell uname -m)),ARMV8,))
test-generic-cpu: $(STAMP)
	NUMBA_CPU_NAME=generic NUMBA_BOUNDSCHECK=1 NUMBA_CACHE_DIR=$(CURDIR)/out/numba-generic \
		$(if $(GENERIC_BLAS),OPENBLAS_CORETYPE=$(GENERIC_BLAS)) \
		$(PY) -m pytest -q -n $(TEST_WORKERS) tests/test_golden.py

lint: $(STAMP)
	$(VENV)/bin/ruff check .

# the documentation site (mkdocs.yml, docs/) into out/site; warnings are errors
docs: $(STAMP)
	NO_MKDOCS_2_WARNING=1 $(VENV)/bin/mkdocs build --strict -d out/site

bench: $(STAMP)
	$(PY) benchmarks/bench_simulate.py
	$(PY) benchmarks/bench_dataset.py
	$(PY) benchmarks/bench_predict.py
	$(PY) benchmarks/bench_serve.py
	$(PY) benchmarks/bench_startup.py
	$(PY) benchmarks/bench_fleet.py
	$(PY) benchmarks/bench_demo.py

clean:
	rm -rf $(VENV) out .pytest_cache .ruff_cache

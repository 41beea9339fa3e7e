# dray: two commands do all the set-up on a fresh machine (see README):
#   make demo   -- create .venv, install, run the main job on built-in defaults
#   make test   -- create .venv, install, run the test suite
PYTHON ?= python3
VENV   ?= .venv
PY      = $(VENV)/bin/python
DRAY    = $(VENV)/bin/dray
STAMP   = $(VENV)/.installed

.PHONY: demo test install lint bench clean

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
	$(DRAY) simulate examples/tacoma_port_to_plateau_dc.geojson --truck electric \
		--payload-kg 12000 --temp-c 2 --trace out/tacoma_electric.parquet
	$(DRAY) performance
	rm -rf out/dataset out/report
	$(DRAY) dataset build --out out/dataset
	$(DRAY) dataset describe out/dataset
	$(DRAY) dataset report out/dataset --out out/report

test: $(STAMP)
	$(PY) -m pytest -q

lint: $(STAMP)
	$(VENV)/bin/ruff check .

bench: $(STAMP)
	$(PY) benchmarks/bench_simulate.py
	$(PY) benchmarks/bench_dataset.py

clean:
	rm -rf $(VENV) out .pytest_cache .ruff_cache

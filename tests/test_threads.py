"""The thread count (``$DRAY_THREADS``) and the threaded paths it switches on.

The suite's worker processes compute on one thread each (tests/conftest.py), so the
threaded paths -- the simulator's spans, the route grids laid out side by side, big ONNX
batches in slices, LightGBM's and torch's training -- are run here on two threads and
compared with one.
"""

from __future__ import annotations

import dataclasses
import os

import numpy as np
import pandas as pd
import pytest

from dray.physics import Weather, make_vehicle, read_geojson, simulate_batch
from dray.physics.errors import DrayUsageError
from dray.physics.threads import ENV, available_cpus, threads

from .conftest import EXAMPLES


def test_threads_default_to_the_cpus_this_process_may_use(monkeypatch):
    monkeypatch.delenv(ENV, raising=False)
    assert threads() == available_cpus() >= 1
    if hasattr(os, "sched_getaffinity"):
        assert available_cpus() == len(os.sched_getaffinity(0))
    monkeypatch.setenv(ENV, " 3 ")
    assert threads() == 3
    monkeypatch.setenv(ENV, "")
    assert threads() == available_cpus()


@pytest.mark.parametrize("raw", ["0", "-2", "1.5", "two", "1025", "9" * 5000, "١"])
def test_a_bad_thread_count_is_one_line_naming_the_value_and_range(monkeypatch, raw):
    monkeypatch.setenv(ENV, raw)
    with pytest.raises(DrayUsageError) as err:
        threads()
    msg = str(err.value)
    assert "\n" not in msg and "DRAY_THREADS=" in msg and "from 1 to 1024" in msg
    assert len(msg) < 250  # a huge value is cut, not echoed whole


def _trips(n: int):
    r = read_geojson(EXAMPLES / "savannah_port_to_i16_warehouse.geojson")
    return [(make_vehicle(pt, payload_kg=1000.0 * k), r, Weather(temp_c=-5.0 + 2 * k))
            for k in range(n) for pt in ("electric", "diesel")]


def test_simulated_batches_on_two_threads_equal_one_bit_for_bit(monkeypatch):
    """18 trips per powertrain: the step loops' spans run on two threads and the route grids
    are laid out on two (``_on_grids`` threads from 16 trips); each trip writes only its own
    rows, so no bit changes."""
    import numba

    if numba.get_num_threads() < 2:
        pytest.skip("numba has one thread here (NUMBA_NUM_THREADS=1)")
    scen = _trips(18)
    monkeypatch.setenv(ENV, "1")
    one = simulate_batch(scen)
    monkeypatch.setenv(ENV, "2")
    two = simulate_batch(scen)
    for a, b in zip(one, two, strict=True):
        assert dataclasses.asdict(a) == dataclasses.asdict(b)
    assert len({round(r.duration_s, 6) for r in one}) > 1  # the trips differ


def test_big_onnx_batches_in_slices_on_threads_equal_one_session_run(monkeypatch):
    from dray.surrogate import export

    p = export.load_model(truck="electric")
    rng = np.random.default_rng(3)
    X = pd.DataFrame({f["name"]: rng.uniform(f["train_min"], f["train_max"], 1000)
                      for f in p.card["features"]})
    monkeypatch.setenv(ENV, "1")
    whole = p.predict_per_100km(X)
    monkeypatch.setattr(export, "THREADED_ROWS", 100)
    sliced = {}
    for n in ("1", "2", "3"):
        monkeypatch.setenv(ENV, n)
        sliced[n] = p.predict_per_100km(X)
    assert np.isfinite(whole).all()
    for got in sliced.values():
        np.testing.assert_array_equal(got, whole)


@pytest.mark.parametrize("kind", ["gbm", "mlp"])
def test_training_on_two_threads_gives_the_model_of_one(monkeypatch, kind):
    """LightGBM is deterministic in its thread count (``deterministic=True``); torch's
    reductions may sum in another order, so its model agrees to a part in 1e5 of the
    prediction."""
    from dray.surrogate.models import GBMRegressor, MLPRegressor

    rng = np.random.default_rng(0)
    X = pd.DataFrame(rng.uniform(0, 1, (600, 4)), columns=["a", "b", "c", "d"])
    y = np.exp(1 + X.a - 0.5 * X.b + 0.2 * X.c * X.d + rng.normal(0, 0.01, 600))

    def fit():
        est = (GBMRegressor(n_estimators=200, seed=1) if kind == "gbm"
               else MLPRegressor(seed=1, epochs=15, n_members=1, patience=20))
        return est.fit(X[:500], y[:500], X[500:], y[500:]).predict(X[500:])

    monkeypatch.setenv(ENV, "1")
    one = fit()
    monkeypatch.setenv(ENV, "2")
    two = fit()
    if kind == "gbm":
        np.testing.assert_array_equal(one, two)
    else:
        np.testing.assert_allclose(one, two, rtol=1e-5)
    assert np.corrcoef(one, y[500:])[0, 1] > 0.9  # a model was learnt

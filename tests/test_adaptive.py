"""Adaptive design (dray surrogate train --adaptive): rounds that simulate where an ensemble
disagrees, the one-shot comparison on the same trips counts, and the learning-curve report."""

from __future__ import annotations

import json

import numpy as np
import pytest

from dray.datasets.build import build_dataset, read_dataset, read_manifest
from dray.datasets.design import load_spec

from .conftest import run_dray


@pytest.mark.validation  # two rounds of training on simulated trips: about a minute
def test_adaptive_rounds_pick_new_trips_and_write_a_dataset_and_curve(tmp_path):
    from dray.surrogate.adaptive import POOL_FACTOR, adaptive_design

    budget, step = 200, 100  # two rounds of 100 trips over a pool of 800 candidates
    build_dataset(load_spec("holdout", n=80), tmp_path / "ho")
    ho = read_dataset(tmp_path / "ho")
    res = adaptive_design("default", budget, 2, ho, tmp_path / "ad", quick=True, workers=2,
                          log=lambda m: None)
    a, o = res["curve"]["adaptive"], res["curve"]["one_shot"]
    assert [p["trips"] for p in a] == [step, budget] == [p["trips"] for p in o]
    assert a[0] == o[0]  # round 0 is the one-shot design's first trips: the same models
    assert res["pool"] == POOL_FACTOR * budget
    data = read_dataset(tmp_path / "ad" / "data")
    assert read_manifest(tmp_path / "ad" / "data")["complete"]
    assert len(data) == budget and data.run_id.is_unique
    first = set(range(step))
    picked = set(data.run_id) - first
    assert len(picked) == step and first <= set(data.run_id)
    # the adaptive round chose differently from the design order (the one-shot's next trips)
    assert picked != set(range(step, budget))
    # one-shot trips not shared with the adaptive ones were simulated too
    assert res["simulated_trips"] == budget + len(set(range(step, budget)) - picked)
    for p in a + o:
        for truck in ("electric", "diesel"):
            assert np.isfinite(p[truck][0]) and p[truck][0] > 0
    rep = tmp_path / "ad" / "report"
    assert (rep / "learning_curve.png").stat().st_size > 10_000
    assert json.loads((rep / "learning_curve.json").read_text())["budget"] == budget
    assert f"| {budget} |" in (rep / "learning_curve.md").read_text()


@pytest.mark.slow
def test_adaptive_bad_options_get_one_line_errors(tmp_path):
    r = run_dray("surrogate", "train", "--adaptive", "--budget", "50", "--out",
                 str(tmp_path / "m"))
    assert r.returncode == 2 and "--budget 50 is outside the valid range 200..500000" in r.stderr
    assert "Traceback" not in r.stderr
    r = run_dray("surrogate", "train", "--adaptive", "--data", str(tmp_path))
    assert r.returncode == 2 and "leave out --data" in r.stderr

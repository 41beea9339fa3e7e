"""Output paths are checked before any work (issue: hardening): a folder that cannot be
written stops a command before minutes of training, predicting or simulating, in one line."""

from __future__ import annotations

import pytest

from dray.cli.main import main
from dray.files import check_writable


def _refuse(*_args, **_kwargs):
    raise AssertionError("the work started before the output was checked")


@pytest.mark.parametrize("argv,heavy", [
    (["fleet", "--trucks", "1", "--out", "/proc/dray-fleet"], "dray.surrogate.fleet.run_fleet"),
    (["surrogate", "export", "models", "--lookup-table", "/proc/dray-lookup.csv"],
     "dray.surrogate.lookup.build_lookup"),
    (["surrogate", "train", "--out", "/proc/dray-models"], "dray.surrogate.train.train"),
    (["surrogate", "crossval", "--report", "/proc/dray-cv"], "dray.surrogate.crossval.crossval"),
    (["dataset", "report", "datasets", "--out", "/proc/dray-report"],
     "dray.datasets.report.write_report"),
])
def test_an_unwritable_output_stops_the_command_before_its_work(monkeypatch, capsys, argv,
                                                                heavy):
    monkeypatch.setattr(heavy, _refuse)
    with pytest.raises(SystemExit) as exit_:
        main(argv)
    assert exit_.value.code == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("dray: error: ") and "/proc/dray-" in err[0]


def test_check_writable_accepts_new_files_and_folders_and_refuses_the_rest(tmp_path):
    check_writable(tmp_path / "a.csv")
    check_writable(tmp_path / "new" / "deeper", folder=True)  # made with its parents
    (tmp_path / "f").write_text("x")
    from dray.physics.errors import DrayUsageError

    with pytest.raises(DrayUsageError, match="is not a folder"):
        check_writable(tmp_path / "f", folder=True)
    with pytest.raises(DrayUsageError, match="is a folder"):
        check_writable(tmp_path, folder=False)
    with pytest.raises(DrayUsageError, match="does not exist"):
        check_writable(tmp_path / "missing" / "a.csv")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f"]  # the probes left nothing

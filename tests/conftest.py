"""Shared fixtures: reference data location, vehicles, and the CLI runner."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
REFERENCE = Path(os.environ.get("DRAY_REFERENCE", ROOT.parent / "shared" / "reference"))
CYCLES = REFERENCE / "cycles"
EXAMPLES = ROOT / "examples"


def cycle_files() -> list[Path]:
    return sorted(CYCLES.glob("*.csv")) if CYCLES.is_dir() else []


@pytest.fixture
def cycles_dir() -> Path:
    if not CYCLES.is_dir():
        pytest.skip(f"reference drive cycles not found at {CYCLES} (../shared/reference is "
                    "outside the repository; set DRAY_REFERENCE to use another copy)")
    return CYCLES


def run_dray(*args: str, cwd: Path | None = None, timeout: float = 300) -> subprocess.CompletedProcess:
    """Run the installed ``dray`` entry point (falls back to ``python -m dray``)."""
    exe = Path(sys.executable).with_name("dray")
    cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "dray"]
    return subprocess.run(cmd + list(args), capture_output=True, text=True, cwd=cwd or ROOT,
                          timeout=timeout, stdin=subprocess.DEVNULL)

"""Dataset build speed: trips per minute and simulated truck-hours per wall-minute.

    python benchmarks/bench_dataset.py [--n 2000] [--workers 2] [--no-dask] [--default]

Builds the `default` spec's design (first --n trips, or all 10,000 with
--default) locally with a process pool and on a local Dask cluster (a real
scheduler and --workers worker processes on 127.0.0.1) and prints both rates
side by side.  Issue 3 goal: the default spec builds within 10 minutes on
this 2-core machine.
"""

from __future__ import annotations

import argparse
import shutil
import tempfile
import time
from pathlib import Path


def _rate(label: str, man: dict, out: Path, el: float) -> None:
    from dray.datasets.build import read_dataset

    df = read_dataset(out)
    hours = df.duration_s.sum() / 3600.0
    print(f"{label:28s} {man['rows']:6d} trips in {el:7.1f} s: {man['rows'] / el * 60:8.0f} "
          f"trips/min, {hours / el * 60:8.0f} truck-hours per wall-minute")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=2000)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--no-dask", action="store_true")
    ap.add_argument("--default", action="store_true", help="the whole default spec (10,000)")
    args = ap.parse_args()

    from dray.datasets.build import build_dataset
    from dray.datasets.design import load_spec

    spec = load_spec("default", n=None if args.default else args.n)
    tmp = Path(tempfile.mkdtemp(prefix="dray-bench-"))
    try:
        warm = load_spec("default", n=8)
        build_dataset(warm, tmp / "warm")  # compile / load the simulator cache
        t0 = time.perf_counter()
        man = build_dataset(spec, tmp / "local", workers=args.workers)
        _rate(f"local, {args.workers} processes", man, tmp / "local", time.perf_counter() - t0)
        if not args.no_dask:
            _dask(spec, tmp, args.workers)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def _dask(spec, tmp: Path, workers: int) -> None:
    from dray.datasets.build import build_dataset
    from dray.datasets.cluster import local_cluster
    from dray.datasets.design import load_spec

    with local_cluster(n_workers=workers) as addr:
        build_dataset(load_spec("default", n=8), tmp / "dwarm", scheduler=addr)  # warm workers
        t0 = time.perf_counter()
        man = build_dataset(spec, tmp / "dask", scheduler=addr)
        _rate(f"Dask, {workers} workers", man, tmp / "dask", time.perf_counter() - t0)


if __name__ == "__main__":
    main()

"""Fleet-year throughput and peak memory: `dray fleet` at 100, 1,000 and 10,000 trucks.

    python benchmarks/bench_fleet.py [--trucks 100 1000 10000] [--no-trips]

Each size runs as its own `dray fleet` process (the console script, the shipped models,
trips written to a temporary folder unless --no-trips) and reports its trips, wall time,
trips per second end to end (start-up included) and peak resident memory (the process's
maximum RSS).  Goals (issue 23): resident memory flat in fleet size (<= 2 GB at any size),
>= 100,000 trips/s on 2 cores.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path


def run(trucks: int, no_trips: bool) -> dict:
    exe = Path(sys.executable).with_name("dray")
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "fleet"
        cmd = [str(exe), "fleet", "--trucks", str(trucks), "--out", str(out)]
        if no_trips:
            cmd.append("--no-trips")
        # the child's peak RSS: ru_maxrss of RUSAGE_CHILDREN is the largest child's so far,
        # so each size runs in a fresh intermediate process that reports its one child
        probe = ("import resource, subprocess, sys, time; t = time.perf_counter(); "
                 "subprocess.run(sys.argv[1:], check=True, stdout=subprocess.DEVNULL, "
                 "stderr=subprocess.DEVNULL); "
                 "print(time.perf_counter() - t, "
                 "resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)")
        p = subprocess.run([sys.executable, "-c", probe, *cmd], capture_output=True, text=True,
                           check=True)
        wall, rss_kb = p.stdout.split()
        s = json.loads((out / "summary.json").read_text())
        size = sum(f.stat().st_size for f in out.rglob("*") if f.is_file())
    return {"trucks": trucks, "trips": s["trips"], "wall_s": float(wall),
            "trips_per_s": s["trips"] / float(wall), "peak_rss_mb": int(rss_kb) / 1024.0,
            "output_mb": size / 1e6}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trucks", type=int, nargs="+", default=[100, 1000, 10000])
    ap.add_argument("--no-trips", action="store_true", help="tables and summary only")
    args = ap.parse_args()
    print(f"dray fleet, default options (Savannah, 60,000 mi/yr, electric), "
          f"{os.cpu_count()} cores{', --no-trips' if args.no_trips else ''}")
    print(f"{'trucks':>7} {'trips':>11} {'wall s':>8} {'trips/s':>9} {'peak RSS MB':>12} "
          f"{'output MB':>10}")
    for n in args.trucks:
        r = run(n, args.no_trips)
        print(f"{r['trucks']:>7,} {r['trips']:>11,} {r['wall_s']:>8.1f} "
              f"{r['trips_per_s']:>9,.0f} {r['peak_rss_mb']:>12,.0f} {r['output_mb']:>10,.1f}",
              flush=True)


if __name__ == "__main__":
    main()

"""Fleet-year throughput and peak memory: `dray fleet` at 100, 1,000 and 10,000 trucks.

    python benchmarks/bench_fleet.py [--trucks 100 1000 10000] [--no-trips]

Each size runs as its own `dray fleet` process (the console script, the shipped models,
trips written to a temporary folder unless --no-trips) and reports its trips, wall time,
trips per second end to end (start-up included) and peak resident memory: the largest
process's peak RSS and the peak of dray's processes together (the command and the pool of
processes predicting its chunks side by side), sampled every 0.1 s.  Goals (issue 23):
resident memory flat in fleet size (<= 2 GB at any size, all processes),
>= 100,000 trips/s on 2 cores.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def _tree_memory_kb(pid: int) -> tuple[int, int]:
    """(resident memory of a process and all its descendants, the largest peak RSS of any of
    them) [kB] (Linux /proc: VmRSS, VmHWM)."""
    total, largest, stack = 0, 0, [pid]
    while stack:
        p = stack.pop()
        try:
            for line in Path(f"/proc/{p}/status").read_text().splitlines():
                if line.startswith("VmRSS:"):
                    total += int(line.split()[1])
                elif line.startswith("VmHWM:"):
                    largest = max(largest, int(line.split()[1]))
            for task in Path(f"/proc/{p}/task").iterdir():
                stack += [int(c) for c in (task / "children").read_text().split()]
        except (OSError, ValueError):
            continue
    return total, largest


def run(trucks: int, no_trips: bool) -> dict:
    exe = Path(sys.executable).with_name("dray")
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "fleet"
        cmd = [str(exe), "fleet", "--trucks", str(trucks), "--out", str(out)]
        if no_trips:
            cmd.append("--no-trips")
        # the peak of the whole tree (dray and its pool) and the largest process's peak
        t0 = time.perf_counter()
        proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        tree = largest = 0
        while proc.poll() is None:
            now, hwm = _tree_memory_kb(proc.pid)
            tree, largest = max(tree, now), max(largest, hwm)
            time.sleep(0.1)
        wall = time.perf_counter() - t0
        if proc.returncode:
            raise SystemExit(f"{' '.join(cmd)} failed with exit {proc.returncode}")
        s = json.loads((out / "summary.json").read_text())
        size = sum(f.stat().st_size for f in out.rglob("*") if f.is_file())
    return {"trucks": trucks, "trips": s["trips"], "wall_s": wall,
            "trips_per_s": s["trips"] / wall, "peak_rss_mb": largest / 1024.0,
            "tree_rss_mb": tree / 1024.0, "output_mb": size / 1e6}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trucks", type=int, nargs="+", default=[100, 1000, 10000])
    ap.add_argument("--no-trips", action="store_true", help="tables and summary only")
    args = ap.parse_args()
    print(f"dray fleet, default options (Savannah, 60,000 mi/yr, electric), "
          f"{os.cpu_count()} cores{', --no-trips' if args.no_trips else ''}")
    print(f"{'trucks':>7} {'trips':>11} {'wall s':>8} {'trips/s':>9} {'peak RSS MB':>12} "
          f"{'all processes':>14} {'output MB':>10}")
    for n in args.trucks:
        r = run(n, args.no_trips)
        print(f"{r['trucks']:>7,} {r['trips']:>11,} {r['wall_s']:>8.1f} "
              f"{r['trips_per_s']:>9,.0f} {r['peak_rss_mb']:>12,.0f} {r['tree_rss_mb']:>14,.0f} "
              f"{r['output_mb']:>10,.1f}",
              flush=True)


if __name__ == "__main__":
    main()

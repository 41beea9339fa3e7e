"""Start-up and scaling figures side by side in one run (issue 10).

    python benchmarks/bench_startup.py [--runs 7] [--batch 64]

Prints, each from this run:

* whole-process `dray predict` on the Savannah example beside `python -c pass`
  (the interpreter floor) and `python -c "import dray"` (goal: predict <= 0.4 s median);
* whole-process `dray simulate` of the 186 km line-haul cycle (goal <= 0.7 s median);
* `simulate_batch` of N trips of that cycle against the single-trip rate on all of
  numba's threads (goal >= 1.8x on 2 cores), and on one thread;
* the single-trip step-loop rate, and twice it: the reference for `dray dataset build`
  (goal: a build at >= 80 % of twice the single-trip loop rate; measure it with
  `benchmarks/bench_dataset.py`).

Medians of whole processes; the machine is shared, so compare figures of one run.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "savannah_port_to_i16_warehouse.geojson"
CYCLE = ROOT / "tests" / "data" / "cycles" / "C8_LineHaul_Lammert.csv"


def whole_process(cmd: list[str], runs: int) -> tuple[float, float]:
    """Median and minimum wall time [s] of a command (one warm-up run first)."""
    subprocess.run(cmd, capture_output=True, check=True)
    times = []
    for _ in range(runs):
        t0 = time.perf_counter()
        subprocess.run(cmd, capture_output=True, check=True)
        times.append(time.perf_counter() - t0)
    return statistics.median(times), min(times)


def batch_scaling(n: int) -> dict[str, float]:
    import numba

    from dray.physics import Weather, loop_electric, make_vehicle, read_cycle, simulate, simulate_batch

    cyc = read_cycle(CYCLE)
    veh = make_vehicle("electric", payload_kg=10_000)
    scen = [(veh, cyc, Weather(temp_c=5.0 + 0.3 * i)) for i in range(n)]
    simulate(veh, cyc, Weather())
    simulate_batch(scen[:4])

    def best(f, repeats=5):
        out = None
        t_best = float("inf")
        for _ in range(repeats):
            t0 = time.perf_counter()
            out = f()
            t_best = min(t_best, time.perf_counter() - t0)
        return t_best, out

    res = {}
    threads = numba.get_num_threads()
    for th in sorted({1, threads}):
        numba.set_num_threads(th)
        t1, one = best(lambda: [simulate(veh, cyc, Weather())])
        tn, many = best(lambda: simulate_batch(scen), 3)
        single = one[0].duration_s / t1
        batch = sum(r.duration_s for r in many) / tn
        res[f"single_{th}"] = single
        res[f"batch_{th}"] = batch
    numba.set_num_threads(1)
    spent = [0.0]
    orig = loop_electric.run

    def timed(*a):
        t0 = time.perf_counter()
        orig(*a)
        spent[0] += time.perf_counter() - t0

    loop_electric.run = timed
    try:
        t_loop = float("inf")
        for _ in range(5):
            spent[0] = 0.0
            r = simulate(veh, cyc, Weather())
            t_loop = min(t_loop, spent[0])
    finally:
        loop_electric.run = orig
        numba.set_num_threads(threads)
    res["loop_single_1"] = r.duration_s / t_loop
    res["threads"] = threads
    return res


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=7)
    ap.add_argument("--batch", type=int, default=64)
    args = ap.parse_args()
    py = sys.executable
    dray = [py, "-m", "dray"]
    floor = whole_process([py, "-c", "pass"], args.runs)
    imp = whole_process([py, "-c", "import dray"], args.runs)
    pred = whole_process(dray + ["predict", str(EXAMPLE), "--json"], args.runs)
    sim = whole_process(dray + ["simulate", str(CYCLE), "--json"], args.runs)
    print(f"python -c pass                      median {floor[0]:.3f} s (min {floor[1]:.3f})")
    print(f"python -c 'import dray'             median {imp[0]:.3f} s (min {imp[1]:.3f})")
    print(f"dray predict (example route)        median {pred[0]:.3f} s (min {pred[1]:.3f})"
          "   goal <= 0.4 s")
    print(f"dray simulate (186 km line haul)    median {sim[0]:.3f} s (min {sim[1]:.3f})"
          "   goal <= 0.7 s")
    s = batch_scaling(args.batch)
    th = s["threads"]
    print(f"single trip, {th} thread(s): {s[f'single_{th}']:,.0f} truck-s/s; batch of "
          f"{args.batch}: {s[f'batch_{th}']:,.0f} truck-s/s = "
          f"{s[f'batch_{th}'] / s[f'single_{th}']:.2f}x the single-trip rate   goal >= 1.8x")
    if th != 1:
        print(f"single trip, 1 thread: {s['single_1']:,.0f} truck-s/s; batch of {args.batch}: "
              f"{s['batch_1']:,.0f} truck-s/s = {s['batch_1'] / s['single_1']:.2f}x")
    print(f"single-trip step loop alone, 1 thread: {s['loop_single_1']:,.0f} truck-s/s; twice "
          f"it: {2 * s['loop_single_1']:,.0f} (the reference of the dataset-build goal)")


if __name__ == "__main__":
    main()

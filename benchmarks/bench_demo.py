"""`make demo` stage by stage: the wall time of each of its commands, and the training's
seconds per model.

    python benchmarks/bench_demo.py [--dry-run]

Runs the commands of the Makefile's ``demo`` recipe (as ``make -n demo`` lists them, so
they are exactly the demo's) one after another in the project folder, timing each, and
prints a table: command, seconds, share of the whole.  The surrogate training's own log
gives each model's fitting and export seconds.  It writes what ``make demo`` writes
(``out/``); ``--dry-run`` lists the commands only.  The machine is shared: compare the
stages of one run, not runs of different hours.
"""

from __future__ import annotations

import argparse
import re
import shlex
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def demo_commands() -> list[str]:
    """The demo recipe's commands, continuation lines joined (the venv set-up left out)."""
    text = subprocess.run(["make", "-n", "--no-print-directory", "demo"], cwd=ROOT, check=True,
                          capture_output=True, text=True).stdout
    text = text.replace("\\\n", " ")
    cmds = [" ".join(line.split()) for line in text.splitlines() if line.strip()]
    venv = re.compile(r"(-m venv|pip install|^touch .*\.installed)")
    return [c for c in cmds if not venv.search(c)]


def label(cmd: str) -> str:
    words = shlex.split(cmd)
    if words and words[0].endswith("/dray"):
        words[0] = "dray"
    keep = []
    for w in words:
        if len(" ".join(keep + [w])) > 70:
            keep.append("...")
            break
        keep.append(w)
    return " ".join(keep)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dry-run", action="store_true")
    args = ap.parse_args()
    cmds = demo_commands()
    if args.dry_run:
        print("\n".join(cmds))
        return
    rows, models = [], []
    t_all = time.perf_counter()
    for cmd in cmds:
        t0 = time.perf_counter()
        p = subprocess.run(cmd, shell=True, cwd=ROOT, capture_output=True, text=True)
        el = time.perf_counter() - t0
        if p.returncode != 0:
            sys.exit(f"bench_demo: '{cmd}' failed ({p.returncode}):\n{p.stderr[-2000:]}")
        rows.append((label(cmd), el))
        models += re.findall(r"dray: (\w+_(?:gbm|mlp)): (\d+) s, hold-out MAPE ([\d.]+) %",
                             p.stderr)
    total = time.perf_counter() - t_all
    print(f"make demo, stage by stage ({total:.0f} s in all):")
    for name, el in rows:
        print(f"  {el:7.1f} s  {100 * el / total:5.1f} %  {name}")
    if models:
        print("surrogate training, per model (fit, calibration, validation, export; the fits "
              "run side by side):")
        for name, sec, mape in models:
            print(f"  {name:14s} {int(sec):5d} s   hold-out MAPE {mape} %")


if __name__ == "__main__":
    main()

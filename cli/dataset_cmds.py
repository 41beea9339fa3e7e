"""``dray dataset build | describe | report``: designed experiments from the shell."""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path
from typing import Annotated

import typer

from dray.physics.errors import DrayUsageError

dataset_app = typer.Typer(name="dataset", add_completion=False, no_args_is_help=True,
                          help="Designed-experiment datasets: build, describe, report.")


@dataset_app.command("build")
def build_cmd(
    out: Annotated[Path, typer.Option(help="Output folder (empty, or an interrupted build with "
                                           "--resume).")],
    spec: Annotated[str, typer.Option(help="Built-in spec (default, holdout) or a TOML file.")] = "default",
    n: Annotated[int | None, typer.Option(help="Number of trips (overrides the spec).")] = None,
    seed: Annotated[int | None, typer.Option(help="Seed (overrides the spec).")] = None,
    workers: Annotated[int | None, typer.Option(
        help="Local worker processes [default: $DRAY_THREADS, else the CPUs dray may use].",
        show_default=False)] = None,
    scheduler: Annotated[str | None, typer.Option(help="Dask scheduler address tcp://HOST:PORT "
                                                      "(runs the work on that cluster).")] = None,
    resume: Annotated[bool, typer.Option(help="Continue an interrupted build in --out.")] = False,
    set_: Annotated[list[str] | None, typer.Option("--set", help="Pin a factor: FACTOR=VALUE "
                                                                "(repeatable).")] = None,
    quiet: Annotated[bool, typer.Option(help="No progress bar.")] = False,
) -> None:
    """Simulate every trip of a designed experiment into a Parquet dataset."""
    from dray.datasets.build import build_dataset
    from dray.datasets.design import load_spec

    if workers is None:
        from dray.physics.threads import threads

        workers = threads()
    if not 1 <= workers <= 256:
        raise DrayUsageError(f"--workers {workers} is outside the valid range 1..256")
    sp = load_spec(spec, n=n, seed=seed, sets=set_ or [])
    t0 = time.perf_counter()
    if quiet or not sys.stderr.isatty():
        last = [0.0]

        def progress(done, total, session):
            now = time.perf_counter()
            if done == total or now - last[0] > 5.0:
                last[0] = now
                from dray.datasets.build import eta_text

                print(f"dray: {eta_text(t0, done, total, session)}", file=sys.stderr)

        man = build_dataset(sp, out, workers=workers, scheduler=scheduler, resume=resume,
                            progress=None if quiet else progress)
    else:
        from .progress import progress_bar

        with progress_bar("trips") as bar:
            task = bar.add_task(f"building {sp.name}", total=sp.n)

            def progress(done, total, session):
                bar.update(task, completed=done)

            man = build_dataset(sp, out, workers=workers, scheduler=scheduler, resume=resume,
                                progress=progress)
    el = time.perf_counter() - t0
    print(f"dray: wrote {man['rows']} trips in {len(man['partitions'])} partitions to {out} "
          f"in {el:.1f} s ({'complete' if man['complete'] else 'INCOMPLETE'})", file=sys.stderr)


@dataset_app.command("describe")
def describe_cmd(
    path: Annotated[Path, typer.Argument(help="Dataset folder.")],
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
) -> None:
    """Counts, ranges, failed and trace-missed trips of a dataset."""
    from dray.datasets.report import describe

    d = describe(path)
    if as_json:
        typer.echo(json.dumps(d))
        return
    typer.echo(f"dataset {path}: {d['rows']} trips "
               f"({'complete' if d['complete'] else 'INCOMPLETE'}), spec {d['spec']} "
               f"seed {d['seed']}")
    for k, v in d["counts"].items():
        typer.echo(f"  {k}: " + ", ".join(f"{a} {b}" for a, b in v.items()))
    typer.echo(f"  not completed: {d['not_completed']}, trace-missed (> 5 % of time): "
               f"{d['trace_missed']}, battery depleted: {d['battery_depleted']}")
    typer.echo("  ranges:")
    for k, (lo, hi) in d["ranges"].items():
        typer.echo(f"    {k:28s} {lo:12.3f} .. {hi:12.3f}")


@dataset_app.command("report")
def report_cmd(
    path: Annotated[Path, typer.Argument(help="Dataset folder.")],
    out: Annotated[Path, typer.Option(help="Report folder (created).")],
) -> None:
    """Energy by port x season x distance band x direction, tables and plots."""
    from dray.datasets.report import write_report
    from dray.files import check_writable

    check_writable(out, folder=True)
    files = write_report(path, out)
    for f in files:
        typer.echo(str(f))

"""``dray fleet``: a year of fleet itineraries, every trip predicted by the surrogate."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated

import typer

from dray.datasets.vocabulary import Config, Port


def fleet_cmd(
    port: Annotated[Port, typer.Option(parser=Port.parse, help="Port.")] = Port.savannah,
    trucks: Annotated[int, typer.Option(help="Number of trucks.")] = 40,
    annual_miles: Annotated[float, typer.Option(help="Miles per truck and year.")] = 60_000.0,
    truck: Annotated[str, typer.Option(help="Truck: a library name or a truck file PATH.toml "
                                            "(the shipped models answer for the study's "
                                            "electric and diesel trucks).")] = "electric",
    battery_kwh: Annotated[float | None, typer.Option(help="Pack size [kWh] (electric; default "
                                                           "the truck's).")] = None,
    soc0: Annotated[float, typer.Option(help="State of charge leaving the depot.")] = 0.9,
    reserve_soc: Annotated[float, typer.Option(help="State of charge kept in reserve.")] = 0.1,
    payload_dist: Annotated[str, typer.Option(help="uniform:LO:HI, normal:MEAN:SD, fixed:KG or "
                                                   "mix:SHARE_EMPTY:LO:HI [kg].")] =
        "uniform:0:18000",
    config: Annotated[Config, typer.Option(parser=Config.parse, help="Body configuration.")] =
        Config.container,
    price_kwh: Annotated[float, typer.Option(help="Electricity price per kWh at the charger.")] =
        0.20,
    price_l: Annotated[float, typer.Option(help="Diesel price per litre.")] = 1.00,
    charger_efficiency: Annotated[float, typer.Option(help="Grid-to-pack efficiency.")] = 0.92,
    routes: Annotated[int, typer.Option(help="Routes in the port's pool.")] = 24,
    seed: Annotated[int, typer.Option(help="Seed of routes, weather and itineraries.")] = 0,
    model: Annotated[Path | None, typer.Option(help="Model folder (default: the shipped "
                                                    "models).")] = None,
    check: Annotated[int, typer.Option(help="Also simulate this many sampled trips with the "
                                            "full simulator.")] = 0,
    physics: Annotated[bool, typer.Option("--physics", help="Every trip by the full simulator "
                                                            "instead of the surrogate (any "
                                                            "library truck or truck file; "
                                                            "slower: minutes for a fleet "
                                                            "year).")] = False,
    out: Annotated[Path | None, typer.Option(help="Write trips.parquet (a Parquet dataset, one "
                                                  "part per chunk of trucks), monthly tables, "
                                                  "plots and summary here.")] = None,
    no_trips: Annotated[bool, typer.Option("--no-trips", help="With --out: the tables, plots "
                                                             "and summary only, no trip "
                                                             "rows.")] = False,
    resume: Annotated[bool, typer.Option("--resume", help="Continue a killed run in --out "
                                                          "(the same options): its finished "
                                                          "chunks of trucks are kept.")] = False,
    scheduler: Annotated[str | None, typer.Option(help="Dask scheduler address tcp://HOST:PORT "
                                                      "(runs the chunks of trucks on that "
                                                      "cluster).")] = None,
    workers: Annotated[int | None, typer.Option(
        help="Local processes predicting chunks of trucks side by side [default: "
             "$DRAY_THREADS, else the CPUs dray may use].", show_default=False)] = None,
    strict: Annotated[bool, typer.Option(help="Refuse a truck file setting values the surrogate "
                                              "does not see, and trips outside the model's "
                                              "training ranges.")] = False,
) -> None:
    """Monthly energy and cost per truck and for the fleet, and trips one charge cannot cover."""
    import time

    from dray.physics.errors import DrayError, DrayUsageError
    from dray.surrogate.fleet import (
        FleetSpec,
        check_against_physics,
        run_fleet,
        summarize,
        summary_markdown,
        write_outputs,
    )

    if workers is None:
        from dray.physics.threads import threads

        workers = threads()
    if not 1 <= workers <= 256:
        raise DrayUsageError(f"--workers {workers} is outside the valid range 1..256")
    if resume and out is None:
        raise DrayUsageError("--resume continues a run written to --out DIR; give its --out")
    if not resume and out is not None and out.exists() and (
            not out.is_dir() or any(out.iterdir())):
        raise DrayError(f"--out {out} exists and is not an empty folder; choose a new one "
                        "(or --resume a killed run there)")
    if out is not None:
        from dray.files import check_writable

        check_writable(out, folder=True)  # before the fleet year, not after it

    t0 = time.perf_counter()
    if physics and check:
        raise DrayUsageError("--check compares the surrogate with the full simulator; with "
                             "--physics every trip is simulated already")
    # run_fleet loads and checks the truck (load_truck; for the surrogate also the values it
    # does not see: warned, refused with --strict) before any trip
    spec = FleetSpec(port=port, trucks=trucks, annual_miles=annual_miles, truck=truck,
                     battery_kwh=battery_kwh, soc0=soc0, reserve_soc=reserve_soc,
                     payload_dist=payload_dist, config=config, price_kwh=price_kwh,
                     price_l=price_l, charger_efficiency=charger_efficiency, routes=routes,
                     seed=seed)
    # the year runs in chunks of trucks in flat memory: trips go to --out as they are made
    # (or nowhere), the tables and a sample for --check are built on the way
    trips_dir = out / "trips.parquet" if out is not None and not no_trips else None
    what = "trips simulated" if physics else "trucks"

    def run(progress) -> dict:
        return run_fleet(spec, model=model, physics=physics, progress=progress, strict=strict,
                         trips_dir=trips_dir, keep_trips=False, sample=check,
                         scheduler=scheduler, state_dir=None if out is None else out / ".fleet",
                         resume=resume, workers=workers)

    if sys.stderr.isatty():  # a bar over the chunks of trucks (or the simulated trips)
        from .progress import progress_bar

        with progress_bar(what, stderr=True) as bar:
            task = bar.add_task(f"fleet {spec.port}", total=None)
            res = run(lambda done, total: bar.update(task, completed=done, total=total))
    else:
        def lines(done: int, total: int) -> None:
            if physics or done < total:
                print(f"dray: {done:,}/{total:,} {what}", file=sys.stderr)

        res = run(lines)
    el = time.perf_counter() - t0
    chk = check_against_physics(res, check) if check > 0 else None
    s = summarize(res, chk)
    typer.echo(summary_markdown(res, s))
    print(f"dray: {s['trips']:,} trips of {trucks} trucks x 12 months "
          f"{'simulated' if physics else 'predicted'} in {el:.1f} s",
          file=sys.stderr)
    if out is not None:
        files = write_outputs(res, out, chk)
        print(f"dray: wrote {', '.join(f.name for f in files)} to {out}", file=sys.stderr)

"""``dray tco``: hand dray's energy to NREL T3CO and run it (T3CO in its own interpreter)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

tco_app = typer.Typer(name="tco", no_args_is_help=True,
                      help="Total cost of ownership: write NREL T3CO inputs from dray's energy "
                           "and run T3CO on them.")


@tco_app.command("export")
def export_cmd(
    out: Annotated[Path, typer.Option(help="Folder for the T3CO input set (new or empty, or "
                                           "one written by dray tco export and not changed "
                                           "since).")],
    fleet: Annotated[list[Path] | None, typer.Option(help="A folder written by 'dray fleet "
                                                          "--out' (repeatable).")] = None,
    duty: Annotated[list[str] | None, typer.Option(
        help="A duty without a fleet run: truck=NAME,annual_miles=MI,payload_kg=KG"
             "[,port=savannah][,name=LABEL][,trucks=4] (repeatable; predicted as by "
             "dray fleet).")] = None,
    prices: Annotated[str, typer.Option(help="dray: the fleet run's prices, flat; t3co: "
                                             "T3CO's own by the port's census division.")] =
        "dray",
    life_years: Annotated[int | None, typer.Option(help="Vehicle life [years] (default "
                                                        "T3CO's day cab: 4).")] = None,
    model: Annotated[Path | None, typer.Option(help="Model folder for --duty (default: the "
                                                    "shipped models).")] = None,
    by_season: Annotated[bool, typer.Option("--by-season", help="One row per season (that "
                                                                "season's energy per mile at "
                                                                "the annual miles) instead of "
                                                                "the year's mean.")] = False,
    strict: Annotated[bool, typer.Option(help="Refuse a --duty truck file that sets values the "
                                              "surrogate does not see (before predicting) and "
                                              "trips outside the model's training ranges; "
                                              "refuse a --fleet run that warned of either.")] =
        False,
) -> None:
    """Write a complete T3CO input set, one vehicle and scenario per truck and duty.

    The output folder, the options, the fleet folders and the duty texts are checked before
    anything is predicted; an existing folder is written into only when it holds nothing but
    an earlier export's files, unchanged since (the list in its dray_tco.json), and T3CO's
    results."""
    from dray.surrogate.t3co import export

    duties, files = export(out, fleet or [], duty or [], prices=prices, life_years=life_years,
                           model=model, by_season=by_season, strict=strict)
    for d in duties:
        typer.echo(f"{d.name}: {d.energy_per_mile:.4g} {d.energy_unit} "
                   f"({'wall-side' if d.powertrain == 'electric' else 'diesel'}; mpgge "
                   f"{d.mpgge:.4g}), range {d.range_mi:.0f} mi, {d.annual_miles:,.0f} mi/yr, "
                   f"payload {d.payload_kg:,.0f} kg")
    typer.echo(f"dray: wrote {len(files)} T3CO input files to {out}", err=True)


@tco_app.command("run")
def run_cmd(
    folder: Annotated[Path, typer.Argument(help="A folder written by dray tco export.")],
    t3co_python: Annotated[str | None, typer.Option(help="T3CO's interpreter (default "
                                                         "$DRAY_T3CO_PYTHON).")] = None,
    as_json: Annotated[bool, typer.Option("--json", help="One JSON object per truck.")] = False,
    plot: Annotated[Path | None, typer.Option(help="Bar chart of discounted TCO and $/mi "
                                                   "(.png, .svg or .pdf).")] = None,
) -> None:
    """Run T3CO on an exported folder and print each truck's TCO beside its energy.

    The plot path and the folder's files are checked before T3CO runs."""
    from dray.surrogate.t3co import run_t3co

    fmt = None if plot is None else plot_format(plot)
    res = run_t3co(folder, t3co_python)
    if as_json:
        for r in res:
            typer.echo(json.dumps(r))
    else:
        typer.echo(f"{'duty':<40} {'energy/mi':>14} {'TCO [$]':>12} {'$/mi':>7} "
                   f"{'fuel yr 1 [$]':>13} {'mi yr 1':>9}")
        for r in res:
            typer.echo(f"{r['duty'][:40]:<40} {r['energy_per_mile']:>7.3f} {r['energy_unit']:<6} "
                       f"{r['discounted_tco_dol']:>12,.0f} {r['levelized_dol_per_mi']:>7.3f} "
                       f"{r['fuel_cost_year1_dol']:>13,.0f} {r['vmt_year1_mi']:>9,.0f}")
        for pt in sorted({r["powertrain"] for r in res}):
            basis = next(r["energy_basis"] for r in res if r["powertrain"] == pt)
            typer.echo(f"energy basis, {pt}: {basis}")
    if plot is not None:
        _plot(res, plot, fmt)
        typer.echo(f"dray: wrote {plot}", err=True)


PLOT_FORMATS = {".png": "png", ".svg": "svg", ".pdf": "pdf"}  # suffix -> matplotlib format


def plot_format(path: Path) -> str:
    """The format of ``--plot PATH`` from its suffix (.png, .svg or .pdf, in any case),
    checked before any work: another suffix or none, a folder, or a folder that does not
    exist is a :class:`DrayUsageError` naming the path and what is valid."""
    from dray.physics.errors import DrayUsageError

    fmt = PLOT_FORMATS.get(path.suffix.lower())
    if fmt is None:
        got = f"the suffix {path.suffix!r}" if path.suffix else "no suffix"
        raise DrayUsageError(f"--plot {path}: {got} is not an image format dray writes; valid: "
                             f"{', '.join(PLOT_FORMATS)}")
    if path.is_dir():
        raise DrayUsageError(f"--plot {path} is a folder; give a file name ending "
                             f"{', '.join(PLOT_FORMATS)}")
    folder = path.parent if str(path.parent) else Path(".")
    if not folder.is_dir():
        raise DrayUsageError(f"--plot {path}: the folder {folder} does not exist")
    return fmt


def _plot(res: list[dict], path: Path, fmt: str = "png") -> None:
    """Discounted TCO [k$] and levelized cost [$/mi] per duty, written as ``fmt``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from dray.files import atomic_write

    fig, ax = plt.subplots(1, 2, figsize=(10, 4))
    names = [r["duty"] for r in res]
    colors = ["tab:green" if r["powertrain"] == "electric" else "tab:gray" for r in res]
    ax[0].barh(names, [r["discounted_tco_dol"] / 1e3 for r in res], color=colors)
    ax[0].set_xlabel("discounted TCO [k$]")
    ax[1].barh(names, [r["levelized_dol_per_mi"] for r in res], color=colors)
    ax[1].set_xlabel("levelized cost [$/mi]")
    ax[1].set_yticks([])
    fig.suptitle("T3CO on dray's energy")
    fig.tight_layout()
    atomic_write(path, lambda p: fig.savefig(p, dpi=100, format=fmt))
    plt.close(fig)

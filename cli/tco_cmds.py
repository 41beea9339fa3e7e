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
                                           "one written by dray tco export).")],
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
) -> None:
    """Write a complete T3CO input set, one vehicle and scenario per truck and duty."""
    from dray.surrogate.t3co import duty_from_fleet, duty_from_text, write_inputs

    duties = [d for f in fleet or [] for d in duty_from_fleet(f, by_season)]
    duties += [d for t in duty or [] for d in duty_from_text(t, model, by_season)]
    files = write_inputs(duties, out, prices=prices, life_years=life_years)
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
                                                   "(.png).")] = None,
) -> None:
    """Run T3CO on an exported folder and print each truck's TCO beside its energy."""
    from dray.surrogate.t3co import run_t3co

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
        _plot(res, plot)
        typer.echo(f"dray: wrote {plot}", err=True)


def _plot(res: list[dict], path: Path) -> None:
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
    atomic_write(path, lambda p: fig.savefig(p, dpi=100, format="png"))
    plt.close(fig)

"""Hand-off to NREL T3CO (a truck total-cost-of-ownership tool): dray's energy in, T3CO's TCO out.

:func:`write_inputs` writes a complete T3CO 2.0 input set for each *duty* (a truck on a port's
drayage work: annual miles, payload, energy per mile from a ``dray fleet`` run):
``T3COConfig.csv``, ``vehicles.csv``, ``scenarios.csv``, ``cost_toggles.json``,
``FuelPrices.csv``, ``tractorweightvars.csv`` and ``dray_tco.json`` (what dray wrote, and on
which basis).  T3CO then runs with FASTSim off and takes dray's energy as its ``mpgge`` and
``primary_fuel_range_mi``.  :func:`run_t3co` runs ``python -m t3co.cli.sweep`` in T3CO's own
interpreter (T3CO pins numpy < 2: it never shares dray's environment, and dray never imports
it) and reads its results back.

Energy basis, with T3CO's own constants (``KWH_PER_GGE`` = 33.7, ``DGE_TO_GGE`` = 33.7/37.95):

* electric: T3CO charges electricity on ``mpgge`` without charger losses, so dray writes the
  **wall-side** energy: ``mpgge = 33.7 / (pack kWh per mile / charger efficiency)``; the range
  is the usable pack energy over the pack-side kWh per mile;
* diesel: ``mpgge = mpg x 33.7 / 37.95``; the range is the tank (T3CO's day-cab tank, 300 US
  gal) x mpg.

Known T3CO 2.0.0 pitfalls the files avoid: every config override column is written (a missing
one overrides the scenario with 0); ``veh_override_kg`` is set (T3CO's component-mass formula
divides where it should multiply); depreciation is written as the end-of-life residual (year 1
applies the depreciation twice); ``selections`` is a list; lists per year cover the life;
results are read from the file T3CO names on its standard output, and $/mi is
``discounted_tco_dol / disc_total_vmt`` (the ``cumu_*`` columns double-count).
"""

from __future__ import annotations

import csv
import gzip
import io
import json
import math
import os
import re
import shutil
import subprocess
import tomllib
from dataclasses import asdict, dataclass, replace
from importlib import resources
from pathlib import Path

from dray.files import atomic_write
from dray.physics.errors import DrayError, DrayUsageError, check_range

KWH_PER_GGE = 33.7  # T3CO's constants
KWH_PER_GAL_DIESEL = 37.95
L_PER_GAL = 3.785411784
KM_PER_MILE = 1.609344
# the census division of each port: the rows of T3CO's FuelPrices.csv
REGIONS = {"savannah": "South Atlantic", "houston": "West South Central",
           "seattle_tacoma": "Pacific"}
DATA = resources.files("dray.surrogate") / "data" / "t3co"
MARKER = "dray_tco.json"
FILES = ("T3COConfig.csv", "vehicles.csv", "scenarios.csv", "cost_toggles.json",
         "FuelPrices.csv", "tractorweightvars.csv", MARKER)


class TcoError(DrayError):
    """T3CO is missing or failed (exit code 1)."""


def assumptions() -> dict:
    return tomllib.loads((DATA / "assumptions.toml").read_text())


@dataclass(frozen=True)
class Duty:
    """A truck on a port's drayage work, as the TCO needs it (US units where T3CO uses them)."""

    name: str
    truck: str
    powertrain: str  # electric | diesel
    port: str
    annual_miles: float  # per truck
    payload_kg: float  # distance-weighted mean
    empty_mass_kg: float
    energy_per_mile: float  # electric: wall-side kWh/mi; diesel: US gal/mi
    pack_kwh_per_mile: float  # electric: at the pack (NaN for diesel)
    usable_kwh: float  # electric: one charge's usable energy (NaN for diesel)
    pack_kwh: float  # electric: the pack (0 for diesel)
    power_kw: float  # motors' combined peak or the engine's rated power
    price: float  # dray's energy price: $/kWh at the wall or $/L
    fleet_cost_per_mile: float  # the fleet run's energy cost per mile [$/mi]
    source: str  # the fleet folder or the duty text

    @property
    def energy_unit(self) -> str:
        return "kWh/mi" if self.powertrain == "electric" else "gal/mi"

    @property
    def mpgge(self) -> float:
        if self.powertrain == "electric":
            return KWH_PER_GGE / self.energy_per_mile
        return (1.0 / self.energy_per_mile) * KWH_PER_GGE / KWH_PER_GAL_DIESEL

    @property
    def range_mi(self) -> float:
        if self.powertrain == "electric":
            return self.usable_kwh / self.pack_kwh_per_mile
        tank_gal = assumptions()["diesel"]["fs_kwh"] / KWH_PER_GAL_DIESEL
        return tank_gal / self.energy_per_mile

    @property
    def price_t3co_unit(self) -> float:
        """dray's price in FuelPrices units: $/kWh (electric) or $/US gal (diesel)."""
        return self.price if self.powertrain == "electric" else self.price * L_PER_GAL


def _duty(spec, s: dict, trips, name: str, source: str) -> Duty:
    """A duty from a fleet run's spec, summary and trips."""
    from dray.datasets.summary import vehicle_summary

    veh = spec.vehicle(0.0)
    km = float(trips["distance_km"].sum())
    miles = km / KM_PER_MILE
    payload = float((trips["payload_kg"] * trips["distance_km"]).sum() / km)
    months = len(spec.months)
    annual = miles / spec.trucks * 12.0 / months
    energy = float(trips["energy"].sum())
    if spec.powertrain == "electric":
        pack_per_mi = energy / miles
        per_mi = pack_per_mi / spec.charger_efficiency
        usable = float(s["usable_kwh_per_charge"])
        pack, price = float(veh.battery_kwh), spec.price_kwh
    else:
        pack_per_mi = usable = math.nan
        per_mi = energy / L_PER_GAL / miles
        pack, price = 0.0, spec.price_l
    return Duty(name=name, truck=spec.truck, powertrain=spec.powertrain, port=spec.port,
                annual_miles=annual, payload_kg=payload, empty_mass_kg=veh.empty_mass_kg,
                energy_per_mile=per_mi, pack_kwh_per_mile=pack_per_mi, usable_kwh=usable,
                pack_kwh=pack, power_kw=float(vehicle_summary(veh)["power_kw"]), price=price,
                fleet_cost_per_mile=float(trips["cost"].sum()) / miles, source=source)


def _by_season(spec, s: dict, trips, name: str, source: str, by_season: bool) -> list[Duty]:
    """The duty of a fleet run: one (the distance-weighted year), or one per season (each with
    that season's energy per mile, payload and cost, at the year's annual miles)."""
    year = _duty(spec, s, trips, name, source)
    if not by_season:
        return [year]
    from dray.datasets.build import SEASON

    season = trips["month"].map(SEASON)
    return [replace(_duty(spec, s, trips[season == sn], f"{name} {sn}", source),
                    annual_miles=year.annual_miles)
            for sn in dict.fromkeys(SEASON.values()) if (season == sn).any()]


def duty_from_fleet(folder: str | Path, by_season: bool = False) -> list[Duty]:
    """The duty of a ``dray fleet --out FOLDER`` run (its summary.json and trips.parquet); with
    ``by_season`` one per season."""
    import pandas as pd

    from .fleet import FleetSpec

    f = Path(folder)
    try:
        s = json.loads((f / "summary.json").read_text())
        trips = pd.read_parquet(f / "trips.parquet")
    except FileNotFoundError as exc:
        raise DrayUsageError(f"--fleet {f}: no {Path(exc.filename).name} there (a folder "
                             "written by 'dray fleet --out FOLDER')") from None
    except (OSError, ValueError) as exc:
        raise DrayUsageError(f"--fleet {f}: not a readable fleet run ({exc})") from None
    raw = dict(s.get("spec", {}))
    try:
        raw["distance_km"] = tuple(raw["distance_km"])
        raw["months"] = tuple(raw["months"])
        spec = FleetSpec(**raw)
    except (KeyError, TypeError) as exc:
        raise DrayUsageError(f"--fleet {f}: summary.json has no fleet spec dray can read "
                             f"({exc})") from None
    return _by_season(spec, s, trips, f"{spec.truck}@{spec.port} ({f.name})", str(f),
                      by_season)


DUTY_KEYS = {"truck": str, "port": str, "annual_miles": float, "payload_kg": float,
             "name": str, "trucks": int}


def parse_duty(text: str) -> dict:
    """``truck=electric,port=savannah,annual_miles=60000,payload_kg=12000[,name=...]``."""
    out: dict = {}
    for item in filter(None, (p.strip() for p in text.split(","))):
        k, eq, v = item.partition("=")
        k = k.strip()
        if not eq or k not in DUTY_KEYS:
            raise DrayUsageError(f"--duty '{text}': '{item}' is not KEY=VALUE with KEY one of "
                                 f"{', '.join(DUTY_KEYS)}")
        try:
            out[k] = DUTY_KEYS[k](v.strip())
        except ValueError:
            raise DrayUsageError(f"--duty '{text}': {k} = {v!r} is not a number") from None
    for k in ("truck", "annual_miles", "payload_kg"):
        if k not in out:
            raise DrayUsageError(f"--duty '{text}': {k}= is missing (truck, annual_miles and "
                                 "payload_kg are required; port defaults to savannah)")
    check_range("--duty payload_kg", out["payload_kg"], 0.0, 30_000.0, "kg", DrayUsageError)
    return out


def duty_from_text(text: str, model: str | Path | None = None, by_season: bool = False
                   ) -> list[Duty]:
    """A duty defined without a fleet run: the year of ``trucks`` (default 4) such trucks at the
    port, every trip predicted by the surrogate (as ``dray fleet`` does); with ``by_season``
    one per season."""
    from .fleet import FleetSpec, run_fleet, summarize

    d = parse_duty(text)
    spec = FleetSpec(port=d.get("port", "savannah"), trucks=d.get("trucks", 4),
                     annual_miles=d["annual_miles"], truck=d["truck"],
                     payload_dist=f"fixed:{d['payload_kg']:g}")
    res = run_fleet(spec, model=model)
    name = d.get("name") or f"{spec.truck}@{spec.port} {d['payload_kg']:g} kg"
    return _by_season(spec, summarize(res), res["trips"], name, text, by_season)


# --------------------------------------------------------------------------- writing
def _years(value, life: int) -> list[float]:
    """A T3CO per-year list of ``life`` entries (a scalar repeated, a list extended with its
    last value)."""
    v = list(value) if isinstance(value, list | tuple) else [value]
    return (v + [v[-1]] * life)[:life]


def _lst(values) -> str:
    return "[" + ",".join(f"{float(x):.10g}" for x in values) + "]"


def _fuel_rows(duties: list[Duty], prices: str, first: int, life: int
               ) -> tuple[list[list[str]], dict[str, str]]:
    """FuelPrices rows and the region each duty's scenario names."""
    years = [str(first + k) for k in range(life)]
    region_of: dict[str, str] = {}
    rows: list[list[str]] = []
    if prices == "t3co":
        with (DATA / "FuelPrices.csv").open(encoding="utf-8-sig", newline="") as fh:
            table = list(csv.DictReader(fh))
        wanted = {REGIONS[d.port] for d in duties}
        for r in table:
            if r["Region"] in wanted and r["Fuel"] in ("electricity_dol_per_kwh",
                                                        "diesel_dol_per_gal"):
                rows.append([r["Region"], r["Fuel"], *(r[y] for y in years)])
        region_of = {d.name: REGIONS[d.port] for d in duties}
    else:  # dray's own prices, flat over the life, one region per duty
        for k, d in enumerate(duties):
            region = f"dray duty {k + 1}"
            region_of[d.name] = region
            fuel = ("electricity_dol_per_kwh" if d.powertrain == "electric"
                    else "diesel_dol_per_gal")
            rows.append([region, fuel, *(f"{d.price_t3co_unit:.10g}" for _ in years)])
    return [["Region", "Fuel", *years], *rows], region_of


def _csv_text(rows: list[list]) -> str:
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerows(rows)
    return buf.getvalue()


def write_inputs(duties: list[Duty], out: str | Path, prices: str = "dray",
                 life_years: int | None = None) -> list[Path]:
    """Write the T3CO input set of ``duties`` into ``out`` (a new or empty folder, or one this
    function wrote before: its inputs are replaced, T3CO's results kept)."""
    if prices not in ("dray", "t3co"):
        raise DrayUsageError(f"--prices {prices!r}: valid: dray (the fleet run's prices), t3co "
                             "(T3CO's own by census division)")
    if not duties:
        raise DrayUsageError("nothing to export: give --fleet FLEET_DIR or --duty SPEC")
    a = assumptions()
    c = a["common"]
    life = int(life_years if life_years is not None else c["vehicle_life_yr"])
    check_range("--life-years", life, 1, 20, "years", DrayUsageError)
    first = int(c["model_year"])
    if prices == "t3co" and first + life - 1 > 2050:
        raise DrayUsageError(f"--life-years {life}: T3CO's prices end in 2050; the valid range "
                             f"is 1..{2050 - first + 1} from model year {first}")
    names = [d.name for d in duties]
    if len(set(names)) != len(names):
        raise DrayUsageError("two duties share the name "
                             f"{next(n for n in names if names.count(n) > 1)!r}; name them "
                             "apart (--duty ...,name=NAME)")
    out = Path(out)
    if out.exists() and any(out.iterdir()) and not (out / MARKER).is_file():
        raise DrayUsageError(f"--out {out} holds files dray did not write; give an empty or "
                             "new folder")
    out.mkdir(parents=True, exist_ok=True)
    fuel, region_of = _fuel_rows(duties, prices, first, life)
    residual = (1.0 - c["depreciation_rate_per_yr"]) ** life
    veh_cols = ["selection", "veh_pt_type", "fc_eff_type", "fc_max_kw", "fs_kwh", "mc_max_kw",
                "ess_max_kwh", "chg_eff", "glider_kg", "trans_kg", "cargo_kg", "fc_base_kg",
                "fs_kwh_per_kg", "fc_kw_per_kg", "mc_pe_kg_per_kw", "mc_pe_base_kg",
                "ess_kg_per_kwh", "ess_base_kg", "veh_override_kg", "max_soc", "min_soc"]
    sc_cols = ["selection", "scenario_name", "fuel_type", "mpgge", "primary_fuel_range_mi",
               "region", "model_year", "vehicle_life_yr", "vmt", "discount_rate_pct_per_yr",
               "vehicle_glider_cost_dol", "markup_pct", "tax_rate_pct", "ess_cost_dol_per_kwh",
               "pe_mc_cost_dol_per_kw", "pe_mc_base_cost_dol", "plug_base_cost_dol",
               "fc_ice_cost_dol_per_kw", "fc_ice_base_cost_dol", "fs_cost_dol_per_kwh",
               "residual_rate_pct", "maint_oper_cost_dol_per_mi", "gvwr_credit_kg",
               "ess_max_charging_power_kw", "insurance_rates_pct_per_yr", "gvwr_kg",
               "plf_ref_veh_empty_mass_kg", "plf_weight_distribution_file", "shifts_per_year",
               "downtime_oppy_cost_dol_per_hr", "fdt_num_free_dwell_trips",
               "fdt_available_freetime_hr", "fdt_avg_overhead_hr_per_dwell_hr",
               "mr_planned_downtime_hr_per_yr", "mr_unplanned_downtime_hr_per_mi",
               "mr_tire_replace_downtime_hr_per_event", "mr_avg_tire_life_mi"]
    vehicles, scenarios = [veh_cols], [sc_cols]
    for k, d in enumerate(duties, start=1):
        elec = d.powertrain == "electric"
        vehicles.append([k, "BEV" if elec else "Conv", "", 0 if elec else f"{d.power_kw:.6g}",
                         0 if elec else a["diesel"]["fs_kwh"], f"{d.power_kw:.6g}" if elec else 0,
                         f"{d.pack_kwh:.6g}", 1.0 if elec else 0, "", "",
                         f"{d.payload_kg:.6g}", "", "", "", "", "", "", "",
                         f"{d.empty_mass_kg + d.payload_kg:.6g}", c["max_soc"], c["min_soc"]])
        p = a["electric" if elec else "diesel"]
        scenarios.append([
            k, d.name, "electricity" if elec else "diesel", f"{d.mpgge:.10g}",
            f"{d.range_mi:.10g}", region_of[d.name], first, life,
            _lst(_years(d.annual_miles, life)), c["discount_rate_pct_per_yr"],
            c["vehicle_glider_cost_dol"], c["markup_pct"], c["tax_rate_pct"],
            c["ess_cost_dol_per_kwh"], c["pe_mc_cost_dol_per_kw"], c["pe_mc_base_cost_dol"],
            c["plug_base_cost_dol"], c["fc_ice_cost_dol_per_kw"], c["fc_ice_base_cost_dol"],
            c["fs_cost_dol_per_kwh"], f"{residual:.10g}",
            _lst(_years(c["maint_oper_cost_dol_per_mi"], life)), p["gvwr_credit_kg"],
            c["ess_max_charging_power_kw"], _lst(_years(c["insurance_rates_pct_per_yr"], life)),
            c["gvwr_kg"], c["plf_ref_veh_empty_mass_kg"], "./tractorweightvars.csv",
            _lst(_years(c["shifts_per_year"], life)), c["downtime_oppy_cost_dol_per_hr"],
            c["fdt_num_free_dwell_trips"], c["fdt_available_freetime_hr"],
            c["fdt_avg_overhead_hr_per_dwell_hr"], c["mr_planned_downtime_hr_per_yr"],
            _lst(_years(c["mr_unplanned_downtime_hr_per_mi"], life)),
            c["mr_tire_replace_downtime_hr_per_event"], c["mr_avg_tire_life_mi"]])
    config = [["analysis_id", "selections", "vehicle_file", "scenario_file", "cost_toggles_file",
               "fuel_prices_file", "vehicle_life_yr", "fs_fueling_rate_diesel_gpm",
               "fdt_frac_full_charge_bounds", "include_calcs", "dst_dir", "resfile_suffix"],
              [0, _lst(range(1, len(duties) + 1)), "./vehicles.csv",
               "./scenarios.csv", "./cost_toggles.json", "./FuelPrices.csv", life,
               c["fs_fueling_rate_diesel_gpm"], _lst(c["fdt_frac_full_charge_bounds"]), "TRUE",
               "./results", "dray"]]
    toggles = {"Energy": {"run_fastsim": False}, "OperatingCosts": {"eia_fuel_prices": False}}
    basis = {"written_by": "dray tco export", "prices": prices, "life_years": life,
             "model_year": first, "assumptions": a["source"],
             "energy_basis": {"electric": "wall-side kWh per mile (pack energy / charger "
                                          "efficiency): mpgge = 33.7 / (kWh/mi)",
                              "diesel": "US gal per mile: mpgge = mpg x 33.7 / 37.95"},
             "duties": [_finite({**asdict(d), "selection": k, "mpgge": d.mpgge,
                                 "range_mi": d.range_mi, "energy_unit": d.energy_unit,
                                 "region": region_of[d.name]})
                        for k, d in enumerate(duties, start=1)]}
    texts = {"T3COConfig.csv": _csv_text(config), "vehicles.csv": _csv_text(vehicles),
             "scenarios.csv": _csv_text(scenarios), "FuelPrices.csv": _csv_text(fuel),
             "cost_toggles.json": json.dumps(toggles, indent=1) + "\n",
             MARKER: json.dumps(basis, indent=1, allow_nan=False) + "\n"}
    written = []
    for fname, text in texts.items():
        atomic_write(out / fname, lambda p, t=text: p.write_text(t))
        written.append(out / fname)
    weights = out / "tractorweightvars.csv"
    if not weights.is_file():
        with gzip.open(str(DATA / "tractorweightvars.csv.gz"), "rb") as src:
            data = src.read()
        atomic_write(weights, lambda p: p.write_bytes(data))
    written.append(weights)
    return written


def _finite(d: dict) -> dict:
    """NaN (what a diesel duty has no value for) as null: dray_tco.json is strict JSON."""
    return {k: (None if isinstance(v, float) and not math.isfinite(v) else v)
            for k, v in d.items()}


# --------------------------------------------------------------------------- running
INSTALL_HINT = ("install it into its own environment: python3 -m venv ~/.t3co && "
                "~/.t3co/bin/pip install t3co, then give --t3co-python ~/.t3co/bin/python "
                "(or set DRAY_T3CO_PYTHON)")


def find_t3co_python(given: str | Path | None = None) -> str:
    """T3CO's interpreter: ``given``, else ``$DRAY_T3CO_PYTHON``; checked to import t3co."""
    py = str(given) if given else os.environ.get("DRAY_T3CO_PYTHON", "")
    if not py:
        raise TcoError(f"T3CO not found (no --t3co-python and no DRAY_T3CO_PYTHON); "
                       f"{INSTALL_HINT}")
    exe = shutil.which(py) or py
    if not Path(exe).is_file():
        raise TcoError(f"--t3co-python {py}: no such interpreter; {INSTALL_HINT}")
    try:
        p = subprocess.run([exe, "-c", "import t3co"], capture_output=True, text=True,
                           timeout=120)
    except (OSError, subprocess.TimeoutExpired) as exc:
        raise TcoError(f"--t3co-python {py} cannot run ({exc}); {INSTALL_HINT}") from None
    if p.returncode != 0:
        raise TcoError(f"--t3co-python {py} has no t3co package; {INSTALL_HINT}")
    return exe


def _last_line(text: str) -> str:
    lines = [ln.strip() for ln in text.strip().splitlines() if ln.strip()]
    return lines[-1] if lines else "no message"


def run_t3co(folder: str | Path, python: str | Path | None = None,
             timeout_s: float = 900.0) -> list[dict]:
    """Run T3CO on an exported folder; one result per duty, beside dray's own figures."""
    import pandas as pd

    f = Path(folder)
    if not (f / MARKER).is_file() or not (f / "T3COConfig.csv").is_file():
        raise DrayUsageError(f"{f}: not a folder written by 'dray tco export' (no {MARKER})")
    basis = json.loads((f / MARKER).read_text())
    exe = find_t3co_python(python)
    try:
        p = subprocess.run([exe, "-m", "t3co.cli.sweep", "--config",
                            str((f / "T3COConfig.csv").resolve()), "--analysis-id", "0"],
                           cwd=str(f), capture_output=True, text=True, timeout=timeout_s)
    except subprocess.TimeoutExpired:
        raise TcoError(f"T3CO did not finish within {timeout_s:g} s") from None
    m = re.search(r"T3CO results saved to:\s*(\S.*?\.csv)", p.stdout)
    if p.returncode != 0 or not m:
        raise TcoError(f"T3CO failed: {_last_line(p.stderr or p.stdout)}")
    res = pd.read_csv(m.group(1).strip())
    out = []
    for d in basis["duties"]:
        row = res[res["selection"] == d["selection"]]
        if row.empty:
            raise TcoError(f"T3CO's results have no row for selection {d['selection']} "
                           f"({d['name']})")
        r = row.iloc[0]
        year1 = json.loads(r["tco_per_year"])[0]
        tco, vmt = float(r["discounted_tco_dol"]), float(r["disc_total_vmt"])
        out.append({"truck": d["truck"], "duty": d["name"], "powertrain": d["powertrain"],
                    "port": d["port"], "scenario_name": str(r["scenario_name"]),
                    "energy_per_mile": d["energy_per_mile"], "energy_unit": d["energy_unit"],
                    "energy_basis": basis["energy_basis"][d["powertrain"]],
                    "mpgge_written": d["mpgge"], "mpgge_t3co": float(r["mpgge"]),
                    "range_mi_written": d["range_mi"],
                    "range_mi_t3co": float(r["vehicle_range_mi"]),
                    "discounted_tco_dol": tco, "levelized_dol_per_mi": tco / vmt,
                    "fuel_cost_year1_dol": float(year1["oper_costs_dol_fuel_cost_dol_per_yr"]),
                    "vmt_year1_mi": float(year1["oper_costs_dol_distance_traveled_mi_per_yr"]),
                    "prices": basis["prices"], "life_years": basis["life_years"],
                    "results_file": m.group(1).strip()})
    return out

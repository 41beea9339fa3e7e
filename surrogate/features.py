"""The surrogate's feature contract: one function from (route, weather, truck, payload) to features.

Training reads the same statistics from dataset rows (computed there by
:func:`dray.datasets.summary.route_summary` / ``weather_summary`` from the
route and weather alone, never from simulation results); prediction computes
them from a user's route and conditions with the same functions, so the two
paths cannot drift apart.  This module imports neither torch nor any training
library.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # pandas only where a DataFrame is asked for: the predict path runs without it
    import pandas as pd

from dray.datasets.summary import TRUCK_COLUMNS
from dray.physics.vocabulary import Truck


@dataclass(frozen=True)
class Feature:
    name: str
    unit: str
    meaning: str
    low: float  # physically valid range (the training range is recorded per model)
    high: float


_COMMON = [
    Feature("route_distance_km", "km", "route length", 1.0, 1000.0),
    Feature("elevation_gain_per_km", "m/km", "total climb divided by distance", 0.0, 100.0),
    Feature("elevation_gain_1km_per_km", "m/km", "climb of the elevation averaged over 1 km "
            "(long-wave relief: without bumps and DEM or GPS noise a truck rides over on its "
            "momentum) divided by distance", 0.0, 100.0),
    Feature("elevation_loss_per_km", "m/km", "total descent divided by distance", 0.0, 100.0),
    Feature("net_elevation_per_km", "m/km", "(end - start elevation) / distance", -60.0, 60.0),
    Feature("max_elevation_m", "m", "highest point of the route", -100.0, 4000.0),
    Feature("mean_abs_grade_pct", "%", "distance-weighted mean absolute grade", 0.0, 15.0),
    Feature("grade_p95_pct", "%", "95th percentile of absolute grade by distance", 0.0, 30.0),
    Feature("share_uphill_gt2pct", "1", "share of distance climbing more than 2 %", 0.0, 1.0),
    Feature("share_downhill_gt2pct", "1", "share of distance descending more than 2 %", 0.0, 1.0),
    Feature("stops_per_km", "1/km", "stop points (signals, signs, gates) per km", 0.0, 10.0),
    Feature("stop_dwell_s_per_km", "s/km", "total standstill time at stops per km", 0.0, 600.0),
    Feature("limit_drops_per_km", "1/km", "decreases of the speed limit per km", 0.0, 10.0),
    Feature("mean_limit_kph", "km/h", "distance-weighted mean speed limit", 5.0, 140.0),
    Feature("sd_limit_kph", "km/h", "distance-weighted standard deviation of the limit", 0.0, 80.0),
    Feature("min_limit_kph", "km/h", "lowest speed limit on the route", 1.0, 140.0),
    Feature("share_highway", "1", "share of distance with a limit of 55 mph or more", 0.0, 1.0),
    Feature("free_flow_speed_kph", "km/h", "distance / time at the speed limits", 5.0, 140.0),
    Feature("temp_mean_c", "degC", "distance-weighted mean ambient temperature", -50.0, 60.0),
    Feature("temp_min_c", "degC", "lowest ambient temperature along the route", -50.0, 60.0),
    Feature("temp_max_c", "degC", "highest ambient temperature along the route", -50.0, 60.0),
    Feature("temp_start_c", "degC", "ambient temperature at departure (the pack and tyres start "
            "soaked to it; BTMS heating below 20 degC, cooling above 30 degC)", -50.0, 60.0),
    Feature("air_density_mean_kgm3", "kg/m^3", "distance-weighted mean air density", 0.6, 1.6),
    Feature("headwind_mean_mps", "m/s", "distance-weighted mean head-wind component", -40.0, 40.0),
    Feature("wind_mps", "m/s", "distance-weighted mean wind speed", 0.0, 40.0),
    Feature("gross_mass_kg", "kg", "gross vehicle mass", 5000.0, 40000.0),
    # physics-informed indices (from the inputs alone): road-load energy scales per 100 km
    Feature("aero_index_kwh_per_100km", "kWh/100 km",
            "1/2 rho CdA v^2 at the distance-weighted limit speed (head wind added)",
            0.0, 1000.0),
    Feature("rolling_index_kwh_per_100km", "kWh/100 km", "M g x the tyres' label Crr",
            0.0, 1000.0),
    Feature("climb_index_kwh_per_100km", "kWh/100 km", "M g x elevation gain per km",
            0.0, 5000.0),
    Feature("stop_index_kwh_per_100km", "kWh/100 km",
            "M x kinetic energy per kg shed per km: braking to rest at each stop and the end "
            "from the limit there, and at every limit drop", 0.0, 5000.0),
    Feature("start_limit_kph", "km/h", "speed limit where the trip starts", 1.0, 140.0),
    Feature("config_bobtail", "1", "1 for a bobtail tractor, else 0", 0.0, 1.0),
    Feature("config_flatbed", "1", "1 for tractor + flatbed, else 0 (0/0: container)", 0.0, 1.0),
    # the truck through its parameters (truck file, body, tyres): one model per powertrain
    Feature("drag_area_m2", "m^2", "cd0(body) x cd_factor x frontal area of the combination",
            0.5, 15.0),
    Feature("empty_mass_kg", "kg", "tractor (with pack), chassis and body without payload",
            4000.0, 30000.0),
    Feature("power_kw", "kW", "the engine's rated power or the motors' combined peak power",
            50.0, 3000.0),
    Feature("governed_speed_kph", "km/h", "the truck's governed top speed", 50.0, 160.0),
    Feature("rpm_at_90kph", "rpm", "engine or motor speed at 90 km/h in top gear", 300.0,
            20000.0),
    Feature("tyre_crr_kg_per_t", "kg/t", "the tyres' rolling resistance at the EU label's "
            "test conditions (their class)", 2.0, 15.0),
    Feature("warm_start", "1", "1: departs with tyres, oils and engine at work temperature; "
            "0: soaked to the ambient", 0.0, 1.0),
]
_ELECTRIC = [
    Feature("battery_kwh", "kWh", "pack nominal energy", 100.0, 1200.0),
    Feature("soc0", "1", "state of charge at departure", 0.0, 1.0),
    Feature("pack_voltage_v", "V", "pack nominal voltage (cells in series x cell voltage)",
            100.0, 1500.0),
    Feature("btms_heat_index_kwh_per_100km", "kWh/100 km",
            "electric energy to warm a pack soaked at the start temperature to 22 degC, "
            "limited by heater power x trip time (parameter-set BTMS values)", 0.0, 5000.0),
    Feature("btms_cool_index_kwh_per_100km", "kWh/100 km",
            "the same for cooling a pack that starts above 30 degC down to 28 degC",
            0.0, 5000.0),
]
_TIME = [
    Feature("trip_hours_per_100km", "h/100 km", "(free-flow time + stop dwell) per 100 km",
            0.0, 100.0),
    Feature("hvac_index_kwh_per_100km", "kWh/100 km",
            "trip time x the truck's HVAC load curve at the mean temperature", 0.0, 1000.0),
]
_DIESEL = [
    Feature("engine_displacement_l", "l", "engine displacement", 3.0, 25.0),
]
FEATURES = {"electric": _COMMON + _TIME + _ELECTRIC, "diesel": _COMMON + _TIME + _DIESEL}
TARGETS = {"electric": ("kwh_per_100km", "kWh/100 km", "battery_net_kwh", "kWh"),
           "diesel": ("l_per_100km", "L/100 km", "fuel_l", "L")}
MONOTONE_INCREASING = ("gross_mass_kg",)  # physics: more mass never less energy


# the bodies the features encode (one-hot config_bobtail / config_flatbed, else container)
FEATURE_BODIES = ("container", "bobtail", "flatbed")


def feature_names(truck: str) -> list[str]:
    return [f.name for f in FEATURES[truck]]


def glossary_markdown() -> str:
    lines = ["| feature | unit | meaning | valid range |", "|---|---|---|---|"]
    seen = set()
    for truck in Truck:
        for f in FEATURES[truck]:
            if f.name not in seen:
                seen.add(f.name)
                lines.append(f"| {f.name} | {f.unit} | {f.meaning} | {f.low:g}..{f.high:g} |")
    return "\n".join(lines) + "\n"


def from_stats(stats: pd.DataFrame | dict, truck: str, as_frame: bool = True):
    """Features from route/weather statistics and vehicle columns (dataset rows or one trip).

    Computed on numpy columns, so a single trip costs well under a millisecond; a
    DataFrame at the end, or with ``as_frame=False`` a dict of arrays in contract order
    (the predict path then never imports pandas).
    """
    if isinstance(stats, dict):
        col = {k: np.asarray([v]) for k, v in stats.items()}
    else:
        col = {k: stats[k].to_numpy() for k in stats.columns}

    def f(name):
        return col[name].astype(np.float64)

    km = f("route_distance_km")
    config = col["config"].astype(str)
    unknown = sorted(set(config.tolist()) - set(FEATURE_BODIES))
    if unknown:
        from dray.physics.errors import ModelError

        raise ModelError(f"the surrogate's features describe the bodies "
                         f"{', '.join(FEATURE_BODIES)}; '{unknown[0]}' is not among them (no "
                         f"model is trained on it: simulate it with dray simulate --config "
                         f"{unknown[0]})")
    cda = f("drag_area_m2")
    v = f("mean_limit_kph") / 3.6
    m = f("gross_mass_kg")
    to_kwh100 = 1e5 / 3.6e6  # N (J/m) -> kWh/100 km
    out = {
        "route_distance_km": km,
        "elevation_gain_per_km": f("elevation_gain_m") / km,
        "elevation_gain_1km_per_km": f("elevation_gain_1km_m") / km,
        "elevation_loss_per_km": f("elevation_loss_m") / km,
        "net_elevation_per_km": f("net_elevation_m") / km,
        "max_elevation_m": f("max_elevation_m"),
        "mean_abs_grade_pct": f("mean_abs_grade_pct"),
        "grade_p95_pct": f("grade_p95_pct"),
        "share_uphill_gt2pct": f("share_uphill_gt2pct"),
        "share_downhill_gt2pct": f("share_downhill_gt2pct"),
        "stops_per_km": f("stops_per_km"),
        "stop_dwell_s_per_km": f("stop_dwell_s") / km,
        "limit_drops_per_km": f("limit_drops_per_km"),
        "mean_limit_kph": f("mean_limit_kph"),
        "sd_limit_kph": f("sd_limit_kph"),
        "min_limit_kph": f("min_limit_kph"),
        "share_highway": f("share_highway"),
        "free_flow_speed_kph": km / (f("free_flow_time_s") / 3600.0),
        "temp_mean_c": f("temp_mean_c"),
        "temp_min_c": f("temp_min_c"),
        "temp_max_c": f("temp_max_c"),
        "temp_start_c": f("temp_start_c"),
        "air_density_mean_kgm3": f("air_density_mean_kgm3"),
        "headwind_mean_mps": f("headwind_mean_mps"),
        "wind_mps": f("wind_mps"),
        "gross_mass_kg": m,
        "aero_index_kwh_per_100km": (0.5 * f("air_density_mean_kgm3") * cda
                                     * (v + f("headwind_mean_mps")) ** 2 * to_kwh100),
        "rolling_index_kwh_per_100km": (m * 9.80665 * f("tyre_crr_kg_per_t") / 1000
                                        * to_kwh100),
        "climb_index_kwh_per_100km": m * 9.80665 * f("elevation_gain_m") / km / 1000 * to_kwh100,
        "stop_index_kwh_per_100km": m * f("kinetic_j_per_kg_per_km") / 1000 * to_kwh100,
        "start_limit_kph": f("start_limit_kph"),
        "config_bobtail": (config == "bobtail").astype(np.float64),
        "config_flatbed": (config == "flatbed").astype(np.float64),
    }
    out.update({k: f(k) for k in TRUCK_COLUMNS[truck]})  # the truck's parameters as they are
    hours = (f("free_flow_time_s") + f("stop_dwell_s")) / 3600.0
    per100 = 100.0 / km
    out["trip_hours_per_100km"] = hours * per100
    temps, loads = _hvac_curve(truck)
    out["hvac_index_kwh_per_100km"] = hours * np.interp(f("temp_mean_c"), temps, loads) * per100
    if truck == "electric":
        b = f("battery_kwh")
        out["battery_kwh"] = b
        out["soc0"] = f("soc0")
        bt = _btms()
        t0 = f("temp_start_c")
        heat = b * bt["c_per_kwh"] * np.maximum(0.0, bt["heat_off"] - t0) / 3.6e6 / bt["cop_h"]
        heat = np.minimum(heat, b * bt["heat_kw_per_kwh"] / bt["cop_h"] * hours)
        heat = np.where(t0 < bt["heat_on"], heat, 0.0)
        cool = b * bt["c_per_kwh"] * np.maximum(0.0, t0 - bt["cool_off"]) / 3.6e6 / bt["cop_c"]
        cool = np.minimum(cool, b * bt["cool_kw_per_kwh"] / bt["cop_c"] * hours)
        cool = np.where(t0 > bt["cool_on"], cool, 0.0)
        out["btms_heat_index_kwh_per_100km"] = heat * per100
        out["btms_cool_index_kwh_per_100km"] = cool * per100
    cols = {k: out[k] for k in feature_names(truck)}
    if not as_frame:
        return cols
    import pandas as pd

    return pd.DataFrame(cols)


@lru_cache(maxsize=2)
def _hvac_curve(truck: str):
    from dray.physics import load_truck

    a = load_truck(truck).auxiliaries
    return np.asarray(a.hvac_load_temp_degc), np.asarray(a.hvac_load_kw)


@lru_cache(maxsize=1)
def _btms() -> dict[str, float]:
    from dray.physics import load_truck

    t = load_truck("electric")
    bp, cell = t.battery, t.cell.cell
    per_kwh = cell.heat_capacity_j_per_k / (cell.energy_nominal_wh / 1000.0)
    return {"c_per_kwh": per_kwh + bp.housing_heat_capacity_j_per_k_per_kwh,
            "heat_on": bp.heat_on_below_degc, "heat_off": bp.heat_off_above_degc,
            "cool_on": bp.cool_on_above_degc, "cool_off": bp.cool_off_below_degc,
            "cop_h": bp.heater_cop, "cop_c": bp.chiller_cop,
            "heat_kw_per_kwh": bp.heater_heat_kw_per_kwh,
            "cool_kw_per_kwh": bp.chiller_heat_kw_per_kwh}


def route_stats(route) -> dict:
    """Route statistics of one route (reusable across weathers and vehicles)."""
    from dray.datasets.summary import route_summary

    rs = route_summary(route)
    return {("route_distance_km" if k == "distance_km" else k): v for k, v in rs.items()}


def trip_stats(route, weather, vehicle, route_statistics: dict | None = None) -> dict:
    """Route, weather and vehicle statistics of one trip (the columns a dataset row carries)."""
    from dray.datasets.summary import weather_summary

    stats = dict(route_stats(route) if route_statistics is None else route_statistics)
    stats.update(weather_summary(route, weather.on_grid(route.elevation_m)))
    stats.update(vehicle_stats(vehicle))
    return stats


def vehicle_stats(vehicle) -> dict:
    """The vehicle columns of a trip's statistics (:func:`dray.datasets.summary.vehicle_summary`:
    mass, body, pack, SoC and the truck's parameters)."""
    from dray.datasets.summary import vehicle_summary

    return vehicle_summary(vehicle)


def trip_features(route, weather, vehicle, as_frame: bool = True):
    """The feature row of one trip (same code path as training)."""
    return from_stats(trip_stats(route, weather, vehicle), vehicle.powertrain, as_frame)

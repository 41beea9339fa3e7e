"""Public simulation API: vehicles, settings, one trip or a batch, typed results.

    from dray.physics import make_vehicle, read_geojson, Weather, simulate
    veh = make_vehicle("electric", payload_kg=12_000, battery_kwh=450)
    res = simulate(veh, read_geojson("examples/savannah_port_to_pooler.geojson"),
                   Weather(temp_c=5.0))
    res.kwh_per_100km

``Simulation(vehicle, route, weather, settings)`` keeps model, inputs and
numerical settings apart; ``simulate_batch`` steps many scenarios in one
compiled call (grouped by powertrain).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from functools import lru_cache

import numpy as np

from . import layout as L
from .diesel import RPM, build_fuel_map
from .electric import build_loss_map
from .errors import ScenarioError, check_choice, check_range
from .params import (
    DRIVERS,
    DieselTruck,
    Driver,
    ElectricTruck,
    RoadLoad,
    load_driver,
    load_road_load,
    load_truck,
)
from .route import DriveCycle, Route, braking_envelope
from .weather import Weather

CONFIGS = ("container", "bobtail", "flatbed")
J_PER_KWH = 3.6e6


# --------------------------------------------------------------------------- vehicle
@dataclass(frozen=True)
class Vehicle:
    """A truck parameter set in a configuration with a payload (and a pack, if electric)."""

    truck: DieselTruck | ElectricTruck
    config: str
    payload_kg: float
    gross_mass_kg: float
    driver: Driver
    driver_name: str
    road: RoadLoad
    battery_kwh: float | None = None
    soc0: float | None = None
    pack_temp_c: float | None = None

    @property
    def powertrain(self) -> str:
        return self.truck.powertrain

    @property
    def empty_mass_kg(self) -> float:
        c = self.road.configs[self.config]
        return self.truck.curb_mass_kg(self.battery_kwh) + c.chassis_mass_kg + c.body_mass_kg


@lru_cache(maxsize=8)
def _truck(name: str) -> DieselTruck | ElectricTruck:
    return load_truck(name)


@lru_cache(maxsize=1)
def _road() -> RoadLoad:
    return load_road_load()


@lru_cache(maxsize=8)
def _driver(name: str) -> Driver:
    return load_driver(name)


def gross_mass_limit_kg(powertrain: str, road: RoadLoad | None = None) -> float:
    r = road or _road()
    lim = r.limits.gross_mass_legal_kg
    return lim + (r.limits.zero_emission_allowance_kg if powertrain == "electric" else 0.0)


def make_vehicle(truck: str | DieselTruck | ElectricTruck = "electric", *,
                 config: str = "container", payload_kg: float | None = None,
                 gross_mass_kg: float | None = None, battery_kwh: float | None = None,
                 soc0: float | None = None, driver: str = "conservative",
                 pack_temp_c: float | None = None, check_legal: bool = True) -> Vehicle:
    """Build and validate a :class:`Vehicle`.

    Give ``payload_kg`` (default 10,000 kg, a typical loaded 40 ft container)
    or ``gross_mass_kg`` (then the payload is what the mass leaves after
    tractor, chassis and container).  Gross mass must not exceed 36,287 kg
    (80,000 lb), plus 907 kg for the electric truck; the electric pack mass
    follows from the cell count, so a bigger pack costs payload.
    ``pack_temp_c`` is the pack temperature at departure (depot parking);
    ``None`` means soaked to ambient.
    """
    t = _truck(truck) if isinstance(truck, str) else truck
    road = _road()
    check_choice("configuration", config, CONFIGS)
    check_choice("driver", driver, DRIVERS)
    bkwh = None
    if t.powertrain == "electric":
        assert isinstance(t, ElectricTruck)
        bkwh = t.battery.default_size_kwh if battery_kwh is None else battery_kwh
        check_range("battery size", bkwh, 100.0, 1200.0, "kWh")
        bkwh = t.pack_energy_kwh(bkwh)
        soc0 = 0.9 if soc0 is None else soc0
        check_range("initial state of charge", soc0, 0.0, 1.0)
        if soc0 <= 0.0:
            raise ScenarioError("initial state of charge = 0 leaves no energy; valid range 0..1 "
                                "(exclusive of 0)")
    elif battery_kwh is not None or soc0 is not None:
        raise ScenarioError("battery size and initial state of charge apply to the electric "
                            "truck only")
    if pack_temp_c is not None:
        check_range("pack temperature", pack_temp_c, -40.0, 60.0, "degC")
    c = road.configs[config]
    empty = t.curb_mass_kg(bkwh) + c.chassis_mass_kg + c.body_mass_kg
    limit = gross_mass_limit_kg(t.powertrain, road)
    if payload_kg is not None and gross_mass_kg is not None:
        raise ScenarioError("give either payload or gross mass, not both")
    if gross_mass_kg is not None:
        check_range("gross mass", gross_mass_kg, empty, limit if check_legal else 80_000.0, "kg")
        payload = gross_mass_kg - empty
    else:
        payload = 10_000.0 if payload_kg is None else payload_kg
        top = limit - empty if check_legal else 80_000.0
        if config == "bobtail" and payload > 0 and payload_kg is not None:
            raise ScenarioError(f"payload = {payload:g} kg: a bobtail tractor carries no payload "
                                "(valid: 0)")
        if config == "bobtail":
            payload = 0.0
        check_range("payload", payload, 0.0, max(top, 0.0), "kg")
    gross = empty + payload
    return Vehicle(truck=t, config=config, payload_kg=float(payload), gross_mass_kg=float(gross),
                   driver=_driver(driver), driver_name=driver, road=road, battery_kwh=bkwh,
                   soc0=soc0, pack_temp_c=pack_temp_c)


@dataclass(frozen=True)
class Settings:
    """Numerical settings: fixed step and per-step recording."""

    dt_s: float = 1.0
    record: bool = False
    time_limit_factor: float = 3.0
    em_limit: str = "peak"  # "peak" or "continuous" motor limits (performance tests)
    launch_test: bool = False  # full pedal, no driver comfort limits
    # electric: when the pack runs empty, recharge it to the departure SoC (a virtual charge
    # stop without dwell, counted in TripResult.recharges) and drive on, instead of ending
    recharge_when_empty: bool = False

    def __post_init__(self) -> None:
        check_range("time step", self.dt_s, 0.005, 5.0, "s")
        check_choice("motor limit", self.em_limit, ("peak", "continuous"))


# --------------------------------------------------------------------------- results
@dataclass
class TripResult:
    """Per-trip outputs (physics.md section 9).  Energies in kWh unless stated."""

    truck: str
    config: str
    gross_mass_kg: float
    payload_kg: float
    route: str
    distance_km: float
    duration_s: float
    mean_speed_kph: float
    completed: bool
    trace_miss_share: float
    stop_time_s: float
    aux_kwh: float
    aux_by_component_kwh: dict[str, float]
    energy_balance_kwh: dict[str, float]
    mean_temp_c: float
    battery_kwh: float | None = None
    battery_out_kwh: float | None = None
    regen_kwh: float | None = None
    battery_net_kwh: float | None = None
    kwh_per_100km: float | None = None
    initial_soc: float | None = None
    final_soc: float | None = None
    min_soc: float | None = None
    max_cell_temp_c: float | None = None
    battery_depleted: bool | None = None
    recharges: int | None = None
    fuel_kg: float | None = None
    fuel_l: float | None = None
    l_per_100km: float | None = None
    fuel_kwh: float | None = None
    stuck: bool = False
    trace: object | None = field(default=None, repr=False)

    def to_dict(self) -> dict:
        d = asdict(self)
        d.pop("trace")
        return {k: v for k, v in d.items() if v is not None}

    @property
    def closure_error(self) -> float:
        """Relative gap of the energy bookkeeping (source vs sum of sinks)."""
        b = self.energy_balance_kwh
        return abs(b["source"] - b["sinks"]) / max(abs(b["source"]), 1e-9)


# --------------------------------------------------------------------------- packing
def _route_of(item: Route | DriveCycle) -> tuple[Route, DriveCycle | None]:
    if isinstance(item, DriveCycle):
        return item.as_route(), item
    if isinstance(item, Route):
        return item, None
    raise ScenarioError(f"expected a Route or DriveCycle, got {type(item).__name__}")


def _common_row(veh: Vehicle, route: Route, cycle: DriveCycle | None, wx: dict,
                st: Settings) -> np.ndarray:
    road, tyre, drv = veh.road, veh.road.tyre, veh.driver
    cfg = road.configs[veh.config]
    row = np.zeros(L.NC)
    m = veh.gross_mass_kg
    row[L.C_MASS] = m
    row[L.C_MEQ] = m * (1.0 + tyre.rotating_mass_fraction)
    row[L.C_G] = road.limits.gravity_mps2
    row[L.C_AREA] = road.limits.frontal_area_m2
    row[L.C_CD0] = cfg.cd0
    row[L.C_YK1] = cfg.yaw_k1_per_deg
    row[L.C_YK2] = cfg.yaw_k2_per_deg2
    row[L.C_YCAP] = cfg.yaw_cap_deg
    row[L.C_RW] = veh.truck.vehicle.wheel_radius_m
    row[L.C_MU] = road.limits.tyre_road_friction * road.limits.drive_axle_load_share
    row[L.C_CRR0] = tyre.crr_0
    row[L.C_CRRH] = tyre.crr_h
    row[L.C_LAM] = tyre.lambda_degc
    row[L.C_SH0] = tyre.shift_0_degc
    row[L.C_SHH] = tyre.shift_h_degc
    row[L.C_ALPV] = tyre.alpha_shift_mps
    row[L.C_TAU0] = tyre.tau_0_s
    row[L.C_TAUH] = tyre.tau_h_s
    row[L.C_DTAU] = tyre.delta_tau_mps
    row[L.C_KT] = tyre.k_degc_per_mps
    row[L.C_NT] = tyre.n_degc
    row[L.C_GAMT] = tyre.gamma_mps
    row[L.C_TAREF] = tyre.t_aref_degc
    row[L.C_TIRE0] = wx["temp_k"][0]  # cold start: tyres at ambient
    row[L.C_AMAX] = drv.accel_max_mps2
    row[L.C_AFADE] = drv.accel_fade_speed_mps
    row[L.C_BCOMF] = drv.decel_comfort_mps2
    row[L.C_BMAX] = drv.decel_max_mps2
    row[L.C_KP] = drv.speed_gain_per_s
    row[L.C_KI] = drv.integral_gain_per_s2
    row[L.C_PREV] = drv.preview_s
    row[L.C_DT] = st.dt_s
    row[L.C_TRACE] = 1.0 if cycle is not None else 0.0
    row[L.C_LAUNCH] = 1.0 if st.launch_test else 0.0
    row[L.C_RECHARGE] = 1.0 if st.recharge_when_empty else 0.0
    if cycle is not None:
        row[L.C_TMAX] = float(cycle.time_s[-1]) + st.dt_s
        row[L.C_V0] = float(cycle.speed_mps[0])  # a cycle may start at speed
    else:
        free = float(np.sum(route.ds_m / _limits(veh, route)))
        row[L.C_TMAX] = st.time_limit_factor * free + float(np.sum(route.stop_dwell_s)) + 1800.0
    return row


def _limits(veh: Vehicle, route: Route) -> np.ndarray:
    v = route.speed_limit_mps * veh.driver.speed_factor
    return np.minimum(v, veh.truck.vehicle.governed_speed_mps)


def _electric_row(veh: Vehicle, st: Settings, wx: dict) -> np.ndarray:
    t = veh.truck
    assert isinstance(t, ElectricTruck)
    m, gb, bp, cell, aux = t.motor, t.gearbox, t.battery, t.cell, t.auxiliaries
    row = np.zeros(L.NE - L.NC)
    off = L.NC

    def put(i, val):
        row[i - off] = val

    npar = t.parallel_count(veh.battery_kwh)
    e_kwh = veh.battery_kwh
    put(L.E_NE, m.count)
    put(L.E_TPK, m.peak_torque_nm)
    put(L.E_PPK, m.peak_power_kw * 1e3)
    put(L.E_TCONT, m.continuous_torque_nm)
    put(L.E_PCONT, m.continuous_power_kw * 1e3)
    put(L.E_USECONT, 1.0 if st.em_limit == "continuous" else 0.0)
    put(L.E_WMAX, m.max_speed_rpm * RPM)
    put(L.E_JROT, m.rotor_inertia_kgm2)
    put(L.E_REGHI, m.regen_fade_high_mps)
    put(L.E_REGLO, m.regen_fade_low_mps)
    put(L.E_FD, gb.final_drive_ratio)
    put(L.E_EFD, gb.final_drive_efficiency)
    put(L.E_WE, gb.wheel_end_ratio)
    put(L.E_EWE, gb.wheel_end_efficiency)
    put(L.E_SHT, gb.shift_time_s)
    put(L.E_SHHOLD, gb.shift_hold_s)
    put(L.E_SHGAIN, gb.shift_gain_min_kw * 1e3)
    put(L.E_NCELL, npar * bp.series)
    put(L.E_NPAR, npar)
    put(L.E_QAH, cell.cell.capacity_ah)
    put(L.E_VMIN, cell.cell.voltage_min_v)
    put(L.E_VMAX, cell.cell.voltage_max_v)
    put(L.E_IDIS, cell.cell.current_discharge_max_a)
    put(L.E_ICHG, cell.cell.current_charge_max_a)
    put(L.E_CCELL, cell.cell.heat_capacity_j_per_k)
    put(L.E_RTH, bp.cell_to_housing_k_per_w)
    put(L.E_CH, bp.housing_heat_capacity_j_per_k_per_kwh * e_kwh)
    put(L.E_RHAMB, 1.0 / (bp.housing_to_ambient_w_per_k_per_kwh * e_kwh))
    put(L.E_QHEAT, bp.heater_heat_kw_per_kwh * e_kwh * 1e3)
    put(L.E_QCOOL, bp.chiller_heat_kw_per_kwh * e_kwh * 1e3)
    put(L.E_COPH, bp.heater_cop)
    put(L.E_COPC, bp.chiller_cop)
    put(L.E_HON, bp.heat_on_below_degc + 273.15)
    put(L.E_HOFF, bp.heat_off_above_degc + 273.15)
    put(L.E_CON, bp.cool_on_above_degc + 273.15)
    put(L.E_COFF, bp.cool_off_below_degc + 273.15)
    put(L.E_EA0, cell.ecm.activation_r0_j_per_mol)
    put(L.E_EA1, cell.ecm.activation_r1_j_per_mol)
    put(L.E_TREF, cell.ecm.reference_temp_degc + 273.15)
    put(L.E_SOC0, veh.soc0)
    t_pack = wx["temp_k"][0] if veh.pack_temp_c is None else veh.pack_temp_c + 273.15
    put(L.E_TCELL0, t_pack)
    put(L.E_TH0, t_pack)
    put(L.E_SOCMIN, 0.0)
    put(L.E_HVACON, aux.hvac_kw * 1e3)
    put(L.E_HVACPER, aux.hvac_period_s)
    put(L.E_ABON, aux.air_brake_kw * 1e3)
    put(L.E_ABPER, aux.air_brake_period_s)
    put(L.E_PSON, aux.power_steering_kw * 1e3)
    put(L.E_PSPER, aux.power_steering_period_s)
    put(L.E_PSDUTY, aux.power_steering_duty)
    put(L.E_FANON, aux.cooling_fan_kw * 1e3)
    put(L.E_FANPER, aux.cooling_fan_period_s)
    put(L.E_FANDUTY, aux.cooling_fan_duty)
    put(L.E_AUXCONT, (aux.em_cooling_pump_kw + aux.transmission_pump_kw + aux.electrical_kw) * 1e3)
    return row


def _diesel_row(veh: Vehicle) -> np.ndarray:
    t = veh.truck
    assert isinstance(t, DieselTruck)
    en, tr, aux = t.engine, t.transmission, t.auxiliaries
    row = np.zeros(L.ND - L.NC)
    off = L.NC

    def put(i, val):
        row[i - off] = val

    put(L.D_FD, tr.final_drive_ratio)
    put(L.D_EFD, tr.final_drive_efficiency)
    put(L.D_SHT, tr.shift_time_s)
    put(L.D_SHHOLD, tr.shift_hold_s)
    put(L.D_UPL, tr.upshift_speed_light_rpm * RPM)
    put(L.D_DNL, tr.downshift_speed_light_rpm * RPM)
    put(L.D_DNF, tr.downshift_speed_full_rpm * RPM)
    put(L.D_JENG, en.inertia_kgm2)
    put(L.D_JTR, tr.inertia_kgm2)
    put(L.D_WIDLE, en.idle_speed_rpm * RPM)
    put(L.D_WLAUNCH, en.launch_speed_rpm * RPM)
    put(L.D_WGOV, float(en.full_load_speed_rpm[-1]) * RPM)
    put(L.D_FA, en.fmep_a_kpa * 1e3)
    put(L.D_FB, en.fmep_b_kpa_per_rpm * 1e3)
    put(L.D_FC, en.fmep_c_kpa_per_rpm2 * 1e3)
    put(L.D_VD, en.displacement_l * 1e-3)
    put(L.D_LHV, en.fuel_lhv_mj_per_kg * 1e6)
    put(L.D_CUTM, en.fuel_cut_margin_rpm * RPM)
    put(L.D_FANPER, aux.engine_fan_period_s)
    put(L.D_FANDUTY, aux.engine_fan_duty)
    put(L.D_HVACPER, aux.hvac_period_s)
    put(L.D_ABPER, aux.air_brake_period_s)
    put(L.D_PSPER, aux.power_steering_period_s)
    put(L.D_PSDUTY, aux.power_steering_duty)
    put(L.D_AUXCONST, (aux.transmission_pump_kw + aux.electrical_kw) * 1e3)
    put(L.D_TINMAX, tr.input_torque_max_nm)
    put(L.D_LGEARS, tr.launch_gears)
    put(L.D_LACC, tr.launch_accel_mps2)
    put(L.D_UPRES, tr.upshift_reserve_mps2)
    return row


_TABLES: dict[int, tuple] = {}


def _cached_tables(t, build) -> tuple:
    """Kernel tables of a parameter set, built once per object (identity-keyed, bounded)."""
    hit = _TABLES.get(id(t))
    if hit is not None and hit[0] is t:
        return hit[1]
    if len(_TABLES) > 16:
        _TABLES.clear()
    tabs = build(t)
    _TABLES[id(t)] = (t, tabs)
    return tabs


def _electric_tables(t: ElectricTruck) -> tuple:
    lm = build_loss_map(t.motor)
    c = t.cell
    a = t.auxiliaries
    f = np.ascontiguousarray
    return (f(t.gearbox.ratios), f(t.gearbox.efficiencies), lm.speed0, lm.dspeed,
            lm.loss_w.shape[0], lm.torque0, lm.dtorque, lm.loss_w.shape[1], lm.loss_w,
            f(c.ocv.soc), f(c.ocv.voltage_v), f(c.ecm.soc), f(c.ecm.r0_ohm), f(c.ecm.r1_ohm),
            f(c.ecm.c1_f), f(c.cell.charge_derate_temp_degc), f(c.cell.charge_derate_factor),
            f(a.hvac_load_temp_degc), f(a.hvac_load_kw), f(a.air_brake_duty_temp_degc),
            f(a.air_brake_duty))


def _diesel_tables(t: DieselTruck) -> tuple:
    fm = build_fuel_map(t.engine)
    e, a = t.engine, t.auxiliaries
    f = np.ascontiguousarray
    tr = t.transmission
    return (f(tr.ratios), f(tr.efficiencies), f(tr.upshift_speed_full_rpm * RPM),
            f(e.full_load_speed_rpm * RPM), f(e.full_load_torque_nm), fm.speed0, fm.dspeed,
            fm.fuel_kgps.shape[0], fm.torque0, fm.dtorque, fm.fuel_kgps.shape[1], fm.fuel_kgps,
            f(a.speed_axis_rpm), f(a.engine_fan_kw), f(a.hvac_kw), f(a.air_brake_kw),
            f(a.power_steering_kw), f(a.coolant_pump_kw), f(a.oil_pump_kw),
            f(a.hvac_load_temp_degc), f(a.hvac_load_kw), f(a.air_brake_duty_temp_degc),
            f(a.air_brake_duty))


def _pad(rows: list[np.ndarray], width: int) -> np.ndarray:
    out = np.empty((len(rows), max(width, 2)))
    for i, r in enumerate(rows):
        out[i, : r.size] = r
        out[i, r.size:] = r[-1] if r.size else 0.0
    return out


def _run_group(items: list[tuple[Vehicle, Route, DriveCycle | None, Weather]],
               st: Settings) -> tuple[np.ndarray, np.ndarray, list[dict]]:
    from .kernel import run_diesel, run_electric

    veh0 = items[0][0]
    electric = veh0.powertrain == "electric"
    rows, grids, wxs, stops, dwells, trv, trn, trdt, envs, vlims = ([] for _ in range(10))
    for veh, route, cycle, weather in items:
        wx = weather.on_grid(route.elevation_m)
        wxs.append(wx)
        grids.append(route)
        row_c = _common_row(veh, route, cycle, wx, st)
        row_s = _electric_row(veh, st, wx) if electric else _diesel_row(veh)
        rows.append(np.concatenate([row_c, row_s]))
        vl = _limits(veh, route)
        vlims.append(vl)
        envs.append(braking_envelope(vl, route.ds_m, veh.driver.decel_comfort_mps2))
        if cycle is None:
            s_stop = list(route.stop_distance_m)
            d_stop = list(route.stop_dwell_s)
            if not s_stop or s_stop[-1] < route.length_m - 1e-6:
                s_stop.append(route.length_m)
                d_stop.append(0.0)
            stops.append(np.array(s_stop))
            dwells.append(np.array(d_stop))
            trv.append(np.zeros(2))
            trn.append(2)
            trdt.append(1.0)
        else:
            stops.append(np.zeros(1))
            dwells.append(np.zeros(1))
            trv.append(cycle.speed_mps)
            trn.append(cycle.speed_mps.size)
            trdt.append(cycle.dt_s)
    nmax = max(r.distance_m.size for r in grids)
    P = np.ascontiguousarray(np.vstack(rows))
    args = (
        P,
        np.array([r.distance_m.size for r in grids], np.int64),
        np.array([r.ds_m for r in grids]),
        _pad([r.elevation_m for r in grids], nmax),
        _pad([r.grade_rad for r in grids], nmax),
        _pad(vlims, nmax),
        _pad(envs, nmax),
        _pad([r.heading_rad for r in grids], nmax),
        _pad([w["temp_k"] for w in wxs], nmax),
        _pad([w["rho_kgm3"] for w in wxs], nmax),
        _pad([w["wind_mps"] for w in wxs], nmax),
        _pad([w["wind_from_rad"] for w in wxs], nmax),
        _pad(stops, max(s.size for s in stops)),
        _pad(dwells, max(s.size for s in stops)),
        np.array([s.size if items[i][2] is None else 0 for i, s in enumerate(stops)], np.int64),
        _pad(trv, max(trn)),
        np.array(trn, np.int64),
        np.array(trdt),
    )
    out = np.zeros((len(items), L.NO))
    if st.record:
        kmax = int(math.ceil(P[:, L.C_TMAX].max() / st.dt_s)) + 2
        rec = np.zeros((len(items), L.NR, kmax))
    else:
        rec = np.zeros((0, L.NR, 0))
    if electric:
        run_electric(*args, _cached_tables(veh0.truck, _electric_tables), out, rec)
    else:
        run_diesel(*args, _cached_tables(veh0.truck, _diesel_tables), out, rec)
    return out, rec, wxs


def _result(veh: Vehicle, route: Route, o: np.ndarray, rec: np.ndarray | None, wx: dict,
            st: Settings) -> TripResult:
    kwh = 1.0 / J_PER_KWH
    dist_km = o[L.O_DIST] / 1e3
    dur = o[L.O_TIME]
    elec = veh.powertrain == "electric"
    aux = {"hvac": o[L.O_EHVAC] * kwh, "air_brake": o[L.O_EAB] * kwh,
           "rest": o[L.O_EREST] * kwh}
    if elec:
        aux["btms_heater"] = o[L.O_EHEAT] * kwh
        aux["btms_chiller"] = o[L.O_ECHILL] * kwh
    wheel_side = (o[L.O_EINER] + o[L.O_EAERO] + o[L.O_EROLL] + o[L.O_EGRADE] + o[L.O_EFRIC])
    bal = {
        "source": o[L.O_ESRC] * kwh,
        "inertial": o[L.O_EINER] * kwh, "aero": o[L.O_EAERO] * kwh, "rolling": o[L.O_EROLL] * kwh,
        "grade": o[L.O_EGRADE] * kwh, "potential_mg_dz": o[L.O_EPOT] * kwh,
        "friction_brakes": o[L.O_EFRIC] * kwh, "driveline_loss": o[L.O_EDRV] * kwh,
        "machine_loss": o[L.O_EMACH] * kwh, "auxiliaries": o[L.O_EAUX] * kwh,
        "traction_wheel": o[L.O_ETRAC] * kwh,
    }
    if elec:
        bal["battery_loss"] = o[L.O_ESTLOSS] * kwh
        bal["regen_wheel"] = o[L.O_EREGW] * kwh
        bal["shortfall"] = o[L.O_ESHORT] * kwh
        sinks = wheel_side + o[L.O_EDRV] + o[L.O_EMACH] + o[L.O_ESTLOSS] + o[L.O_EAUX]
        sinks -= o[L.O_ESHORT]
    else:
        bal["clutch_loss"] = o[L.O_ECLUTCH] * kwh
        bal["engine_brake_wheel"] = o[L.O_EENGBRK] * kwh
        sinks = wheel_side + o[L.O_EDRV] + o[L.O_EMACH] + o[L.O_EAUX] + o[L.O_ECLUTCH]
    bal["sinks"] = sinks * kwh
    res = TripResult(
        truck=veh.powertrain, config=veh.config, gross_mass_kg=veh.gross_mass_kg,
        payload_kg=veh.payload_kg, route=route.name, distance_km=dist_km, duration_s=dur,
        mean_speed_kph=(dist_km / (dur / 3600.0)) if dur > 0 else 0.0,
        completed=bool(o[L.O_DONE] > 0.5), trace_miss_share=o[L.O_MISS] / dur if dur else 0.0,
        stop_time_s=o[L.O_DWELL], aux_kwh=o[L.O_EAUX] * kwh, aux_by_component_kwh=aux,
        energy_balance_kwh=bal, mean_temp_c=float(np.mean(wx["temp_k"]) - 273.15),
        stuck=bool(o[L.O_STUCK] > 0.5),
    )
    if elec:
        res.battery_kwh = veh.battery_kwh
        res.battery_out_kwh = o[L.O_EOUT] * kwh
        res.regen_kwh = o[L.O_EIN] * kwh
        res.battery_net_kwh = o[L.O_ESRC] * kwh
        res.kwh_per_100km = res.battery_net_kwh / dist_km * 100.0 if dist_km > 0 else math.nan
        res.initial_soc = veh.soc0
        res.final_soc = o[L.O_SOCEND]
        res.min_soc = o[L.O_SOCMIN]
        res.max_cell_temp_c = o[L.O_TCMAX] - 273.15
        res.battery_depleted = bool(o[L.O_DEPL] > 0.5)
        res.recharges = int(o[L.O_RECH])
    else:
        eng = veh.truck.engine  # type: ignore[union-attr]
        res.fuel_kg = o[L.O_FUEL]
        res.fuel_l = o[L.O_FUEL] / eng.fuel_density_kg_per_l
        res.l_per_100km = res.fuel_l / dist_km * 100.0 if dist_km > 0 else math.nan
        res.fuel_kwh = o[L.O_ESRC] * kwh
    if rec is not None and rec.size:
        import pandas as pd

        k = int(round(dur / st.dt_s))
        df = pd.DataFrame({name: rec[c, :k] for c, name in enumerate(L.RECORD)})
        if elec:
            df = df.drop(columns=["fuel_rate_kgps"])
        else:
            df = df.drop(columns=["current_a", "voltage_v", "soc", "cell_temp_k",
                                  "housing_temp_k", "btms_power_w"])
        res.trace = df
    return res


# --------------------------------------------------------------------------- API
class Simulation:
    """One trip: ``Simulation(vehicle, route, weather, settings).run()``."""

    def __init__(self, vehicle: Vehicle, route: Route | DriveCycle,
                 weather: Weather | None = None, settings: Settings | None = None):
        self.vehicle = vehicle
        self.route, self.cycle = _route_of(route)
        self.weather = weather or Weather()
        self.settings = settings or Settings()

    def run(self) -> TripResult:
        out, rec, wxs = _run_group([(self.vehicle, self.route, self.cycle, self.weather)],
                                   self.settings)
        return _result(self.vehicle, self.route, out[0], rec[0] if rec.size else None, wxs[0],
                       self.settings)


def simulate(vehicle: Vehicle, route: Route | DriveCycle, weather: Weather | None = None,
             settings: Settings | None = None, **kw) -> TripResult:
    """Simulate one trip (a batch of one)."""
    if kw:
        settings = Settings(**kw)
    return Simulation(vehicle, route, weather, settings).run()


def simulate_batch(scenarios: Sequence[tuple[Vehicle, Route | DriveCycle, Weather | None]],
                   settings: Settings | None = None) -> list[TripResult]:
    """Simulate many trips; scenarios of one powertrain and parameter set run in one kernel call."""
    st = settings or Settings()
    prepared = []
    for veh, item, wx in scenarios:
        r, c = _route_of(item)
        prepared.append((veh, r, c, wx or Weather()))
    results: list[TripResult | None] = [None] * len(prepared)
    groups: dict[tuple, list[int]] = {}
    for i, (veh, *_rest) in enumerate(prepared):
        groups.setdefault((veh.powertrain, id(veh.truck)), []).append(i)
    for idx in groups.values():
        out, rec, wxs = _run_group([prepared[i] for i in idx], st)
        for j, i in enumerate(idx):
            veh, r, _c, _w = prepared[i]
            results[i] = _result(veh, r, out[j], rec[j] if rec.size else None, wxs[j], st)
    return [r for r in results if r is not None]


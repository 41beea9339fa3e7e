"""Parameter sets: data files loaded into fresh, validated, frozen objects.

Every parameter file is TOML whose leaves are inline tables
``key = { value = ..., source = "..." }``: the loader refuses a value without a
source, unknown keys (with a "did you mean" hint) and missing keys.  Units are
in the key names (``_kg``, ``_kw``, ``_rpm``, ``_degc`` ...); values are
converted to SI only where the model uses them (see ``dray.physics.kernel``).
"""

from __future__ import annotations

import dataclasses
import hashlib
import tomllib
from dataclasses import dataclass, fields
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from .errors import ParameterError, did_you_mean

DATA = resources.files("dray.physics") / "data"


def _read_toml(path: Path | Any) -> dict:
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ParameterError(f"parameter file not found: {path}") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(f"parameter file {path} is not valid TOML: {exc}") from None


def _unwrap(name: str, leaf: Any, where: str) -> Any:
    if not isinstance(leaf, dict) or "value" not in leaf:
        raise ParameterError(f"{where}.{name} must be an inline table {{ value = ..., source = \"...\" }}")
    extra = set(leaf) - {"value", "source"}
    if extra:
        raise ParameterError(f"{where}.{name} has unknown field(s) {sorted(extra)}; only value and source")
    src = leaf.get("source", "")
    if not isinstance(src, str) or not src.strip():
        raise ParameterError(f"{where}.{name} has no source: every parameter value must cite one")
    return leaf["value"]


def _section(cls: type, data: Any, where: str) -> Any:
    if not isinstance(data, dict):
        raise ParameterError(f"missing section [{where}]")
    names = [f.name for f in fields(cls)]
    for key in data:
        if key not in names:
            raise ParameterError(f"unknown parameter {where}.{key}{did_you_mean(key, names)}")
    kwargs = {}
    for f in fields(cls):
        if f.name not in data:
            raise ParameterError(f"missing parameter {where}.{f.name}")
        raw = _unwrap(f.name, data[f.name], where)
        kwargs[f.name] = _convert(raw, f.type, f"{where}.{f.name}")
    obj = cls(**kwargs)
    check = getattr(obj, "_validate", None)
    if check:
        check(where)
    return obj


def _convert(raw: Any, typ: Any, where: str) -> Any:
    t = str(typ)
    try:
        if t == "float":
            if isinstance(raw, bool):
                raise TypeError
            v = float(raw)
            if not np.isfinite(v):
                raise ValueError
            return v
        if t == "int":
            if isinstance(raw, bool) or int(raw) != raw:
                raise TypeError
            return int(raw)
        if t == "str":
            if not isinstance(raw, str):
                raise TypeError
            return raw
        if t == "Array":
            arr = np.asarray(raw, dtype=np.float64)
            if arr.ndim != 1 or arr.size == 0 or not np.all(np.isfinite(arr)):
                raise ValueError
            arr.setflags(write=False)
            return arr
    except (TypeError, ValueError):
        raise ParameterError(f"{where} = {raw!r} is not a valid {t}") from None
    raise ParameterError(f"{where}: unsupported type {t}")  # pragma: no cover


Array = np.ndarray


def _increasing(where: str, name: str, x: np.ndarray) -> None:
    if x.size > 1 and not np.all(np.diff(x) > 0):
        raise ParameterError(f"{where}.{name} must be strictly increasing, got {x.tolist()}")


def _same_len(where: str, a: str, xa: np.ndarray, b: str, xb: np.ndarray) -> None:
    if xa.size != xb.size:
        raise ParameterError(f"{where}.{a} has {xa.size} values but {where}.{b} has {xb.size}")


# --------------------------------------------------------------------------- road load
@dataclass(frozen=True)
class Limits:
    gross_mass_legal_kg: float
    zero_emission_allowance_kg: float
    frontal_area_m2: float
    gravity_mps2: float
    tyre_road_friction: float
    drive_axle_load_share: float


@dataclass(frozen=True)
class Configuration:
    chassis_mass_kg: float
    body_mass_kg: float
    cd0: float
    yaw_k1_per_deg: float
    yaw_k2_per_deg2: float
    yaw_cap_deg: float

    def _validate(self, where: str) -> None:
        if not 0.2 < self.cd0 < 1.5:
            raise ParameterError(f"{where}.cd0 = {self.cd0} is outside 0.2..1.5")


@dataclass(frozen=True)
class Tyre:
    crr_0: float
    crr_h: float
    lambda_degc: float
    shift_0_degc: float
    shift_h_degc: float
    alpha_shift_mps: float
    tau_0_s: float
    tau_h_s: float
    delta_tau_mps: float
    k_degc_per_mps: float
    n_degc: float
    gamma_mps: float
    t_aref_degc: float
    rotating_mass_fraction: float


@dataclass(frozen=True)
class RoadLoad:
    limits: Limits
    configs: dict[str, Configuration]
    tyre: Tyre
    digest: str


def load_road_load(path: str | Path | None = None) -> RoadLoad:
    p = Path(path) if path else DATA / "road_load.toml"
    d = _read_toml(p)
    _known(d, ["limits", "config", "tyre"], str(p))
    configs = d.get("config")
    if not isinstance(configs, dict) or not configs:
        raise ParameterError(f"{p}: no [config.*] sections")
    return RoadLoad(
        limits=_section(Limits, d.get("limits"), "limits"),
        configs={k: _section(Configuration, v, f"config.{k}") for k, v in configs.items()},
        tyre=_section(Tyre, d.get("tyre"), "tyre"),
        digest=_digest(p),
    )


def _known(d: dict, sections: list[str], where: str) -> None:
    for k in d:
        if k not in sections:
            raise ParameterError(f"{where}: unknown section [{k}]{did_you_mean(k, sections)}")


def _digest(p: Path | Any) -> str:
    return hashlib.sha256(p.read_bytes()).hexdigest()[:16]


# --------------------------------------------------------------------------- drivers
@dataclass(frozen=True)
class Driver:
    speed_factor: float
    accel_max_mps2: float
    accel_fade_speed_mps: float
    decel_comfort_mps2: float
    decel_max_mps2: float
    speed_gain_per_s: float
    integral_gain_per_s2: float
    preview_s: float
    stop_dwell_s: float


DRIVERS = ("conservative", "calm", "aggressive")


def load_driver(name: str = "conservative", path: str | Path | None = None) -> Driver:
    from .errors import check_choice

    p = Path(path) if path else DATA / "drivers.toml"
    d = _read_toml(p)
    check_choice("driver", name, list(d), error=ParameterError)
    return _section(Driver, d[name], name)


# --------------------------------------------------------------------------- diesel
@dataclass(frozen=True)
class DieselVehicle:
    powertrain: str
    tractor_curb_mass_kg: float
    wheel_radius_m: float
    governed_speed_mps: float


@dataclass(frozen=True)
class Engine:
    rated_power_kw: float
    displacement_l: float
    idle_speed_rpm: float
    launch_speed_rpm: float
    full_load_speed_rpm: Array
    full_load_torque_nm: Array
    fmep_a_kpa: float
    fmep_b_kpa_per_rpm: float
    fmep_c_kpa_per_rpm2: float
    willans_e0: float
    willans_speed_opt_rpm: float
    willans_k_speed: float
    willans_load_opt: float
    willans_k_load: float
    inertia_kgm2: float
    fuel_density_kg_per_l: float
    fuel_lhv_mj_per_kg: float
    fuel_cut_margin_rpm: float

    def _validate(self, where: str) -> None:
        _increasing(where, "full_load_speed_rpm", self.full_load_speed_rpm)
        _same_len(where, "full_load_speed_rpm", self.full_load_speed_rpm,
                  "full_load_torque_nm", self.full_load_torque_nm)


@dataclass(frozen=True)
class Transmission:
    ratios: Array
    efficiencies: Array
    final_drive_ratio: float
    final_drive_efficiency: float
    shift_time_s: float
    input_torque_max_nm: float
    launch_gears: int
    launch_accel_mps2: float
    upshift_reserve_mps2: float
    shift_hold_s: float
    upshift_speed_light_rpm: float
    upshift_speed_full_rpm: Array
    downshift_speed_light_rpm: float
    downshift_speed_full_rpm: float
    inertia_kgm2: float

    def _validate(self, where: str) -> None:
        _same_len(where, "ratios", self.ratios, "efficiencies", self.efficiencies)
        _same_len(where, "ratios", self.ratios, "upshift_speed_full_rpm",
                  self.upshift_speed_full_rpm)
        if not np.all(np.diff(self.ratios) < 0):
            raise ParameterError(f"{where}.ratios must decrease from first to top gear")


@dataclass(frozen=True)
class DieselAux:
    speed_axis_rpm: Array
    engine_fan_kw: Array
    engine_fan_period_s: float
    engine_fan_duty: float
    hvac_kw: Array
    hvac_period_s: float
    hvac_duty_nominal: float
    hvac_load_temp_degc: Array
    hvac_load_kw: Array
    air_brake_kw: Array
    air_brake_period_s: float
    air_brake_duty_nominal: float
    air_brake_duty_temp_degc: Array
    air_brake_duty: Array
    power_steering_kw: Array
    power_steering_period_s: float
    power_steering_duty: float
    coolant_pump_kw: Array
    oil_pump_kw: Array
    transmission_pump_kw: float
    electrical_kw: float

    def _validate(self, where: str) -> None:
        _increasing(where, "speed_axis_rpm", self.speed_axis_rpm)
        for n in ("engine_fan_kw", "hvac_kw", "air_brake_kw", "power_steering_kw",
                  "coolant_pump_kw", "oil_pump_kw"):
            _same_len(where, "speed_axis_rpm", self.speed_axis_rpm, n, getattr(self, n))
        _increasing(where, "hvac_load_temp_degc", self.hvac_load_temp_degc)
        _same_len(where, "hvac_load_temp_degc", self.hvac_load_temp_degc, "hvac_load_kw",
                  self.hvac_load_kw)
        _increasing(where, "air_brake_duty_temp_degc", self.air_brake_duty_temp_degc)
        _same_len(where, "air_brake_duty_temp_degc", self.air_brake_duty_temp_degc,
                  "air_brake_duty", self.air_brake_duty)


@dataclass(frozen=True)
class DieselTruck:
    name: str
    vehicle: DieselVehicle
    engine: Engine
    transmission: Transmission
    auxiliaries: DieselAux
    digest: str

    powertrain = "diesel"

    def curb_mass_kg(self, battery_kwh: float | None = None) -> float:
        return self.vehicle.tractor_curb_mass_kg


# --------------------------------------------------------------------------- electric
@dataclass(frozen=True)
class ElectricVehicle:
    powertrain: str
    tractor_mass_without_pack_kg: float
    wheel_radius_m: float
    governed_speed_mps: float


@dataclass(frozen=True)
class Motor:
    count: int
    peak_power_kw: float
    peak_torque_nm: float
    continuous_power_kw: float
    continuous_torque_nm: float
    max_speed_rpm: float
    loss_copper_w_per_nm2: float
    loss_iron_w_per_rads15: float
    loss_windage_w_per_rads3: float
    loss_fixed_w: float
    rotor_inertia_kgm2: float
    regen_fade_high_mps: float
    regen_fade_low_mps: float

    def _validate(self, where: str) -> None:
        if self.continuous_torque_nm > self.peak_torque_nm:
            raise ParameterError(f"{where}: continuous torque exceeds peak torque")
        if self.continuous_power_kw > self.peak_power_kw:
            raise ParameterError(f"{where}: continuous power exceeds peak power")


@dataclass(frozen=True)
class Gearbox:
    ratios: Array
    efficiencies: Array
    final_drive_ratio: float
    final_drive_efficiency: float
    wheel_end_ratio: float
    wheel_end_efficiency: float
    shift_time_s: float
    shift_hold_s: float
    shift_gain_min_kw: float

    def _validate(self, where: str) -> None:
        _same_len(where, "ratios", self.ratios, "efficiencies", self.efficiencies)
        if not np.all(np.diff(self.ratios) < 0):
            raise ParameterError(f"{where}.ratios must decrease from first to top gear")


@dataclass(frozen=True)
class BatteryPack:
    cell: str
    series: int
    reference_sizes_kwh: Array
    default_size_kwh: float
    cell_to_pack_mass_ratio: float
    housing_heat_capacity_j_per_k_per_kwh: float
    housing_to_ambient_w_per_k_per_kwh: float
    cell_to_housing_k_per_w: float
    heater_heat_kw_per_kwh: float
    chiller_heat_kw_per_kwh: float
    heater_cop: float
    chiller_cop: float
    heat_on_below_degc: float
    heat_off_above_degc: float
    cool_on_above_degc: float
    cool_off_below_degc: float

    def _validate(self, where: str) -> None:
        if not (self.heat_on_below_degc < self.heat_off_above_degc
                <= self.cool_off_below_degc < self.cool_on_above_degc):
            raise ParameterError(f"{where}: BTMS thresholds must satisfy heat_on < heat_off <= "
                                 "cool_off < cool_on")


@dataclass(frozen=True)
class ElectricAux:
    hvac_kw: float
    hvac_period_s: float
    hvac_duty_nominal: float
    hvac_load_temp_degc: Array
    hvac_load_kw: Array
    air_brake_kw: float
    air_brake_period_s: float
    air_brake_duty_nominal: float
    air_brake_duty_temp_degc: Array
    air_brake_duty: Array
    power_steering_kw: float
    power_steering_period_s: float
    power_steering_duty: float
    cooling_fan_kw: float
    cooling_fan_period_s: float
    cooling_fan_duty: float
    em_cooling_pump_kw: float
    transmission_pump_kw: float
    electrical_kw: float

    def _validate(self, where: str) -> None:
        _increasing(where, "hvac_load_temp_degc", self.hvac_load_temp_degc)
        _same_len(where, "hvac_load_temp_degc", self.hvac_load_temp_degc, "hvac_load_kw",
                  self.hvac_load_kw)
        _increasing(where, "air_brake_duty_temp_degc", self.air_brake_duty_temp_degc)
        _same_len(where, "air_brake_duty_temp_degc", self.air_brake_duty_temp_degc,
                  "air_brake_duty", self.air_brake_duty)


@dataclass(frozen=True)
class CellSpec:
    chemistry: str
    capacity_ah: float
    mass_kg: float
    voltage_min_v: float
    voltage_max_v: float
    current_discharge_max_a: float
    current_charge_max_a: float
    charge_derate_temp_degc: Array
    charge_derate_factor: Array
    heat_capacity_j_per_k: float
    energy_nominal_wh: float

    def _validate(self, where: str) -> None:
        _increasing(where, "charge_derate_temp_degc", self.charge_derate_temp_degc)
        _same_len(where, "charge_derate_temp_degc", self.charge_derate_temp_degc,
                  "charge_derate_factor", self.charge_derate_factor)


@dataclass(frozen=True)
class Ocv:
    soc: Array
    voltage_v: Array

    def _validate(self, where: str) -> None:
        _increasing(where, "soc", self.soc)
        _same_len(where, "soc", self.soc, "voltage_v", self.voltage_v)
        if self.soc[0] != 0.0 or self.soc[-1] != 1.0:
            raise ParameterError(f"{where}.soc must run from 0 to 1")
        if not np.all(np.diff(self.voltage_v) > 0):
            raise ParameterError(f"{where}.voltage_v must increase with SoC")


@dataclass(frozen=True)
class Ecm:
    soc: Array
    r0_ohm: Array
    r1_ohm: Array
    c1_f: Array
    activation_r0_j_per_mol: float
    activation_r1_j_per_mol: float
    reference_temp_degc: float

    def _validate(self, where: str) -> None:
        _increasing(where, "soc", self.soc)
        for n in ("r0_ohm", "r1_ohm", "c1_f"):
            _same_len(where, "soc", self.soc, n, getattr(self, n))
            if not np.all(getattr(self, n) > 0):
                raise ParameterError(f"{where}.{n} must be positive")


@dataclass(frozen=True)
class Cell:
    name: str
    cell: CellSpec
    ocv: Ocv
    ecm: Ecm
    digest: str


def load_cell(name: str = "lg_inr21700_m50t", path: str | Path | None = None) -> Cell:
    p = Path(path) if path else DATA / "cells" / f"{name}.toml"
    if path is None and not p.is_file():
        avail = sorted(f.name[:-5] for f in (DATA / "cells").iterdir() if f.name.endswith(".toml"))
        raise ParameterError(f"unknown cell '{name}'{did_you_mean(name, avail)}; valid: "
                             f"{', '.join(avail)}")
    d = _read_toml(p)
    _known(d, ["cell", "ocv", "ecm"], str(p))
    return Cell(name=name, cell=_section(CellSpec, d.get("cell"), "cell"),
                ocv=_section(Ocv, d.get("ocv"), "ocv"), ecm=_section(Ecm, d.get("ecm"), "ecm"),
                digest=_digest(p))


@dataclass(frozen=True)
class ElectricTruck:
    name: str
    vehicle: ElectricVehicle
    motor: Motor
    gearbox: Gearbox
    battery: BatteryPack
    auxiliaries: ElectricAux
    cell: Cell
    digest: str

    powertrain = "electric"

    def parallel_count(self, battery_kwh: float) -> int:
        """Parallel strings giving the nearest pack energy to ``battery_kwh``."""
        e_string_kwh = self.battery.series * self.cell.cell.energy_nominal_wh / 1000.0
        return max(1, int(round(battery_kwh / e_string_kwh)))

    def pack_energy_kwh(self, battery_kwh: float) -> float:
        return (self.parallel_count(battery_kwh) * self.battery.series
                * self.cell.cell.energy_nominal_wh / 1000.0)

    def pack_mass_kg(self, battery_kwh: float) -> float:
        n = self.parallel_count(battery_kwh) * self.battery.series
        return n * self.cell.cell.mass_kg / self.battery.cell_to_pack_mass_ratio

    def curb_mass_kg(self, battery_kwh: float | None = None) -> float:
        b = self.battery.default_size_kwh if battery_kwh is None else battery_kwh
        return self.vehicle.tractor_mass_without_pack_kg + self.pack_mass_kg(b)


TRUCKS = ("electric", "diesel")


def load_truck(name: str = "electric", path: str | Path | None = None) -> DieselTruck | ElectricTruck:
    """Load a truck parameter set: ``"electric"``, ``"diesel"`` or a TOML file path."""
    if path is None:
        from .errors import check_choice

        check_choice("truck", name, TRUCKS, error=ParameterError)
        fname = {"electric": "electric_tractor.toml", "diesel": "diesel_tractor.toml"}[name]
        p: Any = DATA / "trucks" / fname
    else:
        p = Path(path)
    d = _read_toml(p)
    veh = d.get("vehicle", {})
    kind = veh.get("powertrain", {}).get("value") if isinstance(veh, dict) else None
    if kind == "diesel":
        _known(d, ["vehicle", "engine", "transmission", "auxiliaries"], str(p))
        return DieselTruck(
            name=name, vehicle=_section(DieselVehicle, veh, "vehicle"),
            engine=_section(Engine, d.get("engine"), "engine"),
            transmission=_section(Transmission, d.get("transmission"), "transmission"),
            auxiliaries=_section(DieselAux, d.get("auxiliaries"), "auxiliaries"),
            digest=_digest(p))
    if kind == "electric":
        _known(d, ["vehicle", "motor", "gearbox", "battery", "auxiliaries"], str(p))
        battery = _section(BatteryPack, d.get("battery"), "battery")
        return ElectricTruck(
            name=name, vehicle=_section(ElectricVehicle, veh, "vehicle"),
            motor=_section(Motor, d.get("motor"), "motor"),
            gearbox=_section(Gearbox, d.get("gearbox"), "gearbox"),
            battery=battery,
            auxiliaries=_section(ElectricAux, d.get("auxiliaries"), "auxiliaries"),
            cell=load_cell(battery.cell), digest=_digest(p))
    raise ParameterError(f"{p}: vehicle.powertrain must be 'diesel' or 'electric', got {kind!r}")


def replace(obj: Any, **changes: Any) -> Any:
    """``dataclasses.replace`` re-exported for parameter studies."""
    return dataclasses.replace(obj, **changes)

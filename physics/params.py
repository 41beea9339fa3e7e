"""Parameter sets: the sourced parameter files loaded into fresh, validated, frozen objects.

Each section of a file is declared by the component it parameterises (a
frozen dataclass in that component's module) and read by
``dray.physics.sourced`` (every value with its source, unknown and missing
keys refused); the component's ``pack`` function converts it to SI.  Files:
``road_load.toml`` (limits, configurations, tyres), ``drivers.toml``,
``motion.toml`` (the simulator's rules for stops, stuck trucks, misses),
``trucks/*.toml`` and ``cells/*.toml``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .amt import Transmission
from .battery import BatteryPack, CellSpec, Ecm, Ocv
from .diesel_aux import DieselAux
from .driver import Driver
from .electric import Gearbox, Motor
from .electric_aux import ElectricAux
from .engine import Engine
from .errors import ParameterError, did_you_mean
from .motion import MotionConstants
from .road import Configuration, Limits
from .sourced import DATA, digest, known_sections, read_toml, section
from .tyre import Tyre
from .vocabulary import DRIVERS, TRUCKS, Truck  # noqa: F401  (DRIVERS, TRUCKS re-exported)


# --------------------------------------------------------------------------- road load
@dataclass(frozen=True)
class RoadLoad:
    limits: Limits
    configs: dict[str, Configuration]
    tyre: Tyre
    digest: str


def load_road_load(path: str | Path | None = None) -> RoadLoad:
    p = Path(path) if path else DATA / "road_load.toml"
    d = read_toml(p)
    known_sections(d, ["limits", "config", "tyre"], str(p))
    configs = d.get("config")
    if not isinstance(configs, dict) or not configs:
        raise ParameterError(f"{p}: no [config.*] sections")
    return RoadLoad(
        limits=section(Limits, d.get("limits"), "limits"),
        configs={k: section(Configuration, v, f"config.{k}") for k, v in configs.items()},
        tyre=section(Tyre, d.get("tyre"), "tyre"),
        digest=digest(p),
    )


def load_motion(path: str | Path | None = None) -> MotionConstants:
    """The simulator's judgement rules (motion.toml [motion])."""
    p = Path(path) if path else DATA / "motion.toml"
    d = read_toml(p)
    known_sections(d, ["motion"], str(p))
    return section(MotionConstants, d.get("motion"), "motion")


# --------------------------------------------------------------------------- drivers
def load_driver(name: str = "conservative", path: str | Path | None = None) -> Driver:
    from .errors import check_choice

    p = Path(path) if path else DATA / "drivers.toml"
    d = read_toml(p)
    check_choice("driver", name, list(d), error=ParameterError)
    return section(Driver, d[name], name)


# --------------------------------------------------------------------------- diesel
@dataclass(frozen=True)
class DieselVehicle:
    powertrain: str
    tractor_curb_mass_kg: float
    wheel_radius_m: float
    governed_speed_mps: float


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
    d = read_toml(p)
    known_sections(d, ["cell", "ocv", "ecm"], str(p))
    return Cell(name=name, cell=section(CellSpec, d.get("cell"), "cell"),
                ocv=section(Ocv, d.get("ocv"), "ocv"), ecm=section(Ecm, d.get("ecm"), "ecm"),
                digest=digest(p))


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


def load_truck(name: str = "electric", path: str | Path | None = None) -> DieselTruck | ElectricTruck:
    """Load a truck parameter set: ``"electric"``, ``"diesel"`` or a TOML file path."""
    if path is None:
        fname = f"{Truck.check(name, ParameterError)}_tractor.toml"
        p: Any = DATA / "trucks" / fname
    else:
        p = Path(path)
    d = read_toml(p)
    veh = d.get("vehicle", {})
    kind = veh.get("powertrain", {}).get("value") if isinstance(veh, dict) else None
    if kind == "diesel":
        known_sections(d, ["vehicle", "engine", "transmission", "auxiliaries"], str(p))
        return DieselTruck(
            name=name, vehicle=section(DieselVehicle, veh, "vehicle"),
            engine=section(Engine, d.get("engine"), "engine"),
            transmission=section(Transmission, d.get("transmission"), "transmission"),
            auxiliaries=section(DieselAux, d.get("auxiliaries"), "auxiliaries"),
            digest=digest(p))
    if kind == "electric":
        known_sections(d, ["vehicle", "motor", "gearbox", "battery", "auxiliaries"], str(p))
        battery = section(BatteryPack, d.get("battery"), "battery")
        return ElectricTruck(
            name=name, vehicle=section(ElectricVehicle, veh, "vehicle"),
            motor=section(Motor, d.get("motor"), "motor"),
            gearbox=section(Gearbox, d.get("gearbox"), "gearbox"),
            battery=battery,
            auxiliaries=section(ElectricAux, d.get("auxiliaries"), "auxiliaries"),
            cell=load_cell(battery.cell), digest=digest(p))
    raise ParameterError(f"{p}: vehicle.powertrain must be 'diesel' or 'electric', got {kind!r}")

"""Port parameter sets: location, climatology and terrain of each port region.

Loaded like every parameter file (``{value, source}`` leaves, unknown keys
refused, see ``dray.physics.params``); temperatures published in degF are
converted to degC here.
"""

from __future__ import annotations

from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from dray.physics.errors import ParameterError
from dray.physics.sourced import Array, digest, known_sections, read_toml, section

from .vocabulary import PORTS as PORTS  # the port names, re-exported
from .vocabulary import Port as PortName

DATA = resources.files("dray.datasets") / "data"


@dataclass(frozen=True)
class PortInfo:
    name: str
    title: str
    terminal_lon: float
    terminal_lat: float
    terminal_elevation_m: float
    climate_station: str
    monthly_mean_temp_degf: Array
    monthly_diurnal_range_degf: Array
    daily_temp_sd_degc: Array
    monthly_wind_mps: Array
    monthly_wind_from_deg: Array
    humidity: float

    def _validate(self, where: str) -> None:
        for n in ("monthly_mean_temp_degf", "monthly_diurnal_range_degf", "daily_temp_sd_degc",
                  "monthly_wind_mps", "monthly_wind_from_deg"):
            if getattr(self, n).size != 12:
                raise ParameterError(f"{where}.{n} needs 12 monthly values, got "
                                     f"{getattr(self, n).size}")


@dataclass(frozen=True)
class Terrain:
    inland_rise_m_per_km: float
    hill_amplitude_m: float
    hill_wavelength_km: float
    mountain_probability: float
    mountain_height_m: float
    max_grade: float
    bearing_sectors_deg: Array

    def _validate(self, where: str) -> None:
        if self.bearing_sectors_deg.size % 2 or self.bearing_sectors_deg.size == 0:
            raise ParameterError(f"{where}.bearing_sectors_deg must hold [from, to] pairs")
        if not 0.0 < self.max_grade <= 0.12:
            raise ParameterError(f"{where}.max_grade = {self.max_grade} outside 0..0.12")


@dataclass(frozen=True)
class Port:
    port: PortInfo
    terrain: Terrain
    digest: str

    @property
    def name(self) -> str:
        return self.port.name

    @property
    def monthly_mean_temp_c(self) -> np.ndarray:
        return (self.port.monthly_mean_temp_degf - 32.0) / 1.8

    @property
    def monthly_diurnal_range_c(self) -> np.ndarray:
        return self.port.monthly_diurnal_range_degf / 1.8


def load_port(name: str, path: str | Path | None = None) -> Port:
    """Load a port parameter set by name (a :class:`~dray.datasets.vocabulary.Port`) or file."""
    if path is None:
        p = DATA / "ports" / f"{PortName.check(name, ParameterError)}.toml"
    else:
        p = Path(path)
    d = read_toml(p)
    known_sections(d, ["port", "terrain"], str(p))
    return Port(port=section(PortInfo, d.get("port"), "port"),
                terrain=section(Terrain, d.get("terrain"), "terrain"), digest=digest(p))

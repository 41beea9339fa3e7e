"""Electric auxiliaries component: the loads on the battery-electric truck's HV bus.

Gao et al. 2014 duty-cycle items (``dray.physics.auxiliaries``): the electric
HVAC compressor, air compressor, power-steering pump and cooling fan switch
on for ``duty * period`` of every period at a fixed phase; pumps and
electrical loads run continuously::

    P_hvac = P_on u(t; T_hvac, d_hvac)  (+ P_avg - P_on when the load curve exceeds the rating)
    d_hvac = P_avg(T_amb) / P_on,   P_avg(T_amb) from the cab's load curve
    P_ab   = P_on,ab u(t; T_ab, d_ab(T_amb))
    P_aux  = P_hvac + P_ab + P_steer + P_fan + P_cont + P_heater + P_chiller

HVAC load curve (derivation in the truck file): day cab UA ~100 W/K with
ventilation (NREL CoolCab day-cab studies), set point 21 degC, 1.5 kW solar
in the cooling season, heating by PTC/heat pump at an effective COP of 1 in
the cold, cooling by the electric compressor at COP 2.5.  The air-brake
compressor's duty rises in the cold (dryer purge, leakage).

Parameters: the truck file's [auxiliaries] (record ``electric_aux.params``,
tables :class:`AuxTables`); state ``electric_aux.state``.
"""

from __future__ import annotations

from collections import namedtuple
from dataclasses import dataclass

import numpy as np

from ._jit import jit, jit_inline
from .auxiliaries import check_temperature_curves, duty_for_average, duty_on
from .interp import interp1
from .sourced import Array, physical

AuxTables = namedtuple("AuxTables", "hvac_temp_c hvac_kw air_brake_temp_c air_brake_duty")


@jit_inline
def step(p, tab, st, t, t_amb, btms):
    """Auxiliary power of this step at time ``t`` [s], ambient ``t_amb`` [K], with the BTMS
    electrical power of ``btms`` (``btms.state``) on the same bus."""
    t_amb_c = t_amb - 273.15
    hv_avg = interp1(t_amb_c, tab.hvac_temp_c, tab.hvac_kw) * 1e3
    hv_on = p.hvac_on_w
    hv_duty = duty_for_average(hv_avg, hv_on)
    p_hvac = hv_on * duty_on(t, p.hvac_period_s, hv_duty, p.hvac_phase)
    if hv_avg > hv_on:
        p_hvac += hv_avg - hv_on  # PTC supplement above the compressor's rating
    ab_d = interp1(t_amb_c, tab.air_brake_temp_c, tab.air_brake_duty)
    p_ab = p.air_brake_on_w * duty_on(t, p.air_brake_period_s, ab_d, p.air_brake_phase)
    p_rest = (p.steering_on_w * duty_on(t, p.steering_period_s, p.steering_duty, p.steering_phase)
              + p.fan_on_w * duty_on(t, p.fan_period_s, p.fan_duty, p.fan_phase)
              + p.continuous_w)
    st.hvac_power_w = p_hvac
    st.air_brake_power_w = p_ab
    st.aux_rest_power_w = p_rest
    st.aux_power_w = p_hvac + p_ab + p_rest + btms.heater_power_w + btms.chiller_power_w


@jit
def book(led, st, btms, dt):
    """Auxiliary energies of the step into the ledger."""
    led.auxiliaries_j += st.aux_power_w * dt
    led.hvac_j += st.hvac_power_w * dt
    led.btms_heater_j += btms.heater_power_w * dt
    led.btms_chiller_j += btms.chiller_power_w * dt
    led.air_brake_j += st.air_brake_power_w * dt
    led.aux_rest_j += st.aux_rest_power_w * dt


# --------------------------------------------------------------------------- parameters
@dataclass(frozen=True)
class ElectricAux:
    """Truck file [auxiliaries] of the battery-electric truck."""

    hvac_kw: float = physical(0.0, 30.0)
    hvac_period_s: float = physical(1.0, 3600.0)
    hvac_phase: float = physical(0.0, 1.0)
    hvac_load_temp_degc: Array = physical(-60.0, 60.0)
    hvac_load_kw: Array = physical(0.0, 30.0)
    air_brake_kw: float = physical(0.0, 15.0)
    air_brake_period_s: float = physical(1.0, 3600.0)
    air_brake_phase: float = physical(0.0, 1.0)
    air_brake_duty_temp_degc: Array = physical(-60.0, 60.0)
    air_brake_duty: Array = physical(0.0, 1.0)
    power_steering_kw: float = physical(0.0, 20.0)
    power_steering_period_s: float = physical(1.0, 3600.0)
    power_steering_duty: float = physical(0.0, 1.0)
    power_steering_phase: float = physical(0.0, 1.0)
    cooling_fan_kw: float = physical(0.0, 20.0)
    cooling_fan_period_s: float = physical(1.0, 3600.0)
    cooling_fan_duty: float = physical(0.0, 1.0)
    cooling_fan_phase: float = physical(0.0, 1.0)
    em_cooling_pump_kw: float = physical(0.0, 5.0)
    transmission_pump_kw: float = physical(0.0, 5.0)
    electrical_kw: float = physical(0.0, 10.0)

    def _validate(self, where: str) -> None:
        check_temperature_curves(where, self)


def pack(a: ElectricAux) -> dict:
    """The ``electric_aux.params`` record (SI)."""
    return {"hvac_on_w": a.hvac_kw * 1e3, "hvac_period_s": a.hvac_period_s,
            "hvac_phase": a.hvac_phase, "air_brake_on_w": a.air_brake_kw * 1e3,
            "air_brake_period_s": a.air_brake_period_s, "air_brake_phase": a.air_brake_phase,
            "steering_on_w": a.power_steering_kw * 1e3,
            "steering_period_s": a.power_steering_period_s,
            "steering_duty": a.power_steering_duty, "steering_phase": a.power_steering_phase,
            "fan_on_w": a.cooling_fan_kw * 1e3, "fan_period_s": a.cooling_fan_period_s,
            "fan_duty": a.cooling_fan_duty, "fan_phase": a.cooling_fan_phase,
            "continuous_w": (a.em_cooling_pump_kw + a.transmission_pump_kw
                             + a.electrical_kw) * 1e3}


def tables(a: ElectricAux) -> AuxTables:
    f = np.ascontiguousarray
    return AuxTables(f(a.hvac_load_temp_degc), f(a.hvac_load_kw), f(a.air_brake_duty_temp_degc),
                     f(a.air_brake_duty))

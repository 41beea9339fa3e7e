"""BTMS component: the battery thermal-management thermostat, heater and chiller.

A thermostat with hysteresis on the cell temperature switches between off,
heating and cooling::

    off -> heating  when T_cell < T_heat,on;   heating -> off when T_cell >= T_heat,off
    off -> cooling  when T_cell > T_cool,on;   cooling -> off when T_cell <= T_cool,off
    Qdot_heat = q_heat,        P_heater  = Qdot_heat / COP_heat
    Qdot_cool = -q_cool,       P_chiller = q_cool / COP_cool

The heat goes into (or out of) the pack housing (``dray.physics.battery``);
the electrical power is an auxiliary load on the HV bus.  The mode of a step
is the one chosen at the end of the step before (a thermostat acts on what it
measured).  Heat rates scale with the pack size.

Parameters: the truck file's [battery] section (record ``btms.params``);
state ``btms.state``.  References: heavy-duty pack warm-up rates of tens of
K/h; heat-pump COP 3-4 for pack conditioning (the drayage study's BTMS).
"""

from __future__ import annotations

from ._jit import jit

OFF, HEATING, COOLING = 0, 1, 2


@jit
def btms_mode(mode, t_cell_k, heat_on_k, heat_off_k, cool_on_k, cool_off_k):
    """Thermostat with hysteresis: 0 off, 1 heating, 2 cooling (temperatures [K])."""
    if mode == 1:
        if t_cell_k >= heat_off_k:
            mode = 0
    elif mode == 2:
        if t_cell_k <= cool_off_k:
            mode = 0
    if mode == 0:
        if t_cell_k < heat_on_k:
            mode = 1
        elif t_cell_k > cool_on_k:
            mode = 2
    return mode


@jit
def start(p, st, t_cell_k):
    """Departure: the thermostat's first reading."""
    st.mode = btms_mode(OFF, t_cell_k, p.heat_on_k, p.heat_off_k, p.cool_on_k, p.cool_off_k)


@jit
def power(p, st):
    """Heat into the housing and electrical power of this step's mode (into ``btms.state``)."""
    q = 0.0
    p_heat = 0.0
    p_chill = 0.0
    if st.mode == HEATING:
        q = p.heat_w
        p_heat = q / p.heater_cop
    elif st.mode == COOLING:
        q = -p.cool_w
        p_chill = p.cool_w / p.chiller_cop
    st.heat_to_pack_w = q
    st.heater_power_w = p_heat
    st.chiller_power_w = p_chill
    st.btms_power_w = p_heat + p_chill


@jit
def update(p, st, t_cell_k):
    """The thermostat reads the cell temperature at the end of the step."""
    st.mode = btms_mode(st.mode, t_cell_k, p.heat_on_k, p.heat_off_k, p.cool_on_k, p.cool_off_k)


def pack(bp, energy_kwh: float) -> dict:
    """The ``btms.params`` record from the [battery] section (``BatteryPack``) of a pack (SI)."""
    return {"heat_w": bp.heater_heat_kw_per_kwh * energy_kwh * 1e3,
            "cool_w": bp.chiller_heat_kw_per_kwh * energy_kwh * 1e3,
            "heater_cop": bp.heater_cop, "chiller_cop": bp.chiller_cop,
            "heat_on_k": bp.heat_on_below_degc + 273.15,
            "heat_off_k": bp.heat_off_above_degc + 273.15,
            "cool_on_k": bp.cool_on_above_degc + 273.15,
            "cool_off_k": bp.cool_off_below_degc + 273.15}

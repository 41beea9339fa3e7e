"""Battery pack: first-order equivalent circuit, lumped cell/housing thermal, BTMS.

Cell equations (physics.md section 6, positive current discharges)::

    dV_RC/dt = -V_RC / (R1 C1) + I / C1
    V        = V_oc(SoC) - R0 I - V_RC
    dSoC/dt  = -I / (3600 Q_nom)
    C_cell dT_cell/dt = I (V_oc - V) + (T_h - T_cell) / R_th
    C_h    dT_h/dt    = N (T_cell - T_h) / R_th + (T_amb - T_h) / R_h,amb
                        - Qdot_cool u_c + Qdot_heat u_h

All cells are identical, so the pack is ``series x parallel`` copies of one
cell.  The RC state is advanced with the exact exponential for a current held
over the step (unconditionally stable); SoC by coulomb counting.  R0 and R1
follow Arrhenius in cell temperature.
"""

from __future__ import annotations

import math

import numpy as np

from ._jit import jit
from .interp import interp1

R_GAS = 8.314462618


def chen2020_ocv(soc, z0: float = 0.021019360050782032):
    """Cell OCV [V] from the Chen et al. 2020 LG M50 electrode OCP fits (PyBaMM Chen2020).

    ``U = U_p(y) - U_n(x)``, stoichiometries linear in the electrode window
    (x 0.0279 -> 0.9014, y 0.9077 -> 0.2661); SoC 0 starts ``z0`` into that
    window where the OCV is 2.85 V.  Reproduces the table in the cell file.
    """
    z = z0 + (1.0 - z0) * np.asarray(soc, dtype=float)
    x = 0.0279 + (0.9014 - 0.0279) * z
    y = 0.9077 + (0.2661 - 0.9077) * z
    un = (1.9793 * np.exp(-39.3631 * x) + 0.2482 - 0.0909 * np.tanh(29.8538 * (x - 0.1234))
          - 0.04478 * np.tanh(14.9159 * (x - 0.2769)) - 0.0205 * np.tanh(30.4444 * (x - 0.6103)))
    up = (-0.809 * y + 4.4875 - 0.0428 * np.tanh(18.5138 * (y - 0.5542))
          - 17.7326 * np.tanh(15.789 * (y - 0.3117)) + 17.5842 * np.tanh(15.9308 * (y - 0.312)))
    return up - un


@jit
def arrhenius(t_k, ea, t_ref_k):
    """Arrhenius factor exp(Ea/R (1/T - 1/T_ref)) (> 1 below T_ref)."""
    return math.exp(ea / R_GAS * (1.0 / t_k - 1.0 / t_ref_k))


@jit
def cell_parameters(soc, t_k, ocv_soc, ocv_v, ecm_soc, r0_tab, r1_tab, c1_tab, ea0, ea1, t_ref_k):
    """V_oc, R0, R1, C1 of one cell at SoC and temperature."""
    voc = interp1(soc, ocv_soc, ocv_v)
    r0 = interp1(soc, ecm_soc, r0_tab) * arrhenius(t_k, ea0, t_ref_k)
    r1 = interp1(soc, ecm_soc, r1_tab) * arrhenius(t_k, ea1, t_ref_k)
    c1 = interp1(soc, ecm_soc, c1_tab)
    return voc, r0, r1, c1


@jit
def current_limits(voc, vrc, r0, v_min, v_max, i_dis_max, i_chg_max):
    """Cell current window [A] from the voltage and current limits (positive = discharge)."""
    i_hi = (voc - vrc - v_min) / r0
    if i_hi > i_dis_max:
        i_hi = i_dis_max
    if i_hi < 0.0:
        i_hi = 0.0
    i_lo = (voc - vrc - v_max) / r0
    if i_lo < -i_chg_max:
        i_lo = -i_chg_max
    if i_lo > 0.0:
        i_lo = 0.0
    return i_lo, i_hi


@jit
def power_at_current(i, voc, vrc, r0):
    return (voc - vrc - r0 * i) * i


@jit
def power_limits(voc, vrc, r0, v_min, v_max, i_dis_max, i_chg_max):
    """Cell discharge and charge power limits [W] (charge limit returned negative).

    Terminal power ``(V_oc - V_RC - R0 I) I`` peaks at ``I* = (V_oc - V_RC)/(2 R0)``;
    the usable maximum is at ``min(I*, I_hi)``.
    """
    i_lo, i_hi = current_limits(voc, vrc, r0, v_min, v_max, i_dis_max, i_chg_max)
    i_star = (voc - vrc) / (2.0 * r0)
    i_d = i_hi if i_hi < i_star else i_star
    return power_at_current(i_d, voc, vrc, r0), power_at_current(i_lo, voc, vrc, r0)


@jit
def current_for_power(p, voc, vrc, r0, i_lo, i_hi):
    """Cell current [A] delivering terminal power p [W]: root of R0 I^2 - (V_oc - V_RC) I + p = 0.

    The smaller root is the physical one; the result is clipped to the current
    window.  Returns (current, limited flag).
    """
    e = voc - vrc
    disc = e * e - 4.0 * r0 * p
    if disc < 0.0:
        i = e / (2.0 * r0)
    else:
        i = 2.0 * p / (e + math.sqrt(disc))
    limited = False
    if i > i_hi:
        i = i_hi
        limited = True
    elif i < i_lo:
        i = i_lo
        limited = True
    return i, limited


@jit
def rc_step(vrc, i, r1, c1, dt):
    """Exact update of V_RC for a current held constant over dt."""
    tau = r1 * c1
    a = math.exp(-dt / tau)
    return vrc * a + r1 * i * (1.0 - a)


@jit
def btms_mode(mode, t_cell_k, heat_on_k, heat_off_k, cool_on_k, cool_off_k):
    """Thermostat with hysteresis: 0 off, 1 heating, 2 cooling."""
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
def thermal_step(t_cell, t_h, q_cell, t_amb, n_cells, c_cell, r_th, c_h, r_h_amb, q_btms, dt):
    """Advance cell and housing temperatures by dt (explicit, sub-stepped for stability).

    ``q_cell`` is the heat generated per cell [W], ``q_btms`` the net BTMS heat
    into the housing [W] (heating positive, cooling negative).
    """
    tau = min(c_cell * r_th, c_h / (n_cells / r_th + 1.0 / r_h_amb))
    nsub = int(dt / (0.2 * tau)) + 1
    h = dt / nsub
    for _ in range(nsub):
        q_ch = (t_cell - t_h) / r_th
        d_cell = (q_cell - q_ch) / c_cell
        d_h = (n_cells * q_ch + (t_amb - t_h) / r_h_amb + q_btms) / c_h
        t_cell += h * d_cell
        t_h += h * d_h
    return t_cell, t_h

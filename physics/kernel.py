"""The compiled time-stepping kernels (electric and diesel).

One call simulates a batch of scenarios.  Each scenario's components are
stepped in the fixed order of the house style (FASTSim-like)::

    limits -> driver -> powertrain -> battery/thermal (or fuel) -> auxiliaries

with a fixed step ``dt``.  Forces are evaluated at the start of the step; the
speed is advanced explicitly and the position by the trapezoid rule, and every
power that crosses the wheel is evaluated at the mid-step speed, so that wheel
work equals the change of kinetic energy plus the resistive work exactly and
the energy bookkeeping closes (physics.md section 10).  The kernels loop over
the batch (``prange``: scenarios run on all cores when numba threading is on);
a single route is a batch of one.

Inputs are the packed arrays of ``dray.physics.simulate`` (layout in
``dray.physics.layout``).  All quantities are SI.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from . import _jit  # noqa: F401  (chooses the compiled-code cache folder first)
from . import layout as L
from .auxiliaries import duty_for_average, duty_on
from .battery import (
    btms_mode,
    cell_parameters,
    current_for_power,
    current_limits,
    power_limits,
    rc_step,
    thermal_step,
)
from .diesel import friction_torque, fuel_rate, full_load_torque
from .diesel import select_gear as diesel_select_gear
from .electric import motor_loss, torque_limit
from .electric import select_gear as electric_select_gear
from .interp import interp1
from .road import (
    aero_force,
    crr_transient,
    drag_coefficient,
    grade_force,
    rolling_force,
    tire_temp_step,
    yaw_and_air_speed,
)

STOP_SNAP_M = 2.0  # a truck at rest this close to a stop point is at the stop


@njit(cache=True, nogil=True)
def _route_at(s, ds, n):
    """Grid index and weight of position s on a uniform grid of n points."""
    f = s / ds
    if f <= 0.0:
        return 0, 0.0
    if f >= n - 1:
        return n - 2, 1.0
    i = int(f)
    return i, f - i


@njit(cache=True, nogil=True)
def _lerp(a, i, w):
    return a[i] * (1.0 - w) + a[i + 1] * w


@njit(cache=True, nogil=True)
def _driver_route(s, v, p, ds, n, env, st_s, k_stop, n_stop, integ):
    """Target speed and desired acceleration of the route-following driver.

    The target is the braking envelope of the speed limits (pre-computed
    backwards over the route at the comfortable deceleration, so slowing for a
    lower limit starts ahead of it), read at the current position and at the
    preview point, and capped by the stopping curve ``sqrt(2 b d)`` of the next
    stop.  Desired acceleration = feed-forward along the envelope + PI on the
    speed error, limited to the driver's comfortable acceleration (fading with
    speed) and firm braking.
    """
    i, w = _route_at(s, ds, n)
    v_here = _lerp(env, i, w)
    i2, w2 = _route_at(s + v * p[L.C_PREV], ds, n)
    v_prev = _lerp(env, i2, w2)
    v_tgt = v_here if v_here < v_prev else v_prev
    b = p[L.C_BCOMF]
    a_ff = 0.0
    slope = (env[i + 1] - env[i]) / ds
    if slope < 0.0 and v_tgt >= v_prev:
        a_ff = slope * v
    stop_brake = 0.0
    if k_stop < n_stop:
        d = st_s[k_stop] - s
        if d < 0.0:
            d = 0.0
        v_stop = math.sqrt(2.0 * b * d)
        if v_stop < v_tgt:
            v_tgt = v_stop
            a_ff = -b
        if d > 1e-3:
            stop_brake = v * v / (2.0 * d)
        elif v > 0.0:
            stop_brake = 1e3
    e = v_tgt - v
    a = a_ff + p[L.C_KP] * e + integ
    amax = p[L.C_AMAX] * (1.0 - 0.7 * min(v / p[L.C_AFADE], 1.0))
    if a > amax:
        a = amax
    if a < -p[L.C_BMAX]:
        a = -p[L.C_BMAX]
    if stop_brake > 0.8 * b and -stop_brake < a:
        a = -stop_brake
    return v_tgt, a, e


@njit(cache=True, nogil=True)
def _driver(p, trace, dwelling, launch_test, t, dt, s, v, tr_v, n_tr, tr_dt, ds, n, env, st_s,
            k_stop, n_stop, integ):
    """Target speed, desired acceleration and speed error of the driver for this step.

    Drive cycle: reach the trace speed of the next sample time.  Route: the
    look-ahead driver of ``_driver_route``; held at rest while dwelling.  The
    launch test of the performance table asks for full pedal.
    """
    if launch_test:
        return 1e3, 1e3, 0.0
    if trace:
        tt = (t + dt) / tr_dt
        j = int(tt)
        if j >= n_tr - 1:
            v_tgt = tr_v[n_tr - 1]
        else:
            v_tgt = tr_v[j] + (tt - j) * (tr_v[j + 1] - tr_v[j])
        return v_tgt, (v_tgt - v) / dt, 0.0
    if dwelling:
        return 0.0, -p[L.C_BMAX], 0.0
    return _driver_route(s, v, p, ds, n, env, st_s, k_stop, n_stop, integ)


@njit(cache=True, nogil=True)
def _arrive(s, v, s_new, v_new, v_mid, f_fric, m_eq, dt, st_s, st_dwell, k_stop, n_stop, dwell,
            integ):
    """Arrival at the next stop: snap to the stop point, come to rest, start the dwell."""
    if k_stop >= n_stop:
        return s_new, v_new, v_mid, f_fric, False, dwell, integ
    d_left = st_s[k_stop] - s_new
    if d_left <= 0.0 or (v_new <= 0.0 and d_left < STOP_SNAP_M):
        if v_new > 0.0:
            # crossed the stop point within the step: the brakes take the rest
            f_fric += m_eq * v_new / dt
            v_new = 0.0
            v_mid = 0.5 * v
        return st_s[k_stop], v_new, v_mid, f_fric, True, st_dwell[k_stop], 0.0
    return s_new, v_new, v_mid, f_fric, False, dwell, integ


@njit(cache=True, nogil=True)
def _integrate(integ, err, acc_pedal, ki, dt):
    """PI integrator with anti-windup (frozen when saturated or far off target), clamped."""
    if err < 2.0 and err > -2.0 and acc_pedal < 0.999:
        integ += ki * err * dt
    if integ > 0.3:
        integ = 0.3
    if integ < -0.3:
        integ = -0.3
    return integ


@njit(cache=True, nogil=True)
def _progress(trace, dwelling, dwell, k_stop, n_stop, t, dt, s, s_end, tr_dt, n_tr):
    """Count down a dwell, move on to the next stop, and decide whether the trip is done."""
    done = False
    if dwelling:
        dwell -= dt
        if dwell <= 1e-9:
            dwelling = False
            k_stop += 1
            if k_stop >= n_stop:
                done = True
    if trace and t >= tr_dt * (n_tr - 1) - 1e-9:
        done = True
    if not trace and s >= s_end and k_stop >= n_stop:
        done = True
    return dwelling, dwell, k_stop, done


@njit(cache=True, nogil=True)
def _resistance(p, v, alpha, rho, wind, wind_from, heading, tire_k):
    psi, u = yaw_and_air_speed(v, wind, wind_from, heading)
    cd = drag_coefficient(p[L.C_CD0], p[L.C_YK1], p[L.C_YK2], p[L.C_YCAP], psi)
    f_aero = aero_force(rho, cd, p[L.C_AREA], u)
    crr = crr_transient(tire_k, v, p[L.C_CRR0], p[L.C_CRRH], p[L.C_LAM], p[L.C_SH0], p[L.C_SHH],
                        p[L.C_ALPV])
    f_roll = rolling_force(p[L.C_MASS], p[L.C_G], crr, alpha)
    f_grade = grade_force(p[L.C_MASS], p[L.C_G], alpha)
    return f_aero, f_roll, f_grade, crr, cd


@njit(cache=True, nogil=True)
def _advance(v, dt, m_eq, f_trac, f_regen, f_fric, f_aero, f_roll, f_grade):
    """Explicit speed update with standstill and no roll-back; returns v_new, f_fric."""
    if v <= 0.0:
        # at rest: rolling resistance and brakes hold the truck unless traction wins
        drive = f_trac - f_grade - f_aero
        if drive <= f_roll:
            return 0.0, 0.0, True
    a = (f_trac - f_regen - f_fric - f_aero - f_roll - f_grade) / m_eq
    v_new = v + a * dt
    if v_new < 1e-6:  # at rest (no creeping at round-off speeds)
        v_new = 0.0
        # the friction brake delivers what it takes to come to rest at the step's end
        f_fric = f_trac - f_regen - f_aero - f_roll - f_grade + m_eq * v / dt
        if f_fric < 0.0:
            f_fric = 0.0
    return v_new, f_fric, False


@njit(cache=True, nogil=True)
def _record(rec, b, k, vals):
    if rec.shape[0] > 0 and k < rec.shape[2]:
        for c in range(vals.shape[0]):
            rec[b, c, k] = vals[c]


# =============================================================================== electric
@njit(cache=True, nogil=True, parallel=True)
def run_electric(P, r_n, r_ds, r_z, r_alpha, r_vlim, r_env, r_head, w_temp, w_rho, w_wind,
                 w_from, st_s, st_dwell, st_n, tr_v, tr_n, tr_dt, tabs, out, rec):
    (ratios, effs, ls0, lds, lns, lt0, ldt, lnt, loss, ocv_soc, ocv_v, ecm_soc, r0_t, r1_t, c1_t,
     der_t, der_f, hvac_t, hvac_kw, ab_t, ab_duty) = tabs
    nb = P.shape[0]
    for b in prange(nb):
        _electric_one(b, P[b], r_n[b], r_ds[b], r_z[b], r_alpha[b], r_vlim[b], r_env[b],
                      r_head[b], w_temp[b], w_rho[b], w_wind[b], w_from[b], st_s[b], st_dwell[b],
                      st_n[b], tr_v[b], tr_n[b], tr_dt[b], ratios, effs, ls0, lds, lns, lt0, ldt,
                      lnt, loss, ocv_soc, ocv_v, ecm_soc, r0_t, r1_t, c1_t, der_t, der_f, hvac_t,
                      hvac_kw, ab_t, ab_duty, out[b], rec)


@njit(cache=True, nogil=True)
def _electric_one(b, p, n, ds, z, alpha_a, vlim, env, head, temp, rho_a, wind_a, from_a, st_s,
                  st_dwell, n_stop, tr_v, n_tr, tr_dt, ratios, effs, ls0, lds, lns, lt0, ldt, lnt,
                  loss, ocv_soc, ocv_v, ecm_soc, r0_t, r1_t, c1_t, der_t, der_f, hvac_t, hvac_kw,
                  ab_t, ab_duty, o, rec):
    dt = p[L.C_DT]
    trace = p[L.C_TRACE] > 0.5
    launch_test = p[L.C_LAUNCH] > 0.5
    s_end = ds * (n - 1)
    n_e = p[L.E_NE]
    r_w = p[L.C_RW]
    mass = p[L.C_MASS]
    g_acc = p[L.C_G]
    fd_we = p[L.E_FD] * p[L.E_WE]
    eff_fw = p[L.E_EFD] * p[L.E_EWE]
    if p[L.E_USECONT] > 0.5:
        t_lim = p[L.E_TCONT]
        p_lim = p[L.E_PCONT]
    else:
        t_lim = p[L.E_TPK]
        p_lim = p[L.E_PPK]
    w_max = p[L.E_WMAX]
    n_cells = p[L.E_NCELL]
    q_as = p[L.E_QAH] * 3600.0
    t_ref = p[L.E_TREF]
    vals = np.zeros(L.NR)

    # state
    t = 0.0
    s = 0.0
    v = p[L.C_V0]
    gear = 0
    while gear < ratios.shape[0] - 1 and v / r_w * ratios[gear] * fd_we >= 0.95 * w_max:
        gear += 1  # a cycle that starts at speed starts in a gear that can run it
    shift_left = 0.0
    t_shift = -1e9
    integ = 0.0
    tire = p[L.C_TIRE0]
    soc = p[L.E_SOC0]
    vrc = 0.0
    t_cell = p[L.E_TCELL0]
    t_h = p[L.E_TH0]
    mode = btms_mode(0, t_cell, p[L.E_HON], p[L.E_HOFF], p[L.E_CON], p[L.E_COFF])
    k_stop = 0
    dwell = 0.0
    dwelling = False
    done = False
    depleted = False
    stuck = False
    soc_min = soc
    tc_max = t_cell
    v_max = 0.0
    e = np.zeros(L.NO)
    z0 = z[0]
    k = 0
    stuck_time = 0.0
    while not done:
        if t >= p[L.C_TMAX]:
            break
        # ------------------------------------------------------------- inputs here
        i, w = _route_at(s, ds, n)
        alpha = _lerp(alpha_a, i, w)
        t_amb = _lerp(temp, i, w)
        rho = _lerp(rho_a, i, w)
        wind = _lerp(wind_a, i, w)
        wfrom = from_a[i] if w < 0.5 else from_a[i + 1]
        heading = head[i] if w < 0.5 else head[i + 1]
        # ------------------------------------------------------------- limits
        voc, r0, r1, c1 = cell_parameters(soc, t_cell, ocv_soc, ocv_v, ecm_soc, r0_t, r1_t, c1_t,
                                          p[L.E_EA0], p[L.E_EA1], t_ref)
        i_chg = p[L.E_ICHG] * interp1(t_cell - 273.15, der_t, der_f)
        p_dis_cell, p_chg_cell = power_limits(voc, vrc, r0, p[L.E_VMIN], p[L.E_VMAX], p[L.E_IDIS],
                                              i_chg)
        # auxiliaries (time and temperature driven, known before the powertrain)
        t_amb_c = t_amb - 273.15
        hv_avg = interp1(t_amb_c, hvac_t, hvac_kw) * 1e3
        hv_on = p[L.E_HVACON]
        hv_duty = duty_for_average(hv_avg, hv_on)
        p_hvac = hv_on * duty_on(t, p[L.E_HVACPER], hv_duty, 0.25)
        if hv_avg > hv_on:
            p_hvac += hv_avg - hv_on
        ab_d = interp1(t_amb_c, ab_t, ab_duty)
        p_ab = p[L.E_ABON] * duty_on(t, p[L.E_ABPER], ab_d, 0.5)
        p_rest = (p[L.E_PSON] * duty_on(t, p[L.E_PSPER], p[L.E_PSDUTY], 0.75)
                  + p[L.E_FANON] * duty_on(t, p[L.E_FANPER], p[L.E_FANDUTY], 0.0)
                  + p[L.E_AUXCONT])
        q_btms = 0.0
        p_heat = 0.0
        p_chill = 0.0
        if mode == 1:
            q_btms = p[L.E_QHEAT]
            p_heat = q_btms / p[L.E_COPH]
        elif mode == 2:
            q_btms = -p[L.E_QCOOL]
            p_chill = p[L.E_QCOOL] / p[L.E_COPC]
        p_aux = p_hvac + p_ab + p_rest + p_heat + p_chill
        p_dis = p_dis_cell * n_cells
        p_chg = p_chg_cell * n_cells
        if p_dis - p_aux <= 0.0 or soc <= p[L.E_SOCMIN]:
            depleted = True
            if p[L.C_RECHARGE] < 0.5:
                break
            # a virtual charge stop: back to the departure SoC, counted, and drive on
            e[L.O_RECH] += 1.0
            soc = p[L.E_SOC0]
            continue
        # ------------------------------------------------------------- resistive forces
        f_aero, f_roll, f_grade, crr, cd = _resistance(p, v, alpha, rho, wind, wfrom, heading,
                                                       tire)
        # ------------------------------------------------------------- driver
        v_tgt, a_des, err = _driver(p, trace, dwelling, launch_test, t, dt, s, v, tr_v, n_tr,
                                    tr_dt, ds, n, env, st_s, k_stop, n_stop, integ)
        itot = ratios[gear] * fd_we
        m_eq = p[L.C_MEQ] + n_e * p[L.E_JROT] * (itot / r_w) ** 2
        f_res = f_aero + f_roll + f_grade
        if v <= 0.0 and a_des <= 0.0:
            f_req = 0.0
        else:
            f_req = m_eq * a_des + f_res
        # ------------------------------------------------------------- powertrain: gear
        w_wheel = v / r_w
        if shift_left <= 0.0 and t - t_shift >= p[L.E_SHHOLD]:
            g_new = electric_select_gear(gear, w_wheel, f_req, ratios, effs, p[L.E_FD],
                                         p[L.E_EFD], p[L.E_WE], p[L.E_EWE], r_w, n_e, t_lim,
                                         p_lim, w_max, p_dis - p_aux, ls0, lds, lns, lt0, ldt,
                                         lnt, loss, p[L.E_SHGAIN])
            if g_new != gear:
                gear = g_new
                t_shift = t
                if v > 0.0:
                    shift_left = p[L.E_SHT]
                    e[L.O_NSHIFT] += 1.0
                itot = ratios[gear] * fd_we
                m_eq = p[L.C_MEQ] + n_e * p[L.E_JROT] * (itot / r_w) ** 2
                if not (v <= 0.0 and a_des <= 0.0):
                    f_req = m_eq * a_des + f_res
        eta = effs[gear] * eff_fw
        w_em = w_wheel * itot
        tl = torque_limit(w_em, t_lim, p_lim, w_max)
        # battery discharge limit as a motor torque limit
        p_em_max = (p_dis - p_aux) / n_e
        if w_em > 1.0:
            tb = (p_em_max - motor_loss(w_em, tl, ls0, lds, lns, lt0, ldt, lnt, loss)) / w_em
            if tb < tl:
                tl = tb if tb > 0.0 else 0.0
        f_trac_max = n_e * tl * itot * eta / r_w
        f_tyre = p[L.C_MU] * mass * g_acc * math.cos(alpha)
        if f_trac_max > f_tyre:
            f_trac_max = f_tyre
        # regeneration limit (motor envelope, battery charge limit, low-speed fade)
        p_gen_max = (-p_chg + p_aux) / n_e
        tr = torque_limit(w_em, p[L.E_TPK], p[L.E_PPK], w_max)
        if w_em > 1.0:
            tg = (p_gen_max + motor_loss(w_em, tr, ls0, lds, lns, lt0, ldt, lnt, loss)) / w_em
            if tg < tr:
                tr = tg if tg > 0.0 else 0.0
        else:
            tr = 0.0
        # fade evaluated at the expected mid-step speed (step-size independent)
        v_exp = v + a_des * dt
        v_exp = 0.5 * (v + (v_exp if v_exp > 0.0 else 0.0))
        fade = (v_exp - p[L.E_REGLO]) / (p[L.E_REGHI] - p[L.E_REGLO])
        fade = 0.0 if fade < 0.0 else (1.0 if fade > 1.0 else fade)
        f_regen_max = n_e * tr * itot / (r_w * eta) * fade
        # shift interruption: no wheel torque for the part of the step spent shifting
        f_shift = 1.0
        if shift_left > 0.0:
            f_shift = 1.0 - shift_left / dt
            if f_shift < 0.0:
                f_shift = 0.0
            shift_left -= dt
        # ------------------------------------------------------------- pedals -> forces
        acc_pedal = 0.0
        brk_pedal = 0.0
        f_trac = 0.0
        f_regen = 0.0
        f_fric = 0.0
        if f_req > 0.0:
            acc_pedal = f_req / f_trac_max if f_trac_max > 0.0 else 1.0
            if acc_pedal > 1.0:
                acc_pedal = 1.0
            f_trac = acc_pedal * f_trac_max * f_shift
        elif f_req < 0.0:
            brk = -f_req
            brk_pedal = brk / (p[L.C_BMAX] * 2.0 * mass)
            if brk_pedal > 1.0:
                brk_pedal = 1.0
                brk = p[L.C_BMAX] * 2.0 * mass
            f_regen = brk if brk < f_regen_max * f_shift else f_regen_max * f_shift
            f_fric = brk - f_regen
        # ------------------------------------------------------------- motion
        v_new, f_fric, held = _advance(v, dt, m_eq, f_trac, f_regen, f_fric, f_aero, f_roll,
                                       f_grade)
        if held:
            f_trac = 0.0
            f_regen = 0.0
            f_fric = 0.0
            if not dwelling and v_tgt > 0.5 and not trace:
                stuck_time += dt
                if stuck_time > 120.0:
                    stuck = True
                    break
        else:
            stuck_time = 0.0
        v_mid = 0.5 * (v + v_new)
        s_new = s + v_mid * dt
        if not trace and not dwelling:
            s_new, v_new, v_mid, f_fric, dwelling, dwell, integ = _arrive(
                s, v, s_new, v_new, v_mid, f_fric, m_eq, dt, st_s, st_dwell, k_stop, n_stop,
                dwell, integ)
        # ------------------------------------------------------------- machine power (mid-step)
        w_em_mid = v_mid / r_w * itot
        if f_trac > 0.0:
            t_em = f_trac * r_w / (n_e * itot * eta)
        elif f_regen > 0.0:
            t_em = -f_regen * r_w * eta / (n_e * itot)
        else:
            t_em = 0.0
        p_mech = n_e * t_em * w_em_mid
        if v_mid > 0.0 or t_em != 0.0:
            p_loss = n_e * motor_loss(w_em_mid, t_em, ls0, lds, lns, lt0, ldt, lnt, loss)
        else:
            p_loss = 0.0
        p_wheel = (f_trac - f_regen) * v_mid
        # ------------------------------------------------------------- battery
        p_batt = p_mech + p_loss + p_aux
        i_lo, i_hi = current_limits(voc, vrc, r0, p[L.E_VMIN], p[L.E_VMAX], p[L.E_IDIS], i_chg)
        i_cell, limited = current_for_power(p_batt / n_cells, voc, vrc, r0, i_lo, i_hi)
        v_cell = voc - vrc - r0 * i_cell
        p_term = v_cell * i_cell * n_cells
        if limited:
            e[L.O_ESHORT] += (p_batt - p_term) * dt
        q_cell = i_cell * (voc - v_cell)
        soc -= i_cell * dt / q_as
        vrc = rc_step(vrc, i_cell, r1, c1, dt)
        t_cell, t_h = thermal_step(t_cell, t_h, q_cell, t_amb, n_cells, p[L.E_CCELL], p[L.E_RTH],
                                   p[L.E_CH], p[L.E_RHAMB], q_btms, dt)
        mode = btms_mode(mode, t_cell, p[L.E_HON], p[L.E_HOFF], p[L.E_CON], p[L.E_COFF])
        tire = tire_temp_step(tire, v_mid, t_amb, dt, p[L.C_KT], p[L.C_NT], p[L.C_GAMT],
                              p[L.C_TAREF], p[L.C_TAU0], p[L.C_TAUH], p[L.C_DTAU])
        # ------------------------------------------------------------- bookkeeping
        e_chem = voc * i_cell * n_cells * dt
        e[L.O_ESRC] += e_chem
        if e_chem > 0.0:
            e[L.O_EOUT] += e_chem
        else:
            e[L.O_EIN] -= e_chem
        e[L.O_ESTLOSS] += q_cell * n_cells * dt
        e[L.O_EAUX] += p_aux * dt
        e[L.O_EHVAC] += p_hvac * dt
        e[L.O_EHEAT] += p_heat * dt
        e[L.O_ECHILL] += p_chill * dt
        e[L.O_EAB] += p_ab * dt
        e[L.O_EREST] += p_rest * dt
        e[L.O_EMACH] += p_loss * dt
        e[L.O_EDRV] += (p_mech - p_wheel) * dt
        e[L.O_ETRAC] += f_trac * v_mid * dt
        e[L.O_EREGW] += f_regen * v_mid * dt
        e[L.O_EFRIC] += f_fric * v_mid * dt
        e[L.O_EAERO] += f_aero * v_mid * dt
        e[L.O_EROLL] += f_roll * v_mid * dt
        e[L.O_EGRADE] += f_grade * v_mid * dt
        e[L.O_EINER] += 0.5 * m_eq * (v_new * v_new - v * v)
        if acc_pedal >= 0.999 and v_new < v_tgt - 0.5:
            e[L.O_MISS] += dt
        # ------------------------------------------------------------- record
        if rec.shape[0] > 0:
            vals[0] = t
            vals[1] = s
            vals[2] = v
            vals[3] = v_tgt
            vals[4] = gear + 1
            vals[5] = acc_pedal
            vals[6] = brk_pedal
            vals[7] = f_trac
            vals[8] = f_regen + f_fric
            vals[9] = f_aero
            vals[10] = f_roll
            vals[11] = f_grade
            vals[12] = w_em_mid
            vals[13] = t_em
            vals[14] = i_cell * p[L.E_NPAR]
            vals[15] = v_cell * n_cells / p[L.E_NPAR]
            vals[16] = soc
            vals[17] = t_cell
            vals[18] = t_h
            vals[19] = tire
            vals[20] = p_aux
            vals[21] = p_hvac
            vals[22] = p_heat + p_chill
            vals[23] = 0.0
            vals[24] = _lerp(z, i, w)
            vals[25] = crr
            vals[26] = cd
            vals[27] = t_amb
            _record(rec, b, k, vals)
        k += 1
        # ------------------------------------------------------------- advance
        t += dt
        s = s_new
        v = v_new
        if not trace and not dwelling:
            integ = _integrate(integ, err, acc_pedal, p[L.C_KI], dt)
        if soc < soc_min:
            soc_min = soc
        if t_cell > tc_max:
            tc_max = t_cell
        if v > v_max:
            v_max = v
        if dwelling:
            e[L.O_DWELL] += dt
        dwelling, dwell, k_stop, done = _progress(trace, dwelling, dwell, k_stop, n_stop, t, dt,
                                                  s, s_end, tr_dt, n_tr)
    i, w = _route_at(s, ds, n)
    o[:] = e
    o[L.O_DIST] = s
    o[L.O_TIME] = t
    o[L.O_DONE] = 1.0 if done else 0.0
    o[L.O_SOCEND] = soc
    o[L.O_SOCMIN] = soc_min
    o[L.O_TCMAX] = tc_max
    o[L.O_TCEND] = t_cell
    o[L.O_DEPL] = 1.0 if depleted else 0.0
    o[L.O_STUCK] = 1.0 if stuck else 0.0
    o[L.O_EPOT] = mass * g_acc * (_lerp(z, i, w) - z0)
    o[L.O_VMAX] = v_max
    o[L.O_TIREEND] = tire


# =============================================================================== diesel
@njit(cache=True, nogil=True, parallel=True)
def run_diesel(P, r_n, r_ds, r_z, r_alpha, r_vlim, r_env, r_head, w_temp, w_rho, w_wind,
               w_from, st_s, st_dwell, st_n, tr_v, tr_n, tr_dt, tabs, out, rec):
    (ratios, effs, up_full, fl_w, fl_t, fs0, fds, fns, ft0, fdt, fnt, fuel, aux_w, fan_kw, hvac_kw,
     ab_kw, ps_kw, cool_kw, oil_kw, hvac_t, hvac_load, ab_t, ab_duty) = tabs
    nb = P.shape[0]
    for b in prange(nb):
        _diesel_one(b, P[b], r_n[b], r_ds[b], r_z[b], r_alpha[b], r_vlim[b], r_env[b], r_head[b],
                    w_temp[b], w_rho[b], w_wind[b], w_from[b], st_s[b], st_dwell[b], st_n[b],
                    tr_v[b], tr_n[b], tr_dt[b], ratios, effs, up_full, fl_w, fl_t, fs0, fds, fns, ft0, fdt,
                    fnt, fuel, aux_w, fan_kw, hvac_kw, ab_kw, ps_kw, cool_kw, oil_kw, hvac_t,
                    hvac_load, ab_t, ab_duty, out[b], rec)


@njit(cache=True, nogil=True)
def _diesel_aux(t, w_eng, t_amb_c, p, aux_w, fan_kw, hvac_kw, ab_kw, ps_kw, cool_kw, oil_kw,
                hvac_t, hvac_load, ab_t, ab_duty):
    """Engine-driven auxiliary shaft power [W]: (total, hvac, air brake)."""
    rpm = w_eng * 60.0 / (2.0 * math.pi)
    fan = interp1(rpm, aux_w, fan_kw) * 1e3
    hv_on = interp1(rpm, aux_w, hvac_kw) * 1e3
    # HVAC duty from the load curve, referenced to the compressor power at 1,200 rpm
    hv_ref = interp1(1200.0, aux_w, hvac_kw) * 1e3
    hv_duty = duty_for_average(interp1(t_amb_c, hvac_t, hvac_load) * 1e3, hv_ref)
    hv = hv_on * duty_on(t, p[L.D_HVACPER], hv_duty, 0.25)
    ab = interp1(rpm, aux_w, ab_kw) * 1e3 * duty_on(t, p[L.D_ABPER],
                                                    interp1(t_amb_c, ab_t, ab_duty), 0.5)
    ps = interp1(rpm, aux_w, ps_kw) * 1e3 * duty_on(t, p[L.D_PSPER], p[L.D_PSDUTY], 0.75)
    fan = fan * duty_on(t, p[L.D_FANPER], p[L.D_FANDUTY], 0.0)
    cont = (interp1(rpm, aux_w, cool_kw) + interp1(rpm, aux_w, oil_kw)) * 1e3 + p[L.D_AUXCONST]
    return fan + hv + ab + ps + cont, hv, ab


@njit(cache=True, nogil=True)
def _launch_gear(p, f_res, m_eq, ratios, effs, fd, r_w, w_launch, fl_w, fl_t, t_aux):
    """Start gear: the highest of the first ``launch_gears`` that gives ``launch_accel``."""
    t_cl = full_load_torque(w_launch, fl_w, fl_t) - t_aux
    if t_cl > p[L.D_TINMAX]:
        t_cl = p[L.D_TINMAX]
    g_best = 0
    for g in range(int(p[L.D_LGEARS])):
        f = t_cl * ratios[g] * fd * effs[g] * p[L.D_EFD] / r_w
        if f >= f_res + m_eq * p[L.D_LACC]:
            g_best = g
    return g_best


@njit(cache=True, nogil=True)
def _diesel_one(b, p, n, ds, z, alpha_a, vlim, env, head, temp, rho_a, wind_a, from_a, st_s,
                st_dwell, n_stop, tr_v, n_tr, tr_dt, ratios, effs, up_full, fl_w, fl_t, fs0, fds, fns, ft0,
                fdt, fnt, fuel, aux_w, fan_kw, hvac_kw, ab_kw, ps_kw, cool_kw, oil_kw, hvac_t,
                hvac_load, ab_t, ab_duty, o, rec):
    dt = p[L.C_DT]
    trace = p[L.C_TRACE] > 0.5
    launch_test = p[L.C_LAUNCH] > 0.5
    s_end = ds * (n - 1)
    r_w = p[L.C_RW]
    mass = p[L.C_MASS]
    g_acc = p[L.C_G]
    fd = p[L.D_FD]
    w_idle = p[L.D_WIDLE]
    w_launch = p[L.D_WLAUNCH]
    w_gov = p[L.D_WGOV]
    lhv = p[L.D_LHV]
    vals = np.zeros(L.NR)

    t = 0.0
    s = 0.0
    v = p[L.C_V0]
    gear = 0
    while gear < ratios.shape[0] - 1 and v / r_w * ratios[gear] * fd > p[L.D_UPL]:
        gear += 1  # a cycle that starts at speed starts in an economy gear for that speed
    shift_left = 0.0
    t_shift = -1e9
    integ = 0.0
    tire = p[L.C_TIRE0]
    k_stop = 0
    dwell = 0.0
    dwelling = False
    done = False
    stuck = False
    v_max = 0.0
    pedal_last = 0.0
    a_last = 0.0
    last_dir = 0
    e = np.zeros(L.NO)
    z0 = z[0]
    k = 0
    stuck_time = 0.0
    while not done:
        if t >= p[L.C_TMAX]:
            break
        i, w = _route_at(s, ds, n)
        alpha = _lerp(alpha_a, i, w)
        t_amb = _lerp(temp, i, w)
        rho = _lerp(rho_a, i, w)
        wind = _lerp(wind_a, i, w)
        wfrom = from_a[i] if w < 0.5 else from_a[i + 1]
        heading = head[i] if w < 0.5 else head[i + 1]
        t_amb_c = t_amb - 273.15
        f_aero, f_roll, f_grade, crr, cd = _resistance(p, v, alpha, rho, wind, wfrom, heading,
                                                       tire)
        # ------------------------------------------------------------- driver
        v_tgt, a_des, err = _driver(p, trace, dwelling, launch_test, t, dt, s, v, tr_v, n_tr,
                                    tr_dt, ds, n, env, st_s, k_stop, n_stop, integ)
        f_res = f_aero + f_roll + f_grade
        lam = ratios[gear] * fd
        m_eq = p[L.C_MEQ] + (p[L.D_JENG] + p[L.D_JTR]) * (lam / r_w) ** 2
        if v <= 0.0 and a_des <= 0.0:
            f_req = 0.0
        else:
            f_req = m_eq * a_des + f_res
        # ------------------------------------------------------------- gear (shift schedule)
        w_wheel = v / r_w
        w_in = w_wheel * lam
        w_eng = w_in if w_in > w_idle else w_idle
        t_aux_est = _diesel_aux(t, w_eng, t_amb_c, p, aux_w, fan_kw, hvac_kw, ab_kw, ps_kw,
                                cool_kw, oil_kw, hvac_t, hvac_load, ab_t, ab_duty)[0] / w_eng
        if v <= 0.05:
            if shift_left <= 0.0 and f_req > 0.0:
                gear = _launch_gear(p, f_res, m_eq, ratios, effs, fd, r_w, w_launch, fl_w, fl_t,
                                    t_aux_est)
        elif shift_left <= 0.0 and (w_in >= w_launch or f_req <= 0.0):
            g_new = diesel_select_gear(gear, w_wheel, f_req, pedal_last, ratios, fd, effs,
                                       p[L.D_EFD], r_w, p[L.D_UPL], up_full[gear], p[L.D_DNL],
                                       p[L.D_DNF], w_gov, w_idle, fl_w, fl_t, t_aux_est,
                                       max(f_res, 0.0) / m_eq * p[L.D_SHT], f_res,
                                       p[L.D_TINMAX], m_eq * p[L.D_UPRES], a_last)
            # hysteresis: a shift against the direction of the last one waits shift_hold_s
            if g_new != gear and ((g_new - gear) * last_dir > 0 or t - t_shift >= p[L.D_SHHOLD]):
                last_dir = 1 if g_new > gear else -1
                gear = g_new
                t_shift = t
                shift_left = p[L.D_SHT]
                e[L.O_NSHIFT] += 1.0
        lam = ratios[gear] * fd
        eta = effs[gear] * p[L.D_EFD]
        w_in = w_wheel * lam
        # the engine's inertia joins the vehicle only with the clutch closed
        j_drive = p[L.D_JTR] + (p[L.D_JENG] if w_in >= w_launch else 0.0)
        m_eq = p[L.C_MEQ] + j_drive * (lam / r_w) ** 2
        if not (v <= 0.0 and a_des <= 0.0):
            f_req = m_eq * a_des + f_res
        # clutch: engaged above idle speed, slipping at launch, open at rest or while shifting
        shifting = shift_left > 0.0
        f_shift = 1.0
        if shifting:
            f_shift = 1.0 - shift_left / dt
            if f_shift < 0.0:
                f_shift = 0.0
            shift_left -= dt
        # launch: the clutch slips with the engine held at launch speed until it can close
        slipping = w_in < w_launch and f_req > 0.0 and gear < int(p[L.D_LGEARS])
        if slipping:
            w_eng = w_launch
        elif w_in < w_idle:
            w_eng = w_idle
        else:
            w_eng = w_in
        p_aux, p_hv, p_ab = _diesel_aux(t, w_eng, t_amb_c, p, aux_w, fan_kw, hvac_kw, ab_kw,
                                        ps_kw, cool_kw, oil_kw, hvac_t, hvac_load, ab_t, ab_duty)
        t_aux = p_aux / w_eng
        t_full = full_load_torque(w_eng, fl_w, fl_t)
        t_clutch_max = t_full - t_aux
        if t_clutch_max > p[L.D_TINMAX]:
            t_clutch_max = p[L.D_TINMAX]
        if t_clutch_max < 0.0:
            t_clutch_max = 0.0
        f_trac_max = t_clutch_max * lam * eta / r_w
        f_tyre = p[L.C_MU] * mass * g_acc * math.cos(alpha)
        if f_trac_max > f_tyre:
            f_trac_max = f_tyre
        t_fric = friction_torque(w_eng, p[L.D_FA], p[L.D_FB], p[L.D_FC], p[L.D_VD])
        engaged = w_in >= w_idle and not slipping
        f_eb_max = 0.0
        if engaged and w_eng > w_idle + p[L.D_CUTM]:
            f_eb_max = (t_fric + t_aux) * lam / (eta * r_w)
        # ------------------------------------------------------------- pedals -> forces
        acc_pedal = 0.0
        brk_pedal = 0.0
        f_trac = 0.0
        f_eb = 0.0
        f_fric = 0.0
        if f_req > 0.0:
            acc_pedal = f_req / f_trac_max if f_trac_max > 0.0 else 1.0
            if acc_pedal > 1.0:
                acc_pedal = 1.0
            f_trac = acc_pedal * f_trac_max * f_shift
        elif f_req < 0.0:
            brk = -f_req
            brk_pedal = brk / (p[L.C_BMAX] * 2.0 * mass)
            if brk_pedal > 1.0:
                brk_pedal = 1.0
                brk = p[L.C_BMAX] * 2.0 * mass
            f_eb = brk if brk < f_eb_max * f_shift else f_eb_max * f_shift
            f_fric = brk - f_eb
        # the shift controller sees pedal and acceleration low-passed (tau 1 s), as AMT
        # controllers do; this also keeps shift timing independent of the step size
        filt = 1.0 - math.exp(-dt / 1.0)
        pedal_last += (acc_pedal - pedal_last) * filt
        v_new, f_fric, held = _advance(v, dt, m_eq, f_trac, f_eb, f_fric, f_aero, f_roll, f_grade)
        if held:
            f_trac = 0.0
            f_eb = 0.0
            f_fric = 0.0
            if not dwelling and v_tgt > 0.5 and not trace:
                stuck_time += dt
                if stuck_time > 120.0:
                    stuck = True
                    break
        else:
            stuck_time = 0.0
        v_mid = 0.5 * (v + v_new)
        s_new = s + v_mid * dt
        if not trace and not dwelling:
            s_new, v_new, v_mid, f_fric, dwelling, dwell, integ = _arrive(
                s, v, s_new, v_new, v_mid, f_fric, m_eq, dt, st_s, st_dwell, k_stop, n_stop,
                dwell, integ)
        # ------------------------------------------------------------- engine (mid-step)
        w_in_mid = v_mid / r_w * lam
        if f_trac > 0.0:
            t_cl = f_trac * r_w / (lam * eta)
            if slipping or w_in_mid < w_idle:
                w_e = w_launch if w_launch > w_in_mid else w_in_mid
            else:
                w_e = w_in_mid
        elif f_eb > 0.0:
            t_cl = -f_eb * r_w * eta / lam
            w_e = w_in_mid if w_in_mid > w_idle else w_idle
        else:
            t_cl = 0.0
            w_e = w_in_mid if (engaged and w_in_mid > w_idle) else w_idle
        p_aux, p_hv, p_ab = _diesel_aux(t, w_e, t_amb_c, p, aux_w, fan_kw, hvac_kw, ab_kw, ps_kw,
                                        cool_kw, oil_kw, hvac_t, hvac_load, ab_t, ab_duty)
        t_eng = t_cl + p_aux / w_e
        t_fric_e = friction_torque(w_e, p[L.D_FA], p[L.D_FB], p[L.D_FC], p[L.D_VD])
        if t_eng < -t_fric_e:
            t_eng = -t_fric_e
        mdot = fuel_rate(w_e, t_eng, fs0, fds, fns, ft0, fdt, fnt, fuel)
        if t_cl < 0.0 and t_eng <= -t_fric_e + 1e-6:
            mdot = 0.0  # fuel cut while motoring
        p_clutch_in = t_cl * w_e
        p_trans_in = t_cl * w_in_mid
        p_wheel = (f_trac - f_eb) * v_mid
        tire = tire_temp_step(tire, v_mid, t_amb, dt, p[L.C_KT], p[L.C_NT], p[L.C_GAMT],
                              p[L.C_TAREF], p[L.C_TAU0], p[L.C_TAUH], p[L.C_DTAU])
        # ------------------------------------------------------------- bookkeeping
        e_fuel = mdot * lhv * dt
        e[L.O_FUEL] += mdot * dt
        e[L.O_ESRC] += e_fuel
        e[L.O_EMACH] += e_fuel - t_eng * w_e * dt
        e[L.O_EAUX] += p_aux * dt
        e[L.O_EHVAC] += p_hv * dt
        e[L.O_EAB] += p_ab * dt
        e[L.O_EREST] += (p_aux - p_hv - p_ab) * dt
        e[L.O_ECLUTCH] += (p_clutch_in - p_trans_in) * dt
        e[L.O_EDRV] += (p_trans_in - p_wheel) * dt
        e[L.O_ETRAC] += f_trac * v_mid * dt
        e[L.O_EENGBRK] += f_eb * v_mid * dt
        e[L.O_EFRIC] += f_fric * v_mid * dt
        e[L.O_EAERO] += f_aero * v_mid * dt
        e[L.O_EROLL] += f_roll * v_mid * dt
        e[L.O_EGRADE] += f_grade * v_mid * dt
        e[L.O_EINER] += 0.5 * m_eq * (v_new * v_new - v * v)
        if acc_pedal >= 0.999 and v_new < v_tgt - 0.5:
            e[L.O_MISS] += dt
        if rec.shape[0] > 0:
            vals[0] = t
            vals[1] = s
            vals[2] = v
            vals[3] = v_tgt
            vals[4] = gear + 1
            vals[5] = acc_pedal
            vals[6] = brk_pedal
            vals[7] = f_trac
            vals[8] = f_eb + f_fric
            vals[9] = f_aero
            vals[10] = f_roll
            vals[11] = f_grade
            vals[12] = w_e
            vals[13] = t_eng
            vals[14] = 0.0
            vals[15] = 0.0
            vals[16] = 0.0
            vals[17] = 0.0
            vals[18] = 0.0
            vals[19] = tire
            vals[20] = p_aux
            vals[21] = p_hv
            vals[22] = 0.0
            vals[23] = mdot
            vals[24] = _lerp(z, i, w)
            vals[25] = crr
            vals[26] = cd
            vals[27] = t_amb
            _record(rec, b, k, vals)
        k += 1
        t += dt
        a_last += ((v_new - v) / dt - a_last) * filt
        s = s_new
        v = v_new
        if not trace and not dwelling:
            integ = _integrate(integ, err, acc_pedal, p[L.C_KI], dt)
        if v > v_max:
            v_max = v
        if dwelling:
            e[L.O_DWELL] += dt
        dwelling, dwell, k_stop, done = _progress(trace, dwelling, dwell, k_stop, n_stop, t, dt,
                                                  s, s_end, tr_dt, n_tr)
    i, w = _route_at(s, ds, n)
    o[:] = e
    o[L.O_DIST] = s
    o[L.O_TIME] = t
    o[L.O_DONE] = 1.0 if done else 0.0
    o[L.O_STUCK] = 1.0 if stuck else 0.0
    o[L.O_EPOT] = mass * g_acc * (_lerp(z, i, w) - z0)
    o[L.O_VMAX] = v_max
    o[L.O_TIREEND] = tire

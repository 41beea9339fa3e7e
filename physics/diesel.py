"""Diesel powertrain: full-load curve, friction, fuel map, 10-speed AMT shift logic.

Engine torque balance (physics.md section 4)::

    T_eng = T_ax / (lambda_gb,i * lambda_fd) * (eta_gb,i * eta_fd)^gamma + T_aux
    gamma = +1 when T_ax < 0 (motoring), -1 when T_ax >= 0
    omega_eng = omega_w * lambda_gb,i * lambda_fd

Fuel map: no public numeric copy of the EPA GEM 455 hp MY2018 map is shipped,
so the map is built from a documented physical model, a Willans line with a
friction-mean-effective-pressure term (Heywood 2018, ch. 13)::

    P_fuel = (T_b * omega + P_fric(omega)) / e(N, load)
    P_fric = FMEP(N) * V_d * N / 120,   FMEP = a + b N + c N^2
    e      = e0 * (1 - k_N ((N - N_opt)/1000)^2) * (1 - k_L (T_b/T_peak - L_opt)^2)

tabulated over speed x brake torque; ``mdot_f = P_fuel / LHV``.  Brake torque
below ``-T_fric`` is impossible (fuel cut: the engine then absorbs exactly its
friction torque).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ._jit import jit
from .interp import interp1, interp2_regular
from .params import Engine

RPM = 2.0 * math.pi / 60.0  # rad/s per rpm


def friction_power_w(engine: Engine, rpm):
    """Engine friction power [W] from FMEP (four-stroke: one cycle per two revolutions)."""
    rpm = np.asarray(rpm, dtype=float)
    fmep_pa = 1e3 * (engine.fmep_a_kpa + engine.fmep_b_kpa_per_rpm * rpm
                     + engine.fmep_c_kpa_per_rpm2 * rpm**2)
    return fmep_pa * engine.displacement_l * 1e-3 * rpm / 120.0


def willans_efficiency(engine: Engine, rpm, torque_nm):
    peak = float(np.max(engine.full_load_torque_nm))
    n = (np.asarray(rpm, dtype=float) - engine.willans_speed_opt_rpm) / 1000.0
    load = np.asarray(torque_nm, dtype=float) / peak - engine.willans_load_opt
    e = engine.willans_e0 * (1.0 - engine.willans_k_speed * n**2) * (1.0 - engine.willans_k_load * load**2)
    return np.clip(e, 0.05, None)


@dataclass(frozen=True)
class FuelMap:
    """Fuel rate table [kg/s] over engine speed [rad/s] x brake torque [N m]."""

    speed0: float
    dspeed: float
    torque0: float
    dtorque: float
    fuel_kgps: np.ndarray  # [n_speed, n_torque]

    @property
    def speeds_rads(self) -> np.ndarray:
        return self.speed0 + self.dspeed * np.arange(self.fuel_kgps.shape[0])

    @property
    def torques_nm(self) -> np.ndarray:
        return self.torque0 + self.dtorque * np.arange(self.fuel_kgps.shape[1])


def build_fuel_map(engine: Engine, dspeed_rpm: float = 50.0, dtorque_nm: float = 25.0) -> FuelMap:
    """Tabulate the Willans/FMEP fuel model on a regular speed x torque grid."""
    rpm = np.arange(400.0, float(engine.full_load_speed_rpm[-1]) + 2 * dspeed_rpm, dspeed_rpm)
    tq = np.arange(-600.0, float(np.max(engine.full_load_torque_nm)) + 4 * dtorque_nm, dtorque_nm)
    R, T = np.meshgrid(rpm, tq, indexing="ij")
    w = R * RPM
    p_fric = friction_power_w(engine, R)
    e = willans_efficiency(engine, R, np.maximum(T, 0.0))
    p_fuel = np.maximum(T * w + p_fric, 0.0) / e
    fuel = p_fuel / (engine.fuel_lhv_mj_per_kg * 1e6)
    return FuelMap(float(rpm[0] * RPM), float(dspeed_rpm * RPM), float(tq[0]), float(dtorque_nm),
                   np.ascontiguousarray(fuel))


def brake_specific_fuel_g_per_kwh(engine: Engine, rpm, torque_nm):
    """BSFC [g/kWh] of the fuel model at positive brake torque."""
    fm = build_fuel_map(engine)
    w = np.asarray(rpm, float) * RPM
    out = np.empty(np.broadcast(w, torque_nm).shape)
    for idx, (wi, ti) in enumerate(np.broadcast(w, np.asarray(torque_nm, float))):
        f = fuel_rate(wi, ti, fm.speed0, fm.dspeed, fm.fuel_kgps.shape[0], fm.torque0,
                      fm.dtorque, fm.fuel_kgps.shape[1], fm.fuel_kgps)
        out.flat[idx] = f * 3.6e9 / (ti * wi)
    return out


@jit
def full_load_torque(omega, speeds_rads, torques_nm):
    """Full-load brake torque [N m] at engine speed omega [rad/s] (zero past the governor)."""
    return interp1(omega, speeds_rads, torques_nm)


@jit
def friction_torque(omega, fa_pa, fb_pa_per_rpm, fc_pa_per_rpm2, displacement_m3):
    """Motoring (friction) torque [N m] = FMEP * V_d / (4 pi)."""
    rpm = omega / (2.0 * math.pi / 60.0)
    fmep = fa_pa + fb_pa_per_rpm * rpm + fc_pa_per_rpm2 * rpm * rpm
    return fmep * displacement_m3 / (4.0 * math.pi)


@jit
def fuel_rate(omega, torque, s0, ds, ns, t0, dtq, nt, table):
    """Fuel mass rate [kg/s] at engine speed [rad/s] and brake torque [N m]; >= 0."""
    f = interp2_regular(omega, torque, s0, ds, ns, t0, dtq, nt, table)
    return f if f > 0.0 else 0.0


@jit
def select_gear(gear, omega_wheel, force_req, pedal, ratios, fd, eff, eff_fd, r_w,
                up_light, up_full, down_light, down_full, omega_max, omega_idle,
                fl_speeds, fl_torques, t_aux, v_drop, force_res, t_in_max, reserve, accel):
    """Speed/load shift schedule with hysteresis; returns the new gear index (0-based).

    Upshift above an rpm that rises with pedal (economy at light pedal,
    performance at full pedal) when the next gear, at the speed left after the
    shift's torque interruption (``v_drop`` lost), still runs above the
    downshift speed and gives the demanded force, or at least the road load
    ``force_res`` plus an acceleration ``reserve`` [N].  Downshift
    while the truck is not gaining speed (``accel`` <= 0.05 m/s^2): below a
    pedal-dependent lugging speed, or for more force when the demand exceeds
    the current gear and the lower gear would not immediately upshift again.
    The caller enforces the minimum time between shifts.
    """
    n = ratios.shape[0]
    up = up_light + (up_full - up_light) * pedal
    down = down_light + (down_full - down_light) * pedal
    w_cur = omega_wheel * ratios[gear] * fd
    f_cur = _gear_force(gear, omega_wheel, ratios, fd, eff, eff_fd, r_w, omega_idle,
                        fl_speeds, fl_torques, t_aux, t_in_max)
    if gear < n - 1:
        w_after = omega_wheel - v_drop / r_w
        if w_after < 0.0:
            w_after = 0.0
        w_next = w_after * ratios[gear + 1] * fd
        f_next = _gear_force(gear + 1, w_after, ratios, fd, eff, eff_fd, r_w, omega_idle,
                             fl_speeds, fl_torques, t_aux, t_in_max)
        # the next gear must give the demand, or at least an acceleration reserve
        want = force_req if force_req < force_res + reserve else force_res + reserve
        if (w_cur > up and w_next > down + 50.0 * 2.0 * math.pi / 60.0 and f_next >= want):
            return gear + 1
        if w_cur > omega_max and w_next > omega_idle:
            return gear + 1
    if gear > 0:
        w_low = omega_wheel * ratios[gear - 1] * fd
        if w_low < omega_max * 0.97:
            if w_cur < down and accel <= 0.05:
                return gear - 1
            f_low = _gear_force(gear - 1, omega_wheel, ratios, fd, eff, eff_fd, r_w, omega_idle,
                                fl_speeds, fl_torques, t_aux, t_in_max)
            if (force_req > f_cur and f_low > 1.02 * f_cur and w_low < 0.95 * up
                    and accel <= 0.05):
                return gear - 1
    return gear


@jit
def _gear_force(g, omega_wheel, ratios, fd, eff, eff_fd, r_w, omega_idle, fl_speeds, fl_torques,
                t_aux, t_in_max):
    w = omega_wheel * ratios[g] * fd
    if w < omega_idle:
        w = omega_idle
    t = full_load_torque(w, fl_speeds, fl_torques) - t_aux
    if t > t_in_max:
        t = t_in_max
    if t < 0.0:
        t = 0.0
    return t * ratios[g] * fd * eff[g] * eff_fd / r_w

"""Battery-electric powertrain: tandem e-axle, 3-speed gearbox, motor loss map.

Per motor (physics.md section 5)::

    T_em     = T_ax / (n_e * l_gb,i * l_fd * l_we) * (eta_gb,i * eta_fd * eta_we)^gamma
    omega_em = omega_w * l_gb,i * l_fd * l_we
    P_em     = T_em * omega_em * eta_em(omega_em, T_em)^gamma   (gamma = -1 motoring, +1 generating)

The efficiency map is held as a loss-power map ``P_loss(omega, T)`` (motor +
inverter) so that ``P_em = T_em * omega_em + P_loss`` in both quadrants; this
is the same statement as the eta^gamma form with ``eta = T w / (T w + P_loss)``
when motoring and ``eta = (|T| w - P_loss) / (|T| w)`` when generating.  The
map is tabulated from the loss model in the parameter file (copper ~T^2,
iron ~w^1.5, windage ~w^3, fixed inverter loss); a measured map can replace it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ._jit import jit
from .interp import interp2_regular
from .params import Motor

RPM = 2.0 * math.pi / 60.0


@dataclass(frozen=True)
class LossMap:
    speed0: float
    dspeed: float
    torque0: float
    dtorque: float
    loss_w: np.ndarray  # [n_speed, n_torque]

    @property
    def speeds_rads(self) -> np.ndarray:
        return self.speed0 + self.dspeed * np.arange(self.loss_w.shape[0])

    @property
    def torques_nm(self) -> np.ndarray:
        return self.torque0 + self.dtorque * np.arange(self.loss_w.shape[1])


def loss_model_w(motor: Motor, omega, torque):
    """Motor + inverter loss power [W] of the parameterised loss model."""
    w = np.abs(np.asarray(omega, dtype=float))
    t = np.asarray(torque, dtype=float)
    return (motor.loss_copper_w_per_nm2 * t**2 + motor.loss_iron_w_per_rads15 * w**1.5
            + motor.loss_windage_w_per_rads3 * w**3 + motor.loss_fixed_w)


def build_loss_map(motor: Motor, dspeed: float = 10.0, dtorque: float = 20.0) -> LossMap:
    w_max = motor.max_speed_rpm * RPM
    w = np.arange(0.0, w_max + 2 * dspeed, dspeed)
    t = np.arange(-motor.peak_torque_nm - 2 * dtorque, motor.peak_torque_nm + 3 * dtorque, dtorque)
    W, T = np.meshgrid(w, t, indexing="ij")
    return LossMap(0.0, dspeed, float(t[0]), dtorque, np.ascontiguousarray(loss_model_w(motor, W, T)))


def efficiency_map(motor: Motor, omega, torque):
    """Motoring efficiency eta = T w / (T w + P_loss) of the loss model (for reports/tests)."""
    p = np.asarray(omega) * np.asarray(torque)
    return p / (p + loss_model_w(motor, omega, torque))


@jit
def torque_limit(omega, t_max, p_max, omega_max):
    """Torque envelope [N m]: constant torque up to base speed, then constant power; 0 past max speed."""
    if omega >= omega_max:
        return 0.0
    if omega * t_max > p_max:
        return p_max / omega
    return t_max


@jit
def motor_loss(omega, torque, s0, ds, ns, t0, dt, nt, table):
    return interp2_regular(omega, torque, s0, ds, ns, t0, dt, nt, table)


@jit
def select_gear(gear, omega_wheel, force_req, ratios, eff, fd, eff_fd, we, eff_we, r_w, n_e,
                t_lim, p_lim, omega_max, p_elec_max, s0, ds, ns, t0, dtq, nt, loss, gain_min_w):
    """Loss-minimising gear of the 3-speed box within motor and battery limits.

    Among the gears that deliver ``force_req`` within the torque, speed and
    battery limits, choose the one with the least electrical power; if none
    can, the gear with the largest available force.  A change must save at
    least ``gain_min_w`` and 5 % (hysteresis).  While braking the gear is
    held (a shift would interrupt regeneration) unless the motor would
    overspeed.
    """
    n = ratios.shape[0]
    if force_req < 0.0:
        # braking: stay in gear (a shift would interrupt regeneration) unless overspeed
        if omega_wheel * ratios[gear] * fd * we < omega_max * 0.995:
            return gear
    best = -1
    best_p = 1e30
    cur_p = 1e30
    fmax_best = -1.0
    fmax_gear = gear
    for g in range(n):
        itot = ratios[g] * fd * we
        w = omega_wheel * itot
        if w >= omega_max * 0.995:
            continue
        tl = torque_limit(w, t_lim, p_lim, omega_max)
        eta = eff[g] * eff_fd * eff_we
        # available force in this gear (also limited by battery power)
        fmax = n_e * tl * itot * eta / r_w
        if fmax > fmax_best:
            fmax_best = fmax
            fmax_gear = g
        if force_req >= 0.0:
            t_em = force_req * r_w / (n_e * itot * eta)
        else:
            t_em = force_req * r_w * eta / (n_e * itot)
        if abs(t_em) > tl:
            continue
        p = n_e * (t_em * w + motor_loss(w, t_em, s0, ds, ns, t0, dtq, nt, loss))
        if p > p_elec_max:
            continue
        if g == gear:
            cur_p = p
        if p < best_p:
            best_p = p
            best = g
    if best < 0:
        return fmax_gear
    if best != gear and cur_p < 1e29 and (cur_p - best_p < gain_min_w
                                          or cur_p - best_p < 0.05 * abs(cur_p)):
        return gear
    return best

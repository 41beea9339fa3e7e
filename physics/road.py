"""Road load: aerodynamic drag with yaw, transient tyre rolling resistance, grade.

Longitudinal only (physics.md section 2)::

    F_rl = F_aero + F_roll + F_grade + F_inertial

All functions are scalar and compiled (see ``dray.physics._jit``); SI units,
temperatures in kelvin unless a name says ``_c``.
"""

from __future__ import annotations

import math

from ._jit import jit

T0_K = 273.15
R_DRY_AIR = 287.05  # J/(kg K), ISO 2533
R_VAPOUR = 461.495  # J/(kg K)


def air_density(temp_k, pressure_pa, relative_humidity=0.0):
    """Density of (optionally humid) air [kg/m^3] from the ideal-gas law.

    ``rho = p_d/(R_d T) + p_v/(R_v T)`` with the vapour partial pressure
    ``p_v = RH * p_sat(T)`` and ``p_sat`` from the Magnus formula (Alduchov &
    Eskridge 1996).  Works on scalars and numpy arrays.
    """
    import numpy as np

    t_c = np.asarray(temp_k, dtype=float) - T0_K
    p_sat = 610.94 * np.exp(17.625 * t_c / (t_c + 243.04))
    p_v = np.asarray(relative_humidity, dtype=float) * p_sat
    p_d = np.asarray(pressure_pa, dtype=float) - p_v
    rho = p_d / (R_DRY_AIR * np.asarray(temp_k)) + p_v / (R_VAPOUR * np.asarray(temp_k))
    return float(rho) if np.ndim(rho) == 0 else rho


def pressure_at_elevation(elevation_m, sea_level_pa=101325.0, temp_k=288.15):
    """Barometric pressure [Pa] at an elevation, ISA troposphere (lapse 6.5 K/km).

    ``p = p0 * (1 - L z / T0)^(g M / (R L))`` (ICAO standard atmosphere).
    """
    import numpy as np

    z = np.asarray(elevation_m, dtype=float)
    p = sea_level_pa * (1.0 - 0.0065 * z / temp_k) ** 5.25588
    return float(p) if np.ndim(p) == 0 else p


@jit
def yaw_and_air_speed(v, v_wind, wind_from, heading):
    """Yaw angle psi [rad] and longitudinal air speed [m/s] (Howell).

    ``wind_from`` is the meteorological direction the wind blows *from*
    (clockwise from north), ``heading`` the truck's direction of travel.  A
    headwind (``wind_from == heading``) adds to the air speed::

        u   = v + v_w cos(theta_w - theta_h)          (air speed along the truck)
        psi = | atan( v_w sin(theta_w - theta_h) / u ) |
    """
    d = wind_from - heading
    u = v + v_wind * math.cos(d)
    c = v_wind * math.sin(d)
    if u <= 1e-6 and abs(c) <= 1e-6:
        return 0.0, u
    psi = abs(math.atan2(c, u))
    if psi > 0.5 * math.pi:
        psi = math.pi - psi
    return psi, u


@jit
def drag_coefficient(cd0, k1_per_deg, k2_per_deg2, cap_deg, psi):
    """Cd(config, psi) = cd0 * (1 + k1*psi_deg + k2*psi_deg^2), psi capped.

    Yaw-dependent drag of tractor-trailer configurations; shape after published
    wind-tunnel/CFD sweeps (Vegendla et al. 2016, Argonne), see road_load.toml.
    """
    deg = min(psi * 180.0 / math.pi, cap_deg)
    return cd0 * (1.0 + k1_per_deg * deg + k2_per_deg2 * deg * deg)


@jit
def aero_force(rho, cd, area, u):
    """F_aero = 1/2 rho Cd A u|u| [N]; negative with a tailwind faster than the truck."""
    return 0.5 * rho * cd * area * u * abs(u)


@jit
def crr_transient(tire_k, v, crr_0, crr_h, lam, shift_0, shift_h, alpha_v):
    """Rolling-resistance coefficient of a heavy-truck tyre (Hyttinen et al. 2022/2023).

    ``Crr = Crr_m(T_tire + dT(v))`` with ``Crr_m(T) = Crr_h + (Crr_0 - Crr_h) exp(-T/lambda)``
    (T in degC) and the virtual temperature shift
    ``dT(v) = T_h + (T_0 - T_h)(2 - 2/(1 + exp(-v/alpha_v)))``, which runs from
    ``T_0`` at standstill to ``T_h`` at high speed.  (physics.md prints the
    shift with the opposite sign on the bracket; that form does not give
    ``T_0`` at zero speed as its own definition says, so the consistent form
    is used.)
    """
    shift = shift_h + (shift_0 - shift_h) * (2.0 - 2.0 / (1.0 + math.exp(-v / alpha_v)))
    t_eff = tire_k - 273.15 + shift
    return crr_h + (crr_0 - crr_h) * math.exp(-t_eff / lam)


@jit
def tire_steady_temp(v, amb_k, k, n, gamma, t_aref):
    """Stabilised tyre shoulder temperature [K]; equals ambient at standstill.

    ``T_st = k v + n - (n - T_aref) exp(-v/gamma) - (T_aref - T_amb)`` (degC form).
    """
    amb_c = amb_k - 273.15
    t = k * v + n - (n - t_aref) * math.exp(-v / gamma) - (t_aref - amb_c)
    return t + 273.15


@jit
def tire_time_constant(v, tau_0, tau_h, delta_tau):
    """tau(v) = tau_h + (tau_0 - tau_h) exp(-v/delta_tau) [s]."""
    return tau_h + (tau_0 - tau_h) * math.exp(-v / delta_tau)


@jit
def tire_temp_step(tire_k, v, amb_k, dt, k, n, gamma, t_aref, tau_0, tau_h, delta_tau):
    """Advance dT/dt = -(T - T_st)/tau(v) by dt (exact for constant v over the step)."""
    t_st = tire_steady_temp(v, amb_k, k, n, gamma, t_aref)
    tau = tire_time_constant(v, tau_0, tau_h, delta_tau)
    return t_st + (tire_k - t_st) * math.exp(-dt / tau)


@jit
def rolling_force(mass, g, crr, alpha):
    """F_roll = M g Crr cos(alpha) [N] (acts against motion; zero at rest handled by caller)."""
    return mass * g * crr * math.cos(alpha)


@jit
def grade_force(mass, g, alpha):
    """F_grade = M g sin(alpha) [N]."""
    return mass * g * math.sin(alpha)

"""Index layout of the arrays the compiled kernel reads and writes.

The kernel takes per-scenario scalars as rows of one float64 array and writes
trip totals into another; these constants name the columns.  Keeping the
layout in one module is what lets ``dray.physics.simulate`` pack and unpack
typed objects without the kernel knowing about them.
"""

# ---- common scenario scalars (both powertrains)
COMMON = (
    "mass", "meq_base", "g", "area", "cd0", "yaw_k1", "yaw_k2", "yaw_cap", "r_w", "mu_drive",
    "crr0", "crrh", "lam", "sh0", "shh", "alpv", "tau0", "tauh", "dtau", "kt", "nt", "gamt",
    "taref", "tire0",
    "amax", "afade", "bcomf", "bmax", "kp", "ki", "preview", "dt", "tmax", "trace_mode",
    "launch_test", "v0", "recharge",
)
(C_MASS, C_MEQ, C_G, C_AREA, C_CD0, C_YK1, C_YK2, C_YCAP, C_RW, C_MU, C_CRR0, C_CRRH, C_LAM,
 C_SH0, C_SHH, C_ALPV, C_TAU0, C_TAUH, C_DTAU, C_KT, C_NT, C_GAMT, C_TAREF, C_TIRE0, C_AMAX,
 C_AFADE, C_BCOMF, C_BMAX, C_KP, C_KI, C_PREV, C_DT, C_TMAX, C_TRACE, C_LAUNCH, C_V0,
 C_RECHARGE) = range(len(COMMON))
NC = len(COMMON)

# ---- electric scalars (after the common block)
ELECTRIC = (
    "n_e", "t_pk", "p_pk", "t_cont", "p_cont", "use_cont", "w_max", "j_rot", "reg_hi", "reg_lo",
    "fd", "eff_fd", "we", "eff_we", "shift_t", "shift_hold", "shift_gain",
    "n_cells", "q_ah", "v_min", "v_max", "i_dis", "i_chg", "c_cell", "r_th", "c_h", "r_h_amb",
    "q_heat", "q_cool", "cop_h", "cop_c", "heat_on", "heat_off", "cool_on", "cool_off",
    "ea0", "ea1", "t_ref", "soc0", "t_cell0", "t_h0", "soc_min",
    "hvac_on", "hvac_per", "ab_on", "ab_per", "ps_on", "ps_per", "ps_duty", "fan_on", "fan_per",
    "fan_duty", "aux_cont", "n_par",
)
(E_NE, E_TPK, E_PPK, E_TCONT, E_PCONT, E_USECONT, E_WMAX, E_JROT, E_REGHI, E_REGLO, E_FD, E_EFD,
 E_WE, E_EWE, E_SHT, E_SHHOLD, E_SHGAIN, E_NCELL, E_QAH, E_VMIN, E_VMAX, E_IDIS, E_ICHG, E_CCELL,
 E_RTH, E_CH, E_RHAMB, E_QHEAT, E_QCOOL, E_COPH, E_COPC, E_HON, E_HOFF, E_CON, E_COFF, E_EA0,
 E_EA1, E_TREF, E_SOC0, E_TCELL0, E_TH0, E_SOCMIN, E_HVACON, E_HVACPER, E_ABON, E_ABPER, E_PSON,
 E_PSPER, E_PSDUTY, E_FANON, E_FANPER, E_FANDUTY, E_AUXCONT, E_NPAR) = range(NC, NC + len(ELECTRIC))
NE = NC + len(ELECTRIC)

# ---- diesel scalars (after the common block)
DIESEL = (
    "fd", "eff_fd", "shift_t", "shift_hold", "up_light", "down_light", "down_full",
    "j_eng", "j_trans", "w_idle", "w_launch", "w_gov", "fmep_a", "fmep_b", "fmep_c", "v_d",
    "lhv", "cut_margin", "fan_per", "fan_duty", "hvac_per", "ab_per", "ps_per", "ps_duty",
    "aux_const", "t_in_max", "launch_gears", "launch_accel", "up_reserve",
)
(D_FD, D_EFD, D_SHT, D_SHHOLD, D_UPL, D_DNL, D_DNF, D_JENG, D_JTR, D_WIDLE, D_WLAUNCH,
 D_WGOV, D_FA, D_FB, D_FC, D_VD, D_LHV, D_CUTM, D_FANPER, D_FANDUTY, D_HVACPER, D_ABPER, D_PSPER,
 D_PSDUTY, D_AUXCONST, D_TINMAX, D_LGEARS, D_LACC, D_UPRES) = range(NC, NC + len(DIESEL))
ND = NC + len(DIESEL)

# ---- trip totals (energies in J, times in s)
OUTPUTS = (
    "distance_m", "duration_s", "completed", "miss_time_s", "e_source", "e_out", "e_in",
    "e_store_loss", "e_aux", "e_hvac", "e_heater", "e_chiller", "e_air_brake", "e_aux_rest",
    "e_machine_loss", "e_driveline_loss", "e_traction", "e_regen_wheel", "e_friction", "e_aero",
    "e_roll", "e_grade", "e_inertial", "soc_end", "soc_min", "t_cell_max", "t_cell_end",
    "depleted", "e_potential", "e_shortfall", "fuel_kg", "e_clutch", "n_shifts", "v_max",
    "tire_end", "stuck", "dwell_s", "e_engine_brake", "recharges",
)
(O_DIST, O_TIME, O_DONE, O_MISS, O_ESRC, O_EOUT, O_EIN, O_ESTLOSS, O_EAUX, O_EHVAC, O_EHEAT,
 O_ECHILL, O_EAB, O_EREST, O_EMACH, O_EDRV, O_ETRAC, O_EREGW, O_EFRIC, O_EAERO, O_EROLL, O_EGRADE,
 O_EINER, O_SOCEND, O_SOCMIN, O_TCMAX, O_TCEND, O_DEPL, O_EPOT, O_ESHORT, O_FUEL, O_ECLUTCH,
 O_NSHIFT, O_VMAX, O_TIREEND, O_STUCK, O_DWELL, O_EENGBRK, O_RECH) = range(len(OUTPUTS))
NO = len(OUTPUTS)

# ---- per-step record channels
RECORD = (
    "time_s", "position_m", "speed_mps", "target_speed_mps", "gear", "accel_pedal",
    "brake_pedal", "traction_force_n", "brake_force_n", "aero_force_n", "roll_force_n",
    "grade_force_n", "machine_speed_rads", "machine_torque_nm", "current_a", "voltage_v", "soc",
    "cell_temp_k", "housing_temp_k", "tire_temp_k", "aux_power_w", "hvac_power_w",
    "btms_power_w", "fuel_rate_kgps", "elevation_m", "crr", "cd", "ambient_temp_k",
)
NR = len(RECORD)

"""The variables glossary: name, unit, meaning.

One list shared by the simulator's outputs (trip summary, per-step trace) and,
as they arrive, by datasets and surrogate features.  Names carry units where
they would otherwise be ambiguous.  ``dray.physics`` tests that every trip
field and trace channel it produces is listed here.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Variable:
    name: str
    unit: str
    meaning: str


GLOSSARY: dict[str, Variable] = {v.name: v for v in [
    # ---- trip summary (TripResult / dray simulate --json)
    Variable("truck", "-", "powertrain: electric or diesel"),
    Variable("config", "-", "configuration: container (tractor + container chassis + container), "
                            "bobtail (tractor only) or flatbed"),
    Variable("route", "-", "route or drive-cycle name"),
    Variable("gross_mass_kg", "kg", "gross vehicle mass: tractor (with pack) + chassis + body + "
                                    "payload"),
    Variable("payload_kg", "kg", "cargo mass"),
    Variable("distance_km", "km", "distance driven"),
    Variable("duration_s", "s", "trip duration including stops"),
    Variable("mean_speed_kph", "km/h", "distance / duration"),
    Variable("completed", "-", "the truck reached the end of the route (or cycle)"),
    Variable("trace_miss_share", "1", "share of time the truck was at full pedal and more than "
                                      "0.5 m/s below its target speed"),
    Variable("stop_time_s", "s", "time spent standing at stops"),
    Variable("mean_temp_c", "degC", "mean ambient temperature along the route"),
    Variable("aux_kwh", "kWh", "auxiliary energy (electric: from the battery; diesel: engine "
                               "shaft work)"),
    Variable("aux_by_component_kwh", "kWh", "auxiliary energy split into hvac, btms_heater, "
                                            "btms_chiller, air_brake and rest"),
    Variable("energy_balance_kwh", "kWh", "energy bookkeeping: source (battery chemical or fuel "
                                          "energy) and each sink"),
    Variable("battery_kwh", "kWh", "pack nominal energy (series x parallel x cell energy)"),
    Variable("battery_out_kwh", "kWh", "energy taken from the cells while discharging "
                                       "(V_oc * I, internal losses included)"),
    Variable("regen_kwh", "kWh", "energy stored in the cells while charging (regeneration)"),
    Variable("battery_net_kwh", "kWh", "battery_out_kwh - regen_kwh: net energy taken from "
                                       "the battery"),
    Variable("kwh_per_100km", "kWh/100 km", "battery_net_kwh per 100 km"),
    Variable("initial_soc", "1", "state of charge at departure"),
    Variable("final_soc", "1", "state of charge at arrival"),
    Variable("min_soc", "1", "lowest state of charge during the trip"),
    Variable("max_cell_temp_c", "degC", "highest cell temperature during the trip"),
    Variable("battery_depleted", "-", "the battery could not cover the trip on one charge (the "
                                      "trip ended there, or recharged when that is allowed)"),
    Variable("recharges", "-", "virtual recharges to the departure SoC the trip needed "
                               "(Settings(recharge_when_empty=True))"),
    Variable("fuel_kg", "kg", "diesel fuel mass burnt"),
    Variable("fuel_l", "L", "diesel fuel volume burnt (at the fuel density of the parameter set)"),
    Variable("l_per_100km", "L/100 km", "fuel_l per 100 km"),
    Variable("fuel_kwh", "kWh", "fuel energy at the lower heating value"),
    Variable("stuck", "-", "the truck could not move for 2 minutes while asked to"),
    # ---- per-step trace channels (Settings(record=True), dray simulate --trace)
    Variable("time_s", "s", "time since departure"),
    Variable("position_m", "m", "distance along the route"),
    Variable("speed_mps", "m/s", "vehicle speed"),
    Variable("target_speed_mps", "m/s", "the driver's target speed"),
    Variable("gear", "-", "engaged gear (1 = first)"),
    Variable("accel_pedal", "1", "accelerator pedal position 0..1"),
    Variable("brake_pedal", "1", "brake pedal position 0..1"),
    Variable("traction_force_n", "N", "tractive force at the wheels"),
    Variable("brake_force_n", "N", "braking force at the wheels (regeneration or engine braking "
                                   "plus friction brakes)"),
    Variable("aero_force_n", "N", "aerodynamic drag force"),
    Variable("roll_force_n", "N", "rolling-resistance force"),
    Variable("grade_force_n", "N", "grade force M g sin(alpha)"),
    Variable("machine_speed_rads", "rad/s", "motor (electric) or engine (diesel) speed"),
    Variable("machine_torque_nm", "N m", "torque of one motor, or engine brake torque"),
    Variable("current_a", "A", "pack current, positive discharging"),
    Variable("voltage_v", "V", "pack terminal voltage"),
    Variable("soc", "1", "state of charge"),
    Variable("cell_temp_k", "K", "cell temperature"),
    Variable("housing_temp_k", "K", "pack housing (coolant loop) temperature"),
    Variable("tire_temp_k", "K", "tyre shoulder temperature"),
    Variable("aux_power_w", "W", "auxiliary power (all items)"),
    Variable("hvac_power_w", "W", "HVAC power"),
    Variable("btms_power_w", "W", "BTMS heater or chiller electrical power"),
    Variable("fuel_rate_kgps", "kg/s", "fuel mass flow"),
    Variable("elevation_m", "m", "road elevation (smoothed)"),
    Variable("crr", "1", "rolling-resistance coefficient"),
    Variable("cd", "1", "drag coefficient at the current yaw angle"),
    Variable("ambient_temp_k", "K", "ambient air temperature"),
    # ---- scenario inputs
    Variable("temp_c", "degC", "ambient temperature"),
    Variable("air_density_kgm3", "kg/m^3", "air density"),
    Variable("pressure_pa", "Pa", "station air pressure"),
    Variable("wind_mps", "m/s", "wind speed"),
    Variable("wind_from_deg", "deg", "direction the wind blows from, clockwise from north"),
    Variable("soc0", "1", "initial state of charge"),
    Variable("pack_temp_c", "degC", "pack temperature at departure (default: ambient)"),
]}


def describe(name: str) -> Variable:
    """The glossary entry of a variable (KeyError if it is not documented)."""
    return GLOSSARY[name]

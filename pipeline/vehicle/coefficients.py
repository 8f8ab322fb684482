"""The coefficient set of one vehicle, as the compiled kernels see it.

`VehicleCoefficients` is a `typing.NamedTuple` of floats so that numba passes it to compiled code as a
plain struct: field access costs nothing and the field names are the symbols of the reference
(Appendix A, SNAME notation: ``Muw`` is the pitch moment per unit u·w). Values are SI throughout; the
YAML files in ``configs/vehicles`` hold them with units and sources (see `pipeline.vehicle.config`).

Glossary of the less obvious names
----------------------------------
x_g_fixed
    x of the centre of gravity of the vehicle without the movable battery and the drop weight [m].
movable_mass, drop_weight_mass, drop_weight_x
    The battery on the moving tray [kg] and drop weight #1 [kg] at x [m]; together they set x_G
    (see `pipeline.vehicle.model.center_of_gravity_x`).
volume_per_depth
    Change of the displaced volume per metre of depth [m³/m]: the hull's compressibility (negative: the
    hull shrinks) and, as an apparent value, the water's stratification over the log's depths (denser
    water below acts as a volume that grows with depth); see `pipeline.vehicle.model.weight_and_buoyancy`.
buoyancy_engine_x
    x of the buoyancy engine [m]: the volume it displaces beyond its median setting acts there, not at the
    centre of buoyancy (`pipeline.vehicle.model.hydrostatic_forces`).
fin_offset
    Distance of every fin from the hull centreline [m] (App. A "zfin").
fin_crossflow_drag, fin_min_drag, fin_oswald_efficiency
    CDC, Cd0 and e of the fin model: C_L = dCL·α + (CDC/ARE)·α|α|, C_D = Cd0 + C_L²/(π·ARE·e).
fin_lift_kept_past_stall, fin_lift_slope_past_stall
    Fin lift beyond the stall angle: the fraction [-] of the lift coefficient at the stall kept there, and
    the lift coefficient's slope [1/rad] further on (`pipeline.vehicle.model.fin_force`).
fin_speed_cutoff
    Local flow speed [m/s] below which a fin makes no force (the fin model's guard against 0/0).
elevator_rate, elevator_limit, rudder_rate, rudder_limit
    Slew rate [rad/s] and travel either side of neutral [rad] of the elevator and rudder servos
    (see `pipeline.vehicle.actuators`).
elevator_delay
    Time [s] by which the fin's angle follows the logged elevator on this vehicle (servo and linkage latency,
    the logging's timing); a catalogue ``elevator_lag`` adds to it (`pipeline.vehicle.extensions.actual_elevator`).
mass_position_min, mass_position_max, mass_position_rate
    Travel [m] (positive forward) and slew rate [m/s] of the movable battery (the mass shifter).
speed_per_prop_rate
    Propeller advance: steady surge speed per propeller rate [m/s per rad/s].
pitch_sensor_bias
    The attitude sensor's pitch less the vehicle's [rad]: its mounting misalignment about the body y axis. The
    equations of motion never see it; the logged pitch is corrected by it (`pipeline.mission_data.mission_data`)
    and the simulated pitch is compared with the log through it (`pipeline.calibrate.WindowProblem`), the
    sensor-bias term of a flight-test data-compatibility check.
ballast_density
    In-situ sea-water density [kg/m³] the buoyancy of ``rho`` and ``volume`` refers to where a log has a CTD:
    the water's departure from it is a buoyancy change (`pipeline.mission_data.density_volume`). A constant of
    the vehicle, so that the same water gives the same buoyancy on every log.
"""
from __future__ import annotations

from typing import NamedTuple


class VehicleCoefficients(NamedTuple):
    """Every coefficient of the 6-DOF model, SI units (see the YAML for each unit and source)."""

    rho: float
    g: float
    mass: float
    volume: float
    volume_per_depth: float
    x_g_fixed: float
    y_g: float
    z_g: float
    x_b: float
    y_b: float
    z_b: float
    buoyancy_engine_x: float
    Ixx: float
    Iyy: float
    Izz: float
    movable_mass: float
    drop_weight_mass: float
    drop_weight_x: float
    Xudot: float
    Yvdot: float
    Zwdot: float
    Kpdot: float
    Mqdot: float
    Nrdot: float
    Yrdot: float
    Nvdot: float
    Zqdot: float
    Mwdot: float
    Xuu: float
    Xvv: float
    Xww: float
    Xqq: float
    Xrr: float
    Xwq: float
    Xvr: float
    Yvv: float
    Yrr: float
    Yuv: float
    Yur: float
    Ywp: float
    Ypq: float
    Zww: float
    Zqq: float
    Zuw: float
    Zuq: float
    Zvp: float
    Zrp: float
    Kpp: float
    Mww: float
    Mqq: float
    Muw: float
    Muq: float
    Mvp: float
    Mrp: float
    Nvv: float
    Nrr: float
    Nuv: float
    Nur: float
    Nwp: float
    Npq: float
    fin_area: float
    fin_x: float
    fin_offset: float
    fin_lift_slope: float
    fin_aspect_ratio: float
    fin_crossflow_drag: float
    fin_min_drag: float
    fin_oswald_efficiency: float
    fin_stall_angle: float
    fin_lift_kept_past_stall: float
    fin_lift_slope_past_stall: float
    fin_speed_cutoff: float
    propeller_torque: float
    speed_per_prop_rate: float
    elevator_rate: float
    elevator_limit: float
    elevator_delay: float
    rudder_rate: float
    rudder_limit: float
    mass_position_min: float
    mass_position_max: float
    mass_position_rate: float
    pitch_sensor_bias: float
    ballast_density: float

"""Closed-loop flight of the 6-DOF vehicle model: the yo-yo an LRAUV flies, with its controllers in the loop.

The plant is `pipeline.vehicle.model.state_derivative_into` integrated by RK4 at a fine step Δt (the stage
kernels of `pipeline.simulate`); the controller runs once per step and its outputs are held over the step
(zero-order hold). The servos are `pipeline.vehicle.actuators.servo_step` with the vehicle's rates and
travels. What the
controller sees is what the vehicle logs (noisy, quantised sensors); what the plant receives is what
acts (the actual elevator behind the hidden lag, play and offset, the physical hidden effects, faults).

Control structure (one pass per step, all on measured signals)
    * yo-yo: the depth target is the envelope's bottom while descending and its top while ascending; the
      direction flips once the measured depth is within a margin of the target;
    * outer depth loop: θ_c = clip(−k_z · (z_target − z_m), ±θ_max) [rad];
    * inner pitch loop: δ_c = clip(k_p (θ_m − θ_c) + k_i ∫(θ_m − θ_c) dt + k_d q_m, ±δ_max), integrating
      only while unsaturated or unwinding; the elevator servo follows δ_c at a limited rate and reports
      its position on an encoder grid (the logged elevator);
    * battery: the command is a slow trim, integrating the low-passed logged elevator so that the mean
      elevator goes to zero, plus a feed-forward of the pitch command (battery forward to dive) and a
      proportional share of the pitch error; the mass servo moves at a limited rate once the command
      leaves its dead band;
    * heading: PID on the measured heading and yaw rate → rudder, rate- and angle-limited;
    * propulsion: a speed command drives the propeller through a first-order lag; thrust is the hull's
      axial drag at the lagged speed (the reference's propeller model) and u is integrated freely.

Positive elevator is nose down, positive rudder yaws to port (the model's conventions).

External forces that the model has no input for — a collision's pitch moment, seafloor contact, and the
elevator-only lift loss — are added to the generalised forces here: M ν̇ = τ + τ_ext is integrated as
ν̇ = M⁻¹τ + M⁻¹τ_ext, the first term from the model unchanged. The model has no free surface either: a
vehicle pushed up to it loses buoyancy as its hull emerges (see `_closed_loop_derivative`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple, Sequence

import numpy as np

from pipeline.errors import SimulationError
from pipeline.jit import kernel
from pipeline.synth.faults import BATTERY_STUCK, BOTTOMING, COLLISION, ELEVATOR_LOSS, ELEVATOR_STUCK, Fault
from pipeline.vehicle.coefficients import VehicleCoefficients
from pipeline.vehicle.config import VehicleConfig
from pipeline.simulate import rk4_advance_into, rk4_stage_into
from pipeline.vehicle.actuators import servo_step
from pipeline.vehicle.extensions import ModelExtensions, delayed_sample, play_step
from pipeline.vehicle.model import (
    STATE_INDEX,
    axial_drag_thrust,
    center_of_gravity_x,
    fin_force,
    inverse_mass_matrix_into,
    state_derivative_into,
    weight_and_buoyancy,
)

FAST_COLUMNS: tuple[str, ...] = ("pitch", "roll", "heading")
"""Rows of `FlightRecord.fast` (the attitude stream): measured pitch, roll, heading [rad] as the
controller saw them (heading in [0, 2π))."""
SLOW_COLUMNS: tuple[str, ...] = (
    "depth", "speed", "north", "east", "elevator", "elevator_actual", "rudder", "propeller_rate",
    "mass_position", "pitch_cmd", "depth_cmd", "elevator_cmd", "mass_position_cmd", "vertical_mode",
    "speed_cmd", "heading_cmd", "z", "u", "w", "q", "theta", "contact_force", "buoyancy_volume",
)
"""Rows of `FlightRecord.slow`: measured depth [m] and speed [m/s]; north, east [m] from the start;
servo-reported (logged) elevator, the actual elevator, rudder [rad]; propeller rate [rad/s]; battery
position [m]; commands (pitch [rad], depth [m], elevator [rad], battery [m], mode code, speed [m/s],
heading [rad]); true z [m], u, w [m/s], q [rad/s], θ [rad]; seafloor normal force [N]; the buoyancy
engine's volume relative to its neutral setting [m³]."""

STATUS_OK, STATUS_NOT_FINITE, STATUS_PITCH_LIMIT = 0, 1, 2
MAX_STEP_S = 0.1
"""Coarsest fine step [s]: the loop must run faster than the 2.5 Hz log so that the log samples a flight."""
_TWO_PI = 2.0 * math.pi


class ControllerGains(NamedTuple):
    """Controller settings, SI, as the compiled kernel reads them.

    The servos' rates and travels and the propeller advance are properties of the vehicle
    (`VehicleCoefficients`: ``elevator_rate``, ``elevator_limit``, ``rudder_rate``, ``rudder_limit``,
    ``mass_position_min``, ``mass_position_max``, ``mass_position_rate``, ``speed_per_prop_rate``).

    Attributes
    ----------
    depth_gain : float
        Outer-loop gain k_z [rad/m]: pitch command per metre of depth error.
    pitch_limit : float
        Commanded pitch magnitude θ_max of dives and climbs [rad].
    flip_margin : float
        The yo-yo turns when the measured depth is this close to the target [m].
    pitch_kp, pitch_ki, pitch_kd : float
        Pitch PID: elevator per pitch error [rad/rad], per integrated error [rad/(rad·s)], per pitch
        rate [rad/(rad/s)].
    pitch_integral_limit : float
        Bound of the pitch error integral [rad·s].
    elevator_quantum : float
        Encoder resolution of the elevator servo's report [rad] (0: none).
    trim_gain : float
        Battery trim rate per unit of low-passed elevator [m/(rad·s)].
    trim_filter_time : float
        Time constant of the elevator low-pass that the trim sees [s].
    mass_pitch_feedforward : float
        Battery command per rad of pitch command [m/rad] (negative: forward to dive).
    mass_pitch_gain : float
        Battery command per rad of pitch error θ_m − θ_c [m/rad] (positive: forward when nose high), so
        that the battery shares the pitch control with the elevator.
    mass_deadband : float
        Battery servo dead band [m].
    trim_hold_error : float
        The trim stops integrating while the battery is further than this from its command [m]
        (anti-windup: a battery that cannot follow is not trimmed further).
    heading_kp, heading_ki, heading_kd : float
        Heading PID: rudder per heading error [rad/rad], per integrated error [rad/(rad·s)], per yaw
        rate [rad/(rad/s)].
    heading_integral_limit : float
        Bound of the heading error integral [rad·s].
    speed_time_constant : float
        Lag of the propeller behind the speed command [s].
    descend_mode, ascend_mode : float
        ``VerticalControl/verticalMode`` codes logged while descending and ascending.
    """

    depth_gain: float
    pitch_limit: float
    flip_margin: float
    pitch_kp: float
    pitch_ki: float
    pitch_kd: float
    pitch_integral_limit: float
    elevator_quantum: float
    trim_gain: float
    trim_filter_time: float
    mass_pitch_feedforward: float
    mass_pitch_gain: float
    mass_deadband: float
    trim_hold_error: float
    heading_kp: float
    heading_ki: float
    heading_kd: float
    heading_integral_limit: float
    speed_time_constant: float
    descend_mode: float
    ascend_mode: float


class SensorNoise(NamedTuple):
    """Standard deviations of the sensors the controller reads and the vehicle logs, and quantisation.

    Attributes
    ----------
    pitch, roll, heading : float
        Attitude noise [rad].
    rate : float
        Gyro noise of the pitch and yaw rates the controller uses (not logged) [rad/s].
    depth : float
        Depth sensor noise [m].
    speed : float
        Speed-through-water sensor noise [m/s].
    angle_quantum, depth_quantum : float
        Resolution of the logged attitude [rad] and depth [m] (0: none).
    """

    pitch: float
    roll: float
    heading: float
    rate: float
    depth: float
    speed: float
    angle_quantum: float
    depth_quantum: float


class ContactModel(NamedTuple):
    """Seafloor contact: a spring-damper at two points on the underside of the hull, with friction.

    The hull radius also sets where the surface starts to reduce the buoyancy.

    Attributes
    ----------
    nose_x, tail_x : float
        x of the contact points (nose, tail) [m], body axes.
    hull_radius : float
        Depth of the contact points below the hull axis [m].
    stiffness : float
        Normal stiffness [N/m].
    damping : float
        Normal damping [N·s/m].
    friction : float
        Coulomb friction coefficient [-].
    friction_speed : float
        Sliding speed below which friction is scaled down to zero, for smoothness [m/s].
    """

    nose_x: float
    tail_x: float
    hull_radius: float
    stiffness: float
    damping: float
    friction: float
    friction_speed: float


@dataclass(frozen=True)
class FlightSettings:
    """Everything about the closed-loop flight that is not the vehicle or the mission plan.

    Attributes
    ----------
    step_s : float
        Fine integration and control step Δt [s].
    fast_rate_hz, slow_rate_hz : float
        Rates of the attitude stream and of the other stored signals [Hz]; Δt must divide both periods.
    gains : ControllerGains
    noise : SensorNoise
    contact : ContactModel
    initial_mass_position : float
        Battery position at the start [m].
    pitch_guard : float
        The flight is abandoned (SimulationError) beyond this pitch magnitude [rad].
    """

    step_s: float
    fast_rate_hz: float
    slow_rate_hz: float
    gains: ControllerGains
    noise: SensorNoise
    contact: ContactModel
    initial_mass_position: float
    pitch_guard: float

    def __post_init__(self) -> None:
        if not (0.0 < self.step_s <= MAX_STEP_S):
            raise SimulationError("synth settings", f"step_s {self.step_s!r} must be in (0, {MAX_STEP_S}] s")
        for name in ("fast_rate_hz", "slow_rate_hz"):
            _decimation(self.step_s, getattr(self, name), name)

    @property
    def fast_every(self) -> int:
        """Fine steps per attitude sample."""
        return _decimation(self.step_s, self.fast_rate_hz, "fast_rate_hz")

    @property
    def slow_every(self) -> int:
        """Fine steps per slow sample."""
        return _decimation(self.step_s, self.slow_rate_hz, "slow_rate_hz")


def _decimation(step_s: float, rate_hz: float, name: str) -> int:
    """Integer number of steps of ``step_s`` [s] per period of ``rate_hz`` [Hz]."""
    ratio = 1.0 / (rate_hz * step_s) if rate_hz > 0 else 0.0
    every = int(round(ratio))
    if every < 1 or abs(ratio - every) > 1e-9 * ratio:
        raise SimulationError("synth settings", f"{name} {rate_hz!r} Hz is not a whole number of {step_s} s steps")
    return every


@dataclass(frozen=True)
class PlanSettings:
    """Ranges the mission plan is drawn from.

    Attributes
    ----------
    depth_min_range, depth_max_range : tuple of float
        Top and bottom of the yo-yo envelope [m].
    speed_range : tuple of float
        Speed commands [m/s].
    speed_quantum : float
        Speed commands are multiples of this [m/s].
    speed_interval_range_s : tuple of float
        Time between speed changes [s].
    heading_interval_range_s : tuple of float
        Time between heading changes [s].
    buoyancy_sweep_cc : tuple of float
        Buoyancy-engine settings of a commissioning buoyancy sweep, relative to neutral [cc, positive =
        vehicle light] (`draw_flight_plan`).
    """

    depth_min_range: tuple[float, float]
    depth_max_range: tuple[float, float]
    speed_range: tuple[float, float]
    speed_quantum: float
    speed_interval_range_s: tuple[float, float]
    heading_interval_range_s: tuple[float, float]
    buoyancy_sweep_cc: tuple[float, ...]


@dataclass(frozen=True)
class FlightPlan:
    """What the mission asks for: the yo-yo envelope and the speed and heading schedules.

    Attributes
    ----------
    duration_s : float
        Mission length [s].
    depth_min, depth_max : float
        Yo-yo envelope [m].
    speed_change_s, speed_values : ndarray
        From ``speed_change_s[i]`` [s after the start] the speed command is ``speed_values[i]`` [m/s];
        the first change is at 0.
    heading_change_s, heading_values : ndarray
        The same for the heading command [rad].
    buoyancy_change_s, buoyancy_values : ndarray
        The same for the buoyancy engine's volume relative to its neutral setting [m³, positive = vehicle
        light]; by default it stays at neutral.
    """

    duration_s: float
    depth_min: float
    depth_max: float
    speed_change_s: np.ndarray
    speed_values: np.ndarray
    heading_change_s: np.ndarray
    heading_values: np.ndarray
    buoyancy_change_s: np.ndarray = field(default_factory=lambda: np.zeros(1))
    buoyancy_values: np.ndarray = field(default_factory=lambda: np.zeros(1))

    @property
    def engine_at_neutral(self) -> bool:
        """True when the plan never moves the buoyancy engine off neutral."""
        return not np.any(np.asarray(self.buoyancy_values) != 0.0)


def _change_times(duration_s: float, interval_range_s: tuple[float, float], rng: np.random.Generator) -> np.ndarray:
    """0 and then random intervals from ``interval_range_s`` [s] until ``duration_s`` [s]."""
    times = [0.0]
    while True:
        nxt = times[-1] + rng.uniform(*interval_range_s)
        if nxt >= duration_s:
            return np.array(times)
        times.append(nxt)


def draw_flight_plan(duration_s: float, settings: PlanSettings, rng: np.random.Generator, *,
                     speed_sweep: bool = False, buoyancy_sweep: bool = False) -> FlightPlan:
    """Draw an envelope and speed and heading schedules for a mission of ``duration_s`` [s].

    With ``speed_sweep`` the speed schedule is a commissioning one: every level of ``speed_range`` (in
    ``speed_quantum`` steps) for an equal share of the mission, in an order drawn, so that a structure
    identified from the log has seen the whole speed envelope the vehicle's deployments fly. With
    ``buoyancy_sweep`` the buoyancy engine, else held at neutral, takes every setting of
    ``buoyancy_sweep_cc`` for an equal share, in an order drawn: the fins and the hull then carry a known
    net weight, and the heave the log records is no longer only what the controller's pitch makes (the
    w-dependent terms and the engine's own place in the hull are otherwise seen only through it). The
    buoyancy sweep draws after everything else, so that the rest of the plan is the one drawn without it."""
    low, high = settings.speed_range
    quantum = settings.speed_quantum
    steps = np.arange(math.ceil(low / quantum - 1e-9), math.floor(high / quantum + 1e-9) + 1)
    levels = np.round(steps * quantum, 12)  # 1.2, not 1.2000000000000002, in logs and truth
    if levels.shape[0] < 2:
        raise SimulationError("synth settings", "plan.speed_range holds fewer than two speed_quantum levels")
    if speed_sweep:
        speed_times = np.arange(levels.shape[0]) * (duration_s / levels.shape[0])
        speeds = rng.permutation(levels)
    else:
        speed_times = _change_times(duration_s, settings.speed_interval_range_s, rng)
        # every change is a change: the next level is drawn from the others
        picks = [int(rng.integers(levels.shape[0]))]
        for _ in speed_times[1:]:
            step = int(rng.integers(1, levels.shape[0]))
            picks.append((picks[-1] + step) % levels.shape[0])
        speeds = levels[picks]
    heading_times = _change_times(duration_s, settings.heading_interval_range_s, rng)
    depth_min = float(rng.uniform(*settings.depth_min_range))
    depth_max = float(rng.uniform(*settings.depth_max_range))
    headings = rng.uniform(0.0, _TWO_PI, size=heading_times.shape[0])
    engine = {}
    if buoyancy_sweep:
        settings_cc = np.asarray(settings.buoyancy_sweep_cc, dtype=np.float64)
        engine = {"buoyancy_change_s": np.arange(settings_cc.shape[0]) * (duration_s / settings_cc.shape[0]),
                  "buoyancy_values": rng.permutation(settings_cc) * 1e-6}
    return FlightPlan(duration_s=float(duration_s), depth_min=depth_min, depth_max=depth_max,
                      speed_change_s=speed_times, speed_values=speeds, heading_change_s=heading_times,
                      heading_values=headings, **engine)


@dataclass(frozen=True)
class FlightRecord:
    """The flown mission at the storage rates (times relative to the start).

    Attributes
    ----------
    fast_step_s, slow_step_s : float
        Sample periods of the two streams [s]; sample i is at i × period.
    fast : ndarray, shape (len(FAST_COLUMNS), N_fast)
    slow : ndarray, shape (len(SLOW_COLUMNS), N_slow)
        One row per signal, so that a signal is contiguous.
    acting_s : tuple of (float, float) or None
        Per fault (in the order given to `fly`): from when to when it acted [s], on the step grid
        (a seafloor from the first to the last contact, a jammed elevator from the moment it stopped);
        None for a fault that never acted (a seafloor never reached).
    """

    fast_step_s: float
    slow_step_s: float
    fast: np.ndarray
    slow: np.ndarray
    acting_s: tuple[tuple[float, float] | None, ...]

    def fast_column(self, name: str) -> np.ndarray:
        """One signal of the attitude stream by its `FAST_COLUMNS` name."""
        return self.fast[FAST_COLUMNS.index(name)]

    def slow_column(self, name: str) -> np.ndarray:
        """One signal of the slow stream by its `SLOW_COLUMNS` name."""
        return self.slow[SLOW_COLUMNS.index(name)]

    @property
    def fast_time(self) -> np.ndarray:
        """Times of the attitude samples [s after the start]."""
        return np.arange(self.fast.shape[1]) * self.fast_step_s

    @property
    def slow_time(self) -> np.ndarray:
        """Times of the slow samples [s after the start]."""
        return np.arange(self.slow.shape[1]) * self.slow_step_s


@kernel
def _quantise(value: float, quantum: float) -> float:
    """``value`` rounded to a multiple of ``quantum`` (unchanged when ``quantum`` is 0)."""
    return value if quantum <= 0.0 else quantum * math.floor(value / quantum + 0.5)


@kernel
def _wrap_pi(angle: float) -> float:
    """``angle`` [rad] wrapped to [−π, π)."""
    return angle - _TWO_PI * math.floor((angle + math.pi) / _TWO_PI)


@kernel
def _mark(first: np.ndarray, last: np.ndarray, f: int, k: int) -> None:
    """Note that fault ``f`` acted in step ``k``."""
    if first[f] < 0:
        first[f] = k
    last[f] = k


@kernel
def _contact_forces(ct, floor, x):
    """Seafloor reaction (normal spring-damper and friction) at the nose and tail points, body axes.

    The normal is Earth-down, n = (−sin θ, cos θ sin φ, cos θ cos φ) in body axes; a point r_p below the
    hull axis penetrates by d = z + n·r_p − floor. The normal force is F_n = k d + c ṅ (never pulling),
    the friction −μ F_n v_t/√(|v_t|² + v_0²) opposes the point's sliding velocity v_t. Returns the
    6-tuple of forces and moments and the total normal force [N].
    """
    u, v, w, p, q, r = x[0], x[1], x[2], x[3], x[4], x[5]
    sphi, cphi, sth, cth = math.sin(x[9]), math.cos(x[9]), math.sin(x[10]), math.cos(x[10])
    n0, n1, n2 = -sth, cth * sphi, cth * cphi
    fx = fy = fz = mk = mm = mn = normal_total = 0.0
    for point in range(2):
        px = ct.nose_x if point == 0 else ct.tail_x
        pz = ct.hull_radius
        depth = x[8] + n0 * px + n2 * pz
        if depth <= floor:
            continue
        # velocity of the point: v + ω × r_p with r_p = (px, 0, pz)
        vx, vy, vz = u + q * pz, v + r * px - p * pz, w - q * px
        vn = n0 * vx + n1 * vy + n2 * vz
        normal = max(ct.stiffness * (depth - floor) + ct.damping * vn, 0.0)
        tx, ty, tz = vx - vn * n0, vy - vn * n1, vz - vn * n2
        scale = -ct.friction * normal / math.sqrt(tx * tx + ty * ty + tz * tz + ct.friction_speed ** 2)
        ax, ay, az = -normal * n0 + scale * tx, -normal * n1 + scale * ty, -normal * n2 + scale * tz
        fx += ax
        fy += ay
        fz += az
        mk += -pz * ay
        mm += pz * ax - px * az
        mn += px * ay
        normal_total += normal
    return (fx, fy, fz, mk, mm, mn), normal_total


@kernel
def _closed_loop_derivative(vc, ct, x, delta_e, delta_r, thrust, torque, x_g, weight, buoyancy, damping_scale,
                            elevator_lift, rudder_lift, moment, floor, inverse_mass, out):
    """ẋ of the model plus M⁻¹τ_ext: a pitch moment [N·m], seafloor contact below ``floor`` [m] (inf:
    none), and the rudders' lift at ``rudder_lift`` while the model's lift scale is ``elevator_lift``.

    Near the surface the buoyancy shrinks linearly from full with the hull axis one hull radius deep to
    none one radius above the surface, so that a vehicle pushed up stays at the surface instead of
    flying out of the water.
    """
    if x[8] < ct.hull_radius:
        buoyancy *= max(0.0, (x[8] + ct.hull_radius) / (2.0 * ct.hull_radius))
    # this plant holds its buoyancy engine at neutral (`fly`): the engine adds no buoyancy of its own
    state_derivative_into(vc, x, delta_e, delta_r, thrust, torque, x_g, weight, buoyancy, 0.0, damping_scale,
                          elevator_lift, inverse_mass, out)
    ext = (0.0, 0.0, 0.0, 0.0, moment, 0.0)
    touched = moment != 0.0
    if rudder_lift != elevator_lift:
        d = vc.fin_offset
        u, v, w, p, q, r = x[0], x[1], x[2], x[3], x[4], x[5]
        for z_f in (-d, d):
            good = fin_force(vc, 0.0, z_f, delta_r, True, rudder_lift, u, v, w, p, q, r)
            model = fin_force(vc, 0.0, z_f, delta_r, True, elevator_lift, u, v, w, p, q, r)
            ext = (ext[0] + good[0] - model[0], ext[1] + good[1] - model[1], ext[2] + good[2] - model[2],
                   ext[3] + good[3] - model[3], ext[4] + good[4] - model[4], ext[5] + good[5] - model[5])
        touched = True
    if x[8] + max(abs(ct.nose_x), abs(ct.tail_x)) + ct.hull_radius > floor:
        # a cheap bound on the contact points' depth before the exact test
        c, _ = _contact_forces(ct, floor, x)
        ext = (ext[0] + c[0], ext[1] + c[1], ext[2] + c[2], ext[3] + c[3], ext[4] + c[4], ext[5] + c[5])
        touched = True
    if touched:
        for i in range(6):
            acc = 0.0
            for j in range(6):
                acc += inverse_mass[i, j] * ext[j]
            out[i] += acc


@kernel
def _sense(x, noise):
    """What the controller uses and the vehicle logs: measured depth [m], speed [m/s], pitch, roll,
    heading [rad] (heading in [0, 2π)), pitch and yaw rate [rad/s], drawn in this order."""
    depth_m = _quantise(x[8] + noise.depth * np.random.standard_normal(), noise.depth_quantum)
    speed_m = x[0] + noise.speed * np.random.standard_normal()
    pitch_m = _quantise(x[10] + noise.pitch * np.random.standard_normal(), noise.angle_quantum)
    roll_m = _quantise(x[9] + noise.roll * np.random.standard_normal(), noise.angle_quantum)
    heading_m = _quantise(_wrap_pi(x[11] + noise.heading * np.random.standard_normal()) % _TWO_PI,
                          noise.angle_quantum)
    q_m = x[4] + noise.rate * np.random.standard_normal()
    r_m = x[5] + noise.rate * np.random.standard_normal()
    return depth_m, speed_m, pitch_m, roll_m, heading_m, q_m, r_m


@kernel
def _faults_in_step(k, x, servo_e, lift_scale, reach, fault_kind, fault_start, fault_end, fault_value, armed,
                    jam_angle, acting_first, acting_last):
    """What the faults in their interval at step ``k`` do: (elevator jammed, jam angle [rad], battery stuck,
    elevator lift scale, external pitch moment [N·m], seafloor depth [m], inf for none).

    ``armed`` marks the faults that have started and wait for a condition; the step is marked as acting
    for every fault that acts in it (a seafloor only once touched, see `_seafloor_contact`).
    """
    elevator_jammed = battery_stuck = False
    jam_target = 0.0
    elevator_lift = lift_scale
    moment = 0.0
    floor = math.inf
    for f in range(fault_kind.shape[0]):
        if fault_start[f] <= k < fault_end[f]:
            kind = fault_kind[f]
            acting = True
            if kind == ELEVATOR_LOSS:
                elevator_lift = lift_scale * fault_value[f]
            elif kind == ELEVATOR_STUCK:
                # the elevator jams within ±limit of neutral: the servo runs at its rate to the nearest
                # such angle and stays there; the fault acts from the moment it stops
                if not armed[f]:
                    armed[f] = True
                    jam_angle[f] = min(max(servo_e, -fault_value[f]), fault_value[f])
                elevator_jammed = True
                jam_target = jam_angle[f]
                acting = servo_e == jam_angle[f]
            elif kind == COLLISION:
                moment += fault_value[f]
            elif kind == BOTTOMING:
                # the seafloor rises beneath the vehicle: it exists once the vehicle is above it
                armed[f] = armed[f] or x[8] + reach < fault_value[f]
                if armed[f]:
                    floor = min(floor, fault_value[f])
                acting = False
            elif kind == BATTERY_STUCK:
                battery_stuck = True
            if acting:
                _mark(acting_first, acting_last, f, k)
    return elevator_jammed, jam_target, battery_stuck, elevator_lift, moment, floor


@kernel
def _scheduled(k, change_step, values, current, next_change):
    """The command of a schedule at step ``k``: (value, index of the next change)."""
    while next_change < change_step.shape[0] and change_step[next_change] <= k:
        current = values[next_change]
        next_change += 1
    return current, next_change


@kernel
def _yoyo_target(descending, depth_m, depth_min, depth_max, flip_margin):
    """(descending, depth target [m]): the envelope's bottom while descending, its top while ascending,
    flipping once the measured depth ``depth_m`` [m] is within ``flip_margin`` [m] of the target."""
    if descending and depth_m >= depth_max - flip_margin:
        descending = False
    elif not descending and depth_m <= depth_min + flip_margin:
        descending = True
    return descending, depth_max if descending else depth_min


@kernel
def _pid(error, integral, rate, kp, ki, kd, limit, integral_limit, dt):
    """(command clipped to ±``limit``, error integral) of a PID with the derivative on the measured rate;
    the integral moves only while the command is unsaturated or the error unwinds it."""
    wanted = kp * error + ki * integral + kd * rate
    command = min(max(wanted, -limit), limit)
    if wanted == command or wanted * error < 0.0:
        integral = min(max(integral + error * dt, -integral_limit), integral_limit)
    return command, integral


@kernel
def _elevator_servo(position, command, jammed, jam_target, max_step, quantum, limit):
    """Reported elevator [rad] after one step: towards the command at the servo rate, on the encoder grid
    of ``quantum`` and within ±``limit``; a jammed servo runs unquantised to ``jam_target`` and stays."""
    if jammed:
        return servo_step(position, jam_target, max_step)
    moved = servo_step(position, command, max_step)
    return min(max(_quantise(moved, quantum), -limit), limit)


@kernel
def _acting_elevator(history, k, servo_e, shift, play, half_play, offset):
    """The actuator between the servo's report and the water, lag → play → offset as `actual_elevator`
    computes it offline: (play output, acting elevator [rad]). ``history`` is the ring buffer of reports."""
    history[k % history.shape[0]] = servo_e
    delayed = delayed_sample(history, k, shift)
    play = delayed if k == 0 else play_step(play, delayed, half_play)
    return play, play + offset


@kernel
def _battery(g, vc, dt, servo_e, pitch_cmd, pitch_error, stuck, elevator_filtered, trim, mass, mass_cmd,
             moving):
    """One step of the battery: trim on the low-passed logged elevator, the pitch feed-forward and share of
    the pitch error, and the rate-limited mass servo with its dead band (none while ``stuck``).

    Returns (filtered elevator [rad], trim [m], command [m], position [m], servo moving).
    """
    elevator_filtered += dt / g.trim_filter_time * (servo_e - elevator_filtered)
    if abs(mass_cmd - mass) <= g.trim_hold_error:
        trim = min(max(trim + g.trim_gain * elevator_filtered * dt, vc.mass_position_min), vc.mass_position_max)
    mass_cmd = min(max(trim + g.mass_pitch_feedforward * pitch_cmd + g.mass_pitch_gain * pitch_error,
                       vc.mass_position_min), vc.mass_position_max)
    if not stuck:
        if moving or abs(mass_cmd - mass) > g.mass_deadband:
            mass = servo_step(mass, mass_cmd, vc.mass_position_rate * dt)
            moving = mass != mass_cmd
    else:
        moving = False
    return elevator_filtered, trim, mass_cmd, mass, moving


@kernel
def _propulsion(vc, time_constant, dt, prop_speed, speed_cmd):
    """(propeller speed [m/s], thrust [N], torque [N·m]): a first-order lag of ``time_constant`` [s]
    behind the speed command; thrust is the axial drag at the lagged speed (the reference's model)."""
    prop_speed += dt / time_constant * (speed_cmd - prop_speed)
    thrust = axial_drag_thrust(vc, prop_speed)
    torque = vc.propeller_torque if prop_speed > 0.0 else 0.0
    return prop_speed, thrust, torque


@kernel
def _seafloor_contact(ct, floor, x, k, fault_kind, fault_start, fault_end, armed, acting_first, acting_last):
    """Normal force of the seafloor [N] (0 above it); a bottoming fault acts in every step of contact."""
    contact = 0.0
    if floor < math.inf:
        _, contact = _contact_forces(ct, floor, x)
        if contact > 0.0:
            for f in range(fault_kind.shape[0]):
                if fault_kind[f] == BOTTOMING and armed[f] and fault_start[f] <= k < fault_end[f]:
                    _mark(acting_first, acting_last, f, k)
    return contact


@kernel
def _all_finite(x):
    """Whether every element of ``x`` is finite (a loop: no temporary array in the hot loop)."""
    for j in range(x.shape[0]):
        if not math.isfinite(x[j]):
            return False
    return True


@kernel
def _store(out, i, row):
    """Column ``i`` of a stream (one row per signal) from the tuple ``row``."""
    for j in range(len(row)):
        out[j, i] = row[j]


@kernel
def _closed_loop_rk4_step(vc, ct, x, stage, slopes, dt, delta_e, delta_r, thrust, torque, x_g, weight,
                          buoyancy, damping_scale, elevator_lift, rudder_lift, moment, floor, inverse_mass):
    """RK4 over one step with the inputs held (zero-order hold), ``x`` advanced in place.

    The stages run in a loop so that the inlined equations of motion are compiled once, not four times.
    """
    for s in range(4):
        if s == 0:
            stage[:] = x
        else:
            rk4_stage_into(x, slopes, s, dt, stage)
        _closed_loop_derivative(vc, ct, stage, delta_e, delta_r, thrust, torque, x_g, weight, buoyancy,
                                damping_scale, elevator_lift, rudder_lift, moment, floor, inverse_mass, slopes[s])
    rk4_advance_into(x, slopes, dt)


@kernel
def _fly_kernel(vc, gains, noise, ct, elevator_terms, physical, depth_min, depth_max, speed_step, speed_values,
                heading_step, heading_values, fault_kind, fault_start, fault_end, fault_value, x0, mass0, n_steps,
                dt, fast_every, slow_every, pitch_guard, seed, fast_out, slow_out, acting_first, acting_last):
    """The closed-loop flight; the compiled hot loop behind `fly`.

    ``elevator_terms`` = [offset rad, backlash width rad, lag s]; ``physical`` = [buoyancy_offset kg,
    cg_x_offset m, pitch_damping_scale, lift_slope_scale]. Schedules and faults are given in steps. Fills
    ``fast_out`` every ``fast_every`` and ``slow_out`` every ``slow_every`` steps and, per fault, the
    first and last step it acted. Returns (status, step reached).
    """
    np.random.seed(seed)
    g = gains
    offset, half_play, shift = elevator_terms[0], 0.5 * elevator_terms[1], elevator_terms[2] / dt
    buoyancy_offset, cg_x_offset, damping_scale, lift_scale = physical[0], physical[1], physical[2], physical[3]
    history = np.empty(int(math.floor(shift)) + 2)
    matrix = np.empty((6, 6))
    work = np.empty((6, 6))
    inverse_mass = np.empty((6, 6))
    x = x0.copy()
    stage = np.empty(12)
    slopes = np.empty((4, 12))
    armed = np.zeros(fault_kind.shape[0], dtype=np.bool_)
    jam_angle = np.zeros(fault_kind.shape[0])
    reach = max(abs(ct.nose_x), abs(ct.tail_x)) + ct.hull_radius
    elevator_step, rudder_step = vc.elevator_rate * dt, vc.rudder_rate * dt
    descending = True
    pitch_integral = heading_integral = 0.0
    servo_e = servo_r = 0.0
    play = 0.0
    elevator_filtered = 0.0
    trim = mass0
    mass = mass_cmd = mass0
    mass_moving = False
    prop_speed = speed_values[0]
    speed_cmd, heading_cmd = speed_values[0], heading_values[0]
    next_speed, next_heading = 1, 1
    last_xg = math.nan
    for k in range(n_steps):
        depth_m, speed_m, pitch_m, roll_m, heading_m, q_m, r_m = _sense(x, noise)
        elevator_jammed, jam_target, battery_stuck, elevator_lift, moment, floor = _faults_in_step(
            k, x, servo_e, lift_scale, reach, fault_kind, fault_start, fault_end, fault_value, armed, jam_angle,
            acting_first, acting_last)
        speed_cmd, next_speed = _scheduled(k, speed_step, speed_values, speed_cmd, next_speed)
        heading_cmd, next_heading = _scheduled(k, heading_step, heading_values, heading_cmd, next_heading)

        # vertical plane: yo-yo → depth loop → pitch loop → elevator servo → actuator → water
        descending, depth_cmd = _yoyo_target(descending, depth_m, depth_min, depth_max, g.flip_margin)
        pitch_cmd = min(max(-g.depth_gain * (depth_cmd - depth_m), -g.pitch_limit), g.pitch_limit)
        pitch_error = pitch_m - pitch_cmd
        elevator_cmd, pitch_integral = _pid(pitch_error, pitch_integral, q_m, g.pitch_kp, g.pitch_ki, g.pitch_kd,
                                            vc.elevator_limit, g.pitch_integral_limit, dt)
        servo_e = _elevator_servo(servo_e, elevator_cmd, elevator_jammed, jam_target, elevator_step,
                                  g.elevator_quantum, vc.elevator_limit)
        play, elevator_actual = _acting_elevator(history, k, servo_e, shift, play, half_play, offset)
        elevator_filtered, trim, mass_cmd, mass, mass_moving = _battery(
            g, vc, dt, servo_e, pitch_cmd, pitch_error, battery_stuck, elevator_filtered, trim, mass, mass_cmd,
            mass_moving)

        heading_error = _wrap_pi(heading_m - heading_cmd)
        rudder_cmd, heading_integral = _pid(heading_error, heading_integral, r_m, g.heading_kp, g.heading_ki,
                                            g.heading_kd, vc.rudder_limit, g.heading_integral_limit, dt)
        servo_r = servo_step(servo_r, rudder_cmd, rudder_step)
        prop_speed, thrust, torque = _propulsion(vc, g.speed_time_constant, dt, prop_speed, speed_cmd)

        x_g = center_of_gravity_x(vc, mass, cg_x_offset)
        if x_g != last_xg:  # M changes only when the battery has moved
            inverse_mass_matrix_into(vc, x_g, matrix, work, inverse_mass)
            last_xg = x_g
        contact = _seafloor_contact(ct, floor, x, k, fault_kind, fault_start, fault_end, armed, acting_first,
                                    acting_last)

        if k % fast_every == 0:
            _store(fast_out, k // fast_every, (pitch_m, roll_m, heading_m))
        if k % slow_every == 0:
            _store(slow_out, k // slow_every, (
                depth_m, speed_m, x[6], x[7], servo_e, elevator_actual, servo_r, prop_speed / vc.speed_per_prop_rate,
                mass, pitch_cmd, depth_cmd, elevator_cmd, mass_cmd, g.descend_mode if descending else g.ascend_mode,
                speed_cmd, heading_cmd, x[8], x[0], x[2], x[4], x[10], contact, 0.0))

        # The buoyancy engine stays at neutral; the depth term is taken at the step's start, as in `simulate`.
        weight, buoyancy = weight_and_buoyancy(vc, buoyancy_offset, 0.0, x[8])
        _closed_loop_rk4_step(vc, ct, x, stage, slopes, dt, elevator_actual, servo_r, thrust, torque, x_g,
                              weight, buoyancy, damping_scale, elevator_lift, lift_scale, moment, floor, inverse_mass)
        if not _all_finite(x):
            return STATUS_NOT_FINITE, k
        if abs(x[10]) > pitch_guard:
            return STATUS_PITCH_LIMIT, k
    return STATUS_OK, n_steps


def _steps(times_s: np.ndarray, dt: float) -> np.ndarray:
    """Times [s] as step indices (the first step at or after each time)."""
    return np.ceil(np.asarray(times_s, dtype=np.float64) / dt - 1e-9).astype(np.int64)


def fly(vehicle: VehicleConfig | VehicleCoefficients, plan: FlightPlan, extensions: ModelExtensions,
        faults: Sequence[Fault], settings: FlightSettings, seed: int) -> FlightRecord:
    """Fly ``plan`` closed-loop with hidden ``extensions`` and ``faults``.

    Parameters
    ----------
    vehicle : VehicleConfig or VehicleCoefficients
        The true vehicle (the model the plant integrates).
    plan : FlightPlan
    extensions : ModelExtensions
        Hidden effects: the elevator terms act between the servo's report and the water, the others on
        the physics.
    faults : sequence of Fault
        Faults with their times [s after the start] and values (see `pipeline.synth.faults`).
    settings : FlightSettings
    seed : int
        Seed of the sensor noise, in [0, 2³²).

    Returns
    -------
    FlightRecord

    Raises
    ------
    SimulationError
        If the flight leaves the model's domain (non-finite state or pitch beyond the guard), or if the
        plan moves the buoyancy engine (this plant holds it at neutral).
    """
    vc = vehicle.coefficients if isinstance(vehicle, VehicleConfig) else vehicle
    if not plan.engine_at_neutral:
        raise SimulationError("synth flight", "this plant holds its buoyancy engine at neutral; a buoyancy sweep "
                                              "is flown by the second plant (pipeline.synth.second_plant)")
    dt = settings.step_s
    if settings.gains.elevator_quantum >= vc.elevator_rate * dt:
        raise SimulationError("synth settings", "elevator_quantum must be below one step of elevator servo travel")
    n_steps = int(round(plan.duration_s / dt))
    fast_every, slow_every = settings.fast_every, settings.slow_every
    fast = np.full((len(FAST_COLUMNS), -(-n_steps // fast_every)), np.nan)
    slow = np.full((len(SLOW_COLUMNS), -(-n_steps // slow_every)), np.nan)
    x0 = np.zeros(len(STATE_INDEX))
    x0[STATE_INDEX["u"]] = plan.speed_values[0]
    x0[STATE_INDEX["z"]] = plan.depth_min
    x0[STATE_INDEX["psi"]] = plan.heading_values[0]
    kinds = np.array([f.code for f in faults], dtype=np.int64)
    first = np.full(len(faults), -1, dtype=np.int64)
    last = np.full(len(faults), -1, dtype=np.int64)
    # the vehicle's own elevator delay adds to a catalogue lag, as in `pipeline.simulate.run_segments`
    offset, backlash, lag = extensions.elevator_terms()
    status, reached = _fly_kernel(
        vc, settings.gains, settings.noise, settings.contact, np.array([offset, backlash, vc.elevator_delay + lag]),
        extensions.physical_terms(), float(plan.depth_min), float(plan.depth_max), _steps(plan.speed_change_s, dt),
        np.asarray(plan.speed_values, dtype=np.float64), _steps(plan.heading_change_s, dt),
        np.asarray(plan.heading_values, dtype=np.float64), kinds, _steps([f.start_s for f in faults], dt),
        _steps([f.end_s for f in faults], dt), np.array([f.value for f in faults], dtype=np.float64),
        x0, float(settings.initial_mass_position), n_steps, float(dt), fast_every, slow_every,
        float(settings.pitch_guard), int(seed), fast, slow, first, last)
    if status != STATUS_OK:
        problem = "the state became non-finite" if status == STATUS_NOT_FINITE else "pitch passed the guard"
        raise SimulationError("synth flight", f"{problem} at t = {reached * dt:.1f} s")
    acting = tuple((float(a * dt), float((b + 1) * dt)) if a >= 0 else None for a, b in zip(first, last))
    return FlightRecord(fast_every * dt, slow_every * dt, fast, slow, acting)

"""RK4 simulation of the vehicle: full, partial (some states forced from measurements), windowed, batched.

Integration is the fourth-order Runge–Kutta scheme of Eqs. 2.11–2.13 of the reference, with its slips
corrected: k1 = f(x_n, u_n), k2 = f(x_n + Δt/2·k1, u_{n+½}), k3 = f(x_n + Δt/2·k2, u_{n+½}),
k4 = f(x_n + Δt·k3, u_{n+1}), with u_{n+½} = (u_n + u_{n+1})/2 (Eq. 2.12) and
x_{n+1} = x_n + Δt/6·(k1 + 2k2 + 2k3 + k4) (Eq. 2.13).

Inputs live on a uniform time grid of step Δt [s]. A *partial* simulation forces chosen states from a
measured series at every stage (the measured value at t_n, the mean of t_n and t_{n+1} at the half step,
and t_{n+1}), the reference's way of taking u, p and φ from the log (§3.2). A *windowed* simulation
("multiple shooting") restarts from the measured state at the start of every window.

The stage state and the final combination are two small kernels (`rk4_stage_into`, `rk4_advance_into`)
that the closed-loop synthesiser (`pipeline.synth.flight`) integrates with too; a partial simulation then
overwrites its forced states.

Every run is a set of *segments*: (initial state, first sample, number of samples, parameter set). One
compiled call runs any number of them, which is how calibration simulates many parameter sets and many
windows at once.
"""
from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass, field
from typing import Iterable, Sequence

import numpy as np

from pipeline.jit import kernel

from pipeline.errors import SimulationError
from pipeline.vehicle.coefficients import VehicleCoefficients
from pipeline.vehicle.config import VehicleConfig
from pipeline.vehicle.extensions import NEUTRAL, ModelExtensions, actual_elevator
from pipeline.vehicle.model import (
    STATE_INDEX,
    STATE_NAMES,
    center_of_gravity_x,
    engine_buoyancy,
    inverse_mass_matrix_into,
    state_derivative_into,
    weight_and_buoyancy,
)

DEFAULT_FORCED_STATES: tuple[str, ...] = ("u", "p", "phi")
"""States the reference takes from the log at every step (§3.2)."""

_ACTING_ELEVATORS_KEPT = 4  # a Jacobian asks for its base point's and at most three perturbed ones in turn


@dataclass(frozen=True)
class ControlSeries:
    """Inputs on a uniform grid (Eq. 2.10, plus the buoyancy engine).

    Attributes
    ----------
    dt : float
        Grid step [s].
    elevator, rudder : ndarray
        Logged fin angles [rad] (positive elevator = nose down).
    thrust : ndarray
        Propeller thrust X_prop [N].
    torque : ndarray
        Propeller torque K_prop [N·m].
    mass_position : ndarray
        Movable battery position [m], positive forward.
    buoyancy_volume : ndarray
        Displaced volume beyond the vehicle's configured one [m³]: the buoyancy engine's, relative to its
        neutral setting, and what the water's density adds (`pipeline.mission_data.density_volume`).
    engine_volume : ndarray, optional
        The buoyancy engine's share of ``buoyancy_volume`` [m³], which acts at the vehicle's
        ``buoyancy_engine_x`` (`pipeline.vehicle.model.hydrostatic_forces`); by default all of it.
    """

    dt: float
    elevator: np.ndarray
    rudder: np.ndarray
    thrust: np.ndarray
    torque: np.ndarray
    mass_position: np.ndarray
    buoyancy_volume: np.ndarray
    engine_volume: np.ndarray | None = None
    _acting_elevators: OrderedDict = field(default_factory=OrderedDict, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not (np.isfinite(self.dt) and self.dt > 0):
            raise SimulationError("controls", f"time step {self.dt!r} must be positive")
        n = None
        if self.engine_volume is None:
            object.__setattr__(self, "engine_volume", self.buoyancy_volume)
        for name in ("elevator", "rudder", "thrust", "torque", "mass_position", "buoyancy_volume", "engine_volume"):
            values = np.ascontiguousarray(getattr(self, name), dtype=np.float64)
            if values.ndim != 1:
                raise SimulationError("controls", f"{name} must be one-dimensional")
            if n is None:
                n = values.shape[0]
            if values.shape[0] != n:
                raise SimulationError("controls", f"{name} has {values.shape[0]} samples, elevator {n}")
            if not np.all(np.isfinite(values)):
                raise SimulationError("controls", f"{name} has non-finite values")
            object.__setattr__(self, name, values)
        if n is None or n < 2:
            raise SimulationError("controls", "need at least two samples")

    @property
    def n(self) -> int:
        return self.elevator.shape[0]

    def acting_elevator(self, offset: float, backlash: float, delay: float) -> np.ndarray:
        """`actual_elevator` of this series' elevator [rad] (read-only). The last few are kept: a fit asks for
        the same one once per coefficient of every Jacobian, and over a long record each costs a pass."""
        key = (offset, backlash, delay)
        signal = self._acting_elevators.get(key)
        if signal is None:
            signal = actual_elevator(self.elevator, self.dt, offset, backlash, delay)
            signal.setflags(write=False)
            self._acting_elevators[key] = signal
            if len(self._acting_elevators) > _ACTING_ELEVATORS_KEPT:
                self._acting_elevators.popitem(last=False)
        else:
            self._acting_elevators.move_to_end(key)
        return signal

    @classmethod
    def constant(cls, n: int, dt: float, *, elevator: float = 0.0, rudder: float = 0.0, thrust: float = 0.0,
                 torque: float = 0.0, mass_position: float = 0.0,
                 buoyancy_volume: float = 0.0) -> "ControlSeries":
        """``n`` samples of constant inputs (angles [rad], thrust [N], torque [N·m], position [m], m³)."""
        full = lambda value: np.full(n, float(value))  # noqa: E731
        return cls(dt, full(elevator), full(rudder), full(thrust), full(torque), full(mass_position),
                   full(buoyancy_volume))


@kernel
def rk4_stage_into(x: np.ndarray, slopes: np.ndarray, stage: int, dt: float, out: np.ndarray) -> None:
    """The state at which RK4 evaluates slope ``stage`` (1, 2, 3 for k2, k3, k4), into ``out``:
    x_n + Δt/2·k1, x_n + Δt/2·k2, x_n + Δt·k3 (Eq. 2.11). ``slopes`` holds k1…k4 as rows; ``dt`` [s].

    The slopes are rows of one array, indexed here, so that the hot loops make no array views.
    """
    weight = 0.5 * dt if stage < 3 else dt
    for j in range(x.shape[0]):
        out[j] = x[j] + weight * slopes[stage - 1, j]


@kernel
def rk4_advance_into(x: np.ndarray, slopes: np.ndarray, dt: float) -> None:
    """x_{n+1} = x_n + Δt/6·(k1 + 2k2 + 2k3 + k4) (Eq. 2.13), in place; k1…k4 are the rows of ``slopes``."""
    for j in range(x.shape[0]):
        x[j] += dt / 6.0 * (slopes[0, j] + 2.0 * slopes[1, j] + 2.0 * slopes[2, j] + slopes[3, j])


@kernel
def _force_states_into(forced_mask: np.ndarray, forced: np.ndarray, out: np.ndarray) -> None:
    """A partial simulation's forcing: the states of ``forced_mask`` in ``out`` set from ``forced``."""
    for j in range(out.shape[0]):
        if forced_mask[j]:
            out[j] = forced[j]


@kernel
def _cached_slot(x_g, slot_xg):
    """Slot holding the inverse mass matrix at ``x_g``, or −1.

    x_G changes only when the battery moves, so most steps invert nothing; the lookup takes no
    coefficients so that it stays a few compares in the hot loop.
    """
    for j in range(slot_xg.shape[0]):
        if slot_xg[j] == x_g:
            return j
    return -1


@kernel
def _fill_slot(vc, x_g, slot_xg, slots, claimed_a, claimed_b, next_slot, matrix, work):
    """Invert the mass matrix at ``x_g`` into a slot not claimed by this step; (slot, next free slot)."""
    idx = next_slot
    while idx == claimed_a or idx == claimed_b:
        idx = (idx + 1) % slot_xg.shape[0]
    inverse_mass_matrix_into(vc, x_g, matrix, work, slots[idx])
    slot_xg[idx] = x_g
    return idx, (idx + 1) % slot_xg.shape[0]


@kernel
def _run_segments(vc, physical, elevator, rudder, thrust, torque, mass_position, buoyancy_volume, engine_volume,
                  forced_values, forced_mask, x0, start, length, param_index, offsets, dt, out):
    """Integrate every segment; the compiled hot loop behind `simulate` and `simulate_windows`.

    ``physical[p]`` = [buoyancy_offset kg, cg_x_offset m, pitch_damping_scale, lift_slope_scale] and
    ``elevator[p]`` the actual elevator of parameter set p. Segment s starts at sample ``start[s]`` from
    ``x0[s]``, covers ``length[s]`` samples, uses parameter set ``param_index[s]`` and writes its states to
    ``out[offsets[s]:offsets[s] + length[s]]``.
    """
    n_state = 12
    matrix = np.empty((6, 6))
    work = np.empty((6, 6))
    slots = np.empty((3, 6, 6))
    slot_xg = np.full(3, np.nan)
    next_slot = 0
    x = np.empty(n_state)
    stage = np.empty(n_state)
    forced_half = np.zeros(n_state)
    slopes = np.empty((4, n_state))
    k1, k2, k3, k4 = slopes[0], slopes[1], slopes[2], slopes[3]
    for s in range(x0.shape[0]):
        p_idx = param_index[s]
        buoyancy_offset = physical[p_idx, 0]
        cg_x_offset = physical[p_idx, 1]
        damping_scale = physical[p_idx, 2]
        lift_scale = physical[p_idx, 3]
        i0 = start[s]
        o = offsets[s]
        for j in range(n_state):
            x[j] = forced_values[i0, j] if forced_mask[j] else x0[s, j]
            out[o, j] = x[j]
        for k in range(length[s] - 1):
            i = i0 + k
            # Depth moves some 0.1 m a step: the buoyancy's depth term is taken at the step's start.
            weight, buoy0 = weight_and_buoyancy(vc, buoyancy_offset, buoyancy_volume[i], x[8])
            _, buoy1 = weight_and_buoyancy(vc, buoyancy_offset, buoyancy_volume[i + 1], x[8])
            buoyh = 0.5 * (buoy0 + buoy1)
            engine0, engine1 = engine_buoyancy(vc, engine_volume[i]), engine_buoyancy(vc, engine_volume[i + 1])
            engineh = 0.5 * (engine0 + engine1)
            xg0 = center_of_gravity_x(vc, mass_position[i], cg_x_offset)
            xg1 = center_of_gravity_x(vc, mass_position[i + 1], cg_x_offset)
            xgh = 0.5 * (xg0 + xg1)
            m0 = _cached_slot(xg0, slot_xg)
            if m0 < 0:
                m0, next_slot = _fill_slot(vc, xg0, slot_xg, slots, -1, -1, next_slot, matrix, work)
            mh = _cached_slot(xgh, slot_xg)
            if mh < 0:
                mh, next_slot = _fill_slot(vc, xgh, slot_xg, slots, m0, -1, next_slot, matrix, work)
            m1 = _cached_slot(xg1, slot_xg)
            if m1 < 0:
                m1, next_slot = _fill_slot(vc, xg1, slot_xg, slots, m0, mh, next_slot, matrix, work)
            de0, de1 = elevator[p_idx, i], elevator[p_idx, i + 1]
            dr0, dr1 = rudder[i], rudder[i + 1]
            t0, t1 = thrust[i], thrust[i + 1]
            q0, q1 = torque[i], torque[i + 1]
            deh, drh, th, qh = 0.5 * (de0 + de1), 0.5 * (dr0 + dr1), 0.5 * (t0 + t1), 0.5 * (q0 + q1)

            forced_next = forced_values[i + 1]
            for j in range(n_state):
                if forced_mask[j]:
                    forced_half[j] = 0.5 * (forced_values[i, j] + forced_next[j])

            state_derivative_into(vc, x, de0, dr0, t0, q0, xg0, weight, buoy0, engine0, damping_scale, lift_scale,
                                  slots[m0], k1)
            rk4_stage_into(x, slopes, 1, dt, stage)
            _force_states_into(forced_mask, forced_half, stage)
            state_derivative_into(vc, stage, deh, drh, th, qh, xgh, weight, buoyh, engineh, damping_scale,
                                  lift_scale, slots[mh], k2)
            rk4_stage_into(x, slopes, 2, dt, stage)
            _force_states_into(forced_mask, forced_half, stage)
            state_derivative_into(vc, stage, deh, drh, th, qh, xgh, weight, buoyh, engineh, damping_scale,
                                  lift_scale, slots[mh], k3)
            rk4_stage_into(x, slopes, 3, dt, stage)
            _force_states_into(forced_mask, forced_next, stage)
            state_derivative_into(vc, stage, de1, dr1, t1, q1, xg1, weight, buoy1, engine1, damping_scale,
                                  lift_scale, slots[m1], k4)
            rk4_advance_into(x, slopes, dt)
            _force_states_into(forced_mask, forced_next, x)
            for j in range(n_state):
                out[o + k + 1, j] = x[j]


def _coefficients(vehicle: VehicleConfig | VehicleCoefficients) -> VehicleCoefficients:
    return vehicle.coefficients if isinstance(vehicle, VehicleConfig) else vehicle


def _extension_list(extensions: ModelExtensions | Sequence[ModelExtensions] | None) -> tuple[list[ModelExtensions], bool]:
    """The parameter sets and whether the caller passed a batch (so results get a leading axis)."""
    if extensions is None:
        return [NEUTRAL], False
    if isinstance(extensions, ModelExtensions):
        return [extensions], False
    items = list(extensions)
    if not items or not all(isinstance(e, ModelExtensions) for e in items):
        raise SimulationError("extensions", "expected a ModelExtensions or a non-empty sequence of them")
    return items, True


def _forced_mask(forced_states: Iterable[str]) -> np.ndarray:
    mask = np.zeros(len(STATE_NAMES), dtype=np.bool_)
    for name in forced_states:
        if name not in STATE_INDEX:
            raise SimulationError("forced_states", f"unknown state {name!r}; states are {STATE_NAMES}")
        mask[STATE_INDEX[name]] = True
    return mask


def _measured_array(measured: np.ndarray | None, n: int, mask: np.ndarray, start: np.ndarray,
                    length: np.ndarray) -> np.ndarray:
    """``measured`` as the kernel reads it, its forced states checked on the samples the segments cover (a
    fit's windows are a fraction of a long record, checked once per simulation)."""
    if measured is None:
        if mask.any():
            raise SimulationError("measured", "forced states need a measured state series")
        return np.zeros((n, len(STATE_NAMES)))
    values = np.ascontiguousarray(measured, dtype=np.float64)
    if values.shape != (n, len(STATE_NAMES)):
        raise SimulationError("measured", f"expected shape ({n}, {len(STATE_NAMES)}), got {values.shape}")
    if mask.any():
        covered = np.cumsum(np.bincount(start, minlength=n + 1) - np.bincount(start + length, minlength=n + 1))[:n] > 0
        if not np.all(np.isfinite(values[np.ix_(covered, mask)])):
            raise SimulationError("measured", "forced states have non-finite values")
    return values


def run_segments(vehicle: VehicleConfig | VehicleCoefficients, controls: ControlSeries,
                 extensions: Sequence[ModelExtensions], x0: np.ndarray, start: np.ndarray,
                 length: np.ndarray, param_index: np.ndarray, *, measured: np.ndarray | None = None,
                 forced_states: Iterable[str] = ()) -> np.ndarray:
    """Simulate arbitrary segments in one compiled call; the building block of the functions below.

    Parameters
    ----------
    vehicle : VehicleConfig or VehicleCoefficients
    controls : ControlSeries
        Inputs over the whole record, N samples.
    extensions : sequence of ModelExtensions
        P parameter sets.
    x0 : ndarray, shape (S, 12)
        Initial state of each segment (Eq. 2.9 order, SI).
    start, length, param_index : ndarray of int, shape (S,)
        First sample, number of samples and parameter set of each segment.
    measured : ndarray, shape (N, 12), optional
        Measured states, used for the forced ones.
    forced_states : iterable of str
        Names from `STATE_NAMES` to force from ``measured``.

    Returns
    -------
    ndarray, shape (sum(length), 12)
        The states of all segments, concatenated in segment order.
    """
    vc = _coefficients(vehicle)
    mask = _forced_mask(forced_states)
    x0 = np.ascontiguousarray(x0, dtype=np.float64).reshape(-1, len(STATE_NAMES))
    start = np.ascontiguousarray(start, dtype=np.int64)
    length = np.ascontiguousarray(length, dtype=np.int64)
    param_index = np.ascontiguousarray(param_index, dtype=np.int64)
    if not (x0.shape[0] == start.shape[0] == length.shape[0] == param_index.shape[0]):
        raise SimulationError("segments", "x0, start, length and param_index must have one row per segment")
    if np.any(length < 1) or np.any(start < 0) or np.any(start + length > controls.n):
        raise SimulationError("segments", f"segments must lie within the {controls.n} input samples")
    if np.any(param_index < 0) or np.any(param_index >= len(extensions)):
        raise SimulationError("segments", "param_index out of range")
    forced_values = _measured_array(measured, controls.n, mask, start, length)
    unforced = ~mask
    if not np.all(np.isfinite(x0[:, unforced])):
        raise SimulationError("x0", "initial states have non-finite values")
    elevator = np.empty((len(extensions), controls.n))
    for p, ext in enumerate(extensions):
        offset, backlash, lag = ext.elevator_terms()
        elevator[p] = controls.acting_elevator(offset, backlash, vc.elevator_delay + lag)
    physical = np.stack([ext.physical_terms() for ext in extensions])
    offsets = np.concatenate(([0], np.cumsum(length)[:-1])).astype(np.int64)
    out = np.empty((int(length.sum()), len(STATE_NAMES)))
    _run_segments(vc, physical, elevator, controls.rudder, controls.thrust, controls.torque,
                  controls.mass_position, controls.buoyancy_volume, controls.engine_volume, forced_values, mask, x0,
                  start, length, param_index, offsets, float(controls.dt), out)
    return out


def simulate(vehicle: VehicleConfig | VehicleCoefficients, controls: ControlSeries, x0: np.ndarray, *,
             extensions: ModelExtensions | Sequence[ModelExtensions] | None = None,
             measured: np.ndarray | None = None, forced_states: Iterable[str] = ()) -> np.ndarray:
    """Simulate the whole record from one initial state.

    Returns an array of shape (N, 12), or (P, N, 12) when ``extensions`` is a sequence of P parameter
    sets (the batch axis). Forced states (partial simulation) need ``measured``.
    """
    items, batched = _extension_list(extensions)
    n, p = controls.n, len(items)
    x0 = np.broadcast_to(np.asarray(x0, dtype=np.float64), (p, len(STATE_NAMES)))
    out = run_segments(vehicle, controls, items, x0, np.zeros(p, np.int64), np.full(p, n, np.int64),
                       np.arange(p), measured=measured, forced_states=forced_states)
    out = out.reshape(p, n, len(STATE_NAMES))
    return out if batched else out[0]


@dataclass(frozen=True)
class WindowedSimulation:
    """Result of `simulate_windows`.

    Attributes
    ----------
    states : ndarray, shape (N, 12) or (P, N, 12)
        Simulated states, each window started from the measured state at its first sample.
    window_index : ndarray of int, shape (N,)
        The window each sample belongs to.
    window_start : ndarray of int, shape (W,)
        First sample of each window.
    """

    states: np.ndarray
    window_index: np.ndarray
    window_start: np.ndarray


def window_starts(n: int, dt: float, window_s: float) -> np.ndarray:
    """First sample of each window of ``window_s`` [s] over ``n`` samples of step ``dt`` [s]."""
    steps = max(1, int(round(window_s / dt)))
    return np.arange(0, n - 1, steps, dtype=np.int64) if n > 1 else np.zeros(1, np.int64)


def simulate_windows(vehicle: VehicleConfig | VehicleCoefficients, controls: ControlSeries,
                     measured: np.ndarray, *, window_s: float = 240.0,
                     extensions: ModelExtensions | Sequence[ModelExtensions] | None = None,
                     forced_states: Iterable[str] = DEFAULT_FORCED_STATES,
                     initial_states: np.ndarray | None = None) -> WindowedSimulation:
    """Multiple-shooting simulation: restart from the measured state at the start of every window.

    Parameters
    ----------
    measured : ndarray, shape (N, 12)
        Measured states (Eq. 2.9 order, SI); the start of each window and the forced states come from it.
    window_s : float
        Window length [s]; the reference used 240 s.
    initial_states : ndarray, shape (W, 12) or (P, W, 12), optional
        Initial states of the windows in place of the measured ones (e.g. a fitted heave velocity).
    """
    items, batched = _extension_list(extensions)
    n, p = controls.n, len(items)
    measured = np.ascontiguousarray(measured, dtype=np.float64)
    starts = window_starts(n, controls.dt, window_s)
    ends = np.append(starts[1:], n)
    w = starts.shape[0]
    if initial_states is None:
        x0 = np.broadcast_to(measured[starts], (p, w, len(STATE_NAMES)))
    else:
        x0 = np.broadcast_to(np.asarray(initial_states, dtype=np.float64), (p, w, len(STATE_NAMES)))
    lengths = ends - starts
    out = run_segments(vehicle, controls, items, x0.reshape(p * w, -1), np.tile(starts, p),
                       np.tile(lengths, p), np.repeat(np.arange(p), w), measured=measured,
                       forced_states=forced_states)
    states = out.reshape(p, n, len(STATE_NAMES))
    window_index = np.repeat(np.arange(w), lengths)
    return WindowedSimulation(states if batched else states[0], window_index, starts)

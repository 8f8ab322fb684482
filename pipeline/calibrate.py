"""Per-mission calibration: output-error fits of named model extensions over many windows at once.

The reference tuned an elevator offset by grid search over a few hand-picked 240 s windows (§2.3,
Appendix C). Here the windows of normal flight are chosen automatically, without the fault catalogue: a
window is left out by its own residual (`trim_windows`), so a log to score, which has no catalogue, is
calibrated as a labelled one is. Every window is simulated from
the measured state at its start (multiple shooting, u, p and φ forced from the log as in §3.2), and the
extensions are fitted by bounded nonlinear least squares on pitch and depth rate together, each weighted by
its measurement noise. The Jacobian comes from one batched simulation of all perturbed parameter sets.

The windows are shorter than the reference's (``windows.length_s``, 60 s): a vehicle with weak fins is
barely stable open loop at speed, and over long windows the simulation's response to errors in the forced
inputs and initial states grows until the fit prefers a more stable model than the true one.

The heave velocity w is not measured: each window starts from w = (ż + u sin θ) / (cos θ cos φ), the
kinematic estimate from the measured depth rate (smoothed over ``initial_state_smoothing_s``, as is q),
its initial w and q are free (`WindowProblem`), and its first ``burn_in_s`` seconds are left out of the
cost.
"""
from __future__ import annotations

import math
from contextlib import contextmanager, nullcontext
from dataclasses import dataclass, replace
from typing import Iterator, Mapping, Sequence

import numpy as np
from scipy.optimize import least_squares

from pipeline.calibration_settings import CalibrationSettings
from pipeline.errors import CalibrationError
from pipeline.jit import kernel, on_one_blas_thread
from pipeline.mission_data import (PHI, THETA, U, W, MissionData, depth_rate_of, heave_of, kinematic_depth_rate,
                                   runs_of)
from pipeline.simulate import DEFAULT_FORCED_STATES, run_segments
from pipeline.vehicle.config import VehicleConfig
from pipeline.vehicle.extensions import EXTENSION_NAMES, NEUTRAL, ModelExtensions
from pipeline.vehicle.model import STATE_INDEX, STATE_NAMES


@dataclass(frozen=True)
class WindowSelection:
    """Windows of normal flight: where they start, which are held out, and why others were not used."""

    length: int
    fit_starts: np.ndarray
    heldout_starts: np.ndarray
    rejected: Mapping[str, int]

    @property
    def used(self) -> int:
        return int(self.fit_starts.size + self.heldout_starts.size)


def select_windows(data: MissionData, settings: CalibrationSettings) -> WindowSelection:
    """Windows of ``length_s``, or shorter for a short log: the length is halved, down to
    ``min_length_s``, until at least ``min_windows`` windows can be fitted (see `tile_windows`)."""
    win = settings.windows
    length_s = win.length_s
    while True:
        selection = tile_windows(data, settings, length_s)
        if selection.fit_starts.size >= win.min_windows or length_s / 2 < win.min_length_s:
            break
        length_s /= 2
    if selection.fit_starts.size == 0:
        raise CalibrationError(data.mission, "no window of normal flight to calibrate on: "
                                             f"samples excluded {dict(data.exclusions)}")
    return selection


def tile_windows(data: MissionData, settings: CalibrationSettings, length_s: float) -> WindowSelection:
    """Tile every run of usable samples with consecutive windows of ``length_s`` [s].

    A window never spans a gap, the surface or slow or steep flight, since runs end there; a run shorter than one window is rejected, under the reason that ended it. Every
    ``heldout_every``-th window is held out (interleaved, so that held-out windows span the same speeds
    and manoeuvres as the fitted ones; with fewer windows than that, the last one is held out); at most
    ``max_fit_s`` of flight in evenly spread windows is fitted.
    """
    win = settings.windows
    length = int(round(length_s / data.controls.dt))
    starts: list[int] = []
    rejected: dict[str, int] = {}
    for run_start, run_end in runs_of(data.usable):
        count = (run_end - run_start) // length
        starts.extend(run_start + length * np.arange(count))
        if count == 0:
            reason = "run of normal flight shorter than a window"
            rejected[reason] = rejected.get(reason, 0) + 1
    usable_starts = np.asarray(starts, dtype=np.int64)
    every = win.heldout_every
    held = (np.arange(usable_starts.size) % every) == every - 1
    if not held.any() and usable_starts.size >= 2:
        held[-1] = True
    fit_starts, heldout_starts = usable_starts[~held], usable_starts[held]
    fit_starts = fit_starts[evenly_spread(fit_starts.size, max(1, int(win.max_fit_s // length_s)))]
    return WindowSelection(length, fit_starts, heldout_starts, rejected)


def evenly_spread(count: int, cap: int) -> np.ndarray:
    """Indices of at most ``cap`` of ``count`` items, evenly spread from the first to the last."""
    if count <= cap:
        return np.arange(count)
    return np.linspace(0, count - 1, cap).round().astype(int)


@kernel
def _capped(value: float, cap: float) -> float:
    """``value`` within ±``cap``; NaN (a diverged simulation) at +``cap``."""
    if value != value:
        return cap
    return min(max(value, -cap), cap)


@kernel
def _window_residuals_into(states, pitch_bias, burn, obs_pitch, obs_depth_rate, noise_pitch, noise_depth_rate, cap,
                           out):
    """Residuals [noise units] of states (P, windows, length, 12) from sample ``burn`` of each window on:
    row p of ``out`` holds, window by window, its pitch residuals (the simulated pitch as the sensor of set p
    reads it, θ + ``pitch_bias[p]``) and then its depth-rate residuals."""
    scored = states.shape[2] - burn
    for p in range(states.shape[0]):
        for w in range(states.shape[1]):
            row = w * 2 * scored
            for s in range(scored):
                state = states[p, w, burn + s]
                out[p, row + s] = _capped((state[THETA] + pitch_bias[p] - obs_pitch[w, s]) / noise_pitch, cap)
                out[p, row + scored + s] = _capped((depth_rate_of(state) - obs_depth_rate[w, s]) / noise_depth_rate,
                                                   cap)


def initial_state_steps(settings: CalibrationSettings) -> np.ndarray:
    """One row per free initial state (``fit.free_initial_states``): its perturbation, in state units, in
    its column of the 12-state vector."""
    free = settings.fit.free_initial_states
    steps = np.zeros((len(free), len(STATE_NAMES)))
    for i, name in enumerate(free):
        steps[i, STATE_INDEX[name]] = settings.fit.initial_state_step[name]
    return steps


def extensions_from(names: Sequence[str], values: Sequence[float], base: ModelExtensions = NEUTRAL) -> ModelExtensions:
    """``base`` with the named extensions set to ``values``."""
    changes = dict(zip(names, (float(v) for v in values)))
    return ModelExtensions(**{**base.as_dict(), **changes})


@dataclass(frozen=True)
class FreeCoefficient:
    """A vehicle coefficient (a `VehicleCoefficients` field) fitted beside the extensions: its
    forward-difference step and bounds, in the coefficient's SI unit."""

    name: str
    step: float
    lower: float
    upper: float


class WindowProblem:
    """Residuals of a set of windows as a function of some named extensions and, optionally, some vehicle
    coefficients (``coefficients``, appended to ``names`` in the parameter vector).

    Residual vector: for every window, after its burn-in, (simulated − observed) pitch over the pitch
    noise, then (simulated − observed) depth rate over the depth-rate noise. Rows of window k are
    ``rows[k]``. The simulated pitch is compared as the model's attitude sensor reads it: with its
    ``pitch_sensor_bias`` (the vehicle's, or fitted) where the data's pitch was corrected by the file's.

    The initial states listed in ``free_initial_states`` (the unmeasured heave velocity w, and q, which
    is differentiated from a noisy pitch) are free per window by variable projection: each window's
    residual is projected off the directions in which an error in its initial state moves it (found by
    simulating small initial-state perturbations), so that no window's start error is mistaken for a
    cause. The residual is then that of the best initial state for the given extensions.
    """

    def __init__(self, vehicle: VehicleConfig, data: MissionData, starts: np.ndarray, length: int,
                 names: Sequence[str], settings: CalibrationSettings, base: ModelExtensions = NEUTRAL,
                 coefficients: Sequence[FreeCoefficient] = ()) -> None:
        self.vehicle, self.data, self.settings, self.base = vehicle, data, settings, base
        self.extension_names = tuple(names)
        self.coefficients = tuple(coefficients)
        self.names = self.extension_names + tuple(c.name for c in self.coefficients)
        self.starts = np.asarray(starts, dtype=np.int64)
        self.length = int(length)
        burn = int(round(settings.windows.burn_in_s / data.controls.dt))
        self.scored = np.arange(burn, self.length)
        index = (self.starts[:, None] + self.scored[None, :])
        self.obs_pitch = data.measured[index, THETA]
        self.obs_depth_rate = data.depth_rate[index]
        self.neutral = np.array([getattr(NEUTRAL, n) for n in self.extension_names]
                                + [getattr(vehicle.coefficients, c.name) for c in self.coefficients], dtype=float)
        self.steps = np.array([settings.fit.jacobian_step[n] for n in self.extension_names]
                              + [c.step for c in self.coefficients], dtype=float)
        self.lower = np.array([settings.bound(n)[0] for n in self.extension_names]
                              + [c.lower for c in self.coefficients], dtype=float)
        self.upper = np.array([settings.bound(n)[1] for n in self.extension_names]
                              + [c.upper for c in self.coefficients], dtype=float)
        per_window = 2 * self.scored.size
        self.rows = [slice(k * per_window, (k + 1) * per_window) for k in range(self.starts.size)]
        self.initial_steps = initial_state_steps(settings)
        self._point: tuple[bytes, np.ndarray, np.ndarray] | None = None
        self._jacobian: tuple[bytes, np.ndarray, np.ndarray] | None = None
        self._held_basis: np.ndarray | None = None

    @property
    def windows(self) -> int:
        return int(self.starts.size)

    def pitch_sensor_offsets(self, parameter_sets: np.ndarray) -> np.ndarray:
        """Each set's ``pitch_sensor_bias`` less the one the data's pitch was corrected by [rad], shape (P,):
        the set's sensor reads θ + this where the data's reads θ."""
        rows = np.atleast_2d(np.asarray(parameter_sets, dtype=float))
        bias = (rows[:, self.names.index("pitch_sensor_bias")] if "pitch_sensor_bias" in self.names
                else np.full(rows.shape[0], self.vehicle.coefficients.pitch_sensor_bias))
        return bias - self.data.pitch_sensor_bias

    def simulate(self, parameter_sets: np.ndarray, initial_offsets: np.ndarray | None = None) -> np.ndarray:
        """States of every window for each row of ``parameter_sets``: shape (P, windows, length, 12).

        ``initial_offsets`` (P, 12) is added to every window's measured initial state of each set, whose pitch
        starts from the measured one less the set's `pitch_sensor_offsets`. The simulator takes one coefficient
        set per call, so the sets are run in groups of equal coefficients.
        """
        rows = np.atleast_2d(np.asarray(parameter_sets, dtype=float))
        p, w, k = rows.shape[0], self.windows, len(self.extension_names)
        x0 = np.tile(self.data.measured[self.starts], (p, 1, 1))
        if initial_offsets is not None:
            x0 = x0 + initial_offsets[:, None, :]
        offsets = self.pitch_sensor_offsets(rows)
        if offsets.any():  # the initial heave is the kinematic one (`mission_data`) at the set's pitch
            depth_rate = kinematic_depth_rate(x0)
            x0[:, :, THETA] -= offsets[:, None]
            x0[:, :, W] = heave_of(depth_rate, x0[:, :, U], x0[:, :, THETA], x0[:, :, PHI])
        out = np.empty((p, w, self.length, len(STATE_NAMES)))
        groups, which = np.unique(rows[:, k:], axis=0, return_inverse=True)
        for g, values in enumerate(groups):
            members = np.flatnonzero(which.ravel() == g)
            vehicle = self.vehicle.coefficients._replace(**{c.name: float(v) for c, v in zip(self.coefficients, values)})
            sets = [extensions_from(self.extension_names, row[:k], self.base) for row in rows[members]]
            states = run_segments(vehicle, self.data.controls, sets, x0[members].reshape(-1, len(STATE_NAMES)),
                                  np.tile(self.starts, members.size), np.full(members.size * w, self.length),
                                  np.repeat(np.arange(members.size), w), measured=self.data.measured,
                                  forced_states=DEFAULT_FORCED_STATES)
            out[members] = states.reshape(members.size, w, self.length, len(STATE_NAMES))
        return out

    def residuals_of(self, parameter_sets: np.ndarray, states: np.ndarray) -> np.ndarray:
        """Residual vectors, shape (P, rows), of the window states (P, windows, length, 12) simulated with
        ``parameter_sets``."""
        # A window whose simulation diverges (a state overflowing, or NaN) is held at ±``fit.diverged_residual``:
        # finite values of any size would overflow the Jacobian and its column norms inside the optimiser.
        out = np.empty((states.shape[0], states.shape[1] * 2 * self.scored.size))
        _window_residuals_into(states, self.pitch_sensor_offsets(parameter_sets), int(self.scored[0]), self.obs_pitch,
                               self.obs_depth_rate, self.data.noise_pitch, self.data.noise_depth_rate,
                               self.settings.fit.diverged_residual, out)
        return out

    def _projection(self, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Unprojected residual at ``values``, shape (windows, rows per window), and each window's
        orthonormal basis of the directions an initial-state error moves it, (windows, rows, m).

        The last point is kept, so that the Jacobian at a point whose residual the optimiser has just
        evaluated costs only the perturbed extensions."""
        key = values.tobytes()
        if self._point is not None and self._point[0] == key:
            return self._point[1], self._point[2]
        if self._held_basis is not None:
            base = self.residuals_of(values[None, :], self.simulate(values[None, :]))[0].reshape(self.windows, -1)
            self._point = (key, base, self._held_basis)
            return base, self._held_basis
        m = self.initial_steps.shape[0]
        sets = np.repeat(values[None, :], 1 + m, axis=0)
        offsets = np.vstack([np.zeros((1, len(STATE_NAMES))), self.initial_steps])
        res = self.residuals_of(sets, self.simulate(sets, offsets))
        w = self.windows
        base = res[0].reshape(w, -1)
        basis = ((res[1:] - res[0]) / self.initial_steps.sum(axis=1)[:, None]).reshape(m, w, -1).transpose(1, 2, 0)
        q, _ = np.linalg.qr(basis)
        self._point = (key, base, q)
        return base, q

    @contextmanager
    def projection_held_at(self, values: np.ndarray) -> Iterator[None]:
        """Inside, every residual is projected off the initial-state directions found at ``values``.

        The directions change little with the extensions, and finding them costs two simulations more
        than the residual itself: a fit holds them at its start and refreshes them once it has moved
        (`fit`). The Jacobian is then that of the residual actually minimised.
        """
        _, basis = self._projection(np.asarray(values, dtype=float))  # kept: at ``values`` it is the held one
        self._held_basis, self._jacobian = basis, None
        try:
            yield
        finally:
            self._held_basis, self._point, self._jacobian = None, None, None

    @staticmethod
    def _project(q: np.ndarray, vectors: np.ndarray) -> np.ndarray:
        """``vectors`` (windows, rows per window, n) without their components along each window's basis."""
        return vectors - q @ (q.transpose(0, 2, 1) @ vectors)

    def residual(self, values: np.ndarray) -> np.ndarray:
        """Projected residuals at ``values``: those of the best free initial states."""
        base, q = self._projection(np.asarray(values, dtype=float))
        return self._project(q, base[:, :, None]).reshape(-1)

    def residual_and_jacobian(self, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Projected residuals at ``values`` and their forward-difference Jacobian (steps from the settings,
        turned back at an upper bound)."""
        values = np.asarray(values, dtype=float)
        key = values.tobytes()
        if self._jacobian is not None and self._jacobian[0] == key:
            return self._jacobian[1], self._jacobian[2]
        base, q = self._projection(values)
        residual = self._project(q, base[:, :, None]).reshape(-1)
        k, w = values.size, self.windows
        if k:
            steps = np.where(values + self.steps > self.upper, -self.steps, self.steps)
            sets = values + np.diag(steps)
            perturbed = self.residuals_of(sets, self.simulate(sets))
            raw = ((perturbed - base.reshape(-1)) / steps[:, None]).T  # (rows, k)
            jacobian = self._project(q, raw.reshape(w, -1, k)).reshape(-1, k)
        else:
            jacobian = np.zeros((residual.size, 0))
        self._jacobian = (key, residual, jacobian)
        return residual, jacobian


@dataclass(frozen=True)
class FitResult:
    """A fitted set of extensions."""

    names: tuple[str, ...]
    values: np.ndarray
    cost: float
    nfev: int
    success: bool

    def extensions(self, base: ModelExtensions = NEUTRAL) -> ModelExtensions:
        return extensions_from(self.names, self.values, base)


def _starts(problem: WindowProblem, initial: np.ndarray, count: int) -> list[np.ndarray]:
    """``initial`` pulled strictly inside the bounds, then points a third of the way to each bound."""
    span = problem.upper - problem.lower
    inside = np.clip(initial, problem.lower + 0.01 * span, problem.upper - 0.01 * span)
    starts = [inside]
    for fraction in (1 / 3, -1 / 3)[: max(0, count - 1)]:
        target = problem.upper if fraction > 0 else problem.lower
        starts.append(inside + abs(fraction) * (target - inside))
    return starts


@on_one_blas_thread
def fit(problem: WindowProblem, initial: Sequence[float] | None = None, *, starts: int | None = None,
        max_nfev: int | None = None, xtol: float | None = None, hold_projection: bool = True) -> FitResult:
    """Bounded least squares over the problem's windows from a few starts strictly inside the bounds.

    ``starts`` (default: the settings' ``fit.starts``) counts ``initial`` itself; one start suits a warm
    start from a neighbouring model, whose minimum is near. ``max_nfev`` and ``xtol`` (least_squares' step
    tolerance) default to ``fit.max_nfev`` and ``fit.xtol``.
    ``hold_projection``: hold the initial-state directions during a pass (`WindowProblem.projection_held_at`),
    which pays where residuals, not the Jacobian, dominate the cost: few parameters."""
    if not problem.names:
        res = problem.residual(np.zeros(0))
        return FitResult((), np.zeros(0), float(0.5 * res @ res), 1, True)
    initial = problem.neutral if initial is None else np.asarray(initial, dtype=float)
    settings = problem.settings.fit
    best: FitResult | None = None
    for start in _starts(problem, initial, settings.starts if starts is None else starts):
        # Initial-state directions held at the start, refreshed where the fit ends; held there for a second
        # pass only when the refresh changes the cost: near the minimum they differ by second order.
        x, nfev = start, 0
        for _ in range(2 if hold_projection else 1):
            with problem.projection_held_at(x) if hold_projection else nullcontext():
                result = least_squares(problem.residual, x, jac=lambda v: problem.residual_and_jacobian(v)[1],
                                       bounds=(problem.lower, problem.upper), x_scale="jac", loss=settings.loss,
                                       f_scale=settings.f_scale, xtol=settings.xtol if xtol is None else xtol,
                                       max_nfev=settings.max_nfev if max_nfev is None else max_nfev)
                held = problem.residual(result.x)
            x, nfev = result.x, nfev + int(result.nfev)
            res = problem.residual(x)
            cost = float(0.5 * res @ res)
            if abs(cost - float(0.5 * held @ held)) <= settings.projection_refresh_tolerance * cost:
                break
        candidate = FitResult(problem.names, x, cost, nfev, bool(result.success))
        if best is None or candidate.cost < best.cost:
            best = candidate
    assert best is not None
    return best


def window_rms(problem: WindowProblem, values: np.ndarray) -> np.ndarray:
    """RMS of every window's residual at ``values`` (`WindowProblem.residual`: noise units, best initial w, q)."""
    return np.sqrt(np.mean(problem.residual(values).reshape(problem.windows, -1) ** 2, axis=1))


def robust_limit(values: np.ndarray, mads: float) -> float:
    """The median of ``values`` plus ``mads`` scaled median absolute deviations (1.4826 MAD: a normal s.d.), of
    the values within the limit so far, until no further value falls beyond it: where a third of the values are
    far out, they widen the first MAD enough to hide some of themselves (a 20-minute loss of elevator lift in a
    one-hour mission kept 7 of its 20 windows)."""
    within = np.ones(values.size, bool)
    while True:
        median = float(np.median(values[within]))
        limit = median + mads * 1.4826 * float(np.median(np.abs(values[within] - median)))
        narrower = within & (values <= limit)
        if narrower.sum() == within.sum():
            return limit
        within = narrower


def trim_windows(vehicle: VehicleConfig, data: MissionData, windows: WindowSelection,
                 settings: CalibrationSettings) -> WindowSelection:
    """``windows`` without those whose own residual says they are not normal flight; no label is read.

    Least trimmed squares over windows (`trimmed_fit_rms`) judges every window, fitted or held out, by one fit
    of every extension at once; a window whose residual RMS under it lies beyond the fitted windows'
    `robust_limit` (``trimming.limit_mads``) is dropped: a fault the catalogue's extensions cannot absorb leaves
    its windows far out, a hidden effect does not. Held-out windows are judged by that fit, never fitted.
    """
    fitted = windows.fit_starts.size
    rms = trimmed_fit_rms(vehicle, data, windows, settings)
    normal = rms <= robust_limit(rms[:fitted], settings.trimming.limit_mads)
    dropped = int((~normal).sum())
    rejected = {**windows.rejected, **({"residual beyond the robust limit": dropped} if dropped else {})}
    return replace(windows, fit_starts=windows.fit_starts[normal[:fitted]],
                   heldout_starts=windows.heldout_starts[normal[fitted:]], rejected=rejected)


def trimmed_fit_rms(vehicle: VehicleConfig, data: MissionData, windows: WindowSelection,
                    settings: CalibrationSettings) -> np.ndarray:
    """Residual RMS [noise units] of every window (fitted, then held out) under a least-trimmed-squares fit of
    every extension at once over the fitted windows.

    Every extension is fitted (one start from neutral, at most ``trimming.max_fit_windows`` windows, evenly
    spread) on all fitted windows, then on the ``coverage`` fraction of them that the last fit fits best, until
    that fraction stays the same (at most ``max_rounds`` refits). All windows together are led by normal flight
    unless most are faulty, and the robust loss (``fit.loss``) limits what the faulty ones pull; the best
    fraction is then normal flight, with coverage 1/2 while up to half the windows are faulty. Starting instead
    from the fraction the neutral model fits best failed where a hidden effect shows less in a fault than in
    normal flight (an elevator offset of 2.7 deg under a loss of elevator lift: the fit followed the fault).
    """
    trim = settings.trimming
    fitted = windows.fit_starts.size
    judged = WindowProblem(vehicle, data, np.concatenate([windows.fit_starts, windows.heldout_starts]),
                           windows.length, EXTENSION_NAMES, settings)
    count = max(1, math.ceil(trim.coverage * fitted))

    def rms_of_fit_on(chosen: np.ndarray) -> np.ndarray:
        subset = windows.fit_starts[chosen[evenly_spread(chosen.size, trim.max_fit_windows)]]
        problem = WindowProblem(vehicle, data, subset, windows.length, EXTENSION_NAMES, settings)
        # Every extension at once: the Jacobian dominates the cost, as in the structural fit, and with the
        # initial-state directions held, a refit on the best half of a lift slope of 0.5 ran to a pitch damping
        # at its bound, which fitted half the normal windows and dropped the other 45.
        return window_rms(judged, fit(problem, starts=1, hold_projection=False).values)

    chosen = np.arange(fitted)
    rms = rms_of_fit_on(chosen)
    for _ in range(trim.max_rounds):
        best = np.sort(np.argsort(rms[:fitted], kind="stable")[:count])
        if np.array_equal(best, chosen):
            break
        chosen = best
        rms = rms_of_fit_on(chosen)
    return rms

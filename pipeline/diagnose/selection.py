"""Name the cause: forward selection over the catalogue of model extensions, scored by blocked
cross-validation, with window-level uncertainty and an identifiability check.

Where no single cause passes but two together do (effects that partly cancel), the pair is added: a
one-step look-ahead. Residuals of open-loop windows are strongly autocorrelated, so the unit is the
*window*, not the sample: the score is the leave-one-window-out (LOWO) prediction error, a cause is kept only if the
per-window error reductions are consistently positive (an across-window t statistic) and large enough,
and the 95 % interval comes from the window jackknife, widened by the systematic errors that no window
shows: how the log represents the elevator between samples, the attitude sensor's pitch bias, how well a
vehicle file identified from other logs knows its coefficients, and a stated model-form allowance. A selected
cause whose interval then holds its neutral value is reported as within that uncertainty, not named: a
trim-like departure that a pitch bias within the sensor's tolerance, or the file's own uncertainty, explains as
well is not evidence of a fault. Refitting without each window is approximated by
one Gauss–Newton step from the full fit, using the per-window Jacobians that the fit already has, *inside
the bounds* (the fit's feasible region):

    Δθ₋ₖ = argmin ½ Δᵀ(H − Hₖ)Δ + (g − gₖ)ᵀΔ  subject to  lower ≤ θ + Δ ≤ upper,
    H = Σ JₖᵀJₖ,  g = Σ Jₖᵀrₖ,

and the window's cross-validated residual is rₖ + Jₖ Δθ₋ₖ. Bounded, a left-out window's error is never
below its in-sample error (θ is the best feasible point for all windows, θ + Δθ₋ₖ for the others): an
unconstrained step at a bound leaves the feasible region and can score better than the fit itself.
Residuals are those of `WindowProblem.residual` (initial w and q of every window at their best values),
the same definition the held-out gain uses.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Sequence

import numpy as np
from scipy import optimize, stats

from pipeline.calibrate import FitResult, FreeCoefficient, WindowProblem, fit
from pipeline.calibration_settings import CalibrationSettings
from pipeline.mission_data import MissionData
from pipeline.jit import on_one_blas_thread
from pipeline.vehicle.config import VehicleConfig
from pipeline.vehicle.extensions import EXTENSION_NAMES, NEUTRAL, SPECS, actual_elevator


@dataclass(frozen=True)
class CrossValidation:
    """LOWO scores of one fitted model: per-window squared errors (weighted, and pitch only [rad²])."""

    window_error: np.ndarray
    window_pitch_error: np.ndarray
    replicates: np.ndarray  # (windows, parameters): the parameters refitted without each window
    pitch_rows: int
    window_pitch_fit_error: np.ndarray  # in-sample squared pitch error of each window [rad²]

    @property
    def total(self) -> float:
        return float(self.window_error.sum())

    @property
    def pitch_rmse_deg(self) -> float:
        return math.degrees(math.sqrt(self.window_pitch_error.sum() / self.pitch_rows))

    @property
    def in_sample_pitch_rmse_deg(self) -> float:
        return math.degrees(math.sqrt(self.window_pitch_fit_error.sum() / self.pitch_rows))


def gauss_newton_shift(jacobian: np.ndarray, change: np.ndarray) -> np.ndarray:
    """−(JᵀJ)⁻¹Jᵀ·``change`` (a ridge of 1e-9 of JᵀJ's mean diagonal keeps it solvable): the first-order shift of
    least-squares estimates whose residual moves by ``change``, a vector or columns of them. With ``change`` the
    residual itself it is the Gauss–Newton step; with a departure of the data the fit does not model, how far
    that departure moves the estimates."""
    normal = jacobian.T @ jacobian
    scale = max(float(np.trace(normal)) / max(normal.shape[0], 1), 1e-300)
    return -np.linalg.solve(normal + 1e-9 * scale * np.eye(normal.shape[0]), jacobian.T @ change)


def bounded_newton_step(hessian: np.ndarray, gradient: np.ndarray, values: np.ndarray, lower: np.ndarray,
                        upper: np.ndarray) -> np.ndarray:
    """Δ minimising ½ΔᵀHΔ + gᵀΔ with ``lower ≤ values + Δ ≤ upper``: a bounded Gauss–Newton step.

    Solved as the bounded linear least-squares problem ‖LᵀΔ + L⁻¹g‖² with H = LLᵀ (`scipy.optimize.lsq_linear`).
    """
    if values.size == 0:
        return np.zeros(0)
    scale = max(float(np.trace(hessian)) / hessian.shape[0], 1e-300)
    factor = np.linalg.cholesky(hessian + 1e-9 * scale * np.eye(hessian.shape[0]))
    target = -np.linalg.solve(factor, gradient)
    # Every point of the box is allowed, including the bound a fitted value sits on.
    low, high = lower - values, upper - values
    free = np.linalg.solve(factor.T, target)  # the unbounded minimiser of the same quadratic
    if np.all(free >= np.minimum(low, 0.0)) and np.all(free <= np.maximum(high, 0.0)):
        return np.clip(free, low, high)
    result = optimize.lsq_linear(factor.T, target, bounds=(np.minimum(low, 0.0), np.maximum(high, 0.0)),
                                 method="bvls")
    return np.clip(result.x, low, high)


def lowo_steps(jacobian: np.ndarray, residual: np.ndarray, rows: Sequence[slice], values: np.ndarray,
               lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """Bounded one-step refits without each group of ``rows``: (groups, parameters) steps from ``values``.

    Rows in no group (e.g. prior rows of a MAP fit) stay in every refit.
    """
    hessian, gradient = jacobian.T @ jacobian, jacobian.T @ residual
    steps = [bounded_newton_step(hessian - jacobian[r].T @ jacobian[r], gradient - jacobian[r].T @ residual[r],
                                 values, lower, upper) for r in rows]
    return np.array(steps).reshape(len(rows), values.size)


def cross_validate(problem: WindowProblem, values: np.ndarray, residual: np.ndarray, jacobian: np.ndarray,
                   bounds: tuple[np.ndarray, np.ndarray] | None = None) -> CrossValidation:
    """Leave-one-window-out errors of the model fitted at ``values`` (see the module docstring).

    ``bounds`` (default: the problem's) confine the refits.
    """
    lower, upper = (problem.lower, problem.upper) if bounds is None else bounds
    half = problem.scored.size
    steps = lowo_steps(jacobian, residual, problem.rows, values, lower, upper)
    errors, pitch_errors, fitted = [], [], []
    for rows, step in zip(problem.rows, steps):
        predicted = residual[rows] + jacobian[rows] @ step
        errors.append(predicted @ predicted)
        pitch = predicted[:half] * problem.data.noise_pitch
        pitch_errors.append(pitch @ pitch)
        in_sample = residual[rows][:half] * problem.data.noise_pitch
        fitted.append(in_sample @ in_sample)
    return CrossValidation(np.array(errors), np.array(pitch_errors), values + steps, half * problem.windows,
                           np.array(fitted))


@dataclass(frozen=True)
class ModelScore:
    """A fitted set of causes with its LOWO score."""

    fit: FitResult
    cv: CrossValidation


def score_fit(problem: WindowProblem, result: FitResult) -> ModelScore:
    residual, jacobian = problem.residual_and_jacobian(result.values)
    return ModelScore(result, cross_validate(problem, result.values, residual, jacobian))


def jackknife_interval(replicates: np.ndarray, estimate: float, level: float = 0.95,
                       systematic_sd: float = 0.0) -> tuple[float, float]:
    """Window-jackknife interval around ``estimate`` from the leave-one-window-out replicates, with an
    optional systematic standard deviation added in quadrature."""
    w = replicates.size
    se = math.sqrt((w - 1) / w * float(np.sum((replicates - replicates.mean()) ** 2)) + systematic_sd ** 2)
    half = float(stats.t.ppf(0.5 + level / 2, df=max(w - 1, 1))) * se
    return estimate - half, estimate + half


@dataclass(frozen=True)
class Cause:
    """A named cause: its estimate and 95 % interval in SI, and what it gained in cross-validation."""

    name: str
    estimate: float
    ci95: tuple[float, float]
    cv_gain_pitch_rmse_deg: float
    t_statistic: float
    ci95_clipped: bool = False  # the interval ran past a bound and was cut there

    @property
    def unit(self) -> str:
        """The catalogue's unit, in which `as_json` reports the estimate."""
        return SPECS[self.name].unit

    def as_json(self) -> dict[str, object]:
        spec = SPECS[self.name]
        return {"name": self.name, "estimate": spec.from_si(self.estimate), "unit": spec.unit,
                "ci95": [spec.from_si(v) for v in self.ci95], "ci95_clipped": self.ci95_clipped,
                "cv_gain_pitch_rmse_deg": self.cv_gain_pitch_rmse_deg}


@dataclass(frozen=True)
class SelectionStep:
    """One round of forward selection, for the report."""

    candidate: str
    cv_pitch_rmse_deg: float
    t_statistic: float
    relative_gain: float
    accepted: bool


@dataclass(frozen=True)
class Selection:
    causes: tuple[Cause, ...]
    final: ModelScore
    baseline: ModelScore
    steps: tuple[SelectionStep, ...]
    equivalence_classes: tuple[tuple[str, ...], ...] = ()
    separating_advice: dict[str, str] = field(default_factory=dict)
    correlations: dict[str, float] = field(default_factory=dict)
    at_bound: tuple[Cause, ...] = ()  # selected, but fitted at a bound: evidence, never a cause
    within_uncertainty: tuple[Cause, ...] = ()  # selected, but their 95 % interval holds the neutral value


def _improvement(before: CrossValidation, after: CrossValidation) -> tuple[float, float]:
    """(across-window t statistic, relative reduction) of the LOWO error."""
    d = before.window_error - after.window_error
    sd = float(d.std(ddof=1)) if d.size > 1 else 0.0
    t = float(d.mean() / (sd / math.sqrt(d.size))) if sd > 0 else (math.inf if d.mean() > 0 else 0.0)
    return t, float(d.sum() / before.total) if before.total > 0 else 0.0


def _linearised_rank(problem_all: WindowProblem, current: FitResult,
                     additions: Sequence[tuple[str, ...]]) -> list[tuple[str, ...]]:
    """Additions (tuples of causes) ranked by the LOWO error of a one-step Gauss–Newton fit that adds them."""
    point = np.array([dict(zip(current.names, current.values)).get(n, getattr(NEUTRAL, n))
                      for n in problem_all.names])
    residual, jacobian = problem_all.residual_and_jacobian(point)
    columns = {n: i for i, n in enumerate(problem_all.names)}
    scores = {}
    for added in additions:
        idx = [columns[n] for n in current.names + added]
        j = jacobian[:, idx]
        # A ranking only: unbounded, since a cause whose neutral value is its bound (backlash, lag) is
        # non-smooth there and its linearised step may point out of the box; the ranked ones are refitted.
        step = gauss_newton_shift(j, residual)
        moved = residual + j @ step
        free = np.full(len(idx), np.inf)
        scores[added] = cross_validate(problem_all, point[idx] + step, moved, j, (-free, free)).total
    return sorted(additions, key=scores.__getitem__)


def _problem(vehicle: VehicleConfig, data: MissionData, starts: np.ndarray, length: int, names: Sequence[str],
             settings: CalibrationSettings) -> WindowProblem:
    return WindowProblem(vehicle, data, starts, length, names, settings)


def _refit(vehicle, data, starts, length, settings, current: FitResult, added: tuple[str, ...],
           fit_starts: int | None = 1) -> ModelScore:
    """``current`` with ``added`` refitted; candidates are warm-started once, a kept model from every start."""
    names = current.names + added
    problem = _problem(vehicle, data, starts, length, names, settings)
    initial = np.append(current.values, [getattr(NEUTRAL, c) for c in added])
    return score_fit(problem, fit(problem, initial, starts=fit_starts))


def _parameter_correlation(jacobian: np.ndarray) -> np.ndarray:
    cov = np.linalg.pinv(jacobian.T @ jacobian)
    sd = np.sqrt(np.clip(np.diag(cov), 1e-300, None))
    return cov / np.outer(sd, sd)


@on_one_blas_thread
def forward_selection(vehicle: VehicleConfig, data: MissionData, starts: np.ndarray, length: int,
                      settings: CalibrationSettings) -> Selection:
    """Greedy forward selection over the catalogue on the given windows (see the module docstring)."""
    sel = settings.selection
    all_names = EXTENSION_NAMES
    problem_all = _problem(vehicle, data, starts, length, all_names, settings)
    baseline_problem = _problem(vehicle, data, starts, length, (), settings)
    current = score_fit(baseline_problem, fit(baseline_problem))
    baseline = current
    steps: list[SelectionStep] = []
    gains: dict[str, tuple[float, float]] = {}
    # Without enough windows there is no cross-validation, and nothing is named.
    visited = {frozenset()}
    while problem_all.windows >= settings.windows.min_windows:
        candidates = [n for n in all_names if n not in current.fit.names]
        if not candidates or len(current.fit.names) >= sel.max_causes:
            break
        ranked = [c for (c,) in _linearised_rank(problem_all, current.fit, [(c,) for c in candidates])]
        ranked = ranked[: sel.refit_top]
        scored = [_refit(vehicle, data, starts, length, settings, current.fit, (c,)) for c in ranked]
        best_index = int(np.argmin([s.cv.total for s in scored]))
        best, added = scored[best_index], (ranked[best_index],)
        t, relative = _improvement(current.cv, best.cv)
        accepted = t >= sel.min_t and relative >= sel.min_relative_gain
        if not accepted and len(ranked) >= 2:
            # Two causes that partly cancel each other help little one at a time: look one step ahead.
            pairs = _linearised_rank(problem_all, current.fit,
                                     [(a, b) for i, a in enumerate(ranked) for b in ranked[i + 1:]])
            pair_scores = [_refit(vehicle, data, starts, length, settings, current.fit, pair)
                           for pair in pairs[: sel.refit_top_pairs]]
            pair_index = int(np.argmin([s.cv.total for s in pair_scores]))
            pair_t, pair_relative = _improvement(current.cv, pair_scores[pair_index].cv)
            if pair_t >= sel.min_t and pair_relative >= sel.min_relative_gain:
                best, added, t, relative, accepted = (pair_scores[pair_index], pairs[pair_index], pair_t,
                                                      pair_relative, True)
        steps.append(SelectionStep("+".join(added), best.cv.pitch_rmse_deg, t, relative, accepted))
        if not accepted:
            break
        # The kept model is refitted from every start: a warm start may sit in a local minimum.
        best = _refit(vehicle, data, starts, length, settings, best.fit, (), fit_starts=None)
        for name in added:
            gains[name] = ((current.cv.pitch_rmse_deg - best.cv.pitch_rmse_deg) / len(added), t)
        current = _drop_redundant(vehicle, data, starts, length, settings, best, steps)
        # A backward step can undo a forward one (add a, drop b, add b, drop a, ...): a model met before ends it.
        if frozenset(current.fit.names) in visited:
            break
        visited.add(frozenset(current.fit.names))

    causes, bounded, uncertain = [], [], []
    representation = systematic_sd(vehicle, data, starts, length, settings, current.fit)
    final_problem = _problem(vehicle, data, starts, length, current.fit.names, settings)
    at_bound = estimates_at_bound(final_problem, current.fit.values)
    for i, name in enumerate(current.fit.names):
        estimate, neutral = float(current.fit.values[i]), getattr(NEUTRAL, name)
        model_form = sel.model_form_fraction * abs(estimate - neutral)
        interval = jackknife_interval(current.cv.replicates[:, i], estimate,
                                      systematic_sd=math.hypot(float(representation[i]), model_form))
        low, high = float(final_problem.lower[i]), float(final_problem.upper[i])
        cause = Cause(name, estimate, (max(interval[0], low), min(interval[1], high)), gains[name][0],
                      gains[name][1], bool(interval[0] < low or interval[1] > high))
        # At its bound an estimate says the catalogue cannot explain the data, not what the cause is.
        if at_bound[i]:
            bounded.append(cause)
        else:
            (uncertain if interval[0] <= neutral <= interval[1] else causes).append(cause)
    classes, advice, correlations = _equivalences(vehicle, data, starts, length, settings, current, baseline)
    return Selection(tuple(causes), current, baseline, tuple(steps), classes, advice, correlations, tuple(bounded),
                     tuple(uncertain))


def estimates_at_bound(problem: WindowProblem, values: np.ndarray) -> np.ndarray:
    """Which ``values`` lie within one Jacobian step (the fit's resolution) of a bound of ``problem``."""
    return (values - problem.lower <= problem.steps) | (problem.upper - values <= problem.steps)


def _drop_redundant(vehicle, data, starts, length, settings, current: ModelScore,
                    steps: list[SelectionStep]) -> ModelScore:
    """Backward steps: a cause that no longer earns its place once others are in (by the same rule that
    admits one) is removed, the least useful first, until every cause earns its place."""
    sel = settings.selection
    while len(current.fit.names) > 1:
        reduced = []
        for i, name in enumerate(current.fit.names):
            rest = FitResult(tuple(n for n in current.fit.names if n != name), np.delete(current.fit.values, i), 0.0, 0, True)
            without = _refit(vehicle, data, starts, length, settings, rest, ())
            t, relative = _improvement(without.cv, current.cv)
            reduced.append((t, relative, name, without))
        t, relative, name, without = min(reduced, key=lambda item: item[0])
        if t >= sel.min_t and relative >= sel.min_relative_gain:
            break
        steps.append(SelectionStep(f"-{name}", without.cv.pitch_rmse_deg, t, relative, True))
        current = without
    return current


def systematic_sd(vehicle, data: MissionData, starts, length, settings, final: FitResult) -> np.ndarray:
    """Systematic s.d. of each fitted cause from what the log cannot show: how it represents the elevator
    between samples, the bias of its pitch sensor, and how well the vehicle file's identified coefficients
    are known.

    The window jackknife sees only what varies between windows; what the log cannot show is common to
    all of them. Three departures, each taken as one standard deviation, are propagated to the estimates
    by one Gauss–Newton step from the fit: the elevator delayed by the s.d. of a uniform timing error of
    ``timing_resolution_s`` (when in the log cycle the angle was read), the elevator smoothed by one
    sample ([¼, ½, ¼]: the sub-sample motion a 2.5 Hz log misses), and the logged pitch offset by
    ``pitch_sensor_sd_deg`` (a sensor bias the vehicle file does not state: the trim-like causes move with
    it, those the depth rate or the elevator's motion pin down barely do). Where the vehicle file states the
    covariance Σ of coefficients it identified from other logs (`VehicleConfig.uncertainty`), it is propagated
    the same way, A Σ Aᵀ with A = −(JᵀJ)⁻¹JᵀJₛ and Jₛ this log's Jacobian in those coefficients: a departure
    from the file that its own uncertainty explains, in the combination these windows see, is not evidence.
    """
    if not final.names:
        return np.zeros(0)
    dt = data.controls.dt
    delay_s = settings.selection.timing_resolution_s / math.sqrt(12.0)
    elevator = data.controls.elevator
    smoothed = np.convolve(np.pad(elevator, 1, mode="edge"), [0.25, 0.5, 0.25], mode="valid")
    base = _problem(vehicle, data, starts, length, final.names, settings)
    residual, jacobian = base.residual_and_jacobian(final.values)
    variance = np.zeros(len(final.names))
    biased = replace(data, pitch_sensor_bias=data.pitch_sensor_bias + math.radians(settings.selection.pitch_sensor_sd_deg))
    for other in (*(replace(data, controls=replace(data.controls, elevator=perturbed))
                    for perturbed in (actual_elevator(elevator, dt, 0.0, 0.0, delay_s), smoothed)), biased):
        moved = _problem(vehicle, other, starts, length, final.names, settings).residual(final.values)
        variance += gauss_newton_shift(jacobian, moved - residual) ** 2
    known = vehicle.uncertainty
    if known is not None:
        sd = np.sqrt(np.diag(known.covariance))
        free = [FreeCoefficient(n, 0.1 * float(s), -math.inf, math.inf) for n, s in zip(known.names, sd) if s > 0]
        kept = np.flatnonzero(sd > 0)
        # the causes held at the fit (the problem's base), so that only the coefficients' columns are simulated
        coefficients = WindowProblem(vehicle, data, starts, length, (), settings, base=final.extensions(),
                                     coefficients=free)
        point = np.array([getattr(vehicle.coefficients, c.name) for c in free])
        sensitivity = gauss_newton_shift(jacobian, coefficients.residual_and_jacobian(point)[1])
        variance += np.einsum("ij,jk,ik->i", sensitivity, known.covariance[np.ix_(kept, kept)], sensitivity)
    return np.sqrt(variance)


def _equivalences(vehicle, data, starts, length, settings, final: ModelScore, baseline: ModelScore):
    """Causes that this mission's data cannot tell apart from a selected one.

    A pair is an equivalence class when their parameters correlate strongly in the joint Jacobian *and*
    swapping the selected cause for the other keeps most of its cross-validated gain.
    """
    sel = settings.selection
    classes: list[tuple[str, ...]] = []
    advice: dict[str, str] = {}
    correlations: dict[str, float] = {}
    if not final.fit.names:
        return (), advice, correlations
    all_names = EXTENSION_NAMES
    others = [n for n in all_names if n not in final.fit.names]
    joint_names = final.fit.names + tuple(others)
    joint = _problem(vehicle, data, starts, length, joint_names, settings)
    point = np.concatenate([final.fit.values, [getattr(NEUTRAL, n) for n in others]])
    _, jacobian = joint.residual_and_jacobian(point)
    corr = _parameter_correlation(jacobian)
    for i, selected in enumerate(final.fit.names):
        members = [selected]
        for j, other in enumerate(others, start=len(final.fit.names)):
            rho = float(corr[i, j])
            correlations[f"{selected}+{other}"] = rho
            if abs(rho) < sel.equivalence_correlation:
                continue
            rest = FitResult(tuple(n for n in final.fit.names if n != selected),
                             np.delete(final.fit.values, i), 0.0, 0, True)
            swapped = _refit(vehicle, data, starts, length, settings, rest, (other,))
            kept = (baseline.cv.total - swapped.cv.total) / max(baseline.cv.total - final.cv.total, 1e-300)
            if kept >= sel.equivalence_gain_fraction:
                members.append(other)
                key = "+".join(sorted((selected, other)))
                advice[key] = settings.separating_data.get(key, "more varied manoeuvres")
        if len(members) > 1:
            classes.append(tuple(members))
    return tuple(classes), advice, correlations

"""Structural identification: when the catalogue of extensions cannot explain a log, fit the model's own
coefficients.

The catalogue (`pipeline.vehicle.extensions`) describes small departures of a vehicle from its model. Data
from a vehicle the model describes wrongly in structure — another hull, fins elsewhere, no Munk moment —
leave it at its bounds. Here the coefficients of the vehicle file listed in ``configs/structure.yaml``
(M_uw, Z_uw, M_qq, fin lift slope, fin x, …; the terms of Eqs. 2.3 and 2.5 of the reference and of its
fin model) are fitted by regularised output error, the maximum a posteriori estimate

    min_θ  Σₗ ‖rₗ(θ_s, eₗ)‖²  +  ‖(θ_s − θ_s,file)/σ_s‖²  +  Σₗ ‖(eₗ − e_neutral)/σ_e‖²,

over every window of every log given together: the structure θ_s is shared, each log ℓ has its own
extensions eₗ (its per-mission effects) and its own initial states (free per window by variable
projection, `pipeline.calibrate.WindowProblem`). rₗ are the windows' residuals in noise units; the priors
(centre: the vehicle file's value; spread and source in the configuration) are extra residual rows, so the
fit is `pipeline.calibrate.fit` and the leave-one-window-out machinery of `pipeline.diagnose.selection`
applies unchanged.

Identifiability: the data's Jacobian in prior-scaled units, Jₛ = J·diag(σ), has singular values s; a
direction is determined by the data where s exceeds ``identifiability.determined_ratio`` (the prior's
singular value is 1). Parameters whose posterior correlation, from (JₛᵀJₛ + I)⁻¹, exceeds
``equivalence_correlation`` form one equivalence class: this data set determines only their combination,
and the prior shares it among them (Raue et al. 2009 on why the Fisher matrix alone can mislead: the
interval here is the larger of the Laplace and the window-jackknife ones, widened in quadrature by each log's
pitch-sensor bias of ``selection.pitch_sensor_sd_deg``, which is common to a log's windows and so in no
jackknife: a file identified from a reference carries that reference's bias in its trim). A per-log effect can also be a
combination of several structural coefficients, none of them correlated with it beyond the threshold: where
its multiple correlation R with the structure, R² = 1 − Var(e | structure held) / Var(e) in the same
posterior, exceeds the threshold, the effect is recorded as explained by the structure (with the structural
coefficients most correlated with it). That is one-way: the structure's own coefficients may still be
determined by the data, the effect is not told apart from them. On
second-plant missions an elevator lag had R 0.91–0.96 with M_q̇, Z_uq and M_uq (pairwise at most 0.53–0.79),
with the lag hidden or not: one log cannot tell a lagging elevator from the hull's added inertia and damping.

The identified model is the vehicle file with the MAP structure; `write_identified_vehicle` saves it as a
file with ``base:`` the default and, per value, the logs and interval it came from.
"""
from __future__ import annotations

import math
import os
from contextlib import ExitStack, contextmanager
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Iterator, Mapping, Sequence

import numpy as np
import yaml
from scipy.stats import qmc

from pipeline.atomic import atomic_path
from pipeline.calibrate import FitResult, FreeCoefficient, WindowProblem, fit
from pipeline.calibration_settings import CalibrationSettings
from pipeline.diagnose.envelope import envelope_of, window_flight
from pipeline.diagnose.selection import estimates_at_bound, jackknife_interval, lowo_steps, gauss_newton_shift
from pipeline.mission_data import MissionData
from pipeline.jit import on_one_blas_thread
from pipeline.structure_settings import StructureFitSettings, StructureSettings
from pipeline.vehicle.config import CoefficientUncertainty, FlightEnvelope, VehicleConfig
from pipeline.vehicle.extensions import CARRIED_BY, EXTENSION_NAMES, coefficients_absorbing


@dataclass(frozen=True)
class LogWindows:
    """One log as the structural fit sees it: its data and the windows fitted."""

    data: MissionData
    starts: np.ndarray
    length: int


class JointProblem:
    """Residuals of the windows of several logs with shared structure and per-log extensions, plus the
    prior rows; the interface of `WindowProblem` that `fit` and the leave-one-window-out steps use.

    Parameter vector: the structural coefficients, then every log's extensions (``EXTENSION_NAMES``).
    """

    def __init__(self, vehicle: VehicleConfig, logs: Sequence[LogWindows], settings: CalibrationSettings,
                 structure: StructureSettings) -> None:
        free = [FreeCoefficient(c.name, c.step, c.lower, c.upper) for c in structure.coefficients]
        self.settings, self._free = settings, free
        self.problems = [self._log_problem(vehicle, log.data, log.starts, log.length) for log in logs]
        s, e = len(free), len(EXTENSION_NAMES)
        self.structure_names = tuple(c.name for c in free)
        self.names = self.structure_names + tuple(f"{log.data.mission}:{n}" for log in logs for n in EXTENSION_NAMES)
        # Each log's problem orders its parameters extensions first, then structure.
        self._columns = [np.concatenate([s + e * i + np.arange(e), np.arange(s)]) for i in range(len(logs))]
        pick = lambda attribute: np.concatenate([getattr(self.problems[0], attribute)[e:]]  # noqa: E731
                                                + [getattr(p, attribute)[:e] for p in self.problems])
        self.neutral, self.steps, self.lower, self.upper = (pick(a) for a in ("neutral", "steps", "lower", "upper"))
        self.prior_sd = np.concatenate([[c.prior_sd for c in structure.coefficients]]
                                       + [[structure.effect_prior_sd[n] for n in EXTENSION_NAMES]] * len(logs))
        sizes = [p.rows[-1].stop if p.rows else 0 for p in self.problems]
        offsets = np.concatenate(([0], np.cumsum(sizes)))
        self.data_rows = int(offsets[-1])
        self.rows = [slice(o + r.start, o + r.stop) for p, o in zip(self.problems, offsets) for r in p.rows]
        self._offsets = offsets
        self._row_weights = np.ones(self.data_rows)

    def weigh_windows(self, weights: np.ndarray) -> None:
        """Scale every residual row of window k (in ``rows`` order) by ``weights[k]`` from now on."""
        for rows, weight in zip(self.rows, weights):
            self._row_weights[rows] = weight

    def _log_problem(self, vehicle: VehicleConfig, data: MissionData, starts: np.ndarray, length: int) -> WindowProblem:
        """One log's windows: its extensions, then the shared structure."""
        return WindowProblem(vehicle, data, starts, length, EXTENSION_NAMES, self.settings, coefficients=self._free)

    @property
    def windows(self) -> int:
        return len(self.rows)

    def _prior(self, values: np.ndarray) -> np.ndarray:
        return (values - self.neutral) / self.prior_sd

    def residual(self, values: np.ndarray) -> np.ndarray:
        values = np.asarray(values, dtype=float)
        parts = [p.residual(values[c]) for p, c in zip(self.problems, self._columns)]
        return np.concatenate([np.concatenate(parts) * self._row_weights, self._prior(values)])

    def recorded_as(self, values: np.ndarray, index: int, data: MissionData) -> tuple[slice, np.ndarray]:
        """Log ``index``'s rows of the residual and their values at ``values`` had that log recorded ``data``
        instead (same windows: a departure in what its sensors read); no other row depends on it."""
        own = self.problems[index]
        moved = self._log_problem(own.vehicle, data, own.starts, own.length)
        rows = slice(int(self._offsets[index]), int(self._offsets[index + 1]))
        return rows, moved.residual(np.asarray(values, dtype=float)[self._columns[index]]) * self._row_weights[rows]

    @contextmanager
    def projection_held_at(self, values: np.ndarray) -> Iterator[None]:
        """Every log's initial-state directions held at ``values`` (`WindowProblem.projection_held_at`)."""
        values = np.asarray(values, dtype=float)
        with ExitStack() as stack:
            for p, c in zip(self.problems, self._columns):
                stack.enter_context(p.projection_held_at(values[c]))
            yield

    def residual_and_jacobian(self, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        values = np.asarray(values, dtype=float)
        jacobian = np.zeros((self.data_rows + values.size, values.size))
        parts = []
        for p, c, o in zip(self.problems, self._columns, self._offsets):
            residual, block = p.residual_and_jacobian(values[c])
            parts.append(residual)
            jacobian[o:o + residual.size, c] = block
        jacobian[:self.data_rows] *= self._row_weights[:, None]
        jacobian[self.data_rows:, :] = np.diag(1.0 / self.prior_sd)
        return np.concatenate([np.concatenate(parts) * self._row_weights, self._prior(values)]), jacobian


@dataclass(frozen=True)
class StructureEstimate:
    """One identified coefficient: MAP estimate, 95 % interval (clipped at the bounds, and flagged), the
    prior (centre, s.d.), and whether it sits at a bound."""

    name: str
    estimate: float
    unit: str
    ci95: tuple[float, float]
    prior: tuple[float, float]
    ci95_clipped: bool
    at_bound: bool

    def as_json(self) -> dict:
        return {"name": self.name, "estimate": self.estimate, "unit": self.unit, "ci95": list(self.ci95),
                "prior": {"centre": self.prior[0], "sd": self.prior[1]}, "ci95_clipped": self.ci95_clipped,
                "at_bound": self.at_bound}


@dataclass(frozen=True)
class StructureIdentification:
    """The identified structure of one vehicle from the logs given together."""

    logs: tuple[str, ...]
    estimates: tuple[StructureEstimate, ...]
    effects: Mapping[str, Mapping[str, float]]  # per log, the extensions fitted beside the structure
    singular_values: tuple[float, ...]
    determined: tuple[Mapping[str, float], ...]  # the scaled combinations the data determine
    equivalence_classes: tuple[tuple[str, ...], ...]
    separating_advice: Mapping[str, str]
    vehicle: VehicleConfig  # the vehicle file with the MAP structure (from one log, carrying its scales and offsets)
    fit: FitResult
    # per-log effects the structure explains jointly (`explained_by_structure`): name → (R, coefficients)
    explained_effects: Mapping[str, tuple[float, tuple[str, ...]]] = field(default_factory=dict)
    uncertainty: CoefficientUncertainty | None = None  # of ``estimates``, for the identified vehicle file
    envelope: FlightEnvelope | None = None  # where the fitted windows flew, for the identified vehicle file


@dataclass(frozen=True)
class Posterior:
    """The Laplace posterior in prior-scaled units (unit residual variance) and the SVD of the data's
    Jacobian there."""

    information: np.ndarray  # JₛᵀJₛ + I
    covariance: np.ndarray
    singular: np.ndarray
    vt: np.ndarray  # right singular vectors (rows)

    @property
    def correlation(self) -> np.ndarray:
        sd = np.sqrt(np.diag(self.covariance))
        return self.covariance / np.outer(sd, sd)

    def multiple_correlation(self, held: int) -> np.ndarray:
        """R of each parameter from index ``held`` on with the first ``held`` (the structure), the others free:
        R² = 1 − Var(θᵢ | the first held fixed) / Var(θᵢ)."""
        conditional = np.diag(np.linalg.inv(self.information[held:, held:]))
        return np.sqrt(np.clip(1.0 - conditional / np.diag(self.covariance)[held:], 0.0, 1.0))


def _posterior(jacobian: np.ndarray, data_rows: int, prior_sd: np.ndarray) -> Posterior:
    scaled = jacobian[:data_rows] * prior_sd[None, :]
    _, singular, vt = np.linalg.svd(scaled, full_matrices=False)
    information = scaled.T @ scaled + np.eye(prior_sd.size)
    return Posterior(information, np.linalg.inv(information), singular, vt)


def _classes(names: Sequence[str], correlation: np.ndarray, threshold: float) -> list[tuple[str, ...]]:
    """Connected components of |posterior correlation| ≥ ``threshold`` with more than one member."""
    label = list(range(len(names)))
    for i in range(len(names)):
        for j in range(i + 1, len(names)):
            if abs(correlation[i, j]) >= threshold:
                old, new = label[j], label[i]
                label = [new if x == old else x for x in label]
    groups: dict[int, list[str]] = {}
    for name, group in zip(names, label):
        groups.setdefault(group, []).append(name)
    return [tuple(members) for members in groups.values() if len(members) > 1]


def explained_by_structure(names: Sequence[str], posterior: Posterior, structure_count: int, threshold: float,
                           members: int) -> dict[str, tuple[float, tuple[str, ...]]]:
    """The per-log parameters (``names`` from ``structure_count`` on) whose multiple correlation with the
    structural ones (the first ``structure_count``) reaches ``threshold``: name → (R, the ``members``
    structural coefficients most correlated with it)."""
    correlation = posterior.correlation
    out = {}
    for k, r in enumerate(posterior.multiple_correlation(structure_count)):
        if r >= threshold:
            i = structure_count + k
            top = np.argsort(-np.abs(correlation[i, :structure_count]))[:members]
            out[names[i]] = (float(r), tuple(names[j] for j in top))
    return out


def _short(name: str) -> str:
    """A per-log parameter's extension name (``mission:elevator_offset`` → ``elevator_offset``)."""
    return name.rsplit(":", 1)[-1]


def _fit_with_restarts(problem: JointProblem, start: np.ndarray, settings: StructureFitSettings) -> FitResult:
    """The MAP fit from ``start``, started again from where it stops; a restart replaces it only where it lowers
    the cost by more than ``restart_gain``. Far from the minimum least_squares' trust region collapses and it
    stops early, and a restart gains by factors; near it, a restart only wanders along the directions the data
    do not determine."""
    # Many parameters, far from the start: the Jacobian dominates, and held directions would cost a second pass.
    def once(x: np.ndarray) -> FitResult:
        return fit(problem, x, starts=1, max_nfev=settings.max_nfev, xtol=settings.xtol, hold_projection=False)
    result = once(start)
    for _ in range(settings.max_restarts):
        again = once(result.values)
        if again.cost >= (1.0 - settings.restart_gain) * result.cost:
            break
        result = FitResult(again.names, again.values, again.cost, result.nfev + again.nfev, again.success)
    return result


def window_weights(residual: np.ndarray, rows: Sequence[slice], cap: float) -> np.ndarray:
    """Per window (``rows`` of ``residual``), the weight that brings its cost down to ``cap`` times the median
    window's where it is above that, else 1: a Huber-like bound at the window level, so that one window of a regime
    the model cannot fly (its fins stalled at a reversal) does not decide the structure for all the others."""
    costs = np.array([0.5 * float(np.sum(residual[r] ** 2)) for r in rows])
    ceiling = cap * float(np.median(costs))
    if ceiling <= 0.0:
        return np.ones(costs.size)
    return np.sqrt(ceiling / np.maximum(costs, ceiling))


def prior_draws(problem: JointProblem, settings: StructureFitSettings) -> list[np.ndarray]:
    """``settings.prior_draws`` starting points: the structure drawn from a scrambled Sobol sequence (fixed seed)
    uniformly within ``prior_draw_spread`` prior s.d. of the vehicle file's values, kept a step inside the
    bounds; the per-log effects at neutral."""
    if settings.prior_draws == 0:
        return []
    count = len(problem.structure_names)
    unit = qmc.Sobol(count, scramble=True, seed=0).random(settings.prior_draws)
    low, high = problem.lower[:count] + problem.steps[:count], problem.upper[:count] - problem.steps[:count]
    draws = []
    for u in unit:
        x = problem.neutral.copy()
        x[:count] = np.clip(problem.neutral[:count] + (2.0 * u - 1.0) * settings.prior_draw_spread
                            * problem.prior_sd[:count], low, high)
        draws.append(x)
    return draws


STALLED_START_PERCENTILE = 90.0
"""The percentile over windows of their |fin angle of attack| (each window's
`pipeline.diagnose.envelope.ANGLE_PERCENTILE`) where a stalled-fin start puts the stall: about a tenth of the
windows fly past it."""


PAST_STALL = ("fin_lift_kept_past_stall", "fin_lift_slope_past_stall")
"""The structure catalogue's fin lift past the stall (`pipeline.vehicle.model.fin_force`)."""


def with_stall_law_flown(structure: StructureSettings, angles: np.ndarray) -> StructureSettings:
    """``structure`` without the lift past the stall where no window flies past the catalogue's lowest stall
    (``angles``: each window's |fin angle of attack| [rad]): no sample could move it, so it stays the file's and
    costs the fit no Jacobian columns."""
    stall = next((c for c in structure.coefficients if c.name == "fin_stall_angle"), None)
    if stall is None or angles.max() > stall.lower:
        return structure
    return replace(structure, coefficients=tuple(c for c in structure.coefficients if c.name not in PAST_STALL))


def stalled_fin_start(problem: JointProblem, angles: np.ndarray, values: np.ndarray) -> np.ndarray | None:
    """``values`` with the fins stalled inside what the windows fly (``angles``: each window's |fin angle of
    attack| [rad], `pipeline.diagnose.envelope.window_flight`): the stall at their `STALLED_START_PERCENTILE`, all
    of the stall's lift kept past it. From a stall past every sample (the file's 30 deg) no sample moves the
    stall's Jacobian columns, and a fin that loses its lift at a lower stall moves the cost by a step, so no fit
    from there finds a stall the windows flew through. None where ``values`` already stall inside what the
    windows fly, or where the fit has no stall law (`with_stall_law_flown`)."""
    names = problem.structure_names
    if "fin_stall_angle" not in names or PAST_STALL[0] not in names:
        return None
    i, k = names.index("fin_stall_angle"), names.index(PAST_STALL[0])
    if values[i] < angles.max():
        return None
    x = values.copy()
    x[i] = np.clip(np.percentile(angles, STALLED_START_PERCENTILE), problem.lower[i] + problem.steps[i],
                   problem.upper[i] - problem.steps[i])
    x[k] = min(1.0, problem.upper[k] - problem.steps[k])
    return x


def _split(log: LogWindows, pieces: int) -> LogWindows:
    """Every window of ``log`` cut into ``pieces`` consecutive shorter ones."""
    length = log.length // pieces
    return LogWindows(log.data, np.sort(np.concatenate([log.starts + k * length for k in range(pieces)])), length)


@on_one_blas_thread
def identify_structure(vehicle: VehicleConfig, logs: Sequence[LogWindows], settings: CalibrationSettings,
                       structure: StructureSettings) -> StructureIdentification:
    """MAP fit of the structural coefficients shared by ``logs`` (see the module docstring).

    From the vehicle file's values, the full windows' cost has local minima: a simulation that starts far
    from the data strays from it over a window, and the fit can settle where strayed windows stop pulling.
    So the fit runs from there and also from a fit on the same windows cut into ``fit.split_windows`` pieces
    each (shorter multiple-shooting segments stay near the data), and keeps the lower MAP cost on the full
    windows. On second-plant missions the split start ended at cost 8.8e4 against 3.4e5, and 3.5e4 against
    1.6e7; where the direct one was lower (4.7e4 against 5.8e4) it is kept. Both can still stop where the fit
    pulled coefficients to their bounds, so from one log it also starts from ``fit.prior_draws`` structures drawn
    about the file's (`prior_draws`), each through the split windows: on a 2 h second-plant mission with its CTD,
    4.2e5 from the file's values (M_uw near a bound, held out 0.67 deg) and 2.88e4 from the first draw (0.25 deg).
    Several logs given together are not started from draws: each would cost one more joint fit. Of the starts
    fitted on the split windows, only the ``fit.refined_starts`` lowest in MAP cost on the full windows are fitted
    on them, the dearer fit (what that gained and cost: ``configs/structure.yaml``).

    No fit from the file's fins (robsFins.m: a stall at 30 deg, no lift past it) finds a stall the windows flew
    through (`stalled_fin_start`). So where they fly past the catalogue's lowest stall, the file's structure with
    the fins stalled among them is one more start, through the split windows and then on the full ones whatever its
    cost there, and every fit on the full windows from the split-window fits, and the best fit if it is none of
    them, is fitted again with its fins stalled there unless it already stalls among them, where at most
    ``fit.stalled_starts_max_logs`` logs are fitted together. Seed 2043's one sweep reference of `bench seeds`
    (--references 1 --buoyancy-sweep) shows why every such fit: its best fit, stalled from the file's structure, sat
    at a MAP cost of 6.15e5 with the fins 0.81 m aft, a lift slope of 7.6 and Z_ww -2310 (held out 3.01x its floor,
    and the twenty missions diagnosed on it named 1 of 10 effects), while the one of those fits with its fins 1.12 m
    aft, not stalled (8.76e5), stalled reached 3.24e4 (1.16x; the missions 10 of 10), which only a start at the
    plant's own values reached otherwise. On four 1 h second-plant logs flown slow through a buoyancy sweep, the
    plant's LiftDrag fins stalling at 0.101, 0.120, 0.120 and 0.130 rad and keeping their lift (the stall test of
    `tests/diagnose`, LRAUV_TEST_SEED 20261213 to 20261216), the stall came out 0.088, 0.128, 0.113 and 0.126 rad with
    1.02, 0.93, 1.03 and 1.04 of the lift kept (with the best fit alone stalled the fourth was 0.176 rad, 0.61 kept);
    from seed 2031's two sweep references, whose plant stalls at 0.17 rad, keeps all its lift and loses it at
    1.1 /rad, 0.200 rad [0.189, 0.211] with 0.72 [0.59, 0.85] kept, falling at 0.76 /rad [0, 1.88].

    At the best fit a window costing more than ``fit.window_cost_cap`` times the median window is weighted down
    to that (`window_weights`) and the fit continued from there; the posterior, the jackknife and the sensor steps
    are those of the weighted problem, the held-out figures are not weighted. Seed 2043's two references of
    `bench seeds --references 2 --buoyancy-sweep` held out 2.08 and 2.40x their floor unweighted, one window at the
    fins' stall holding 97 % of one log's cost, and 1.45 and 1.25x weighted.

    The logs' pitch-damping and lift-slope scales, x_G offsets, elevator lags and buoyancy offsets, averaged over
    the logs, are carried into M_q|q|, dCL, x_G,fixed, the elevator delay and ρ (`coefficients_absorbing`). From one
    log the log sees only their products and sums, and the fit may have split them anyhow (dCL 9.04 with a
    lift-slope scale 0.52 on a second-plant mission); without them the catalogue afterwards started from a model
    the fit never flew and ended 1.30 deg off where the structural fit held out 0.25 deg. From several, what their
    effects share is the vehicle's as much as the coefficient is, and the data cannot tell them apart: the prior
    splits it, and what it leaves in the effects the file would lose. From two effect-free 2 h second-plant
    references flown with a buoyancy sweep, without it, the effect-free missions diagnosed on their file each
    named a buoyancy offset (-0.08 to -0.13 kg: ρ's prior, 0.43 kg of buoyancy, is tighter than the effects' 0.7
    kg). Those estimates and intervals are the carried ones.
    """
    angles = np.concatenate([window_flight(log.data, vehicle, log.starts, log.length)[1] for log in logs])
    structure = with_stall_law_flown(structure, angles)
    problem = JointProblem(vehicle, logs, settings, structure)
    result = _fit_with_restarts(problem, problem.neutral, structure.fit)
    burn_in = max(int(round(settings.windows.burn_in_s / log.data.controls.dt)) for log in logs)
    splits = [JointProblem(vehicle, [_split(log, pieces) for log in logs], settings, structure)
              for pieces in structure.fit.split_windows
              if min(log.length for log in logs) // pieces >= 2 * burn_in]  # else too little of a piece is scored
    starts = [(split, split.neutral) for split in splits]
    if len(logs) == 1:  # several logs cost a joint fit per draw (12 one-hour logs: about 4 CPU minutes each)
        starts += [(splits[0] if splits else problem, x) for x in prior_draws(problem, structure.fit)]
    first_fits = [_fit_with_restarts(first, start, structure.fit).values for first, start in starts]
    full_cost = [float(0.5 * np.sum(problem.residual(x) ** 2)) for x in first_fits]
    refined = list(np.argsort(full_cost, kind="stable")[:structure.fit.refined_starts])
    stall_starts = len(logs) <= structure.fit.stalled_starts_max_logs  # each costs a joint fit, as a draw does
    stalled = stalled_fin_start(problem, angles, problem.neutral) if stall_starts else None
    if stalled is not None:  # a start of another kind: refined whatever its cost on the split windows
        first_fits.append(_fit_with_restarts(splits[0] if splits else problem, stalled, structure.fit).values)
        refined.append(len(first_fits) - 1)
    refits = [_fit_with_restarts(problem, first_fits[k], structure.fit) for k in refined]
    result = min([result, *refits], key=lambda r: r.cost)
    probed = refits if any(result is r for r in refits) else [result, *refits]
    for candidate in probed:  # a poor fit of good fins can stall into the best, a good fit of poor fins not
        stalled = stalled_fin_start(problem, angles, candidate.values) if stall_starts else None
        if stalled is not None:
            probe = _fit_with_restarts(problem, stalled, structure.fit)
            result = probe if probe.cost < result.cost else result
    weights = window_weights(problem.residual(result.values), problem.rows, structure.fit.window_cost_cap)
    if (weights < 1.0).any():
        problem.weigh_windows(weights)
        result = _fit_with_restarts(problem, result.values, structure.fit)
    residual, jacobian = problem.residual_and_jacobian(result.values)
    posterior = _posterior(jacobian, problem.data_rows, problem.prior_sd)
    correlation = posterior.correlation
    steps = lowo_steps(jacobian, residual, problem.rows, result.values, problem.lower, problem.upper)
    s = len(structure.coefficients)
    effects = {log.data.mission: dict(zip(EXTENSION_NAMES, map(float, result.values[s + k * len(EXTENSION_NAMES):
                                                                             s + (k + 1) * len(EXTENSION_NAMES)])))
               for k, log in enumerate(logs)}
    # Each identified value as the fit's values give it, carrying the logs' mean effects: its interval and the
    # file's covariance are those of that value (a product or sum the logs determine), not of the coefficient alone.
    names = problem.structure_names + tuple(n for n in CARRIED_BY if n not in problem.structure_names)
    # A pitch-sensor bias is common to all of a log's windows, so no jackknife sees it: each log's, one s.d.
    # (the sensor tolerance the selection takes too), moves the identified trim by one Gauss–Newton step.
    bias = math.radians(settings.selection.pitch_sensor_sd_deg)
    sensor_steps = []
    for k, log in enumerate(logs):
        rows, moved = problem.recorded_as(result.values, k, replace(log.data,
                                                                    pitch_sensor_bias=log.data.pitch_sensor_bias + bias))
        change = np.zeros_like(residual)
        change[rows] = moved - residual[rows]
        sensor_steps.append(gauss_newton_shift(jacobian, change))
    values, replicates, laplace, sensor, covariance = _identified_values(
        vehicle, problem, names, result.values, result.values + steps, posterior, np.array(sensor_steps))
    # the fitted value behind each identified one: a coefficient's own, or the logs' mean of the effect it carries
    # (in the first log's place, whose bounds and prior every log's share)
    mean_effects = _mean_effects(result.values, s)
    behind = result.values.copy()
    behind[s:s + len(EXTENSION_NAMES)] = list(mean_effects.values())
    at_bound = estimates_at_bound(problem, behind)
    estimates = []
    for i, name in enumerate(names):
        j = i if i < s else s + EXTENSION_NAMES.index(CARRIED_BY[name])
        # a carried coefficient that is not fitted itself (the elevator delay) is the file's value plus the
        # effect, with the effect's bounds and prior moved by the file's value
        shift = 0.0 if i < s else float(values[i] - behind[j])
        high = jackknife_interval(replicates[:, i], float(values[i]))[1]
        half = math.hypot(max(high - float(values[i]), 1.96 * math.sqrt(max(float(laplace[i, i]), 0.0))),
                          1.96 * math.sqrt(float(sensor[i, i])))
        low, high = float(values[i]) - half, float(values[i]) + half
        lower, upper = float(problem.lower[j]) + shift, float(problem.upper[j]) + shift
        if i < s and name in CARRIED_BY:
            # the catalogue bounds the fitted coefficient; the value that carries the logs' mean effect (a lift slope
            # fitted at 11.5 times a scale of 1.15) is bounded where the carry takes those bounds, not clipped there
            lower, upper = sorted(_carried(vehicle, name, bound, mean_effects) for bound in (lower, upper))
        # an estimate resting at its prior's centre on a bound (no lag; no lift past the stall, as the file says) is
        # where the data left it, not where they pushed it
        resting = abs(float(behind[j]) - float(problem.neutral[j])) <= float(problem.steps[j])
        estimates.append(StructureEstimate(name, float(values[i]), vehicle.units.get(name, ""),
                                           (max(low, lower), min(high, upper)),
                                           (float(problem.neutral[j]) + shift, float(problem.prior_sd[j])),
                                           bool(low < lower or high > upper), bool(at_bound[j] and not resting)))
    determined = tuple({name: float(weight) for name, weight in zip(problem.names, row) if abs(weight) >= 0.2}
                       for value, row in zip(posterior.singular, posterior.vt)
                       if value >= structure.identifiability.determined_ratio)
    threshold = structure.identifiability.equivalence_correlation
    classes = [c for c in _classes(problem.names, correlation, threshold)
               if any(name in problem.structure_names for name in c)]
    explained = explained_by_structure(problem.names, posterior, s, threshold,
                                       structure.identifiability.explained_effect_members)
    advice = {" ~ ".join(c): "; ".join(dict.fromkeys(structure.separating_data.get(_short(n), "more varied manoeuvres")
                                                     for n in c)) for c in classes}
    identified = vehicle.replace(**{e.name: e.estimate for e in estimates})
    uncertainty = CoefficientUncertainty(names, covariance)
    missions = tuple(log.data.mission for log in logs)
    envelope = envelope_of([(log.data, log.starts, log.length) for log in logs], identified,
                           f"the {sum(log.starts.size for log in logs)} windows of {', '.join(missions)} the structure "
                           "was fitted on")
    return StructureIdentification(missions, tuple(estimates), effects,
                                   tuple(map(float, posterior.singular)), determined, tuple(classes), advice, identified, result,
                                   explained, uncertainty, envelope)


def _mean_effects(values: np.ndarray, structure_count: int) -> dict[str, float]:
    """Each extension averaged over the logs, from a joint parameter vector (`JointProblem`)."""
    means = values[structure_count:].reshape(-1, len(EXTENSION_NAMES)).mean(axis=0)
    return dict(zip(EXTENSION_NAMES, map(float, means)))


def _carried(vehicle: VehicleConfig, name: str, value: float, effects: Mapping[str, float]) -> float:
    """Coefficient ``name`` at ``value`` [SI] as it carries ``effects`` (`coefficients_absorbing`)."""
    return coefficients_absorbing(vehicle.replace(**{name: value}).coefficients, effects)[name]


def _identified_values(vehicle: VehicleConfig, problem: JointProblem, names: Sequence[str], values: np.ndarray,
                       replicates: np.ndarray, posterior: Posterior, sensor_steps: np.ndarray) -> tuple[np.ndarray, ...]:
    """The identified values of ``names`` at the fit's ``values``, at each of its jackknife ``replicates`` (the fit
    without each window), the Laplace posterior's covariance and that of the logs' pitch-sensor biases (one
    ``sensor_steps`` row per log: the shift of ``values`` one s.d. of its bias makes) mapped to them, and their
    covariance [SI]: the jackknife's plus the Laplace posterior's plus the sensors'.
    A coefficient carries its effect averaged over the logs (`coefficients_absorbing`), so a product or sum the
    logs determine keeps its small variance even where each term alone is known only to its prior. As each
    interval takes the larger of the two half-widths, the covariance errs wide, by at most √2 in s.d."""
    s = len(problem.structure_names)

    def identified(x: np.ndarray) -> np.ndarray:
        out = dict(zip(problem.structure_names, map(float, x[:s])))
        out.update(coefficients_absorbing(vehicle.replace(**out).coefficients, _mean_effects(x, s)))
        return np.array([out[n] for n in names])

    at = identified(values)
    mapping = np.column_stack([(identified(values + np.eye(values.size)[j] * problem.steps[j]) - at) / problem.steps[j]
                               for j in range(values.size)])
    laplace = mapping @ (posterior.covariance * np.outer(problem.prior_sd, problem.prior_sd)) @ mapping.T
    shifts = sensor_steps @ mapping.T
    sensor = shifts.T @ shifts
    mapped = np.array([identified(r) for r in replicates])
    w = mapped.shape[0]
    centred = mapped - mapped.mean(axis=0)
    covariance = laplace + sensor + (w - 1) / w * centred.T @ centred
    return at, mapped, laplace, sensor, 0.5 * (covariance + covariance.T)


def write_identified_vehicle(identification: StructureIdentification, base: VehicleConfig, path: Path) -> Path:
    """Save the identified model as a vehicle file with ``base:`` the file it was identified from; every
    value names the logs and its 95 % interval. `pipeline.vehicle.config.load_vehicle_config` reads it."""
    logs = ", ".join(identification.logs)
    coefficients = {}
    for e in identification.estimates:
        coefficients[e.name] = {"value": e.estimate, "unit": e.unit,
                                "source": f"identified from {logs}: MAP estimate, 95 % interval "
                                          f"[{e.ci95[0]:.6g}, {e.ci95[1]:.6g}]"
                                          f"{' (clipped at a bound)' if e.ci95_clipped else ''}, prior "
                                          f"{e.prior[0]:.6g} +/- {e.prior[1]:.6g}"}
    base_file = base.files[-1]
    document = {"name": base.name, "description": f"{base.name} with its structure identified from {logs}",
                "base": os.path.relpath(base_file.resolve(), path.parent.resolve()), "coefficients": coefficients}
    if identification.uncertainty is not None:
        document["covariance"] = identification.uncertainty.as_yaml()
    if identification.envelope is not None:
        document["envelope"] = identification.envelope.as_yaml()
    with atomic_path(path) as tmp:
        tmp.write_text(yaml.safe_dump(document, sort_keys=False))
    return path


__all__ = ["JointProblem", "LogWindows", "StructureEstimate", "StructureIdentification", "identify_structure",
           "write_identified_vehicle"]

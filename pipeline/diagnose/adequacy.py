"""Is the calibrated model adequate for this log? The evidence and the verdict.

A diagnosis names causes from a catalogue; that is meaningful only if the catalogue, fitted, explains the
data. Four checks, each on data the fit did not see or on the fit's own honesty (the residual checks of
system identification toolboxes, L. Ljung, *System Identification: Theory for the User*, 2nd ed., 1999, §16.6):

- whiteness of the held-out pitch residual: the Ljung–Box statistic Q = n(n+2) Σₖ ρₖ²/(n−k) over
  ``ljung_box_lags`` lags of each held-out window (Ljung & Box 1978). Open-loop output-error residuals are
  autocorrelated even for a correct model (smoothed forced speed, initial states, sub-sample controls),
  so the p-value from χ² is reported but the threshold is on Q per lag, calibrated on synthesised missions
  whose model is correct (``configs/structure.yaml``, with the evidence);
- held-out pitch RMSE against the log's own noise floor: the pitch noise estimated from its second
  differences (`pipeline.calibrate.mission_data`) with the logged speed's noise propagated
  (`floor_with_speed`): the speed is forced, so its noise moves the simulated pitch of a correct model;
- estimates at a bound: the catalogue has run out of room;
- cross-validated against in-sample pitch RMSE of the fitted windows: a model the windows disagree on.

Verdicts: ``adequate`` (the vehicle file's model, calibrated, passes), ``structure identified`` (it did
not, and the model with its structure identified does), ``inadequate`` (neither does).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
import numpy as np
from scipy import stats

from pipeline.calibrate import WindowProblem
from pipeline.diagnose.analysis import WindowResiduals, window_residuals
from pipeline.diagnose.selection import CrossValidation
from pipeline.mission_data import MissionData, smooth_forced_speed, with_speed_offset
from pipeline.structure_settings import AdequacySettings

ADEQUATE, STRUCTURE_IDENTIFIED, INADEQUATE = "adequate", "structure identified", "inadequate"


def ljung_box(residual: np.ndarray, lags: int) -> tuple[float, float]:
    """Ljung–Box Q and its χ²(``lags``) p-value of one residual series (Ljung & Box 1978, Eq. 2.3)."""
    n = residual.size
    x = residual - residual.mean()
    denominator = float(x @ x)
    if n <= lags + 1 or denominator == 0.0:
        return 0.0, 1.0
    rho = np.array([float(x[k:] @ x[:-k]) / denominator for k in range(1, lags + 1)])
    q = n * (n + 2) * float(np.sum(rho ** 2 / (n - np.arange(1, lags + 1))))
    return q, float(stats.chi2.sf(q, lags))


def floor_with_speed(problem: WindowProblem, values: np.ndarray, nominal: WindowResiduals, draws: int) -> float:
    """The held-out pitch RMSE [rad] a correct model would leave on these windows: the pitch noise and the
    pitch error that the logged speed's noise makes through the forced speed, root-sum-squared.

    The second is the errors-in-variables part of the floor, found by propagation (Monte Carlo): ``draws``
    realisations of white noise of the log's speed noise (``data.noise_speed``), smoothed as the forced speed
    is (`pipeline.mission_data.smooth_forced_speed`), are added to the forced speed and its thrust, and the RMS
    change of the windows' pitch residual from ``nominal`` (`window_residuals` of ``problem``, held-out windows
    with every extension named, at ``values``; free initial states as fitted) is taken. The draws come from a fixed generator, so one log always
    gets one floor. On three first-plant missions diagnosed with the model that flew them, the held-out RMSE was
    0.98-1.22 times this floor and 4.7-7.3 times the pitch noise alone (speed noise 0.1 m/s at 2.5 Hz, smoothed
    over 10 s); with that noise left out of the synthesis, 1.2-2.2 times the pitch noise."""
    data, vehicle = problem.data, problem.vehicle
    if data.noise_speed <= 0.0 or draws <= 0 or not problem.windows:
        return data.noise_pitch
    rng = np.random.default_rng(0)
    changes = []
    for _ in range(draws):
        offset = smooth_forced_speed(rng.normal(0.0, data.noise_speed, data.measured.shape[0]), problem.settings,
                                     data.controls.dt)
        perturbed = with_speed_offset(data, vehicle, offset)
        again = WindowProblem(vehicle, perturbed, problem.starts, problem.length, problem.extension_names,
                              problem.settings, base=problem.base, coefficients=problem.coefficients)
        changes.append(float(np.mean((window_residuals(again, values).pitch - nominal.pitch) ** 2)))
    return math.sqrt(data.noise_pitch ** 2 + float(np.mean(changes)))


@dataclass(frozen=True)
class AdequacyEvidence:
    """What the verdict rests on (units in the names; Q per lag is Q / lags, median over held-out windows).

    The RMSE check is on ``floor_with_speed_deg`` (`floor_with_speed`); the pitch noise floor alone is
    reported beside it."""

    ljung_box_p: float
    ljung_box_q_per_lag: float
    heldout_pitch_rmse_deg: float
    noise_floor_deg: float
    at_bound: tuple[str, ...]
    cv_pitch_rmse_deg: float
    in_sample_pitch_rmse_deg: float
    floor_with_speed_deg: float
    speed_noise_m_s: float

    @property
    def rmse_to_noise(self) -> float:
        return self.heldout_pitch_rmse_deg / self.noise_floor_deg

    @property
    def rmse_to_floor_with_speed(self) -> float:
        return self.heldout_pitch_rmse_deg / self.floor_with_speed_deg

    @property
    def cv_to_in_sample(self) -> float:
        return self.cv_pitch_rmse_deg / self.in_sample_pitch_rmse_deg if self.in_sample_pitch_rmse_deg > 0 else 1.0

    def failures(self, thresholds: AdequacySettings) -> tuple[str, ...]:
        """The checks this evidence fails, in words."""
        failed = []
        if self.ljung_box_q_per_lag > thresholds.max_ljung_box_q_per_lag:
            failed.append(f"held-out residual not white (Ljung-Box Q per lag {self.ljung_box_q_per_lag:.1f} > "
                          f"{thresholds.max_ljung_box_q_per_lag:g})")
        if self.rmse_to_floor_with_speed > thresholds.max_rmse_to_floor_with_speed:
            failed.append(f"held-out pitch RMSE {self.heldout_pitch_rmse_deg:.3g} deg is "
                          f"{self.rmse_to_floor_with_speed:.1f}x the log's noise floor of {self.floor_with_speed_deg:.3g}"
                          f" deg (pitch and speed noise; > {thresholds.max_rmse_to_floor_with_speed:g}x)")
        if self.at_bound:
            failed.append(f"estimates at a bound: {', '.join(self.at_bound)}")
        if self.cv_to_in_sample > thresholds.max_cv_to_in_sample:
            failed.append(f"cross-validated RMSE {self.cv_to_in_sample:.2f}x the in-sample one "
                          f"(> {thresholds.max_cv_to_in_sample:g}x)")
        return tuple(failed)

    def as_json(self) -> dict:
        return {"ljung_box_p": self.ljung_box_p, "ljung_box_q_per_lag": self.ljung_box_q_per_lag,
                "heldout_pitch_rmse_deg": self.heldout_pitch_rmse_deg, "noise_floor_deg": self.noise_floor_deg,
                "rmse_to_noise": self.rmse_to_noise, "noise_floor_with_speed_deg": self.floor_with_speed_deg,
                "rmse_to_floor_with_speed": self.rmse_to_floor_with_speed,
                "speed_noise_m_s": self.speed_noise_m_s, "at_bound": list(self.at_bound),
                "cv_pitch_rmse_deg": self.cv_pitch_rmse_deg, "in_sample_pitch_rmse_deg": self.in_sample_pitch_rmse_deg,
                "cv_to_in_sample": self.cv_to_in_sample}


def adequacy_evidence(heldout: WindowResiduals, data: MissionData, floor: float, cv: CrossValidation,
                      at_bound: tuple[str, ...], lags: int) -> AdequacyEvidence:
    """The evidence from a calibrated model's held-out residuals and its fit's cross-validation.

    ``data`` gives the log's pitch noise floor and speed noise, ``floor`` [rad] is the floor with the speed's
    noise (`floor_with_speed`).
    """
    tests = [ljung_box(r, lags) for r in heldout.pitch]
    q = float(np.median([t[0] for t in tests])) / lags if tests else 0.0
    p = float(np.median([t[1] for t in tests])) if tests else 1.0
    return AdequacyEvidence(p, q, heldout.pitch_rmse_deg, math.degrees(data.noise_pitch), at_bound,
                            cv.pitch_rmse_deg, cv.in_sample_pitch_rmse_deg, math.degrees(floor), data.noise_speed)


@dataclass(frozen=True)
class Adequacy:
    """The verdict with its evidence: that of the model the diagnosis ends with, and, when the structure was
    identified, that of the vehicle file's model before it."""

    verdict: str
    evidence: AdequacyEvidence
    failed: tuple[str, ...]
    before_structure: AdequacyEvidence | None = None
    failed_before_structure: tuple[str, ...] = ()
    before_structure_basis: str = ""  # how the file's model was calibrated for that evidence

    def sentence(self) -> str:
        if self.verdict == ADEQUATE:
            return ("The vehicle file's model, calibrated, is adequate for this log: the held-out residual is as "
                    "white and as small as a correct model's, and no estimate is at a bound.")
        before = "; ".join(self.failed_before_structure)
        if self.verdict == STRUCTURE_IDENTIFIED:
            return (f"The vehicle file's model does not describe this vehicle ({before}); with its structure "
                    "identified from the data it does, and the causes below are on that model.")
        return (f"The model does not describe this vehicle ({'; '.join(self.failed)})"
                + (f", not even with its structure identified (before: {before})" if self.before_structure else "")
                + ": the causes below are the catalogue's best account, not a diagnosis.")

    def as_json(self) -> dict:
        out = {"verdict": self.verdict, "evidence": self.evidence.as_json(), "failed": list(self.failed)}
        if self.before_structure is not None:
            out["evidence_before_structure"] = self.before_structure.as_json()
            out["failed_before_structure"] = list(self.failed_before_structure)
            out["before_structure_basis"] = self.before_structure_basis
        return out

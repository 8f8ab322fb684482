"""Calibration and diagnosis of one mission: show what the simulation gets wrong, name the cause, extend
the model, measure the gain.

`diagnose_mission` runs the five steps on a mission's tables:

1. baseline residuals against the regressors that tell the causes apart (`analysis`);
2. greedy forward selection over the catalogue of extensions, scored by leave-one-window-out
   cross-validation with a stopping rule (`selection`);
3. identifiability: causes that this mission's data cannot separate form equivalence classes;
4. the selected extensions become the mission's calibrated model (`Diagnosis.calibration`);
5. the gain on held-out windows, which neither the fit nor the selection saw.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np

from pipeline.archive.grid import MissionTables
from pipeline.calibrate import WindowProblem, select_windows
from pipeline.calibration import CalibratedCause, Calibration
from pipeline.calibration_settings import CalibrationSettings
from pipeline.diagnose.analysis import WindowResiduals, independence, window_residuals
from pipeline.diagnose.selection import Cause, SelectionStep, forward_selection
from pipeline.mission_data import mission_data
from pipeline.vehicle.config import VehicleConfig
from pipeline.vehicle.extensions import EXTENSION_NAMES, NEUTRAL, ModelExtensions


@dataclass(frozen=True)
class Diagnosis:
    """Everything the diagnosis found for one mission (see `as_json` for the output contract)."""

    mission: str
    vehicle: VehicleConfig
    fit_windows: int
    heldout_windows: int
    rejected: Mapping[str, int]
    baseline_residuals: WindowResiduals
    causes: tuple[Cause, ...]
    steps: tuple[SelectionStep, ...]
    equivalence_classes: tuple[tuple[str, ...], ...]
    separating_advice: Mapping[str, str]
    extensions: ModelExtensions
    heldout_before: WindowResiduals
    heldout_after: WindowResiduals
    correlations: Mapping[str, float] = field(default_factory=dict)

    def calibration(self, *, code_version: str) -> Calibration:
        """The mission's calibrated model: every extension's value and the named causes' intervals."""
        causes = tuple(CalibratedCause(c.name, c.ci95) for c in self.causes)
        return Calibration.create(self.mission, self.vehicle, self.extensions, causes, code_version=code_version)

    @property
    def baseline_bias_deg(self) -> float:
        return self.baseline_residuals.pitch_bias_deg

    def as_json(self) -> dict[str, Any]:
        before, after = self.heldout_before, self.heldout_after
        return {
            "mission": self.mission,
            "windows_used": self.fit_windows + self.heldout_windows,
            "baseline": {"pitch_rmse_deg": self.baseline_residuals.pitch_rmse_deg,
                         "depth_rate_rmse_m_s": self.baseline_residuals.depth_rate_rmse},
            "causes": [c.as_json() for c in self.causes],
            "equivalence_classes": [list(members) for members in self.equivalence_classes],
            "parameters": self.extensions.in_units(),
            "heldout": {"windows": self.heldout_windows,
                        "pitch_rmse_deg_before": before.pitch_rmse_deg, "pitch_rmse_deg_after": after.pitch_rmse_deg,
                        "max_abs_error_deg_before": before.pitch_max_abs_deg,
                        "max_abs_error_deg_after": after.pitch_max_abs_deg,
                        "independence_before": independence(before), "independence_after": independence(after)},
        }


def _values(problem: WindowProblem, extensions: ModelExtensions) -> np.ndarray:
    return np.array([getattr(extensions, n) for n in problem.names], dtype=float)


def diagnose_mission(tables: MissionTables, vehicle: VehicleConfig, settings: CalibrationSettings) -> Diagnosis:
    """Calibrate and diagnose one mission from its state and control tables."""
    data = mission_data(tables, vehicle, settings)
    windows = select_windows(data, settings)
    selection = forward_selection(vehicle, data, windows.fit_starts, windows.length, settings)
    final = selection.final.fit.extensions()
    # Residuals are evaluated with every extension as a named input, so both models share one problem.
    evaluate = lambda starts: WindowProblem(vehicle, data, starts, windows.length, EXTENSION_NAMES, settings)  # noqa: E731
    every = np.sort(np.concatenate([windows.fit_starts, windows.heldout_starts]))
    baseline_problem = evaluate(every)
    heldout_starts = windows.heldout_starts if windows.heldout_starts.size else windows.fit_starts
    heldout_problem = evaluate(heldout_starts)
    return Diagnosis(
        mission=data.mission, vehicle=vehicle, fit_windows=int(windows.fit_starts.size),
        heldout_windows=int(windows.heldout_starts.size), rejected=windows.rejected,
        baseline_residuals=window_residuals(baseline_problem, _values(baseline_problem, NEUTRAL)),
        causes=selection.causes, steps=selection.steps, equivalence_classes=selection.equivalence_classes,
        separating_advice=selection.separating_advice, extensions=final,
        heldout_before=window_residuals(heldout_problem, _values(heldout_problem, NEUTRAL)),
        heldout_after=window_residuals(heldout_problem, _values(heldout_problem, final)),
        correlations=selection.correlations,
    )


__all__ = ["Diagnosis", "diagnose_mission"]

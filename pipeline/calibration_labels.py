"""Do the labels change the calibration? The evaluation's check that the fault catalogue only scores.

Calibration reads no label (`pipeline.mission_data`): faulty flight is left out by its own residual
(`pipeline.calibrate.trim_windows`). For the comparison (``lrauv-fdd evaluate --compare-labels``) a mission with
catalogued faults is calibrated a second time with those samples ruled out, as calibration did when it read the
catalogue, and the two models are set side by side: the causes they name, their pitch RMSE on the same windows
(the labelled calibration's held-out windows, which hold no catalogued fault) and the fault/normal separation of
their residuals over the whole mission. A mission without catalogued faults is not calibrated again: with
nothing to rule out, the labelled calibration is the same computation.
"""
from __future__ import annotations

import math
from typing import Any, Mapping, Sequence

import numpy as np
import pandas as pd

from pipeline.calibrate import WindowProblem, WindowSelection
from pipeline.calibration import Calibration
from pipeline.calibration_settings import CalibrationSettings
from pipeline.diagnose import PreparedLog
from pipeline.diagnose.analysis import window_residuals
from pipeline.vehicle.config import VehicleConfig
from pipeline.vehicle.extensions import EXTENSION_NAMES


def residual_separation(frame: pd.DataFrame) -> dict[str, float]:
    """Mean |pitch residual| [deg] over the usable catalogued fault samples and the usable normal samples of a
    `pipeline.classify.residuals.mission_residuals` frame, and their ratio (NaN without fault samples)."""
    usable = frame["usable"].to_numpy(bool)
    fault = frame["fault"].to_numpy(bool)
    size = frame["pitch_residual_deg"].abs().to_numpy(float)
    faulty = float(size[usable & fault].mean()) if (usable & fault).any() else math.nan
    normal = float(size[usable & ~fault].mean())
    return {"fault_deg": faulty, "normal_deg": normal, "ratio": faulty / normal}


def heldout_pitch_rmse_deg(calibration: Calibration, vehicle: VehicleConfig, prepared: PreparedLog,
                           settings: CalibrationSettings) -> float:
    """Pitch RMSE [deg] of ``calibration``'s model (on the vehicle file ``vehicle``) on ``prepared``'s held-out
    windows, by the fit's residual definition (`pipeline.diagnose.analysis.window_residuals`); NaN without any."""
    windows = prepared.windows
    if not windows.heldout_starts.size:
        return math.nan
    problem = WindowProblem(calibration.vehicle_model(vehicle), prepared.data, windows.heldout_starts,
                            windows.length, EXTENSION_NAMES, settings)
    values = np.array([getattr(calibration.extensions, n) for n in EXTENSION_NAMES], dtype=float)
    return window_residuals(problem, values).pitch_rmse_deg


def samples_in_windows(mask: np.ndarray, windows: WindowSelection) -> int:
    """How many samples of ``mask`` (bool, one per sample) the fitted and held-out windows cover."""
    covered = np.zeros(mask.size, bool)
    for start in np.concatenate([windows.fit_starts, windows.heldout_starts]):
        covered[start:start + windows.length] = True
    return int((covered & mask).sum())


def mission_comparison(label_free: Calibration, labelled: Calibration, *, catalogued: np.ndarray,
                       windows_label_free: WindowSelection, usable: np.ndarray,
                       heldout_rmse_deg: tuple[float, float], heldout_windows: int,
                       separation: tuple[Mapping, Mapping]) -> dict[str, Any]:
    """One mission's comparison, label-free first in every pair: what each calibration names, its parameters
    (catalogue units), its held-out pitch RMSE on the labelled calibration's held-out windows and its residuals'
    fault/normal separation; how many catalogued fault samples the label-free windows still cover."""
    free, labels = (sorted(c.name for c in cal.causes) for cal in (label_free, labelled))
    return {
        "mission": label_free.mission,
        "catalogued_fault_samples": int(catalogued.sum()),
        "fault_samples_in_label_free_windows": samples_in_windows(catalogued, windows_label_free),
        "fault_samples_in_usable_flight": int((catalogued & usable).sum()),
        "causes": {"label_free": free, "labelled": labels},
        "same_causes": free == labels,
        "parameters": {"label_free": label_free.extensions.in_units(), "labelled": labelled.extensions.in_units()},
        "heldout_windows": heldout_windows,
        "heldout_pitch_rmse_deg": {"label_free": heldout_rmse_deg[0], "labelled": heldout_rmse_deg[1]},
        "heldout_rmse_change_deg": heldout_rmse_deg[0] - heldout_rmse_deg[1],
        "residual_separation": {"label_free": dict(separation[0]), "labelled": dict(separation[1])},
        "versions": {"label_free": label_free.version, "labelled": labelled.version},
    }


def comparison_summary(compared: Sequence[dict[str, Any]], without_faults: Sequence[str]) -> dict[str, Any]:
    """The evaluation's ``calibration_labels`` section: missions compared, how many name the same causes with
    and without labels, the largest |held-out RMSE change| [deg] and the smallest ratio of label-free to
    labelled fault/normal separation, then every mission's comparison."""
    changes = [abs(c["heldout_rmse_change_deg"]) for c in compared if math.isfinite(c["heldout_rmse_change_deg"])]
    ratios = [c["residual_separation"]["label_free"]["ratio"] / c["residual_separation"]["labelled"]["ratio"]
              for c in compared]
    ratios = [r for r in ratios if math.isfinite(r)]
    return {
        "missions": len(compared),
        "same_causes": sum(c["same_causes"] for c in compared),
        "max_heldout_rmse_change_deg": max(changes) if changes else math.nan,
        "min_separation_ratio": min(ratios) if ratios else math.nan,
        "without_catalogued_faults": sorted(without_faults),
        "per_mission": list(compared),
    }

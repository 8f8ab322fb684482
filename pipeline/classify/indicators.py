"""Fault indicators from residual frames, and the pooled training set of all missions (§3.1–3.3)."""
from __future__ import annotations

from typing import Sequence

import numpy as np
import pandas as pd

from pipeline.archive.store import METADATA_NAME
from pipeline.classify.residuals import RESIDUAL_MEANINGS, RESIDUAL_UNITS
from pipeline.classify.settings import ClassifierSettings, ClassifyError, IndicatorSpec

LABEL_COLUMNS = ("mission", "time", "fault", "fault_kind", "episode")
SIGNATURE_COLUMNS = ("pitch_prediction_error_deg", "depth_rate_prediction_error_m_s", "elevator_deg",
                     "elevator_servo_residual_deg", "mass_position_servo_residual_mm")
"""Residual-frame columns that fault isolation reads (`pipeline.classify.isolation`), carried when present."""

def _abs_from_median(values: np.ndarray) -> np.ndarray:
    """|x − median x| over one mission's usable samples: the residual beyond the mission's own static offset.

    A calibration on 60 s windows can miss a static pitch offset that a simulation running for minutes shows: on the
    second-plant test archive (``tests/classify``), five of twelve missions flew 2.0-2.9 deg off their residual
    simulation in normal flight, the others 0.1-0.5 deg; over the calibration windows of one of the five the
    offset was -0.04 deg, in its residual simulation -2.45 deg. An offset held through the whole mission is a
    trim the calibration missed, not a fault; a fault that lasts less than half the mission does not move the
    median."""
    return np.abs(values - np.median(values)) if values.size else values


_TRANSFORMS = {
    "identity": lambda values: values,
    "negate": lambda values: -values,
    "abs": np.abs,
    "abs_from_median": _abs_from_median,
}
_TRANSFORM_WORDS = {"identity": "{}", "negate": "minus ({})", "abs": "|{}|",
                    "abs_from_median": "|{} minus its median over the mission|"}


def indicator_meaning(spec: IndicatorSpec) -> str:
    """What an indicator is, from the meaning of its residual column (`RESIDUAL_MEANINGS`) and its transform."""
    return _TRANSFORM_WORDS[spec.transform].format(RESIDUAL_MEANINGS[spec.column])


def training_set_columns(settings: ClassifierSettings) -> tuple[dict[str, str], dict[str, str]]:
    """Units and meanings of the columns of `training_set`: the indicators (in the unit of their residual
    column), then the label and signature columns as the residual frame has them."""
    units = {name: RESIDUAL_UNITS[spec.column] for name, spec in settings.indicators.items()}
    meanings = {name: indicator_meaning(spec) for name, spec in settings.indicators.items()}
    for column in LABEL_COLUMNS + SIGNATURE_COLUMNS:
        units[column], meanings[column] = RESIDUAL_UNITS[column], RESIDUAL_MEANINGS[column]
    return units, meanings


def indicator_values(frame: pd.DataFrame, spec: IndicatorSpec) -> np.ndarray:
    """The indicator ``spec`` of every row of one mission's usable rows of a residual frame (float; booleans
    become 0/1; a transform relative to the mission, ``abs_from_median``, is relative to those rows)."""
    if spec.column not in frame:
        raise ClassifyError(spec.name, f"the residual frame has no column {spec.column!r}")
    return _TRANSFORMS[spec.transform](frame[spec.column].to_numpy(dtype=float))


def indicator_frame(frame: pd.DataFrame, settings: ClassifierSettings) -> pd.DataFrame:
    """Every configured indicator of one mission's usable rows of a residual frame, one column each (same
    index)."""
    return pd.DataFrame({name: indicator_values(frame, spec) for name, spec in settings.indicators.items()},
                        index=frame.index)


def training_set(frames: Sequence[pd.DataFrame], settings: ClassifierSettings) -> pd.DataFrame:
    """Pool the usable samples of one or many missions' residual frames.

    Every configured indicator is a column (not only one set's), so that a model of any set, e.g. a
    registered champion, can be scored on the same samples. No usable sample is dropped: a non-finite
    indicator there is an error (the residual simulation is bounded, `pipeline.classify.residuals`).

    Returns
    -------
    pandas.DataFrame
        Columns: the indicators of ``settings.indicators``, then `LABEL_COLUMNS`, then the
        `SIGNATURE_COLUMNS` the frames have; the index is reset. ``attrs[METADATA_NAME]`` holds
        ``calibration_versions``, ``{mission: version}`` of the frames that record the calibration they were
        simulated with (`pipeline.runner.residuals`).

    Raises
    ------
    ClassifyError
        If there are no frames or no usable sample, or a usable sample has a non-finite indicator.
    """
    if not frames:
        raise ClassifyError("training set", "no residual frames")
    parts = []
    for frame in frames:
        usable = frame[frame["usable"].to_numpy(bool)]
        part = indicator_frame(usable, settings)
        for column in LABEL_COLUMNS + tuple(c for c in SIGNATURE_COLUMNS if c in usable):
            part[column] = usable[column].to_numpy()
        finite = np.isfinite(part[list(settings.indicators)].to_numpy())
        if not finite.all():
            rows, columns = np.nonzero(~finite)
            raise ClassifyError(f"mission {usable['mission'].iloc[rows[0]]}",
                                f"{(~finite.all(axis=1)).sum()} usable samples have a non-finite indicator, the "
                                f"first {list(settings.indicators)[columns[0]]} at t = {usable['time'].iloc[rows[0]]:.1f} s")
        parts.append(part)
    pooled = pd.concat(parts, ignore_index=True)
    if pooled.empty:
        raise ClassifyError("training set", "no usable sample in any mission")
    pooled["fault"] = pooled["fault"].astype(np.int64)
    pooled["episode"] = pooled["episode"].astype(np.int64)
    pooled["fault_kind"] = pooled["fault_kind"].astype(str)
    recorded = [frame.attrs.get(METADATA_NAME, {}) for frame in frames]
    pooled.attrs[METADATA_NAME] = {"calibration_versions": {
        str(meta["mission_id"]): str(meta["calibration_version"]) for meta in recorded if "calibration_version" in meta}}
    return pooled

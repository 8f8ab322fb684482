"""Fault indicators from residual frames, and the pooled training set of all missions (§3.1–3.3)."""
from __future__ import annotations

from typing import Sequence

import numpy as np
import pandas as pd

from pipeline.classify.settings import ClassifierSettings, ClassifyError, IndicatorSpec

LABEL_COLUMNS = ("mission", "time", "fault", "fault_kind", "episode")

_TRANSFORMS = {
    "identity": lambda values: values,
    "negate": lambda values: -values,
    "abs": np.abs,
}


def indicator_values(frame: pd.DataFrame, spec: IndicatorSpec) -> np.ndarray:
    """The indicator ``spec`` of every row of a residual frame (float; booleans become 0/1)."""
    if spec.column not in frame:
        raise ClassifyError(spec.name, f"the residual frame has no column {spec.column!r}")
    return _TRANSFORMS[spec.transform](frame[spec.column].to_numpy(dtype=float))


def indicator_frame(frame: pd.DataFrame, settings: ClassifierSettings) -> pd.DataFrame:
    """Every configured indicator of a residual frame, one column each (same index)."""
    return pd.DataFrame({name: indicator_values(frame, spec) for name, spec in settings.indicators.items()},
                        index=frame.index)


def training_set(frames: Sequence[pd.DataFrame], settings: ClassifierSettings) -> pd.DataFrame:
    """Pool the usable samples of one or many missions' residual frames.

    Every configured indicator is a column (not only one set's), so that a model of any set, e.g. a
    registered champion, can be scored on the same samples. Rows with a non-finite indicator (a
    simulation that left the model's domain) are dropped.

    Returns
    -------
    pandas.DataFrame
        Columns: the indicators of ``settings.indicators``, then `LABEL_COLUMNS`; the index is reset.

    Raises
    ------
    ClassifyError
        If there are no frames or no usable sample.
    """
    if not frames:
        raise ClassifyError("training set", "no residual frames")
    parts = []
    for frame in frames:
        usable = frame[frame["usable"].to_numpy(bool)]
        part = indicator_frame(usable, settings)
        for column in LABEL_COLUMNS:
            part[column] = usable[column].to_numpy()
        parts.append(part[np.isfinite(part[list(settings.indicators)].to_numpy()).all(axis=1)])
    pooled = pd.concat(parts, ignore_index=True)
    if pooled.empty:
        raise ClassifyError("training set", "no usable sample in any mission")
    pooled["fault"] = pooled["fault"].astype(np.int64)
    pooled["episode"] = pooled["episode"].astype(np.int64)
    pooled["fault_kind"] = pooled["fault_kind"].astype(str)
    return pooled

"""A registered classifier applied to one mission's residuals: the fault probability of every usable sample."""
from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd

from pipeline.classify.indicators import indicator_frame
from pipeline.classify.pooled import fault_probability
from pipeline.classify.settings import ClassifierSettings, ClassifyError


def score_frame(frame: pd.DataFrame, results: Any, settings: ClassifierSettings) -> pd.DataFrame:
    """Fault probability of every usable row of a residual frame under fitted logit ``results``.

    Raises
    ------
    ClassifyError
        If a usable row has a non-finite indicator (never dropped).
    """
    usable = frame["usable"].to_numpy(bool)
    indicators = indicator_frame(frame[usable], settings)
    lost = ~np.isfinite(indicators.to_numpy()).all(axis=1)
    if lost.any():
        raise ClassifyError("scoring", f"{int(lost.sum())} usable samples have a non-finite indicator")
    probability = np.full(len(frame), np.nan)
    if usable.any():
        probability[usable] = fault_probability(results, indicators)
    return pd.DataFrame({"time": frame["time"].to_numpy(float), "fault_probability": probability, "usable": usable})

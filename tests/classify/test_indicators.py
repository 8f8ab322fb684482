"""Indicators relative to a mission: computed over that mission's usable samples, in training and in scoring."""
from __future__ import annotations

from dataclasses import replace

import numpy as np
import pandas as pd
import statsmodels.api as sm

from pipeline.classify import load_classifier_settings
from pipeline.classify.indicators import indicator_values
from pipeline.classify.scoring import score_frame
from pipeline.classify.settings import IndicatorSpec

FROM_MEDIAN = IndicatorSpec("from_median", "pitch_residual_deg", "abs_from_median")


def test_a_static_offset_is_removed_and_a_fault_is_not():
    rng = np.random.default_rng(20261217)
    offset = rng.choice([-1, 1]) * rng.uniform(1.0, 3.0)
    residual = offset + rng.normal(0.0, 0.3, 2000)
    start = int(rng.integers(100, 1000))
    inside = np.zeros(residual.size, bool)
    inside[start:start + 400] = True  # a fault of a fifth of the mission
    residual[inside] += rng.choice([-1, 1]) * rng.uniform(5.0, 10.0)
    values = indicator_values(pd.DataFrame({"pitch_residual_deg": residual}), FROM_MEDIAN)
    assert np.median(values[~inside]) < 0.4 < 4.0 < np.median(values[inside])
    assert np.median(np.abs(residual[~inside])) > abs(offset) - 0.3  # without it, normal flight sits at the offset


def test_scoring_takes_the_median_over_usable_samples_only():
    settings = load_classifier_settings()
    only = settings.indicators["abs_pitch_residual_from_median_deg"]
    one = replace(settings, indicators={only.name: only})
    rng = np.random.default_rng(7)
    x = np.abs(rng.normal(0.0, 2.0, 400))
    results = sm.Logit((x + rng.normal(0.0, 1.0, x.size) > 3.0).astype(float),
                       pd.DataFrame({"const": 1.0, only.name: x})).fit(disp=0)
    n = 600
    frame = pd.DataFrame({column: np.zeros(n) for column in {s.column for s in settings.indicators.values()}})
    frame["time"] = np.arange(n, dtype=float)
    frame["usable"] = np.arange(n) < n // 2
    frame["pitch_residual_deg"] = 1.5  # a static offset over the usable samples, so the indicator is 0 there
    frame.loc[~frame["usable"], "pitch_residual_deg"] = 50.0  # at the surface: must not move the median
    scored = score_frame(frame, results, one)
    at_zero = 1.0 / (1.0 + np.exp(-results.params["const"]))
    assert np.allclose(scored["fault_probability"][frame["usable"]], at_zero)
    assert scored["fault_probability"][~frame["usable"]].isna().all()

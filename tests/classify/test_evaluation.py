"""In-fold operating points, onset-only detection, mission-block bootstrap, prospective split, divergence."""
from __future__ import annotations

import math
import os

import numpy as np
import pandas as pd
import pytest
from sklearn.metrics import roc_auc_score

from pipeline.classify import load_classifier_settings
from pipeline.classify.events import alarm_events, event_summary
from pipeline.classify.pooled import evaluate_classifier, fit_classifier, mission_bootstrap, prospective_split
from pipeline.classify.residuals import STATE_INDEX, diverged_samples

SEED = int(os.environ.get("LRAUV_TEST_SEED", "20261216"))
SETTINGS = load_classifier_settings()


def _missions(rng: np.random.Generator, count: int = 8, n: int = 900, separation: float = 2.0) -> pd.DataFrame:
    """``count`` missions of ``n`` samples 0.4 s apart, one fault episode each, an indicator that is
    ``separation`` higher in faults (unit normal noise); every configured indicator column present."""
    parts = []
    for m in range(count):
        fault = np.zeros(n, np.int64)
        onset = int(rng.integers(200, 600))
        fault[onset:onset + 100] = 1
        frame = pd.DataFrame({name: rng.normal(size=n) for name in SETTINGS.indicators})
        frame["abs_pitch_residual_deg"] = rng.normal(size=n) + separation * fault
        frame["mission"] = f"m{m}"
        frame["time"] = 1e9 + m * 1e5 + 0.4 * np.arange(n)
        frame["fault"] = fault
        frame["fault_kind"] = np.where(fault == 1, "collision", "")
        frame["episode"] = np.where(fault == 1, 0, -1)
        parts.append(frame)
    return pd.concat(parts, ignore_index=True)


def test_alarm_events_merge_close_alarms():
    starts, ends = alarm_events(np.array([0.0, 0.4, 0.8, 50.0, 50.4, 200.0]), 30.0)
    assert starts.tolist() == [0.0, 50.0, 200.0] and ends.tolist() == [0.8, 50.4, 200.0]


def test_an_alarm_already_on_does_not_detect_an_episode():
    time = 0.4 * np.arange(1000)
    fault = ((time >= 200) & (time < 240)).astype(np.int64)
    rows = pd.DataFrame({"mission": "m", "time": time, "fault": fault, "fault_kind": np.where(fault, "battery_stuck", ""),
                         "episode": np.where(fault, 0, -1)})
    early = ((time >= 150) & (time < 260)).astype(float)  # on 50 s before the onset, through the episode
    inside = ((time >= 205) & (time < 260)).astype(float)
    kwargs = {"grace_s": 60.0, "merge_s": 30.0, "lead_s": 10.0}
    assert not event_summary(rows, early, 0.5, **kwargs).episodes[0].detected
    outcome = event_summary(rows, inside, 0.5, **kwargs).episodes[0]
    assert outcome.detected and outcome.delay_s == pytest.approx(5.0, abs=0.4)  # the first sample at or after 205 s
    # per-row thresholds: the same alarm at a threshold too high for its rows detects nothing
    assert not event_summary(rows, inside, np.full(time.size, 2.0), **kwargs).episodes[0].detected


def test_in_fold_thresholds_come_from_the_training_folds():
    training = _missions(np.random.default_rng(SEED))
    evaluation = evaluate_classifier(training, "simulated", SETTINGS)
    thresholds = evaluation.thresholds
    per_mission = pd.Series(thresholds).groupby(training["mission"]).nunique()
    assert (per_mission == 1).all() and np.unique(thresholds).size > 1  # one per fold, folds differ
    out = evaluation.as_json()
    assert 0.0 < out["in_fold"]["tpr"] <= 1.0 and out["lost_samples"] == 0
    assert out["auc_ci95"][0] <= out["auc"] <= out["auc_ci95"][1]


def test_the_pooled_fit_starts_the_folds_with_the_same_scores():
    training = _missions(np.random.default_rng(SEED + 2))
    alone = evaluate_classifier(training, "simulated", SETTINGS)
    fitted = fit_classifier(training, "simulated", SETTINGS)
    started = evaluate_classifier(training, "simulated", SETTINGS, fitted=fitted)
    np.testing.assert_allclose(started.thresholds, alone.thresholds, rtol=1e-6)
    assert started.as_json()["auc"] == pytest.approx(alone.as_json()["auc"], abs=1e-9)
    with pytest.raises(Exception, match="other training rows"):
        evaluate_classifier(training.iloc[1:], "simulated", SETTINGS, fitted=fitted)


def _with_transient(training: pd.DataFrame, rng: np.random.Generator, after_s: float) -> pd.DataFrame:
    """``training`` with 30 s of fault-sized indicator values starting ``after_s`` after each episode ends."""
    out = training.copy()
    for _, rows in out.groupby("mission"):
        end = rows.loc[rows["fault"] == 1, "time"].max()
        chosen = rows.index[(rows["time"] > end + after_s) & (rows["time"] <= end + after_s + 30.0)]
        out.loc[chosen, "abs_pitch_residual_deg"] = out.loc[rows.index[rows["fault"] == 1], "abs_pitch_residual_deg"
                                                            ].to_numpy()[rng.integers(0, 100, chosen.size)]
    return out


def test_samples_recovering_from_an_episode_belong_to_neither_class():
    rng = np.random.default_rng(SEED + 3)
    training = _missions(rng, separation=5.0)
    grace = SETTINGS.evaluation.detection_grace_s
    inside = rng.uniform(0.0, grace - 30.0)  # the transient within the grace: the vehicle recovering
    recovering = _with_transient(training, rng, inside)
    beyond = _with_transient(training, rng, grace + rng.uniform(10.0, 60.0))  # the same in normal flight
    expected = 0
    for _, rows in training.groupby("mission"):
        end = rows.loc[rows["fault"] == 1, "time"].max()
        expected += int(((rows["time"] > end) & (rows["time"] <= end + grace)).sum())
    clean = evaluate_classifier(training, "simulated", SETTINGS).as_json()
    after = evaluate_classifier(recovering, "simulated", SETTINGS).as_json()
    normal_flight = evaluate_classifier(beyond, "simulated", SETTINGS).as_json()
    assert after["recovering_samples"] == normal_flight["recovering_samples"] == expected > 0
    assert after["samples"] == len(training)  # scored all the same
    # neither the fit, the ROC nor the thresholds see the transient while the vehicle recovers ...
    assert after["auc"] == pytest.approx(clean["auc"], abs=1e-3) and after["in_fold"]["tpr"] > 0.9
    assert after["in_fold"]["tpr"] == clean["in_fold"]["tpr"]
    assert after["in_fold"]["events"]["false_alarms"] == clean["in_fold"]["events"]["false_alarms"]
    # ... but fault-sized residuals in normal flight are false alarms, and the threshold rises above the faults
    assert normal_flight["auc"] < clean["auc"] - 0.02
    assert normal_flight["in_fold"]["tpr"] < after["in_fold"]["tpr"] - 0.3


def test_mission_bootstrap_is_seeded_and_widens_with_missions_that_differ():
    rng = np.random.default_rng(SEED + 1)
    alike = _missions(rng, count=8, separation=1.0)
    differing = _missions(rng, count=8, separation=1.0)
    shift = differing["mission"].str[1:].astype(int).to_numpy() % 2 * 1.5  # every other mission scores higher
    widths = []
    for training, scores in ((alike, alike["abs_pitch_residual_deg"].to_numpy()),
                             (differing, differing["abs_pitch_residual_deg"].to_numpy() + shift)):
        thresholds = np.full(len(training), 1.5)
        first = mission_bootstrap(training, scores, thresholds, SETTINGS)
        assert first == mission_bootstrap(training, scores, thresholds, SETTINGS)
        assert first["bootstrap_replicates"] + first["bootstrap_left_out"] == SETTINGS.evaluation.bootstrap_replicates
        low, high = first["auc_ci95"]
        assert low <= roc_auc_score(training["fault"], scores) <= high
        widths.append(high - low)
    assert widths[0] < widths[1]


def test_prospective_split_fits_on_the_past_of_each_vehicle():
    training = _missions(np.random.default_rng(SEED + 2), count=6, n=50)
    vehicles = {f"m{m}": ("tethys" if m % 2 == 0 else "daphne") for m in range(6)}
    splits = prospective_split(training, vehicles)
    assert splits["tethys"]["scored"] == ["m2", "m4"] and splits["tethys"]["fitted"] == ["m0", "m1"]
    assert splits["daphne"]["scored"] == ["m3", "m5"] and splits["daphne"]["fitted"] == ["m0", "m1", "m2"]


def test_divergence_flags_runaways_and_non_finite_states():
    measured = np.zeros((5, 12))
    states = np.zeros((5, 12))
    states[1, STATE_INDEX["theta"]] = math.radians(SETTINGS.residuals.divergence_pitch_residual_deg + 1.0)
    states[2, STATE_INDEX["q"]] = math.radians(SETTINGS.residuals.divergence_pitch_rate_deg_s + 1.0)
    states[3, STATE_INDEX["w"]] = np.nan
    states[4, STATE_INDEX["theta"]] = math.radians(5.0)
    assert diverged_samples(states, measured, SETTINGS).tolist() == [False, True, True, True, False]

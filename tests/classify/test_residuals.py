"""Window placement, fault episodes, servo response, single-mission fits, figures."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from pipeline.classify import evaluate_classifier, fit_classifier, load_classifier_settings, mission_figures, training_set
from pipeline.classify.residuals import RESIDUAL_COLUMNS, fault_episodes, staggered_windows
from pipeline.vehicle.actuators import servo_response


def test_every_sample_comes_from_a_window_at_least_one_restart_old():
    mask = np.ones(1000, bool)
    mask[400:430] = False
    starts, lengths, source = staggered_windows(mask, restart=60, length=120)
    offsets = np.concatenate(([0], np.cumsum(lengths)[:-1]))
    window = np.searchsorted(offsets, source, side="right") - 1
    index = np.flatnonzero(mask)
    age = index - (starts[window[index]] + 0)
    assert np.all(source[~mask] == -1)
    assert np.all(index - starts[window[index]] == source[index] - offsets[window[index]])
    run_start = np.where(index < 400, 0, 430)
    settled = index - run_start >= 60
    assert np.all(age[settled] >= 60) and np.all(age < 120)
    assert not np.any((starts < 430) & (starts + lengths > 400))  # no window spans the gap


def test_fault_episodes_split_by_kind_and_gap():
    fault = np.array([0, 1, 1, 0, 1, 1, 1, 0], bool)
    kind = np.array(["", "collision", "collision", "", "bottoming", "bottoming", "elevator_loss", ""], object)
    assert fault_episodes(fault, kind).tolist() == [-1, 0, 0, -1, 1, 1, 2, -1]


def test_servo_follows_at_its_rate_and_clips():
    command = np.r_[np.zeros(5), np.full(20, 1.0)]
    out = servo_response(command, 0.4, 0.5, limit=0.8)
    assert out[5] == pytest.approx(0.2) and out[-1] == pytest.approx(0.8)
    assert np.all(np.abs(np.diff(out)) <= 0.2 + 1e-12)


def test_one_mission_is_evaluated_by_blocks_and_flagged(evaluated):
    settings = load_classifier_settings()
    path = sorted(Path(evaluated["data"], "residuals").glob("daphne_201403051810*.parquet"))[0]
    frame = pd.read_parquet(path)
    assert list(frame.columns) == list(RESIDUAL_COLUMNS)
    training = training_set([frame], settings)
    fit = fit_classifier(training, "simulated", settings)
    assert fit.cluster == "fault episode or normal block" and fit.clusters > 2
    assert set(fit.coefficients["term"]) == {"const", "abs_pitch_residual_deg"}
    assert (fit.coefficients["std_error"] > 0).all()
    evaluation = evaluate_classifier(training, "simulated", settings).as_json()
    assert evaluation["scheme"].startswith("leave-one-block-out") and evaluation["missions"] == 1
    # both episodes are of different kinds: leaving one out still trains on the other, so no fold is in-sample
    assert evaluation["in_sample_folds"] == 0 and 0.5 < evaluation["auc"] <= 1.0


def test_mission_figures_are_pngs(evaluated, tmp_path):
    frame = pd.read_parquet(sorted(Path(evaluated["data"], "residuals").glob("*.parquet"))[0])
    paths = mission_figures(frame, tmp_path)
    assert len(paths) == 2 and all(p.read_bytes()[:4] == b"\x89PNG" for p in paths)

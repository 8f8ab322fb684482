"""Calibration without the fault catalogue (issue 12, item 2): a mission with a severe fault, and half the time a
hidden effect, is calibrated as a log to score is (no label read) and, for comparison, with its catalogued fault
samples ruled out. The label-free calibration must name the same causes, fit the labelled calibration's held-out
windows as well, and keep the fault/normal residual separation within ``SEPARATION_KEPT`` of the labelled one.

The test draws the fault's size and the hidden effect; the synthesiser writes the log and the catalogue; the
calibration sees only the tables, whose label columns it never reads. A jammed elevator and a stuck battery are
logged as they act (the encoder reports the jammed angle, the battery its position), so the calibration, which
simulates the logged positions, sees consistent flight there; a loss of elevator lift is the kind that calibration
must leave out by its residual.
"""
from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

from pipeline.archive import identify_log, load_fault_catalogue, log_entry
from pipeline.calibration_settings import default_settings_path, load_calibration_settings
from pipeline.classify.settings import load_classifier_settings
from pipeline.runner import calibrate, label_comparison, residuals, tabulate
from pipeline.synth import EffectsRequest, FaultRequest, MissionSpec, load_synth_settings, synthesise_mission

sys.path.insert(0, str(Path(__file__).resolve().parent))
from hidden import BASE_SEED, draw_size  # noqa: E402

SEPARATION_KEPT = 0.8  # the label-free fault/normal |pitch residual| ratio is at least this fraction of the labelled
HELDOUT_SLACK_DEG = 0.02  # the label-free model's held-out pitch RMSE exceeds the labelled one's by at most this
EFFECTS = ("elevator_offset", "cg_x_offset", "lift_slope_scale", "elevator_lag")


def severe_fault(kind: str, rng: np.random.Generator) -> FaultRequest:
    """A severe fault of ``kind`` with a drawn size: lift down to 15-40 %, a jam within 1.5-3 deg of neutral,
    a battery stuck for 20-40 min."""
    if kind == "elevator_loss":
        return FaultRequest(kind, duration_s=float(rng.uniform(900.0, 1800.0)), value=float(rng.uniform(0.15, 0.4)))
    if kind == "elevator_stuck":
        return FaultRequest(kind, duration_s=float(rng.uniform(600.0, 900.0)),
                            value=math.radians(float(rng.choice([-1, 1]) * rng.uniform(1.5, 3.0))))
    return FaultRequest(kind, duration_s=float(rng.uniform(1200.0, 2400.0)))


@pytest.mark.parametrize("kind", ["elevator_loss", "elevator_stuck", "battery_stuck"])
def test_labels_do_not_change_the_calibration(tethys, tmp_path, kind):
    seed = BASE_SEED + 500 + ["elevator_loss", "elevator_stuck", "battery_stuck"].index(kind)
    rng = np.random.default_rng(seed)
    fault = severe_fault(kind, rng)
    effects = {}
    if rng.random() < 0.5:
        name = str(rng.choice(EFFECTS))
        effects[name] = draw_size(name, rng)
    spec = MissionSpec(tethys, 1.7e9, 2 * 3600.0, load_synth_settings(), EffectsRequest(fixed=effects), faults=(fault,))
    mission = synthesise_mission(spec, tmp_path / "archive", rng)
    tables = tabulate(identify_log(log_entry(mission.log_path)), tethys,
                      faults=load_fault_catalogue(tmp_path / "archive" / "faults.csv"))
    settings, classifier = load_calibration_settings(), load_classifier_settings()
    _, used = calibrate(tables, tethys, settings, code_version="test")
    comparison = label_comparison(tables, tethys, used, residuals(tables, tethys, used, settings, classifier),
                                  settings, classifier, tmp_path / "calibration", settings_path=default_settings_path(),
                                  code_version="test")
    assert comparison is not None, f"seed {seed}: {fault} was never catalogued"
    separation = comparison["residual_separation"]
    rmse = comparison["heldout_pitch_rmse_deg"]
    context = (f"seed {seed}, {fault}, hidden {effects}: causes {comparison['causes']}, held-out RMSE {rmse}, "
               f"separation {separation}, parameters {comparison['parameters']}")
    assert comparison["same_causes"], context
    for name, truth in effects.items():
        if name in comparison["causes"]["labelled"]:
            assert abs(comparison["parameters"]["label_free"][name] - truth) <= 0.25 * abs(truth), context
    assert rmse["label_free"] <= rmse["labelled"] + HELDOUT_SLACK_DEG, context
    assert separation["label_free"]["ratio"] >= SEPARATION_KEPT * separation["labelled"]["ratio"], context

"""Classifiers on missions the model can disagree with: flown by the second plant, with severe faults.

The second plant (another hull, fins, servos and battery drive, with currents, internal waves and a
pitch-sensor bias) misses the fitted model's trim by up to 30° in normal flight, so these tests hold the
residuals and the evaluation to what they must do when the model is wrong: no sample lost, no runaway, an
honest operating point and intervals.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from pipeline.archive import read_tables
from pipeline.archive.store import table_paths
from pipeline.calibration import Calibration
from pipeline.calibration_settings import load_calibration_settings
from pipeline.classify import load_classifier_settings
from pipeline.runner import residuals, score_log
from pipeline.vehicle.config import load_vehicle_config

KINDS = {"elevator_loss", "elevator_stuck", "collision", "battery_stuck"}


def _residuals(evaluated) -> pd.DataFrame:
    return pd.concat([pd.read_parquet(p) for p in sorted(Path(evaluated["data"], "residuals").glob("*.parquet"))])


def test_the_vehicle_structure_is_identified_from_all_its_missions_and_the_calibrations_carry_it(
        second_plant_evaluated, tethys):
    structures = second_plant_evaluated["result"]["vehicle_structures"]
    assert set(structures) == {"tethys"} and structures["tethys"]["missions"] == 12
    identified = load_vehicle_config(structures["tethys"]["identified"])
    # The plant has no Munk moment (M_uw = 0); the file's is +106 kg.
    assert abs(identified.coefficients.Muw) < 0.25 * tethys.coefficients.Muw
    calibrations = [Calibration.read(p) for p in Path(second_plant_evaluated["data"], "calibration").glob("*/*/*.yaml")]
    assert len(calibrations) == 12
    for calibration in calibrations:
        # a calibration of the vehicle file itself, whose structure reproduces the identified model
        assert calibration.vehicle_files == tuple(str(p) for p in tethys.files)
        changed = {n for n, v in identified.coefficients._asdict().items() if v != getattr(tethys.coefficients, n)}
        assert changed and changed <= {c.name for c in calibration.structure}
        # Every mission is calibrated on the vehicle's structure, adequate on it or not: identified again from its
        # own log, a mission with ten minutes of elevator lift at 15 % took a lift slope of 2.10 and M_uw +71
        # (from all twelve: 5.04 and -3.1; the plant's 4.13 and 0), and flew 2.6 deg off it in normal flight.
        assert calibration.vehicle_model(tethys).coefficients._asdict() == pytest.approx(
            identified.coefficients._asdict(), rel=1e-12)
    # the vehicle file and one stored calibration simulate the residuals the evaluation scored
    calibration = calibrations[0]
    data = Path(second_plant_evaluated["data"])
    tables = read_tables(*table_paths(data / "tables", calibration.mission))
    again = residuals(tables, tethys, calibration, load_calibration_settings(), load_classifier_settings())
    stored = pd.read_parquet(data / "residuals" / f"{calibration.mission}.parquet")
    usable = stored["usable"].to_numpy()
    assert np.array_equal(again["pitch_residual_deg"].to_numpy()[usable], stored["pitch_residual_deg"].to_numpy()[usable])


def test_residuals_are_bounded_and_no_usable_sample_is_lost(second_plant_evaluated):
    result = second_plant_evaluated["result"]
    frame = _residuals(second_plant_evaluated)
    usable = frame[frame["usable"]]
    limit = load_classifier_settings().residuals.divergence_pitch_residual_deg
    assert result["missions"] == 12 and not result["failed"]
    for column in ("pitch_residual_deg", "depth_rate_residual_m_s", "pitch_prediction_error_deg", "since_reinit_s"):
        assert np.isfinite(usable[column]).all(), column
    assert usable["pitch_residual_deg"].abs().max() <= limit
    assert usable["diverged"].any()  # the model does disagree, and its simulation is restarted
    for name, summary in result["classifiers"].items():
        assert summary["lost_samples"] == 0 and summary["samples"] == len(usable), name


def test_the_model_based_classifiers_beat_the_empirical(second_plant_evaluated):
    classifiers = second_plant_evaluated["result"]["classifiers"]
    print("\nsecond plant: " + json.dumps({n: {"auc": round(c["auc"], 3), "auc_ci95": [round(v, 3) for v in c["auc_ci95"]],
                                               "per_kind": {k: round(v, 3) for k, v in c["per_kind_auc"].items()}}
                                           for n, c in classifiers.items()}, indent=1))
    assert set(classifiers["combined"]["per_kind_auc"]) == KINDS
    best = max(("simulated", "combined"), key=lambda name: classifiers[name]["auc"])
    assert classifiers[best]["auc"] > classifiers["empirical"]["auc"] + 0.3, best
    assert classifiers[best]["auc_ci95"][0] > classifiers["empirical"]["auc_ci95"][1], best
    for kind in ("elevator_stuck", "battery_stuck"):
        assert classifiers["combined"]["per_kind_auc"][kind] >= 0.95, kind


def test_simulated_or_combined_auc_reaches_the_required_095(second_plant_evaluated):
    # With each mission calibrated on its own structure: 0.862 simulated, 0.870 combined; on the structure of
    # all twelve together 0.947 / 0.940, and 0.958 combined with the residual beyond the mission's median. With
    # the plant's added mass on the relative acceleration, the samples recovering from a fault in neither class,
    # combined without |residual| and no mission identifying its own structure again: 0.982 / 0.985.
    classifiers = second_plant_evaluated["result"]["classifiers"]
    assert max(classifiers["simulated"]["auc"], classifiers["combined"]["auc"]) >= 0.95


def _detected_in_fold(evaluated) -> dict[str, dict[str, int]]:
    classifiers = evaluated["result"]["classifiers"]
    detected = {kind: {name: c["in_fold"]["events"]["per_kind"].get(kind, {}).get("detected", 0)
                       for name, c in classifiers.items()} for kind in KINDS}
    print("\nepisodes detected in fold: " + json.dumps(detected))
    return detected


def test_every_kind_is_detected_at_an_in_fold_operating_point(second_plant_evaluated):
    detected = _detected_in_fold(second_plant_evaluated)
    # By some classifier at its own in-fold operating point, as issue 12 asks. A loss of elevator lift is the
    # hardest: before the samples recovering from a fault left the sample-level figures, one of four episodes
    # (by the prediction error), none once the plant's added mass acted on the relative acceleration; now four
    # of four by simulated, combined and predicted alike.
    for kind in KINDS:
        assert max(detected[kind].values()) >= 1, kind
    for kind in ("elevator_stuck", "battery_stuck", "collision"):
        assert detected[kind]["combined"] >= 1, kind


def test_in_fold_operating_points_and_intervals(second_plant_evaluated):
    result = second_plant_evaluated["result"]
    limit = load_classifier_settings().evaluation.fpr_limit
    for name, summary in result["classifiers"].items():
        low, high = summary["auc_ci95"]
        assert low <= summary["auc"] <= high, name
        assert 0 <= summary["tpr_ci95"][0] <= summary["tpr_ci95"][1] <= 1, name
        assert 0 <= summary["false_alarms_per_24h_ci95"][0] <= summary["false_alarms_per_24h_ci95"][1]
        assert summary["in_fold"]["fpr"] < 20 * limit  # held out, so not bounded by the limit; but near it
        prospective = result["prospective"][name]
        assert set(prospective["splits"]) == {"tethys"} and len(prospective["splits"]["tethys"]["scored"]) == 6
        assert math.isfinite(prospective["auc"]) and len(prospective["auc_ci95"]) == 2
        assert prospective["scheme"].startswith("prospective") and prospective["missions"] == 6


def test_isolation_confusion_matrix_of_detected_episodes(second_plant_evaluated):
    isolation = second_plant_evaluated["result"]["classifiers"]["combined"]["isolation"]
    print("\nisolation (combined): " + json.dumps(isolation))
    confusion = np.array(isolation["confusion"])
    detected = second_plant_evaluated["result"]["classifiers"]["combined"]["in_fold"]["events"]["detected"]
    assert confusion.shape == (len(isolation["kinds"]),) * 2
    assert confusion.sum() + isolation["unnamed"] == detected
    assert isolation["accuracy"] > 1.0 / len(isolation["kinds"]) + 0.25  # well above chance


def test_a_log_scored_on_its_vehicles_identified_file_is_scored_as_the_archive_scored_it(second_plant_evaluated):
    """`lrauv-fdd score --vehicle <the vehicle's identified file>` calibrates the log on that structure, as the
    archive did, adequate on it or not. Identified again from its own log, the first mission with ten minutes of
    elevator lift at 15 % took the loss into its structure, and its fault probabilities moved from the archive's by
    up to 0.997 (mean 0.36 against 0.20)."""
    archive, data = Path(second_plant_evaluated["archive"]), Path(second_plant_evaluated["data"])
    faults = pd.read_csv(archive / "faults.csv")
    mission = faults.loc[faults["kind"] == "elevator_loss", "mission"].iloc[0]
    log = next(archive.rglob(f"{mission.split('_', 1)[1]}.nc4"))
    identified = second_plant_evaluated["result"]["vehicle_structures"]["tethys"]["identified"]
    calibration = next((data / "calibration" / mission).rglob("*.calibration.yaml"))
    model, uri = "models:/lrauv-fault-simulated@champion", second_plant_evaluated["tracking_uri"]
    on_file = score_log(log, model, vehicle=identified, tracking_uri=uri)
    as_archived = score_log(log, model, calibration=calibration, tracking_uri=uri)
    assert on_file["usable"].to_numpy().sum() > 0.9 * len(on_file), mission
    np.testing.assert_allclose(on_file["fault_probability"].to_numpy(), as_archived["fault_probability"].to_numpy(),
                               rtol=0, atol=1e-9, err_msg=mission)

"""Structural identification on data from a vehicle our model does not describe: the Gazebo Tethys flown by
MBARI's LRAUV application (tests/data/lrauv-app-csv, osrf/lrauv), from the default tethys.yaml with no edits."""
import json
import math
import os
import re
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from pipeline.calibrate import FitResult, WindowSelection
from pipeline.calibration import Calibration
from pipeline.archive import identify_log, log_entry
from pipeline.calibration_settings import load_calibration_settings
from pipeline.diagnose import (PreparedLog, absorbed_by_structure, confounded_with_structure, diagnose_missions,
                                structure_windows)
from pipeline.diagnose.selection import Cause
from pipeline.diagnose.structure import (StructureIdentification, _classes, _posterior, explained_by_structure,
                                         window_weights)
from pipeline.cli import main
from pipeline.runner import tabulate
from pipeline.structure_settings import CoefficientPrior, default_structure_path, load_structure_settings
from pipeline.errors import ConfigError
from pipeline.vehicle.config import load_vehicle_config

DATA = Path(__file__).resolve().parents[1] / "data" / "lrauv-app-csv" / "testYoYoCircle"


@pytest.fixture(scope="module")
def gazebo(tmp_path_factory):
    out = tmp_path_factory.mktemp("gazebo")
    logs = sorted(DATA.glob("*.csv"))
    assert main(["diagnose", *map(str, logs), "--json", str(out / "d.json"), "--report", str(out / "report")]) == 0
    return json.loads((out / "d.json").read_text()), out / "report"


def test_gazebo_runs_are_fitted_from_the_default_file_and_the_model_is_not_called_adequate(gazebo, tethys):
    results, _ = gazebo
    assert len(results) == 2
    for result in results:
        assert result["adequacy"]["verdict"] != "adequate"
        assert result["adequacy"]["failed_before_structure"]
        assert result["heldout"]["pitch_rmse_deg_after"] < 1.5
        assert result["heldout"]["pitch_rmse_deg_before"] > 10.0
        assert {"mission", "windows_used", "baseline", "causes", "equivalence_classes", "parameters",
                "heldout"} <= set(result)


def test_munk_moment_is_identified_far_below_the_default(gazebo, tethys):
    results, _ = gazebo
    default = tethys.coefficients.Muw
    for result in results:
        muw = next(e for e in result["structure"] if e["name"] == "Muw")
        classes = result["structure_identifiability"]["equivalence_classes"]
        assert not any("Muw" in c for c in classes)  # determined on its own, not only as a combination
        assert muw["ci95"][1] < 0.25 * default and muw["prior"]["centre"] == default
        assert {"name", "estimate", "unit", "ci95", "prior"} <= set(muw)


def test_an_effect_the_log_cannot_tell_from_the_structure_is_not_a_cause(tethys):
    def cause(name):
        return Cause(name, 0.1, (0.05, 0.15), 0.2, 5.0)
    identification = StructureIdentification(
        logs=("m1", "m2"), estimates=(), effects={}, singular_values=(), determined=(),
        equivalence_classes=(("fin_lift_slope", "m1:lift_slope_scale", "m2:lift_slope_scale"), ("x_g_fixed", "m2:cg_x_offset")),
        separating_advice={}, vehicle=tethys, fit=FitResult((), np.zeros(0), 0.0, 0, True),
        explained_effects={"m1:elevator_lag": (0.95, ("Mqdot", "Zuq", "Muq")), "m2:elevator_offset": (0.93, ("fin_x",))})
    named = [cause("lift_slope_scale"), cause("cg_x_offset"), cause("elevator_offset"), cause("elevator_lag")]
    kept, confounded = confounded_with_structure(named, identification, "m1")
    assert [c.name for c in kept] == ["cg_x_offset", "elevator_offset"]  # neither is m1's in a class or explained
    assert [(c.name, members) for c, members in confounded] == [
        ("lift_slope_scale", identification.equivalence_classes[0]),
        ("elevator_lag", ("m1:elevator_lag", "Mqdot", "Zuq", "Muq"))]
    assert confounded_with_structure(named, None, "m1") == (tuple(named), ())


def test_an_effect_the_log_cannot_tell_from_its_own_structure_is_reported_untested_not_absent(tethys):
    """Not selected, an effect in a class with the structure identified with that same log was taken in by it: the
    diagnosis says it was not tested; for a log the structure was not identified from, nothing is said."""
    identification = StructureIdentification(
        logs=("m1", "m2"), estimates=(), effects={}, singular_values=(), determined=(),
        equivalence_classes=(("fin_lift_slope", "m1:lift_slope_scale"), ("x_g_fixed", "m2:cg_x_offset")),
        separating_advice={}, vehicle=tethys, fit=FitResult((), np.zeros(0), 0.0, 0, True),
        explained_effects={"m1:elevator_lag": (0.95, ("Mqdot", "Zuq", "Muq"))})
    assert absorbed_by_structure(identification, "m1", ["lift_slope_scale"]) == (
        ("elevator_lag", ("m1:elevator_lag", "Mqdot", "Zuq", "Muq")),)
    assert [name for name, _ in absorbed_by_structure(identification, "m1", [])] == ["elevator_lag", "lift_slope_scale"]
    assert absorbed_by_structure(identification, "m2", []) == (("cg_x_offset", ("x_g_fixed", "m2:cg_x_offset")),)
    assert absorbed_by_structure(identification, "m3", []) == ()
    assert absorbed_by_structure(None, "m1", []) == ()


def test_an_effect_that_several_coefficients_explain_together_joins_their_class():
    """An effect's column near a sum of six structural ones, the data weak beside the priors (as for a
    lag against the added inertia and damping): no pairwise posterior correlation reaches 0.9, R does."""
    rng = np.random.default_rng(20261217)
    structure = rng.normal(size=(4000, 6))
    effect = structure @ rng.uniform(0.6, 1.4, size=6) + 0.1 * rng.normal(size=4000)
    jacobian = np.column_stack([structure, effect, rng.normal(size=4000)]) * 0.05
    posterior = _posterior(jacobian, jacobian.shape[0], np.ones(8))
    correlation = posterior.correlation
    assert np.abs(correlation[6, :6]).max() < 0.9
    r = posterior.multiple_correlation(6)
    assert r[0] > 0.9 and r[1] < 0.2
    names = ["Muw", "Zuw", "Muq", "Zuq", "Mqdot", "fin_x", "m:elevator_lag", "m:elevator_offset"]
    assert _classes(names, correlation, 0.9) == []
    explained = explained_by_structure(names, posterior, 6, 0.9, 3)
    top = np.argsort(-np.abs(correlation[6, :6]))[:3]
    assert list(explained) == ["m:elevator_lag"] and explained["m:elevator_lag"][1] == tuple(names[j] for j in top)


def test_identified_vehicle_file_reads_back_with_its_sources(gazebo, tethys):
    results, report = gazebo
    vehicle = load_vehicle_config(report / "tethys.identified.yaml")
    assert vehicle.files[0] == tethys.files[-1]
    known = vehicle.uncertainty
    assert known.names == tuple(e["name"] for e in results[0]["structure"])
    assert np.linalg.eigvalsh(known.covariance).min() >= -1e-9 * np.abs(known.covariance).max()
    for entry, sd in zip(results[0]["structure"], np.sqrt(np.diag(known.covariance))):
        assert getattr(vehicle.coefficients, entry["name"]) == pytest.approx(entry["estimate"], rel=1e-12)
        assert "identified from" in vehicle.sources[entry["name"]] and results[0]["mission"] in vehicle.sources[entry["name"]]
        # the file's variance is the jackknife's plus the Laplace posterior's, its interval the larger of the two
        # half-widths (the jackknife's with a t quantile, up to 2.2 for the windows here, against 1.96)
        half = (entry["ci95"][1] - entry["ci95"][0]) / 2
        assert entry["ci95_clipped"] or 0.85 * half <= 1.96 * sd <= 1.5 * half, entry
        # a value carrying the logs' mean effect may pass its coefficient's bound; its interval still holds it
        assert entry["ci95"][0] <= entry["estimate"] <= entry["ci95"][1], entry
    # the windows the structure was fitted on: a later log flown elsewhere is told its coefficients are extrapolated
    envelope = vehicle.envelope
    assert all(r["mission"] in envelope.source for r in results)
    assert 0.0 < envelope.speed_low <= envelope.speed_high and 0.0 < envelope.fin_angle_of_attack < 0.5
    for result in results:
        assert result["envelope"]["heldout_windows"] == result["heldout"]["windows"]
        assert result["envelope"]["identified_over"]["speed_m_s"] == [envelope.speed_low, envelope.speed_high]
    markdown = (report / f"{results[0]['mission']}.md").read_text().splitlines()
    assert markdown[2].startswith("The model does not describe this vehicle") or markdown[2].startswith(
        "The vehicle file's model does not describe")


def test_a_value_carried_past_its_coefficients_bound_keeps_an_interval_that_holds_it(tethys):
    # A catalogue whose lift slope may not pass 6.5 /rad, where the Gazebo runs want twice that: the fitted slope
    # stops at the bound and the logs' lift-slope scales take the rest, which the identified value carries.
    settings = load_structure_settings()
    (slope,) = [c for c in settings.coefficients if c.name == "fin_lift_slope"]
    structure = replace(settings, coefficients=tuple(replace(c, upper=6.5) if c is slope else c
                                                     for c in settings.coefficients))
    tables = [tabulate(identify_log(log_entry(str(path))), tethys) for path in sorted(DATA.glob("*.csv"))]
    diagnosis = diagnose_missions(tables, tethys, load_calibration_settings(), structure)[0]
    (carried,) = [e for e in diagnosis.as_json()["structure"] if e["name"] == "fin_lift_slope"]
    assert carried["estimate"] > 6.5, carried  # else this catalogue does not test what it is meant to
    assert carried["ci95"][0] <= carried["estimate"] <= carried["ci95"][1], carried


def test_a_structure_worse_than_the_file_model_on_held_out_windows_is_not_kept(tethys):
    # A catalogue that can only make the model worse: z_G held above the centre of buoyancy (top-heavy).
    settings = load_structure_settings()
    top_heavy = CoefficientPrior("z_g", 0.0001, -0.02, -0.019, 0.001, "test: an unstable vehicle")
    structure = replace(settings, coefficients=(top_heavy,))
    vehicle = tethys
    tables = [tabulate(identify_log(log_entry(str(path))), vehicle) for path in sorted(DATA.glob("*.csv"))]
    for diagnosis in diagnose_missions(tables, vehicle, load_calibration_settings(), structure):
        result = diagnosis.as_json()
        assert diagnosis.structure is None and result["structure"] == [] and diagnosis.vehicle is vehicle
        assert result["adequacy"]["verdict"] == "inadequate"
        (message,) = [f for f in result["adequacy"]["failed"] if "did worse on held-out windows" in f]
        identified, file_model = (float(v) for v in re.findall(r"\(([\d.e+-]+) deg against ([\d.e+-]+) deg", message)[0])
        assert identified > file_model == pytest.approx(result["heldout"]["pitch_rmse_deg_after"], rel=0.1)


def test_bad_structure_catalogue_is_one_line(tmp_path):
    path = tmp_path / "structure.yaml"
    path.write_text("coefficients: {Mfoo: {prior_sd: 1, bounds: [0, 1], step: 0.1}}\neffect_prior_sd: {}\n"
                    "identifiability: {}\nadequacy: {}\n")
    with pytest.raises(ConfigError, match=r"structure\.yaml: coefficients\.Mfoo: not a vehicle coefficient"):
        load_structure_settings(path)


def test_a_typo_in_the_adequacy_thresholds_is_one_line(tmp_path):
    path = tmp_path / "structure.yaml"
    path.write_text(default_structure_path().read_text().replace("max_rmse_to_floor_with_speed:", "max_rmse_to_floor:"))
    with pytest.raises(ConfigError, match=r"structure\.yaml: adequacy\.max_rmse_to_floor: unknown key") as info:
        load_structure_settings(path)
    assert "\n" not in str(info.value)


@pytest.mark.parametrize("shipped, typo, message", [
    ("split_windows: [3]", "split_windows: [3, 1]", r"fit\.split_windows: \[3, 1\]: every entry cuts"),
    ("refined_starts: 2", "refined_starts: 0", r"fit\.refined_starts: expected a positive number"),
    ("max_windows_per_vehicle: 240", "max_windows_per_vehicle: 0",
     r"fit\.max_windows_per_vehicle: expected a positive number"),
])
def test_a_fit_setting_out_of_range_is_one_line(tmp_path, shipped, typo, message):
    path = tmp_path / "structure.yaml"
    text = default_structure_path().read_text()
    assert shipped in text
    path.write_text(text.replace(shipped, typo))
    with pytest.raises(ConfigError, match=r"structure\.yaml: " + message) as info:
        load_structure_settings(path)
    assert "\n" not in str(info.value)


@pytest.mark.parametrize("logs", [1, 5, 12, 500])
def test_logs_fitted_together_share_the_vehicles_windows_evenly(logs):
    structure = load_structure_settings()
    per_log, per_vehicle = structure.fit.max_windows_per_log, structure.fit.max_windows_per_vehicle
    prepared = PreparedLog(None, WindowSelection(150, np.arange(0, 100 * 150, 150), np.zeros(0, int), {}))
    starts = structure_windows(prepared, structure, logs).starts
    assert starts.size == min(per_log, max(1, per_vehicle // logs)) and np.unique(starts).size == starts.size
    assert starts.size * min(logs, per_vehicle) <= per_vehicle  # one window each at least, beyond the cap
    assert starts[0] == 0 and starts[-1] >= 50 * 150 or starts.size == 1  # spread over the log, not its start


def test_effect_prior_spreads_are_held_in_si():
    settings = load_structure_settings()
    assert settings.effect_prior_sd["elevator_offset"] == pytest.approx(math.radians(2.0))
    assert settings.effect_prior_sd["buoyancy_offset"] == pytest.approx(0.7)


def test_the_calibration_records_the_identified_structure(gazebo, tethys):
    results, report = gazebo
    for result in results:
        calibration = Calibration.read(report / f"{result['mission']}.calibration.yaml")
        assert calibration.vehicle_files == tuple(str(p) for p in tethys.files)
        identified = {c.name: c.value for c in calibration.structure}
        assert identified == pytest.approx({e["name"]: e["estimate"] for e in result["structure"]}, rel=1e-12)
        model = calibration.vehicle_model(tethys)
        assert all(getattr(model.coefficients, n) == pytest.approx(v, rel=1e-12) for n, v in identified.items())
        assert Calibration.from_dict(calibration.to_dict()).version == calibration.version


def test_a_window_far_costlier_than_the_others_is_weighted_down_to_the_cap_and_no_other_is():
    rng = np.random.default_rng(int(os.environ.get("LRAUV_TEST_SEED", "0")) + 37)
    rows = [slice(k * 50, (k + 1) * 50) for k in range(21)]
    residual = rng.normal(size=21 * 50)
    odd = int(rng.integers(21))
    residual[rows[odd]] *= rng.uniform(10.0, 40.0)  # a window the model cannot fly
    weights = window_weights(np.append(residual, rng.normal(size=5)), rows, 9.0)  # prior rows after the windows
    costs = np.array([0.5 * np.sum(residual[r] ** 2) for r in rows])
    assert np.all(np.delete(weights, odd) == 1.0)
    assert weights[odd] < 1.0
    assert 0.5 * np.sum((weights[odd] * residual[rows[odd]]) ** 2) == pytest.approx(9.0 * np.median(costs))

"""Structural identification on the second plant (`pipeline.synth.second_plant`), which calibration never reads.

A two-hour mission in still water of one density (the plant's current, internal waves, pitch-sensor bias
and density step off), from the default tethys.yaml. The plant carries 31.7 kg of battery on its tray where
tethys.yaml says 26 kg, has no added-mass Coriolis terms and a rigid hull. The truth is read here from the
plant file; the diagnosis sees only the log. (The pycnocline with the log's CTD: `test_ctd_second_plant.py`.)
"""
import json
import math
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from pipeline.cli import main
from pipeline.synth import load_synth_settings
from pipeline.synth.second_plant import load_plant_config, write_plant_with
from pipeline.synth.second_plant_mission import synthesise_plant_mission, synthesise_second_plant_mission
from pipeline.vehicle.config import load_vehicle_config

sys.path.insert(0, str(Path(__file__).resolve().parent))
from hidden import BASE_SEED  # noqa: E402


def still_water_plant(folder: Path) -> Path:
    """The shipped plant with its current, internal waves and pitch-sensor bias off and one density."""
    return write_plant_with((), folder / "still_water.yaml")


@pytest.fixture(scope="module")
def identified(tmp_path_factory):
    folder = tmp_path_factory.mktemp("plant")
    plant = still_water_plant(folder)
    seed = BASE_SEED + 500
    mission = synthesise_second_plant_mission(folder / "archive", duration_s=7200.0, seed=seed, plant_file=plant)
    out = folder / "diagnosis.json"
    assert main(["diagnose", str(mission.log_path), "--json", str(out), "--report", str(folder / "report")]) == 0
    (result,) = json.loads(out.read_text())
    identified_file = load_vehicle_config(folder / "report" / "tethys.identified.yaml")
    return (load_plant_config(plant), result, {entry["name"]: entry for entry in result["structure"]}, f"seed {seed}",
            identified_file)


def test_the_battery_mass_on_the_tray_is_identified(identified):
    plant, result, structure, context, _ = identified
    movable = structure["movable_mass"]
    assert result["adequacy"]["failed_before_structure"] and movable["prior"]["centre"] == 26.0, context
    assert movable["estimate"] == pytest.approx(plant.coefficients.battery_mass, rel=0.04), context


def test_a_rigid_hull_in_water_of_one_density_gets_no_depth_term(identified):
    _, result, structure, context, _ = identified
    volume_per_depth = structure["volume_per_depth"]
    prior_sd = volume_per_depth["prior"]["sd"]
    assert abs(volume_per_depth["estimate"]) < 0.2 * prior_sd and volume_per_depth["unit"] == "m3/m", context
    assert result["heldout"]["pitch_rmse_deg_after"] < 0.05 * result["heldout"]["pitch_rmse_deg_before"], context


def test_the_floor_counts_the_speed_sensors_noise_of_a_plant_it_did_not_model(identified):
    """The logged speed's noise is estimated from the log as the synthesiser's sensor has it (the truth, read
    here from configs/synth.yaml), and it raises the floor the held-out RMSE is judged against."""
    _, result, _, context, _ = identified
    evidence = result["adequacy"]["evidence"]
    assert evidence["speed_noise_m_s"] == pytest.approx(load_synth_settings().flight.noise.speed, rel=0.15), context
    assert evidence["noise_floor_with_speed_deg"] > 1.2 * evidence["noise_floor_deg"], f"{context}: {evidence}"


def test_the_identified_model_carries_the_logs_elevator_lag_as_the_vehicles_delay(identified):
    """From one log a lag of the elevator is the vehicle's delay (`elevator_delay`, 0 in tethys.yaml), carried into
    the identified model with the lag's interval: the catalogue on that model names no lag beside it."""
    _, result, structure, context, _ = identified
    delay = structure["elevator_delay"]
    assert delay["prior"]["centre"] == 0.0 and delay["unit"] == "s", context
    assert delay["ci95"][0] <= delay["estimate"] <= delay["ci95"][1] and not delay["at_bound"], context
    assert "elevator_lag" not in {cause["name"] for cause in result["causes"]}, context


def test_effects_one_log_cannot_tell_from_its_own_structure_are_reported_untested(identified):
    """From one log an x_G offset is x_G's, a buoyancy offset ρ's, a lift-slope scale the lift slope's and a damping
    scale M_q|q|'s (the identified file carries them): the diagnosis says that it tested none of them, with the
    coefficient it cannot tell each from, rather than reporting nothing found."""
    _, result, _, context, identified_file = identified
    mission = result["mission"]
    absorbed = {a["name"]: a for a in result["absorbed_by_structure"]}
    report = (identified_file.files[-1].parent / f"{mission}.md").read_text()
    assert all(f"`{effect}` was not tested" in report for effect in absorbed), context
    carriers = {"cg_x_offset": "x_g_fixed", "buoyancy_offset": "rho", "lift_slope_scale": "fin_lift_slope",
                "pitch_damping_scale": "Mqq"}
    for effect, carrier in carriers.items():
        assert effect in absorbed, f"{context}: {effect} not reported, {sorted(absorbed)}"
        key, members = f"{mission}:{effect}", absorbed[effect]["class"]
        explained = result["structure_identifiability"]["effects_explained_by_structure"].get(key, {"with": []})
        assert key in members and carrier in {*members, *explained["with"]}, f"{context}: {effect} {members}"
    assert not set(absorbed) & {c["name"] for c in result["causes"]}, context


def test_a_carried_coefficients_interval_is_that_of_the_value_the_file_holds(identified):
    """From one log the file holds M_q|q| times the log's damping scale, dCL times its lift-slope scale, x_G plus its
    x_G offset, ...: the log determines those, not each factor alone. Every interval, and the file's covariance, is
    that of the value held: the covariance's s.d. (jackknife plus Laplace) matches the interval's half-width (the
    larger of the two, the jackknife's with a t quantile)."""
    _, result, structure, context, identified_file = identified
    known = identified_file.uncertainty
    assert known.names == tuple(structure), context
    for (name, entry), sd in zip(structure.items(), [math.sqrt(v) for v in known.covariance.diagonal()]):
        half = (entry["ci95"][1] - entry["ci95"][0]) / 2
        assert entry["ci95_clipped"] or 0.85 * half <= 1.96 * sd <= 1.5 * half, f"{context}: {name} {entry}, s.d. {sd:.4g}"


def test_logs_identified_together_leave_what_their_effects_share_in_the_file(tmp_path):
    """Two still-water logs of one vehicle, flown with one buoyancy offset (size and sign drawn), identified together
    from tethys.yaml: the data cannot tell a shared offset from ρ, so the file must carry what their effects share.
    A third log with the same offset, diagnosed on that file, then names no buoyancy offset. (Left to the prior,
    which puts most of a shared offset in the logs' effects, every effect-free mission diagnosed on a file identified
    from two references named one: `python -m pipeline.bench seeds --references 2`.)"""
    from pipeline.bench import _log_tables
    from pipeline.calibration_settings import load_calibration_settings
    from pipeline.diagnose import diagnose_missions
    from pipeline.diagnose.structure import write_identified_vehicle

    rng = np.random.default_rng(BASE_SEED + 510)
    offset = float(rng.choice([-1.0, 1.0]) * rng.uniform(0.2, 0.4))
    plant = still_water_plant(tmp_path)
    tables = []
    for k in range(3):
        mission = synthesise_second_plant_mission(tmp_path / f"m{k}", duration_s=3600.0, seed=BASE_SEED + 511 + k,
                                                  effect=("buoyancy_offset", offset), plant_file=plant,
                                                  start_s=1.7e9 + k * 86400.0)
        vehicle, log_tables = _log_tables(str(mission.log_path))
        tables.append(log_tables)
    settings = load_calibration_settings()
    first, second = diagnose_missions(tables[:2], vehicle, settings)
    assert first.structure is not None and first.structure is second.structure
    identified = load_vehicle_config(write_identified_vehicle(first.structure, vehicle, tmp_path / "tethys.yaml"))
    (third,) = diagnose_missions(tables[2:], identified, settings)
    result = third.as_json()
    estimate = result["parameters"]["buoyancy_offset"]
    context = f"hidden {offset:.3f} kg on all three; the third log's estimate {estimate:.3f} kg"
    assert "buoyancy_offset" not in {c["name"] for c in result["causes"]}, context
    assert abs(estimate) < 0.25 * abs(offset), context


def fly_slow_through_a_buoyancy_sweep(folder: Path, seed: int, **plant_coefficients: float) -> Path:
    """A 1 h still-water log of the plant with ``plant_coefficients`` replaced, flown at 0.6-0.8 m/s through the
    commissioning buoyancy sweep (+-300 cc): at the slowest speeds the fins carry up to 3 N of net weight."""
    plant = write_plant_with((), folder / "plant.yaml", **plant_coefficients)
    settings = load_synth_settings()
    slow = replace(settings, plan=replace(settings.plan, speed_range=(0.6, 0.8)))
    mission = synthesise_plant_mission(load_plant_config(plant), folder / "archive", np.random.default_rng(seed),
                                       start_s=1.7e9, duration_s=3600.0, settings=slow, buoyancy_sweep=True)
    return mission.log_path


def test_fins_flown_past_their_stall_are_identified_to_stall_there_and_keep_their_lift(tmp_path):
    """The plant's LiftDrag fins stall at an angle drawn here and keep their lift past it; tethys.yaml's fins
    (robsFins.m) stall at 30 deg and keep none. Drawn between 0.10 and 0.13 rad, the stall lies inside what such a
    log flies (with a stall of 0.14 rad its windows reached 0.13 rad at most). From tethys.yaml the identified
    stall lies inside the angles the windows flew, near the plant's, with most of the lift kept past it: from the
    file's stall alone no sample would move either (`pipeline.diagnose.structure.stalled_fin_start`). The model's
    fins are not the plant's (a cross-flow term, their own lift slope and moment arm), so the stall it finds is
    its own: with LRAUV_TEST_SEED 20261213 to 20261216, 12 % low, 6 % high, 6 % low and 3 % low, the lift kept 1.02,
    0.93, 1.03 and 1.04."""
    rng = np.random.default_rng(BASE_SEED + 520)
    stall = float(rng.uniform(0.10, 0.13))
    log = fly_slow_through_a_buoyancy_sweep(tmp_path, int(rng.integers(2**32)), fin_stall_angle=stall)
    out = tmp_path / "diagnosis.json"
    assert main(["diagnose", str(log), "--json", str(out), "--report", str(tmp_path / "report")]) == 0
    (result,) = json.loads(out.read_text())
    structure = {entry["name"]: entry for entry in result["structure"]}
    identified, kept = structure["fin_stall_angle"], structure["fin_lift_kept_past_stall"]
    flown = load_vehicle_config(tmp_path / "report" / "tethys.identified.yaml").envelope.fin_angle_of_attack
    context = f"plant's stall {stall:.3f} rad, flown to {flown:.3f}; identified {identified}, lift kept {kept}"
    assert identified["estimate"] < flown and identified["estimate"] == pytest.approx(stall, rel=0.4), context
    assert kept["estimate"] > 0.5 and not kept["at_bound"], context


def test_an_effect_its_own_log_cannot_test_is_named_on_a_file_identified_from_a_reference(tmp_path):
    """Issue 11's workflow in small (`python -m pipeline.bench seeds --references 1 --buoyancy-sweep` in full): one
    effect-free 2 h reference of the shipped plant flown through the commissioning buoyancy sweep, identified from
    tethys.yaml and written as a vehicle file; then a 2 h mission of the plant with one catalogue effect hidden, kind
    and size drawn here. Diagnosed on its own log the effect is named within 25 % or reported untested
    (`absorbed_by_structure`), never missed without a word; diagnosed on the reference's file it is named within 25 %
    (on five seeds of that bench, 50 of 50)."""
    from pipeline.bench import _log_tables
    from pipeline.calibration_settings import load_calibration_settings
    from pipeline.diagnose import diagnose_missions
    from pipeline.diagnose.structure import write_identified_vehicle
    from pipeline.synth import EffectsRequest
    from pipeline.vehicle.extensions import CATALOGUE

    rng = np.random.default_rng(BASE_SEED + 530)
    kind = str(rng.choice([spec.name for spec in CATALOGUE]))
    plant, synth, settings = load_plant_config(), load_synth_settings(), load_calibration_settings()
    reference = synthesise_plant_mission(plant, tmp_path / "reference", np.random.default_rng(int(rng.integers(2**32))),
                                         start_s=1.6e9, duration_s=7200.0, settings=synth, buoyancy_sweep=True)
    mission = synthesise_plant_mission(plant, tmp_path / "mission", np.random.default_rng(int(rng.integers(2**32))),
                                       start_s=1.7e9, duration_s=7200.0, settings=synth,
                                       hidden_effects=EffectsRequest(drawn=frozenset({kind})))
    truth = mission.extensions.in_units()[kind]
    vehicle, reference_tables = _log_tables(str(reference.log_path))
    _, tables = _log_tables(str(mission.log_path))

    def named_right(result: dict) -> bool:
        causes = {c["name"]: c["estimate"] for c in result["causes"]}
        return kind in causes and abs(causes[kind] - truth) <= 0.25 * abs(truth)

    (alone,) = (d.as_json() for d in diagnose_missions([tables], vehicle, settings))
    untested = [a["name"] for a in alone["absorbed_by_structure"]]
    context = f"hidden {kind} {truth:.4g}; on its own log named {alone['causes']}, untested {untested}"
    assert named_right(alone) or kind in untested, context
    (identified,) = diagnose_missions([reference_tables], vehicle, settings)
    assert identified.structure is not None, context
    file = load_vehicle_config(write_identified_vehicle(identified.structure, vehicle, tmp_path / "tethys.yaml"))
    (on_file,) = (d.as_json() for d in diagnose_missions([tables], file, settings))
    assert named_right(on_file), f"{context}; on the reference's file named {on_file['causes']}"

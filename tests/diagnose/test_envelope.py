"""A vehicle file identified from logs states the envelope they flew (``envelope:``); a later log's held-out windows
beyond it are counted and reported apart. The mission's speed plan is drawn; which windows fly beyond is judged
here from the synthesiser's truth (the commanded speeds), the diagnosis sees the log and the file only."""
import json
import math
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import yaml

from pipeline.archive import build_tables, read_log
from pipeline.calibration_settings import load_calibration_settings
from pipeline.diagnose import diagnose_prepared, prepare_log
from pipeline.diagnose.report import markdown
from pipeline.errors import ConfigError
from pipeline.synth import EffectsRequest, MissionSpec, load_synth_settings, synthesise_mission
from pipeline.vehicle.config import FlightEnvelope, load_vehicle_config

sys.path.insert(0, str(Path(__file__).resolve().parent))
from hidden import BASE_SEED  # noqa: E402

SLOW, FAST = 0.6, 1.2


def _file_with_envelope(folder: Path, tethys, envelope: dict) -> Path:
    path = folder / "identified.yaml"
    path.write_text(yaml.safe_dump({"name": "tethys", "base": str(tethys.files[-1]), "envelope": envelope}))
    return path


@pytest.fixture(scope="module")
def two_speed_mission(tmp_path_factory, tethys):
    """A 1.5 h first-plant mission whose speed commands alternate between two levels, 0.6 m/s apart."""
    folder = tmp_path_factory.mktemp("envelope")
    settings = load_synth_settings()
    settings = replace(settings, plan=replace(settings.plan, speed_range=(SLOW, FAST), speed_quantum=FAST - SLOW))
    seed = BASE_SEED + 830
    mission = synthesise_mission(MissionSpec(tethys, 1.7e9, 5400.0, settings, EffectsRequest()), folder / "archive",
                                 np.random.default_rng(seed))
    commands = json.loads(mission.truth_path.read_text())["plan"]["speed_commands"]
    return folder, build_tables(read_log(mission.log_path)), commands, f"seed {seed}, speed commands {commands}"


def _commanded(commands, t0: float, t1: float) -> float | None:
    """The one speed command over [t0, t1] [s since 1970], from a minute after it was given; None otherwise."""
    times = [t for t, _ in commands]
    i = int(np.searchsorted(times, t0, side="right")) - 1
    held_until = times[i + 1] if i + 1 < len(times) else math.inf
    return commands[i][1] if t0 >= times[i] + 60.0 and t1 <= held_until else None


def test_held_out_windows_beyond_the_files_speeds_are_counted_and_reported_apart(two_speed_mission, tethys):
    folder, tables, commands, context = two_speed_mission
    settings = load_calibration_settings()
    vehicle = load_vehicle_config(_file_with_envelope(folder, tethys, {
        "speed": [SLOW - 0.1, SLOW + 0.1], "fin_angle_of_attack": 1.5, "source": "slow logs"}))
    prepared = prepare_log(tables, vehicle, settings)
    (diagnosis,) = diagnose_prepared([prepared], vehicle, settings)
    check = diagnosis.envelope
    assert check is not None and check.envelope == vehicle.envelope, context
    data, windows = prepared.data, prepared.windows
    flown = [_commanded(commands, data.time[s], data.time[s + windows.length - 1]) for s in windows.heldout_starts]
    assert SLOW in flown and FAST in flown, context
    for command, outside in zip(flown, check.outside):
        if command is not None:
            assert outside == (command == FAST), context
    result = diagnosis.as_json()["envelope"]
    assert result["heldout_windows"] == diagnosis.heldout_windows == check.outside.size
    assert result["heldout_windows_outside"] == int(check.outside.sum())
    assert result["outside_speed_m_s"][0] > SLOW + 0.15, context
    per_window = np.degrees(np.sqrt(np.mean(diagnosis.heldout_after.pitch ** 2, axis=1)))
    inside = per_window[~check.outside]
    assert result["pitch_rmse_deg_inside"] == pytest.approx(np.sqrt(np.mean(inside ** 2)), rel=1e-9)
    report = markdown(diagnosis, {"regressors": "r.png", "heldout": "h.png", "xcorr": "x.png"}).splitlines()
    assert report[4].startswith(f"{result['heldout_windows_outside']} of {result['heldout_windows']} held-out windows "
                                "flew beyond the envelope"), report[:6]


def test_fins_beyond_the_files_angle_of_attack_put_every_window_outside(two_speed_mission, tethys):
    folder, tables, _, context = two_speed_mission
    settings = load_calibration_settings()
    vehicle = load_vehicle_config(_file_with_envelope(folder, tethys, {
        "speed": [0.0, 3.0], "fin_angle_of_attack": 0.0, "source": "fins held level"}))
    (diagnosis,) = diagnose_prepared([prepare_log(tables, vehicle, settings)], vehicle, settings)
    result = diagnosis.as_json()["envelope"]
    assert result["heldout_windows_outside"] == result["heldout_windows"] > 0, context
    assert result["pitch_rmse_deg_inside"] is None and result["outside_max_fin_angle_of_attack_deg"] > 1.0, context


def test_a_file_without_an_envelope_reports_none(two_speed_mission, tethys):
    _, tables, _, _ = two_speed_mission
    settings = load_calibration_settings()
    (diagnosis,) = diagnose_prepared([prepare_log(tables, tethys, settings)], tethys, settings)
    assert diagnosis.envelope is None and diagnosis.as_json()["envelope"] is None


def test_the_envelope_is_read_with_the_file_and_dropped_by_a_changed_model(tmp_path, tethys):
    vehicle = load_vehicle_config(_file_with_envelope(tmp_path, tethys, {
        "speed": [0.7, 1.3], "fin_angle_of_attack": 0.12, "source": "two logs"}))
    assert vehicle.envelope == FlightEnvelope(0.7, 1.3, 0.12, "two logs")
    assert vehicle.replace().envelope is vehicle.envelope and vehicle.replace(Mqq=-400.0).envelope is None
    assert load_vehicle_config(tethys.files[-1]).envelope is None


@pytest.mark.parametrize("envelope, message", [
    ({"speed": [0.7, 1.3]}, "envelope: expected a mapping with 'speed', 'fin_angle_of_attack' and optionally 'source'"),
    ({"speed": [1.3, 0.7], "fin_angle_of_attack": 0.1}, "envelope.speed: expected [low, high] in m/s"),
    ({"speed": [0.7, "fast"], "fin_angle_of_attack": 0.1}, "envelope.speed: expected [low, high] in m/s"),
    ({"speed": [0.7, 1.3], "fin_angle_of_attack": 12.0}, "envelope.fin_angle_of_attack: expected an angle in rad"),
])
def test_a_bad_envelope_is_one_line_naming_the_file(tmp_path, tethys, envelope, message):
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump({"name": "tethys", "base": str(tethys.files[-1]), "envelope": envelope}))
    with pytest.raises(ConfigError) as error:
        load_vehicle_config(path)
    assert "bad.yaml" in str(error.value) and message in str(error.value) and "\n" not in str(error.value)

"""Static trim of the logs window selection refuses: the real Gazebo-Tethys CSVs and a quasi-static plant
written here (not the project's model) with a seeded x_G shift and buoyancy offset."""
from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from pipeline.archive import MissionTables, identify_log, log_entry
from pipeline.cli import main
from pipeline.diagnose.static_trim import load_static_trim_settings, pitch_balance_samples, static_trim, trim_series
from pipeline.runner import tabulate
from pipeline.vehicle.config import default_vehicle_path, load_vehicle_config

DATA = Path(__file__).resolve().parents[1] / "data" / "lrauv-app-csv"
VBS_LOGS = sorted((DATA / "testDepthVBS").glob("*.csv"))
PITCH_MASS = DATA / "testPitchMass" / "202108110141_202108110152.csv"
SEED = int(os.environ.get("LRAUV_TEST_SEED", "20261213"))


@pytest.fixture(scope="module")
def vehicle():
    return load_vehicle_config(default_vehicle_path())


@pytest.fixture(scope="module")
def settings():
    return load_static_trim_settings()


def tabulate_log(path, vehicle):
    return tabulate(identify_log(log_entry(path)), vehicle)


def _estimates(result):
    return {e.name: e for e in result.estimates}


def _inside(value, ci):
    return ci[0] <= value <= ci[1]


def test_battery_test_recognised_and_x_g_per_mm_is_m_batt_over_m(vehicle, settings):
    tables = tabulate_log(PITCH_MASS, vehicle)
    result = static_trim(tables, vehicle, settings)
    assert result.test_kind == "surface_battery"
    per_mm = _estimates(result)["x_g_per_battery_travel"]
    public = settings.public["battery_mass"]["value"] / vehicle.coefficients.mass
    assert _inside(abs(per_mm.value), tuple(sorted(map(abs, per_mm.ci95))))
    assert _inside(public, tuple(sorted(map(abs, per_mm.ci95))))
    # the project's 26 kg battery does not explain the pitch this log holds
    assert not _inside(vehicle.coefficients.movable_mass / vehicle.coefficients.mass, tuple(sorted(map(abs, per_mm.ci95))))
    # sign: x_G moves against tan(theta) (-z_G d tan(theta)/dx), so opposite to the raw pitch-battery correlation
    series = trim_series(tables)
    use = pitch_balance_samples(series, settings)
    correlation = np.corrcoef(series.battery[use], np.tan(series.pitch[use]))[0, 1]
    assert per_mm.ci95[1] < 0 or per_mm.ci95[0] > 0, "the sign must be determined"
    assert np.sign(per_mm.value) == -np.sign(correlation)


@pytest.mark.parametrize("log", VBS_LOGS, ids=lambda p: p.stem)
def test_buoyancy_engine_test_recognised_and_balances_physical(log, vehicle, settings):
    result = static_trim(tabulate_log(log, vehicle), vehicle, settings)
    assert result.test_kind == "buoyancy_engine"
    found = _estimates(result)
    public_volume = settings.public["neutral_volume"]["value"] * 1e6
    # within 2 % of osrf/lrauv's 500 cc (0.1 N of net weight); the intervals of 3 of 5 runs hold it (see below)
    assert abs(found["neutral_volume"].value - public_volume) < 0.02 * public_volume
    zww = found["Zww"]
    assert zww.ci95[1] < 0 and abs(zww.value / settings.public["Zww"]["value"] - 1) < 0.15
    x_v = found["buoyancy_engine_x"]
    assert x_v.ci95[1] < 0, "the engine sits aft of the centre of buoyancy: less volume pitches nose up"


def test_neutral_volume_intervals_hold_the_public_value_in_most_runs(vehicle, settings):
    public_volume = settings.public["neutral_volume"]["value"] * 1e6
    held = [_inside(public_volume, _estimates(static_trim(tabulate_log(p, vehicle), vehicle, settings))
                    ["neutral_volume"].ci95) for p in VBS_LOGS]
    assert sum(held) >= 3, held


def _plant(vehicle, rng, x_g_shift, volume_offset):
    """Quasi-static plant written for this test: pitch I θ'' = hydrostatic moment − d q|q| − c q, heave
    (m + m_a) w' = ρ g (V_n − V) + Z_ww w|w|, explicit Euler at 0.05 s, logged every 0.4 s with noise."""
    vc = vehicle.coefficients
    dt, every = 0.05, 8
    n = int(1800 / dt)
    t = np.arange(n) * dt
    plateau = rng.uniform(0.015, 0.028) * rng.choice([-1.0, 1.0])
    cycle = np.mod(t, 300.0)
    battery = np.interp(cycle, [0, 60, 60 + abs(plateau) / 0.0007, 150, 150 + abs(plateau) / 0.0007, 300],
                  [0, 0, plateau, plateau, 0, 0])
    neutral = 5.0e-4 + volume_offset
    volume = neutral + np.interp(t, [0, 200, 400, 900, 1300, 1800], [0, 0, -2.0e-4, -2.0e-4, 1.0e-4, 0])
    z_ww = rng.uniform(-700, -500)
    x_v = -0.3
    inertia, heave_mass = vc.Iyy - vc.Mqdot, vc.mass - vc.Zwdot
    x_g0 = x_g_shift
    theta = q = w = 0.0
    z = 5.0
    rows = []
    for i in range(n):
        x_g = x_g0 + vc.movable_mass * battery[i] / vc.mass
        dv = volume[i] - neutral
        moment = (-vc.z_g * vc.mass * vc.g * np.sin(theta) - x_g * vc.mass * vc.g * np.cos(theta)
                  + x_v * vc.rho * vc.g * dv * np.cos(theta) - 400.0 * q * abs(q) - 5.0 * q)
        q += dt * moment / inertia
        theta += dt * q
        w += dt * (vc.rho * vc.g * (neutral - volume[i]) + z_ww * w * abs(w)) / heave_mass
        z += dt * w * np.cos(theta)
        if i % every == 0:
            rows.append((t[i], z, w * np.cos(theta), theta, q, battery[i], volume[i]))
    log = np.array(rows)
    m = len(log)
    noise = lambda sd: rng.normal(0.0, sd, m)  # noqa: E731
    theta_obs = log[:, 3] + noise(np.radians(0.05))
    state = pd.DataFrame({"time": log[:, 0], "u": 0.0, "q": np.gradient(theta_obs, 0.4), "z": log[:, 1] + noise(0.01),
                          "depth_rate": log[:, 2] + noise(0.001), "phi": 0.0, "theta": theta_obs, "valid": True})
    control = pd.DataFrame({"time": log[:, 0], "propeller_rate": 0.0, "mass_position": log[:, 5],
                            "buoyancy_volume": log[:, 6], "elevator": 0.0, "valid": True})
    # with the battery at 0, the engine's moment at the log's median volume acts as an x_G shift
    effective_x_g0 = x_g0 - x_v * vc.rho * (np.median(log[:, 6]) - neutral) / vc.mass
    truth = {"x_g_per_battery_travel": vc.movable_mass / vc.mass, "x_g_at_battery_zero": 1e3 * effective_x_g0,
             "neutral_volume": 1e6 * neutral, "Zww": z_ww, "buoyancy_engine_x": x_v}
    return MissionTables(state, control, {"mission_id": "plant"}), truth


PLANT_DRAWS = 12


def test_plant_with_known_trim_is_recovered_with_honest_intervals(vehicle, settings):
    """Twelve seeded draws of x_G shift, neutral volume, Z_ww and battery plateau: every estimate is close to the
    truth, and the 95 % intervals hold it as often as 95 % intervals should. With 60 intervals and a true
    coverage of 95 %, 9 or more misses has a probability of 0.3 %: a test of the intervals that does not fail
    on an honest miss, as a check of each interval on its own would one time in twenty."""
    misses, checked = [], 0
    for draw in range(PLANT_DRAWS):
        rng = np.random.default_rng(SEED + draw)
        tables, truth = _plant(vehicle, rng, x_g_shift=rng.uniform(-0.002, 0.002) * rng.choice([-1, 1]),
                               volume_offset=rng.uniform(-3e-5, 3e-5))
        result = static_trim(tables, vehicle, settings)
        assert result.test_kind == "battery_and_buoyancy_engine"
        found = _estimates(result)
        assert set(found) >= set(truth)
        for name, value in truth.items():
            low, high = found[name].ci95
            assert abs(found[name].value - value) <= 2.0 * (high - low), (draw, name, value, found[name])
            checked += 1
            if not low <= value <= high:
                misses.append((draw, name, value, found[name].value, found[name].ci95))
    assert checked == 5 * PLANT_DRAWS
    assert len(misses) <= 8, misses


def test_cli_turns_a_refused_log_into_a_static_trim_report(tmp_path):
    out = tmp_path / "trim.json"
    assert main(["diagnose", str(VBS_LOGS[0]), "--json", str(out)]) == 0
    [entry] = json.loads(out.read_text())
    assert entry["test_kind"] == "buoyancy_engine" and "no window of normal flight" in entry["refused"]
    names = {e["name"]: e for e in entry["static_trim"]["estimates"]}
    assert {"neutral_volume", "Zww", "buoyancy_engine_x"} <= set(names)
    assert all(len(e["ci95"]) == 2 and e["compared_with"] for e in names.values())

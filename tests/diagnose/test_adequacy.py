"""Adequacy verdict on the first plant, and honest selection statistics at a bound."""
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from pipeline.calibrate import WindowProblem, fit, select_windows
from pipeline.calibration_settings import load_calibration_settings
from pipeline.diagnose.adequacy import floor_with_speed, ljung_box
from pipeline.diagnose.analysis import window_residuals
from pipeline.diagnose.selection import cross_validate, estimates_at_bound
from pipeline.mission_data import mission_data
from pipeline.structure_settings import load_structure_settings
from pipeline.vehicle.extensions import EXTENSION_NAMES, ModelExtensions

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from hidden import BASE_SEED, describe, draw_size, synthesise_and_diagnose  # noqa: E402
from open_loop import open_loop_tables  # noqa: E402


def test_first_plant_mission_is_adequate_and_its_structure_is_left_alone(tethys, tmp_path):
    rng = np.random.default_rng(BASE_SEED + 300)
    name = str(rng.choice(["elevator_offset", "cg_x_offset", "elevator_lag", "lift_slope_scale", "pitch_damping_scale"]))
    effects = {name: draw_size(name, rng)}
    result = synthesise_and_diagnose(tethys, effects, 3.0, BASE_SEED + 300, tmp_path)
    context = describe(BASE_SEED + 300, effects, result)
    assert result["adequacy"]["verdict"] == "adequate", f"{context}; {result['adequacy']}"
    assert result["structure"] == [] and result["structure_identifiability"] is None, context
    assert result["at_bound"] == [], context


def test_the_floor_with_the_speeds_noise_is_what_a_correct_model_leaves(tethys):
    """A yo-yo flown open loop by the fitted model itself, its logged speed given white noise of a drawn size:
    the correct model's held-out pitch RMSE is far above the pitch noise and close to the floor that adds the
    speed's noise, as close as one log's realisation of that noise allows (over 8 seeds of 3 h: 0.85-1.13 times
    it, so 0.7-1.4 is asked); with the exact speed the floor is the pitch noise."""
    settings, draws = load_calibration_settings(), load_structure_settings().adequacy.speed_floor_draws
    rng = np.random.default_rng(BASE_SEED + 303)
    speed_noise = float(rng.uniform(0.05, 0.15))
    tables = open_loop_tables(tethys, ModelExtensions(), 3.0, seed=int(rng.integers(1000)))
    noisy_state = tables.state.assign(u=tables.state["u"] + rng.normal(0.0, speed_noise, len(tables.state)))
    context = f"seed {BASE_SEED + 303}, speed noise {speed_noise:.3f} m/s"
    floors = {}
    for name, state in (("exact", tables.state), ("noisy", noisy_state)):
        data = mission_data(replace(tables, state=state), tethys, settings)
        windows = select_windows(data, settings)
        problem = WindowProblem(tethys, data, windows.heldout_starts, windows.length, EXTENSION_NAMES, settings)
        heldout = window_residuals(problem, problem.neutral)
        floors[name] = (data, heldout.pitch_rmse_deg, np.degrees(floor_with_speed(problem, problem.neutral, heldout,
                                                                                   draws)))
    exact, exact_rmse, exact_floor = floors["exact"]
    assert exact_floor == pytest.approx(np.degrees(exact.noise_pitch), rel=0.01), context
    noisy, rmse, floor = floors["noisy"]
    assert noisy.noise_speed == pytest.approx(speed_noise, rel=0.15), context
    assert rmse > 2.0 * np.degrees(noisy.noise_pitch), f"{context}: {rmse:.3f} deg; the speed's noise shows no effect"
    assert 0.7 < rmse / floor < 1.4, f"{context}: held-out {rmse:.3f} deg, floor {floor:.3f} deg"


def test_a_synthesised_mission_diagnosed_with_the_model_that_flew_it_is_near_the_floor_with_the_speeds_noise(
        tethys, tmp_path):
    """Closed-loop first-plant missions (the synthesiser's speed sensor, its controller, its logging): issue 11's
    1.5x of the noise floor holds against the floor with the speed's noise, not against the pitch noise alone."""
    rng = np.random.default_rng(BASE_SEED + 304)
    for seed in rng.integers(0, 2**31, size=2):
        result = synthesise_and_diagnose(tethys, {}, 1.0, int(seed), tmp_path / str(seed))
        evidence = result["adequacy"]["evidence"]
        context = f"seed {seed}: {evidence}"
        assert result["adequacy"]["verdict"] == "adequate", context
        assert evidence["rmse_to_floor_with_speed"] <= 1.5 and evidence["rmse_to_noise"] > 3.0, context


def test_bounded_leave_one_window_out_refits_stay_feasible_and_never_beat_the_fit(tethys):
    """An effect beyond its bound: the fit sits on the bound, and every refit without a window stays in the
    box; a left-out window's error is not below its in-sample error."""
    settings = load_calibration_settings()
    rng = np.random.default_rng(BASE_SEED + 301)
    truth = float(rng.uniform(1.5, 2.5))
    tables = open_loop_tables(tethys, ModelExtensions(lift_slope_scale=truth), 1.0, seed=int(rng.integers(1000)))
    narrow = replace(settings, bounds={**settings.bounds, "lift_slope_scale": (0.5, 0.8 * truth)})
    data = mission_data(tables, tethys, narrow)
    windows = select_windows(data, narrow)
    problem = WindowProblem(tethys, data, windows.fit_starts, windows.length, ["lift_slope_scale"], narrow)
    result = fit(problem)
    assert estimates_at_bound(problem, result.values).all(), f"truth {truth}, fit {result.values}"
    residual, jacobian = problem.residual_and_jacobian(result.values)
    cv = cross_validate(problem, result.values, residual, jacobian)
    assert np.all(cv.replicates >= problem.lower) and np.all(cv.replicates <= problem.upper)
    assert np.all(cv.window_pitch_error >= cv.window_pitch_fit_error * (1 - 1e-9))
    assert cv.pitch_rmse_deg >= cv.in_sample_pitch_rmse_deg * (1 - 1e-9)


def test_ljung_box_tells_white_noise_from_a_smooth_residual():
    rng = np.random.default_rng(BASE_SEED + 302)
    q_white, p_white = ljung_box(rng.normal(size=400), 10)
    q_smooth, p_smooth = ljung_box(np.cumsum(rng.normal(size=400)), 10)
    assert p_white > 1e-3 and p_smooth < 1e-10 and q_smooth > 10 * q_white

import math
import sys
from pathlib import Path

import numpy as np
import pytest

from pipeline.calibrate import CalibrationError, FreeCoefficient, WindowProblem, fit, select_windows
from pipeline.calibration_settings import load_calibration_settings
from pipeline.mission_data import mission_data
from pipeline.diagnose.selection import cross_validate, jackknife_interval
from pipeline.errors import ConfigError
from pipeline.vehicle.extensions import ModelExtensions

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from open_loop import open_loop_tables  # noqa: E402


@pytest.fixture(scope="module")
def settings():
    return load_calibration_settings()


def test_windows_avoid_gaps_faults_and_interleave_heldout(tethys, settings):
    tables = open_loop_tables(tethys, ModelExtensions(), 2.0, seed=1)
    tables.state.loc[1000:1040, "valid"] = False  # a 16 s gap
    tables.state.loc[5000:5600, "fault"] = True  # a catalogued fault
    data = mission_data(tables, tethys, settings)
    windows = select_windows(data, settings)
    every = np.sort(np.concatenate([windows.fit_starts, windows.heldout_starts]))
    length = windows.length
    assert length == round(settings.windows.length_s / data.controls.dt)
    for start in every:
        block = slice(start, start + length)
        assert data.usable[block].all()
    assert not any(s <= 1020 < s + length or s <= 5300 < s + length for s in every)
    assert windows.heldout_starts.size == every.size // 4
    assert set(windows.heldout_starts) == set(every[3::4])


def test_short_log_gets_shorter_windows_and_no_usable_log_is_an_error(tethys, settings):
    short = open_loop_tables(tethys, ModelExtensions(), 0.05, seed=2)  # 3 min: too few full-length windows
    data = mission_data(short, tethys, settings)
    windows = select_windows(data, settings)
    assert windows.length < round(settings.windows.length_s / data.controls.dt)
    assert windows.fit_starts.size >= settings.windows.min_windows
    shallow = open_loop_tables(tethys, ModelExtensions(), 0.25, seed=2)
    shallow.state["z"] = 0.5
    with pytest.raises(CalibrationError, match="openloop_2: no window of normal flight"):
        select_windows(mission_data(shallow, tethys, settings), settings)


def test_fit_recovers_a_random_offset_and_cv_matches_exact_refits(tethys, settings):
    rng = np.random.default_rng(20261213)
    truth = float(rng.choice([-1, 1]) * rng.uniform(1.0, 3.0))
    tables = open_loop_tables(tethys, ModelExtensions.from_units({"elevator_offset": truth}), 2.0, seed=3)
    data = mission_data(tables, tethys, settings)
    windows = select_windows(data, settings)
    problem = WindowProblem(tethys, data, windows.fit_starts, windows.length, ["elevator_offset"], settings)
    result = fit(problem)
    assert math.degrees(result.values[0]) == pytest.approx(truth, abs=0.02), f"truth {truth}"
    residual, jacobian = problem.residual_and_jacobian(result.values)
    cv = cross_validate(problem, result.values, residual, jacobian)
    for k in (0, problem.windows // 2):
        keep = np.delete(windows.fit_starts, k)
        exact = fit(WindowProblem(tethys, data, keep, windows.length, ["elevator_offset"], settings), result.values)
        assert math.degrees(cv.replicates[k, 0]) == pytest.approx(math.degrees(exact.values[0]), abs=2e-3)
    low, high = jackknife_interval(np.degrees(cv.replicates[:, 0]), math.degrees(result.values[0]))
    assert low < truth < high and high - low < 0.1


def test_bad_settings_file(tmp_path):
    path = tmp_path / "cal.yaml"
    path.write_text("windows: {}\ninputs: {}\nnoise_floor: {}\nfit: {jacobian_step: {}}\nbounds: {elevator_offset: [1, -1]}\nselection: {}\n")
    with pytest.raises(ConfigError, match=r"cal\.yaml: bounds\.elevator_offset: expected \[low, high\]"):
        load_calibration_settings(path)


@pytest.mark.parametrize("name, value", [("Muw", 4000.0), ("Mqq", 2000.0)])
def test_a_diverging_window_gives_a_bounded_residual_and_a_finite_jacobian(tethys, name, value):
    """A coefficient far outside any vehicle makes the simulation overflow (states ~1e299, then NaN); its
    residual is held at the configured divergence value and the Jacobian stays finite (least_squares refuses
    infinities)."""
    settings = load_calibration_settings()
    tables = open_loop_tables(tethys, ModelExtensions(), 0.5, seed=3)
    data = mission_data(tables, tethys, settings)
    windows = select_windows(data, settings)
    problem = WindowProblem(tethys, data, windows.fit_starts[:10], windows.length, ["elevator_offset"], settings,
                            coefficients=[FreeCoefficient(name, 1.0, -1e6, 1e6)])
    point = np.array([0.0, value])
    raw = problem.residuals_of(problem.simulate(point[None, :]))
    assert np.abs(raw).max() == settings.fit.diverged_residual
    residual, jacobian = problem.residual_and_jacobian(point)
    assert np.isfinite(residual).all() and np.isfinite(jacobian).all()
    assert np.isfinite((jacobian ** 2).sum(axis=0)).all()

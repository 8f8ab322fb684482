import math
import sys
from pathlib import Path

import numpy as np
import pytest

from pipeline.calibrate import CalibrationError, FreeCoefficient, WindowProblem, fit, select_windows, trim_windows
from pipeline.archive.grid import MissionTables
from pipeline.calibration_settings import load_calibration_settings
from pipeline.mission_data import mission_data
from pipeline.diagnose.selection import cross_validate, jackknife_interval
from pipeline.errors import ConfigError
from pipeline.vehicle.extensions import ModelExtensions

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))
from hidden import BASE_SEED  # noqa: E402
from open_loop import open_loop_tables  # noqa: E402


@pytest.fixture(scope="module")
def settings():
    return load_calibration_settings()


def test_windows_avoid_gaps_interleave_heldout_and_never_read_the_catalogue(tethys, settings):
    rng = np.random.default_rng(BASE_SEED + 400)
    tables = open_loop_tables(tethys, ModelExtensions(), 2.0, seed=1)
    tables.state.loc[1000:1040, "valid"] = False  # a 16 s gap
    data = mission_data(tables, tethys, settings)
    windows = select_windows(data, settings)
    every = np.sort(np.concatenate([windows.fit_starts, windows.heldout_starts]))
    length = windows.length
    assert length == round(settings.windows.length_s / data.controls.dt)
    for start in every:
        block = slice(start, start + length)
        assert data.usable[block].all()
    assert not any(s <= 1020 < s + length for s in every)
    assert windows.heldout_starts.size == every.size // 4
    assert set(windows.heldout_starts) == set(every[3::4])

    labelled = open_loop_tables(tethys, ModelExtensions(), 2.0, seed=1)
    labelled.state.loc[1000:1040, "valid"] = False
    start = int(rng.integers(0, len(labelled.state) - 3000))
    labelled.state.loc[start:start + int(rng.integers(300, 3000)), "fault"] = True  # a catalogued fault
    labelled.state["fault_kind"] = np.where(labelled.state["fault"], "elevator_loss", "")
    unlabelled = open_loop_tables(tethys, ModelExtensions(), 2.0, seed=1)
    unlabelled.state.loc[1000:1040, "valid"] = False
    for other in (labelled, MissionTables(unlabelled.state.drop(columns="fault"), unlabelled.control,
                                          unlabelled.metadata)):
        again = mission_data(other, tethys, settings)
        np.testing.assert_array_equal(again.usable, data.usable)
        assert again.exclusions == data.exclusions
        chosen = select_windows(again, settings)
        np.testing.assert_array_equal(chosen.fit_starts, windows.fit_starts)
        np.testing.assert_array_equal(chosen.heldout_starts, windows.heldout_starts)

    ruled_out = labelled.state["fault"].to_numpy(bool)
    kept = select_windows(mission_data(labelled, tethys, settings, excluded=ruled_out), settings)
    for start in np.concatenate([kept.fit_starts, kept.heldout_starts]):
        assert not ruled_out[start:start + length].any()


def test_windows_a_stretch_of_wrong_elevator_reads_are_trimmed_and_no_other(tethys, settings):
    """The logged elevator reads wrong (a drawn offset) over a drawn stretch: the windows there, which no
    catalogue marks, are left out by their residual, and normal windows are kept."""
    rng = np.random.default_rng(BASE_SEED + 401)
    tables = open_loop_tables(tethys, ModelExtensions(), 2.0, seed=4)
    n = len(tables.control)
    length = int(rng.integers(1500, 4500))  # 10-30 min at 0.4 s
    start = int(rng.integers(0, n - length))
    wrong = slice(start, start + length)
    tables.control.loc[start:start + length - 1, "elevator"] += np.radians(rng.choice([-1, 1]) * rng.uniform(1.5, 4.0))
    data = mission_data(tables, tethys, settings)
    windows = select_windows(data, settings)
    trimmed = trim_windows(tethys, data, windows, settings)
    size = windows.length
    for name in ("fit_starts", "heldout_starts"):
        before, after = getattr(windows, name), getattr(trimmed, name)
        inside = {s for s in before if s + size > wrong.start + size // 4 and s < wrong.stop - size // 4}
        assert inside and not inside & set(after), (name, start, length)
        normal = {s for s in before if s + size <= wrong.start or s >= wrong.stop}
        assert len(normal - set(after)) <= 0.02 * len(normal), (name, sorted(normal - set(after)))
    assert trimmed.rejected["residual beyond the robust limit"] == windows.used - trimmed.used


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
    raw = problem.residuals_of(point[None, :], problem.simulate(point[None, :]))
    assert np.abs(raw).max() == settings.fit.diverged_residual
    residual, jacobian = problem.residual_and_jacobian(point)
    assert np.isfinite(residual).all() and np.isfinite(jacobian).all()
    assert np.isfinite((jacobian ** 2).sum(axis=0)).all()

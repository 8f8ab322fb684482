"""The attitude sensor's mounting bias (``pitch_sensor_bias``): the logged pitch is the hull's plus the bias, and
the equations of motion never see it. Its size is drawn here; the fit sees only the log."""
import math
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from pipeline.archive.grid import MissionTables
from pipeline.calibrate import FreeCoefficient, WindowProblem, fit, select_windows
from pipeline.calibration_settings import load_calibration_settings
from pipeline.diagnose import prepare_log, structure_windows
from pipeline.diagnose.structure import identify_structure, write_identified_vehicle
from pipeline.mission_data import mission_data
from pipeline.structure_settings import load_structure_settings
from pipeline.vehicle.config import load_vehicle_config
from pipeline.vehicle.extensions import SPECS, ModelExtensions

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))
from hidden import BASE_SEED, draw_size  # noqa: E402
from open_loop import open_loop_tables, selection_on  # noqa: E402

BIAS = FreeCoefficient("pitch_sensor_bias", 5e-4, -0.0873, 0.0873)


def logged_with_bias(tables: MissionTables, bias: float) -> MissionTables:
    return MissionTables(tables.state.assign(theta=tables.state["theta"] + bias), tables.control, tables.metadata)


@pytest.fixture(scope="module")
def settings():
    return load_calibration_settings()


def test_a_known_bias_gives_the_residuals_of_an_aligned_sensor(tethys, settings):
    """The same flight logged by an aligned sensor and by one mounted ``bias`` off: with the bias in the vehicle
    file, or fitted, the residuals are those of the aligned sensor."""
    bias = math.radians(np.random.default_rng(BASE_SEED + 810).uniform(-2.0, 2.0))
    tables = open_loop_tables(tethys, ModelExtensions(), 0.5, seed=11)
    aligned = mission_data(tables, tethys, settings)
    windows = select_windows(aligned, settings)
    starts, length = windows.fit_starts[:12], windows.length
    plain = WindowProblem(tethys, aligned, starts, length, ["elevator_offset"], settings).residual(np.zeros(1))
    mounted = tethys.replace(pitch_sensor_bias=bias)
    logged = logged_with_bias(tables, bias)
    known = WindowProblem(mounted, mission_data(logged, mounted, settings), starts, length, ["elevator_offset"],
                          settings).residual(np.zeros(1))
    free = WindowProblem(tethys, mission_data(logged, tethys, settings), starts, length, ["elevator_offset"], settings,
                         coefficients=[BIAS])
    assert known == pytest.approx(plain, abs=1e-9), f"bias {math.degrees(bias):.3f} deg"
    # fitted, the windows' initial heave is re-derived from the unsmoothed pitch: equal to 1e-4 noise units
    assert free.residual(np.array([0.0, bias])) == pytest.approx(plain, abs=1e-4), f"bias {math.degrees(bias):.3f} deg"
    assert np.sqrt(np.mean(free.residual(np.zeros(2)) ** 2)) > 2.0 * np.sqrt(np.mean(plain ** 2))


def test_a_drawn_bias_is_told_apart_from_a_drawn_elevator_offset(tethys, settings):
    """An elevator offset moves the pitch the vehicle flies, and the depth rate with it; a sensor bias moves only
    the logged pitch. Both drawn, both fitted at once from neutral."""
    rng = np.random.default_rng(BASE_SEED + 811)
    bias = math.radians(rng.uniform(0.2, 1.5) * rng.choice([-1.0, 1.0]))
    offset = math.radians(rng.uniform(0.5, 2.0) * rng.choice([-1.0, 1.0]))
    tables = logged_with_bias(open_loop_tables(tethys, ModelExtensions(elevator_offset=offset), 1.0, seed=12), bias)
    data = mission_data(tables, tethys, settings)
    windows = select_windows(data, settings)
    problem = WindowProblem(tethys, data, windows.fit_starts, windows.length, ["elevator_offset"], settings,
                            coefficients=[BIAS])
    found_offset, found_bias = fit(problem).values
    context = (f"bias {math.degrees(bias):.3f} deg found {math.degrees(found_bias):.3f}; elevator offset "
               f"{math.degrees(offset):.3f} deg found {math.degrees(found_offset):.3f}")
    assert abs(found_bias - bias) < math.radians(0.05), context
    assert found_offset == pytest.approx(offset, rel=0.05), context


def test_a_trim_that_a_sensor_bias_within_its_tolerance_explains_is_not_named(tethys, settings):
    """No catalogue effect, the sensor mounted off by a drawn bias within ``pitch_sensor_sd_deg``: the selection
    finds a trim departure, but its interval, widened by the sensor's tolerance, holds no effect, so it is reported
    as within the uncertainty and not named. Without the tolerance the same departure is named."""
    rng = np.random.default_rng(BASE_SEED + 812)
    bias_deg = rng.uniform(0.4, 1.0) * settings.selection.pitch_sensor_sd_deg * rng.choice([-1.0, 1.0])
    tables = logged_with_bias(open_loop_tables(tethys, ModelExtensions(), 1.0, seed=13), math.radians(bias_deg))
    blind = replace(settings, selection=replace(settings.selection, pitch_sensor_sd_deg=0.0))
    named = selection_on(tables, tethys, blind)
    tolerant = selection_on(tables, tethys, settings)
    context = (f"bias {bias_deg:.3f} deg: named without the tolerance {[(c.name, c.estimate, c.ci95) for c in named.causes]}"
               f", with it {[(c.name, c.estimate, c.ci95) for c in tolerant.causes]}, within the uncertainty "
               f"{[(c.name, c.estimate, c.ci95) for c in tolerant.within_uncertainty]}")
    assert named.causes, context
    assert not tolerant.causes and tolerant.within_uncertainty, context


def test_an_effect_beyond_the_sensors_tolerance_is_still_named(tethys, settings):
    """A drawn x_G offset or elevator offset under a drawn sensor bias within its tolerance: named within 25 %."""
    rng = np.random.default_rng(BASE_SEED + 813)
    name = str(rng.choice(["cg_x_offset", "elevator_offset"]))
    size = draw_size(name, rng)
    bias_deg = rng.uniform(0.0, 1.0) * settings.selection.pitch_sensor_sd_deg * rng.choice([-1.0, 1.0])
    hidden = ModelExtensions(**{name: SPECS[name].to_si(size)})
    tables = logged_with_bias(open_loop_tables(tethys, hidden, 1.0, seed=14), math.radians(bias_deg))
    causes = {c.name: SPECS[c.name].from_si(c.estimate) for c in selection_on(tables, tethys, settings).causes}
    context = f"hidden {name} {size:.4g}, bias {bias_deg:.3f} deg: named {causes}"
    assert name in causes and causes[name] == pytest.approx(size, rel=0.25), context


def test_a_reference_logs_sensor_bias_is_carried_by_the_file_it_identifies(tethys, settings, tmp_path):
    """A vehicle file identified from a reference log whose sensor was mounted off by a drawn bias within its
    tolerance holds that bias in its trim. A later log, logged by an aligned sensor (the selection told so:
    tolerance 0), departs from the file by that trim: the file's covariance carries the reference sensor's
    tolerance, so the departure is within the uncertainty; identified without the tolerance, it is named."""
    rng = np.random.default_rng(BASE_SEED + 814)
    bias_deg = rng.uniform(0.4, 1.0) * settings.selection.pitch_sensor_sd_deg * rng.choice([-1.0, 1.0])
    structure = load_structure_settings()
    # one start from the file's values, on 20 windows: the mechanism, not the fit's search, is under test
    quick = replace(structure, fit=replace(structure.fit, prior_draws=0, split_windows=(), max_windows_per_log=20))
    reference = logged_with_bias(open_loop_tables(tethys, ModelExtensions(), 1.0, seed=21), math.radians(bias_deg))
    later = open_loop_tables(tethys, ModelExtensions(), 1.0, seed=22)
    aligned = replace(settings, selection=replace(settings.selection, pitch_sensor_sd_deg=0.0))
    found = {}
    for label, identifying in (("tolerant", settings), ("blind", aligned)):
        identification = identify_structure(tethys, [structure_windows(prepare_log(reference, tethys, identifying),
                                                                       quick)], identifying, quick)
        identified = load_vehicle_config(write_identified_vehicle(identification, tethys, tmp_path / f"{label}.yaml"))
        found[label] = selection_on(later, identified, aligned)
    context = f"reference bias {bias_deg:.3f} deg: " + "; ".join(
        f"{label}: named {[(c.name, c.estimate, c.ci95) for c in s.causes]}, within the uncertainty "
        f"{[(c.name, c.estimate, c.ci95) for c in s.within_uncertainty]}" for label, s in found.items())
    assert found["blind"].causes, context
    assert not found["tolerant"].causes and found["tolerant"].within_uncertainty, context

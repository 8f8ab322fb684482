"""Values that must not pass silently: physical ranges, units, isolated outliers, time running backwards.

Every case is a real ``.nc4`` written with the project's writer; ranges come from configs/physical_ranges.yaml.
"""
from __future__ import annotations

import numpy as np
import pytest

from pipeline.archive import build_tables, ingest_logs, read_log
from pipeline.archive.ranges import load_physical_ranges, variable_range
from pipeline.errors import ArchiveError
from pipeline.vehicle.config import shipped_vehicle

from test_bad_input import ELEVATOR, PITCH, START, series  # the same real-log helpers

N = 150


def refused(path) -> str:
    with pytest.raises(ArchiveError) as caught:
        build_tables(read_log(path))
    message = str(caught.value)
    assert message.startswith(f"{path}: ") and "\n" not in message
    (outcome,) = ingest_logs([path], path.parent / "out")
    assert not outcome.ok and outcome.error == message
    return message


def test_pitch_in_degrees_labelled_radian_is_refused_naming_variable_and_range(tmp_path, write_log):
    degrees = 24.0 * np.sin(np.arange(N) / 5.0)
    message = refused(write_log(tmp_path / "log.nc4", replace={PITCH: series(degrees)}))
    assert f"{PITCH}: " in message
    assert "outside the physical range [-3.14159, 3.14159] rad" in message
    assert "the series spans -23.9998 to 23.995 rad as logged in 'radian'" in message


def test_pitch_spanning_more_than_pi_is_not_in_radians(tmp_path, write_log):
    # within ±π everywhere, but a pitch angle cannot span 3.1 rad: these are degrees
    degrees = 3.1 * np.sin(np.arange(N) / 5.0)
    message = refused(write_log(tmp_path / "log.nc4", replace={PITCH: series(degrees)}))
    assert f"{PITCH}: values span" in message and "more than 3.14159 rad: not in rad" in message


def test_elevator_beyond_its_vehicle_limit_is_refused(tmp_path, write_log):
    limit = shipped_vehicle(None).coefficients.elevator_limit
    message = refused(write_log(tmp_path / "log.nc4", replace={ELEVATOR: series(np.full(N, 3 * limit))}))
    low, high = variable_range(load_physical_ranges().ranges["elevator"], shipped_vehicle(None).coefficients)
    assert f"{ELEVATOR}: {N} of {N} samples outside the physical range [{low:.6g}, {high:.6g}] rad" in message


@pytest.mark.parametrize("depth", [1e30, -5000.0], ids=["all 1e30", "-5000 m"])
def test_a_whole_depth_series_out_of_range_is_refused(tmp_path, write_log, depth):
    message = refused(write_log(tmp_path / "log.nc4", replace={"depth": series(np.full(N, depth), units="m")}))
    assert f"depth: {N} of {N} samples outside the physical range [-5, 6000] m" in message


def test_battery_and_buoyancy_out_of_range_are_refused(tmp_path, write_log):
    battery = series(np.full(N, 12.0), units="m")  # millimetres labelled m
    assert "MassServo/platform_mass_position: 150 of 150 samples outside" in refused(
        write_log(tmp_path / "a.nc4", replace={"MassServo/platform_mass_position": battery}))
    bladder = series(np.full(N, 500.0), units="m3")  # cc labelled m3
    assert "BuoyancyServo/platform_buoyancy_position: 150 of 150 samples outside the physical range [0, 0.001] m3" \
        in refused(write_log(tmp_path / "b.nc4", replace={"BuoyancyServo/platform_buoyancy_position": bladder}))


def test_propeller_rate_in_rpm_labelled_rad_per_s_is_refused(tmp_path, write_log):
    rpm = series(np.full(N, 300.0), units="rad/s")
    assert "outside the physical range [-100, 100] rad/s" in refused(
        write_log(tmp_path / "log.nc4", replace={"ThrusterServo/platform_propeller_rotation_rate": rpm}))


def test_isolated_spikes_are_masked_and_counted(tmp_path, write_log):
    tau = np.arange(0.0, 600.0, 0.4)
    depth, pitch = 10.0 + 0.01 * tau, 0.1 * np.sin(tau / 5.0)
    depth[[100, 700]] = 1e30
    pitch[[300, 301, 1200]] = 1e30
    path = write_log(tmp_path / "log.nc4", duration_s=600.0,
                     replace={"depth": series(depth, units="m"), PITCH: series(pitch)})
    tables = build_tables(read_log(path))
    assert tables.metadata["source"]["out_of_range_samples"] == {
        "depth": 2, "pitch": 3, "elevator": 0, "mass_position": 0}
    assert tables.state["z"].max() < 20.0 and np.nanmax(np.abs(tables.state["theta"])) <= 0.1
    assert tables.metadata["source"]["dropped_samples"]["pitch"]["non_finite_value"] == 0


def test_time_decreasing_throughout_says_so(tmp_path, write_log):
    backwards = START + 0.4 * np.arange(N)[::-1]
    message = refused(write_log(tmp_path / "log.nc4", replace={PITCH: series(np.zeros(N), time=backwards)}))
    assert f"{PITCH}: time decreases: {N - 1} of {N} samples are out of order" in message
    assert "do not overlap" not in message

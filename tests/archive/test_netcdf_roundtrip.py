"""Known series → LRAUV .nc4 (project writer) → read → tables → Parquet → tables."""
from __future__ import annotations

import hashlib
from pathlib import Path

import netCDF4
import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest

from pipeline.archive import (
    METADATA_KEY,
    build_tables,
    read_log,
    read_tables,
    write_lrauv_nc4,
    write_tables,
)

T0 = 1_378_995_303.0  # 2013-09-12T14:15:03Z [s since 1970]
DURATION = 120.0
PITCH_AMPLITUDE, PITCH_OMEGA = 0.2, 2 * np.pi / 20  # [rad], [rad/s]
ROLL_AMPLITUDE, ROLL_OMEGA = 0.3, 2 * np.pi / 30
HEADING_START, HEADING_RATE = 3.0, 0.1  # [rad], [rad/s]: crosses ±π every 63 s, first at τ ≈ 1.4 s
DEPTH_MEAN, DEPTH_AMPLITUDE, DEPTH_OMEGA = 20.0, 3.0, 2 * np.pi / 40
ELEVATOR_DEG, ELEVATOR_OMEGA = 5.0, 2 * np.pi / 10
GAP = (50.0, 62.0)  # pitch not logged in [50, 62) s: a 12 s gap
MODE_SWITCH = 30.3  # vertical mode 1 → 3 [s]


def theta(tau):
    return PITCH_AMPLITUDE * np.sin(PITCH_OMEGA * tau)


def theta_dot(tau):
    return PITCH_AMPLITUDE * PITCH_OMEGA * np.cos(PITCH_OMEGA * tau)


def phi(tau):
    return ROLL_AMPLITUDE * np.sin(ROLL_OMEGA * tau)


def phi_dot(tau):
    return ROLL_AMPLITUDE * ROLL_OMEGA * np.cos(ROLL_OMEGA * tau)


def wrap(angle):
    return np.mod(angle + np.pi, 2 * np.pi) - np.pi


def known_variables() -> dict[str, tuple[np.ndarray, np.ndarray, str]]:
    """Every series of the test log, with the defects the reader must handle in pitch and roll."""
    rng = np.random.default_rng(7)
    fast = np.arange(0.0, DURATION, 0.1)  # 10 Hz attitude
    slow = np.arange(0.0, DURATION, 0.4)  # 2.5 Hz servos and controllers

    pitch_tau = fast + rng.uniform(-0.02, 0.02, fast.size)
    pitch_tau = pitch_tau[(pitch_tau < GAP[0]) | (pitch_tau >= GAP[1])]
    pitch_time = T0 + pitch_tau
    pitch_values = theta(pitch_tau)
    pitch_time[[5, 6, 7]] = [0.0, np.nan, T0 + 300 * 86_400.0]  # bogus: 1970, NaN, far future
    pitch_time[300] -= 1.0  # one timestamp jumps back
    pitch_time = np.insert(pitch_time, 101, pitch_time[100])  # one duplicated sample
    pitch_values = np.insert(pitch_values, 101, pitch_values[100])

    roll_values = phi(fast)
    roll_values[40] = np.nan
    mode = np.where(slow < MODE_SWITCH, 1, 3)
    return {
        "platform_pitch_angle": (pitch_time, pitch_values, "radian"),
        "platform_roll_angle": (T0 + fast, roll_values, "rad"),
        "platform_orientation": (T0 + fast, wrap(HEADING_START + HEADING_RATE * fast), "radian"),
        "depth": (T0 + slow, DEPTH_MEAN + DEPTH_AMPLITUDE * np.sin(DEPTH_OMEGA * slow), "m"),
        "platform_speed_wrt_sea_water": (T0 + slow, np.full(slow.size, 1.2), "m/s"),
        "ElevatorServo/platform_elevator_angle": (
            T0 + slow, ELEVATOR_DEG * np.sin(ELEVATOR_OMEGA * slow), "degree"
        ),
        "RudderServo/platform_rudder_angle": (T0 + slow, np.full(slow.size, 0.1), "radian"),
        "ThrusterServo/platform_propeller_rotation_rate": (T0 + slow, np.full(slow.size, 300.0), "rpm"),
        "MassServo/platform_mass_position": (T0 + slow, 1.5 + 0.5 * np.sin(slow / 7), "cm"),
        "BuoyancyServo/platform_buoyancy_position": (T0 + slow, np.full(slow.size, 500.0), "cc"),
        "VerticalControl/pitchCmd": (T0 + slow, np.full(slow.size, -0.1), "radian"),
        "VerticalControl/depthCmd": (T0 + slow, np.full(slow.size, 25.0), "m"),
        "VerticalControl/verticalMode": (T0 + slow, mode, "n/a"),
    }


@pytest.fixture(scope="module")
def log_path(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("nc4") / "201309121415_201309121417.nc4"
    write_lrauv_nc4(path, known_variables(), attrs={"vehicle": "tethys"})
    return path


@pytest.fixture(scope="module")
def tables(log_path):
    return build_tables(read_log(log_path))


def test_writer_produces_the_lrauv_layout(log_path):
    with netCDF4.Dataset(log_path) as dataset:
        assert dataset.getncattr("vehicle") == "tethys"
        group = dataset.groups["ElevatorServo"]
        variable = group.variables["platform_elevator_angle"]
        assert variable.dimensions == ("platform_elevator_angle_time",)
        assert variable.units == "degree"
        assert group.dimensions["platform_elevator_angle_time"].isunlimited()
        time = group.variables["platform_elevator_angle_time"]
        assert time.units == "seconds since 1970-01-01 00:00:00Z"
        assert time[0] == pytest.approx(T0)
        assert "platform_pitch_angle" in dataset.variables  # a universal, in the root group
        assert dataset.variables["platform_pitch_angle_time"].shape[0] == len(
            known_variables()["platform_pitch_angle"][0]
        )
        assert dataset["VerticalControl"].variables["verticalMode"].dtype == np.int64


def test_writer_leaves_nothing_when_it_fails(tmp_path):
    path = tmp_path / "log.nc4"
    path.write_bytes(b"previous")
    time = T0 + np.arange(3.0)
    with pytest.raises((ValueError, TypeError)):
        write_lrauv_nc4(path, {"depth": (time, np.array(["a", "b", "c"]), "m")})
    assert path.read_bytes() == b"previous"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["log.nc4"]


def test_writer_rejects_bad_paths_and_shapes(tmp_path):
    time = T0 + np.arange(3.0)
    with pytest.raises(ValueError, match="variable path"):
        write_lrauv_nc4(tmp_path / "a.nc4", {"Elevator Servo/x": (time, time, "m")})
    with pytest.raises(ValueError, match="equal length"):
        write_lrauv_nc4(tmp_path / "a.nc4", {"depth": (time, time[:2], "m")})
    assert not list(tmp_path.iterdir())


def test_raw_series_are_si_and_clean(log_path):
    raw = read_log(log_path)
    elevator = raw.series["elevator"]
    np.testing.assert_allclose(
        elevator.values, np.radians(ELEVATOR_DEG) * np.sin(ELEVATOR_OMEGA * (elevator.time - T0)), atol=1e-8
    )
    assert raw.series["propeller_rate"].values[0] == pytest.approx(10 * np.pi)
    assert raw.series["mass_position"].values[0] == pytest.approx(0.015)
    assert raw.series["buoyancy_volume"].values[0] == pytest.approx(5e-4)
    for series in raw.series.values():
        assert np.all(np.diff(series.time) > 0)
        assert np.all(np.isfinite(series.values))
    assert raw.mission.mission_id == "tethys_201309121415_201309121417"
    assert raw.mission.vehicle_source == "global attribute"


def test_dropped_samples_are_counted_per_variable(tables):
    dropped = tables.metadata["source"]["dropped_samples"]
    assert dropped["pitch"] == {"bad_time": 3, "non_finite_value": 0, "out_of_order": 2}
    assert dropped["roll"] == {"bad_time": 0, "non_finite_value": 1, "out_of_order": 0}
    assert dropped["depth"] == {"bad_time": 0, "non_finite_value": 0, "out_of_order": 0}


def test_time_base_is_a_uniform_epoch_grid(tables):
    time = tables.state["time"].to_numpy()
    np.testing.assert_allclose(np.diff(time), 0.4, atol=1e-6)
    np.testing.assert_allclose(time / 0.4, np.round(time / 0.4), atol=1e-6)
    assert T0 <= time[0] < T0 + 0.4 + 0.1  # the pitch series starts up to 0.02 s late
    assert T0 + DURATION - 1.0 < time[-1] <= T0 + DURATION
    np.testing.assert_array_equal(tables.control["time"], time)


def test_state_matches_known_series(tables):
    state = tables.state[tables.state["valid"]]
    tau = state["time"].to_numpy() - T0
    psi_dot = HEADING_RATE
    th, ph = theta(tau), phi(tau)
    np.testing.assert_allclose(state["theta"], th, atol=1e-3)
    np.testing.assert_allclose(state["phi"], ph, atol=1e-4)
    np.testing.assert_allclose(wrap(state["psi"] - (HEADING_START + psi_dot * tau)), 0.0, atol=1e-6)
    assert state["psi"].between(-np.pi, np.pi).all()
    z = DEPTH_MEAN + DEPTH_AMPLITUDE * np.sin(DEPTH_OMEGA * tau)
    np.testing.assert_allclose(state["z"], z, atol=3e-3)
    np.testing.assert_allclose(
        state["depth_rate"], DEPTH_AMPLITUDE * DEPTH_OMEGA * np.cos(DEPTH_OMEGA * tau), atol=5e-3
    )
    np.testing.assert_allclose(state["u"], 1.2)
    q = theta_dot(tau) * np.cos(ph) + psi_dot * np.cos(th) * np.sin(ph)
    p = phi_dot(tau) - psi_dot * np.sin(th)
    r = -theta_dot(tau) * np.sin(ph) + psi_dot * np.cos(th) * np.cos(ph)
    # The 10 Hz pitch is jittered by ±0.02 s; the centred difference on 0.4 s errs by ~(ωh)²/6.
    np.testing.assert_allclose(state["q"], q, atol=1.5e-3)
    np.testing.assert_allclose(state["p"], p, atol=1e-3)
    np.testing.assert_allclose(state["r"], r, atol=1.5e-3)  # would jump by 2π/0.8 without unwrapping


def test_control_matches_known_series(tables):
    control = tables.control
    tau = control["time"].to_numpy() - T0
    np.testing.assert_allclose(
        control["elevator"], np.radians(ELEVATOR_DEG) * np.sin(ELEVATOR_OMEGA * tau), atol=2e-3
    )  # positive stays positive (nose down), degrees become radians
    np.testing.assert_allclose(control["rudder"], 0.1)
    np.testing.assert_allclose(control["propeller_rate"], 10 * np.pi)
    np.testing.assert_allclose(control["mass_position"], 0.015 + 0.005 * np.sin(tau / 7), atol=1e-5)
    np.testing.assert_allclose(control["buoyancy_volume"], 5e-4)
    np.testing.assert_allclose(control["pitch_cmd"], -0.1)
    np.testing.assert_allclose(control["depth_cmd"], 25.0)
    mode = control.set_index(np.round(tau, 1))["vertical_mode"]
    assert mode[30.2] == 1 and mode[30.6] == 3  # held, not interpolated to 2
    for absent in ("elevator_cmd", "mass_position_cmd", "speed_cmd"):
        assert control[absent].isna().all()
        assert absent in tables.metadata["missing_columns"]["control"]
    assert control["valid"].all()


def test_long_gap_is_invalid_and_never_interpolated(tables):
    state = tables.state
    tau = state["time"] - T0
    in_gap = (tau > GAP[0]) & (tau < GAP[1])
    assert in_gap.sum() >= 25
    assert not state.loc[in_gap, "valid"].any()
    assert state.loc[in_gap, "theta"].isna().all()
    away = ((tau > 2) & (tau < GAP[0] - 1)) | ((tau > GAP[1] + 1) & (tau < DURATION - 2))
    assert state.loc[away, "valid"].all()


def test_metadata_records_units_sources_and_checksum(tables, log_path):
    meta = tables.metadata
    assert meta["units"]["state"]["q"] == "rad/s"
    assert meta["units"]["control"]["buoyancy_volume"] == "m3"
    assert meta["units"]["control"]["elevator"] == "rad"
    assert meta["sources"]["control"]["elevator"] == "ElevatorServo/platform_elevator_angle [degree]"
    assert meta["sources"]["state"]["u"] == "platform_speed_wrt_sea_water [m/s]"
    assert meta["source"]["sha256"] == hashlib.sha256(log_path.read_bytes()).hexdigest()
    assert meta["grid_s"] == 0.4 and meta["max_gap_s"] == 5.0
    assert meta["assumptions"] == []  # speed, roll and heading were all logged
    assert meta["vehicle"] == "tethys" and meta["vehicle_known"] is True


def test_parquet_round_trip(tables, tmp_path):
    state_path, control_path = write_tables(tables, tmp_path)
    assert state_path.name == "tethys_201309121415_201309121417.state.parquet"
    assert control_path.name == "tethys_201309121415_201309121417.control.parquet"
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([state_path.name, control_path.name])
    assert METADATA_KEY in pq.read_schema(state_path).metadata
    back = read_tables(state_path, control_path)
    pd.testing.assert_frame_equal(back.state, tables.state)
    pd.testing.assert_frame_equal(back.control, tables.control)
    assert back.metadata == tables.metadata


def test_grid_and_gap_are_configurable(log_path):
    tables = build_tables(read_log(log_path), grid_s=0.2, max_gap_s=15.0)
    np.testing.assert_allclose(np.diff(tables.state["time"]), 0.2, atol=1e-6)
    assert tables.state["valid"].mean() > 0.95  # the 12 s gap is now bridged
    with pytest.raises(ValueError):
        build_tables(read_log(log_path), grid_s=0.0)

"""The shipped real LRAUV unserialize CSVs (osrf/lrauv, Apache-2.0) and CSV-specific rules."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pipeline.archive import build_tables, read_log
from pipeline.archive.grid import CONTROL_MEASURED

DATA = Path(__file__).resolve().parents[1] / "data" / "lrauv-app-csv"
REAL_CSVS = sorted(DATA.glob("*/*.csv"))
YOYO = DATA / "testYoYoCircle" / "202108110022_202108110032.csv"
PITCH_MASS = DATA / "testPitchMass" / "202108110141_202108110152.csv"


def test_all_eight_real_csvs_are_shipped():
    assert len(REAL_CSVS) == 8
    assert "Apache" in (DATA / "README.md").read_text()


@pytest.mark.parametrize("path", REAL_CSVS, ids=lambda p: f"{p.parent.name}/{p.stem}")
def test_real_csv_gives_plausible_tables(path):
    tables = build_tables(read_log(path))
    state, control, meta = tables.state, tables.control, tables.metadata
    valid = state[state["valid"]]
    assert state["valid"].mean() > 0.6
    assert valid["theta"].abs().max() < np.radians(45)
    assert (valid["z"] >= -1.0).all()
    assert (valid["phi"] == 0).all()
    assert valid[["u", "q", "z", "depth_rate", "theta"]].notna().all().all()
    assert control.loc[control["valid"], list(CONTROL_MEASURED)].notna().all().all()
    assert control["elevator"].abs().max() < np.radians(15)  # radians, not arcdeg
    np.testing.assert_allclose(control["buoyancy_volume"].dropna().median(), 500e-6, rtol=0.5)
    assumptions = " ".join(meta["assumptions"])
    assert "speed_per_prop_rate" in assumptions and "roll not logged" in assumptions
    assert meta["sources"]["state"]["u"].startswith("platform_propeller_rotation_rate [rad/s] x ")
    assert meta["missing_columns"]["state"] == ["psi", "p", "r", "temperature", "salinity"]  # no CTD in these runs
    assert meta["source"]["format"] == "csv"
    assert "SpeedControl.propOmegaAction" in meta["source"]["unused_columns"]
    assert meta["mission_id"] == f"unknown_{path.stem}" and meta["vehicle_known"] is False


def test_cell_units_are_converted_once():
    raw = read_log(YOYO)
    assert raw.series["pitch"].values[0] == pytest.approx(np.radians(-0.055844))
    assert raw.series["pitch"].unit == "arcdeg"
    assert raw.series["buoyancy_volume"].values[0] == pytest.approx(499.993561e-6)
    assert raw.series["elevator_cmd"].source == "VerticalControl.elevatorAngleAction"
    assert raw.series["mass_position_cmd"].source == "VerticalControl.massPositionAction"
    assert "depth_cmd" in raw.provenance["ignored_inputs"]  # the column is all nan in this run


def test_speed_from_propeller_rate_uses_the_advance_ratio():
    raw = read_log(YOYO)
    default = build_tables(raw).state
    cruising = default["valid"] & (default["time"] > default["time"].iloc[0] + 30)
    np.testing.assert_allclose(default.loc[cruising, "u"].median(), 1.0, atol=0.01)
    faster = build_tables(raw, speed_per_prop_rate=0.05)
    np.testing.assert_allclose(faster.state.loc[cruising, "u"].median(), 31.4155 * 0.05, atol=0.01)
    assert faster.metadata["speed_per_prop_rate"] == 0.05


def test_speed_command_is_preferred_over_propeller_rate(tmp_path):
    lines = YOYO.read_text().splitlines()
    with_cmd = [lines[0] + ",SpeedControl.speedCmd"] + [line + ",1.3 m/s" for line in lines[1:]]
    path = tmp_path / "withspeed.csv"
    path.write_text("\n".join(with_cmd) + "\n")
    tables = build_tables(read_log(path))
    np.testing.assert_allclose(tables.state.loc[tables.state["valid"], "u"], 1.3)
    assert any("SpeedControl.speedCmd" in a for a in tables.metadata["assumptions"])
    assert "speed_cmd" not in tables.metadata["missing_columns"]["control"]


def test_long_gaps_in_a_real_log_are_invalid():
    tables = build_tables(read_log(PITCH_MASS))
    time = tables.state["time"].to_numpy()
    logged = read_log(PITCH_MASS).series["pitch"].time
    gap = np.argmax(np.diff(logged))  # 56 s without a log record
    inside = (time > logged[gap]) & (time < logged[gap + 1])
    assert inside.sum() > 100
    assert not tables.state.loc[inside, "valid"].any()
    assert not tables.control.loc[inside, "valid"].any()


def test_vehicle_argument_names_a_csv_mission():
    raw = read_log(YOYO, vehicle="Tethys")
    assert raw.mission.mission_id == "tethys_202108110022_202108110032"
    assert raw.mission.vehicle_source == "argument"

"""The written log: LRAUV NetCDF4 layout, rates, jitter, defects, noise, syslog — read back from real files."""
from __future__ import annotations

import json
import math
import re
from pathlib import Path

import netCDF4
import numpy as np
import pytest

from pipeline.archive import read_syslog, write_lrauv_nc4
from pipeline.synth.mission import MissionSpec, synthesise_mission
from pipeline.synth.faults import EffectsRequest, FaultRequest
from pipeline.synth.sensor_log import BAD_TIMESTAMP_KINDS, LOGGED_VARIABLES, draw_gaps, log_flight

START_S = 1_378_995_303.0  # 2013-09-12T14:15:03Z
TIME_UNITS = "seconds since 1970-01-01 00:00:00Z"
GROUPS = {"ElevatorServo", "RudderServo", "ThrusterServo", "MassServo", "BuoyancyServo", "VerticalControl",
          "SpeedControl"}


def read_all(path: Path) -> dict[str, tuple[np.ndarray, np.ndarray, str]]:
    """Every variable of a log as path → (time, values, units), straight from netCDF4."""
    out = {}
    with netCDF4.Dataset(path) as dataset:
        for group in [dataset, *dataset.groups.values()]:
            prefix = "" if group is dataset else f"{group.name}/"
            for name, variable in group.variables.items():
                if name.endswith("_time"):
                    continue
                (axis,) = variable.dimensions
                out[prefix + name] = (group.variables[axis][:].filled(np.nan), variable[:].filled(np.nan),
                                      variable.units)
    return out


def valid(time_s: np.ndarray, start_s: float, end_s: float) -> np.ndarray:
    return np.isfinite(time_s) & (time_s >= start_s - 1.0) & (time_s <= end_s + 1.0)


def base_key(path: str, rates_hz) -> str:
    return f"{path.rpartition('/')[0] or '/'}@{rates_hz[path]:g} Hz"


def good_samples(time_s: np.ndarray, bad_positions: dict[str, list[int]]) -> np.ndarray:
    """Mask of the samples that got no bad stamp (and are no duplicate copy)."""
    good = np.ones(time_s.shape, dtype=bool)
    for positions in bad_positions.values():
        good[positions] = False
    return good


@pytest.fixture(scope="module")
def written(tmp_path_factory, tethys, settings):
    """One 2 h mission synthesised into a fresh archive."""
    root = tmp_path_factory.mktemp("archive")
    spec = MissionSpec(tethys, START_S, 2 * 3600.0, settings, EffectsRequest(draw_others=True),
                       (FaultRequest("bottoming"), FaultRequest("elevator_stuck")), name="test/yoyo")
    mission = synthesise_mission(spec, root, np.random.default_rng(3))
    truth = json.loads(mission.truth_path.read_text())
    return mission, read_all(mission.log_path), truth


def test_log_has_the_lrauv_netcdf4_layout(written):
    mission, _, _ = written
    with netCDF4.Dataset(mission.log_path) as dataset:
        assert dataset.data_model == "NETCDF4"
        assert dataset.getncattr("vehicle") == "tethys"
        assert set(dataset.groups) == GROUPS
        for variable in LOGGED_VARIABLES:
            *group_names, name = variable.path.split("/")
            group = dataset.groups[group_names[0]] if group_names else dataset
            var = group.variables[name]
            assert var.dimensions == (f"{name}_time",)
            assert group.dimensions[f"{name}_time"].isunlimited()
            time_var = group.variables[f"{name}_time"]
            assert time_var.units == TIME_UNITS and time_var.dimensions == (f"{name}_time",)
            assert var.units == variable.units
        assert dataset.groups["VerticalControl"].variables["verticalMode"].dtype == np.int64


def test_variables_are_logged_at_their_rates_with_jitter(written, settings):
    mission, data, truth = written
    jitter = settings.logging.jitter_s
    for path, rate in settings.logging.rates_hz.items():
        time_s = data[path][0]
        bad = truth["log_defects"]["bad_timestamps"][base_key(path, settings.logging.rates_hz)]
        good = time_s[good_samples(time_s, bad)]
        assert np.all(np.diff(good) > 0)
        step = np.diff(good)
        assert np.median(step) == pytest.approx(1.0 / rate, abs=jitter), path
        residual = (good - mission.start_s) * rate
        residual = (residual - np.round(residual)) / rate
        assert np.abs(residual).max() <= jitter + 1e-6
        assert np.std(residual) == pytest.approx(jitter / math.sqrt(3), rel=0.2)


def test_bad_timestamps_are_where_the_truth_says(written, settings):
    mission, data, truth = written
    counts = settings.logging.bad_timestamps
    bases = truth["log_defects"]["bad_timestamps"]
    rates = settings.logging.rates_hz
    assert set(bases) == {base_key(p, rates) for p in rates}
    for path in rates:
        time_s, values, _ = data[path]
        where = bases[base_key(path, rates)]
        assert {k: len(v) for k, v in where.items()} == {k: counts[k] for k in BAD_TIMESTAMP_KINDS}
        assert np.isnan(time_s[where["nan"]]).all() and np.isnan(time_s).sum() == counts["nan"]
        assert (time_s[where["zero"]] == 0).all() and (time_s == 0).sum() == counts["zero"]
        assert (time_s[where["far_future"]] > mission.end_s + 1e8).all()
        assert (time_s > mission.end_s + 1).sum() == counts["far_future"]
        for i in where["back_step"]:
            assert time_s[i] < time_s[i - 1] - 0.9 or not np.isfinite(time_s[i - 1]) or time_s[i - 1] == 0
        for i in where["duplicate"]:
            assert time_s[i] == time_s[i - 1] and values[i] == values[i - 1]
        good = valid(time_s, mission.start_s, mission.end_s)
        assert (np.diff(time_s[good]) < 0).sum() >= counts["back_step"] > 0
        assert (np.diff(time_s[good]) == 0).sum() >= counts["duplicate"] > 0


def test_gaps_silence_every_variable(written, settings):
    mission, data, truth = written
    gaps = truth["log_defects"]["gaps_s"]
    log_settings = settings.logging
    assert len(gaps) == math.ceil(log_settings.gaps_per_hour * 2)
    for a, b in gaps:
        assert log_settings.gap_range_s[0] <= b - a <= log_settings.gap_range_s[1]
        for path, (time_s, _, _) in data.items():
            inside = (time_s > a + log_settings.jitter_s) & (time_s < b - log_settings.jitter_s)
            assert not inside.any(), path
        # and the gaps keep clear of the labelled faults
        for label in (label for fault in truth["faults"] for label in fault["labels"]):
            assert b + log_settings.gap_fault_clearance_s <= label["start_s"] + 1e-6 \
                or label["end_s"] + log_settings.gap_fault_clearance_s <= a + 1e-6


@pytest.mark.parametrize("seed", [1, 2])
def test_sensor_noise_is_about_as_configured(tmp_path, flight, drawn_plan, settings, seed):
    """Logged pitch and depth against the true state, through a written and re-read file."""
    record = flight(drawn_plan(seed, 3600.0), seed=seed)
    rng = np.random.default_rng(seed)
    log = log_flight(record, START_S, settings.flight, settings.logging, draw_gaps(3600.0, settings.logging, (), rng),
                     rng)
    write_lrauv_nc4(tmp_path / "log.nc4", log.variables)
    data = read_all(tmp_path / "log.nc4")
    noise = settings.flight.noise
    slow_every = int(round(record.slow_step_s / record.fast_step_s))
    for path, truth_name, sigma, period in (("platform_pitch_angle", "theta", noise.pitch, record.fast_step_s),
                                            ("depth", "z", noise.depth, record.slow_step_s),
                                            ("platform_speed_wrt_sea_water", "u", noise.speed, record.slow_step_s)):
        time_s, values, _ = data[path]
        good = good_samples(time_s, log.bad_timestamps[base_key(path, settings.logging.rates_hz)])
        row = np.round((time_s[good] - START_S) / period).astype(int)  # jitter < half a period
        if period == record.fast_step_s:
            on_slow = row % slow_every == 0
            values_good, row = values[good][on_slow], row[on_slow] // slow_every
        else:
            values_good = values[good]
        error = values_good - record.slow_column(truth_name)[row]
        assert np.std(error) == pytest.approx(sigma, rel=0.1), path
        assert abs(np.mean(error)) < 4 * sigma / math.sqrt(error.shape[0]) + 1e-4
    pitch = data["platform_pitch_angle"][1]
    np.testing.assert_allclose(pitch / noise.angle_quantum, np.round(pitch / noise.angle_quantum), atol=1e-6)


def test_syslog_lines_follow_the_lrauv_format(written):
    mission, _, truth = written
    lines = mission.syslog_path.read_text().splitlines()
    pattern = re.compile(r"^\d{4}-\d{2}-\d{2}T\d{2}:\d{2}:\d{2}\.\d{3}Z,[A-Za-z]+ \[(INFO|CRITICAL)\]: \S.*$")
    assert lines and all(pattern.match(line) for line in lines)
    assert "Started mission test/yoyo" in lines[0]
    labels = read_syslog(mission.syslog_path)
    assert labels.unparsed_lines == 0
    critical = {e.component: e.time_s for e in labels.events}
    kinds = {f["kind"]: f for f in truth["faults"] if f["labelled"]}
    assert set(critical) == {"VerticalControl", "ElevatorServo"} and set(kinds) == {"bottoming", "elevator_stuck"}
    for component, kind in (("VerticalControl", "bottoming"), ("ElevatorServo", "elevator_stuck")):
        assert kinds[kind]["label_start_s"] <= critical[component] <= kinds[kind]["label_end_s"]

"""Whole archives: the demo definition, MBARI layout, catalogue and truth agreeing, reproducibility."""
from __future__ import annotations

import hashlib
import json
import math
import re
import shutil
from pathlib import Path

import netCDF4
import numpy as np
import pytest
import yaml

from pipeline.archive import discover_logs, load_fault_catalogue, read_syslog
from pipeline.errors import ConfigError
from pipeline.synth import (
    FAULT_KINDS,
    MissionSpec,
    demo_definition_path,
    load_archive_definition,
    load_synth_settings,
    replay_flight,
    synthesise_archive,
    synthesise_mission,
)
from pipeline.synth.faults import FaultRequest
from pipeline.vehicle.extensions import CATALOGUE, NEUTRAL

LAYOUT = re.compile(r"^(?P<vehicle>[a-z]+)/missionlogs/(?P<year>\d{4})/(?P<d0>\d{8})_(?P<d1>\d{8})/"
                    r"(?P<folder>\d{8}T\d{6})/(?P<start>\d{12})_(?P<end>\d{12})\.nc4$")

SMALL_DEFINITION = """
name: small
seed: 11
settings: {settings}
mission_gap_s: 600.0
vehicles: {{tethys: {vehicles}/tethys.yaml}}
deployments:
  - vehicle: tethys
    start: 2015-06-01T00:00:00Z
    missions:
      - {{duration_h: 1.0, hidden_effects: draw, faults: [{{kind: collision}}]}}
      - {{duration_h: 1.0, hidden_effects: {{elevator_offset: draw}}}}
"""


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    root = tmp_path_factory.mktemp("demo")
    return root, synthesise_archive(demo_definition_path(), root)


def read(path: Path, variable: str) -> tuple[np.ndarray, np.ndarray]:
    """A variable with its usable samples only (plausible, increasing stamps), as a reader would keep."""
    *groups, name = variable.split("/")
    with netCDF4.Dataset(path) as dataset:
        group = dataset.groups[groups[0]] if groups else dataset
        time_s = group.variables[f"{name}_time"][:].filled(np.nan)
        values = group.variables[name][:].filled(np.nan)
    keep = np.isfinite(time_s) & (time_s > 1e9) & (time_s < 2e9)
    time_s, values = time_s[keep], values[keep]
    order = np.argsort(time_s, kind="stable")
    return time_s[order], values[order]


def test_demo_definition_covers_both_vehicles_every_fault_and_every_effect():
    definition = load_archive_definition(demo_definition_path())
    missions = definition.missions
    assert 10 <= len(missions) <= 14
    assert all(2 * 3600 <= m.duration_s <= 4 * 3600 for m in missions)
    vehicles = {m.vehicle.name: m.vehicle for m in missions}
    assert set(vehicles) == {"tethys", "daphne"}
    assert vehicles["daphne"].files[0].name == "tethys.yaml"  # daphne is tethys with overrides
    changed = [n for n in vehicles["tethys"].coefficients._fields
               if getattr(vehicles["tethys"].coefficients, n) != getattr(vehicles["daphne"].coefficients, n)]
    assert 2 <= len(changed) <= 10
    assert {r.kind for m in missions for r in m.faults} == set(FAULT_KINDS)
    assert {name for m in missions for name in m.hidden_effects.fixed} == {s.name for s in CATALOGUE}
    assert any(not m.faults and not m.hidden_effects.fixed and not m.hidden_effects.draw_others for m in missions)


def test_demo_archive_has_mbari_layout_and_discoverable_mission_ids(demo):
    root, missions = demo
    entries = discover_logs(root)
    assert [e.mission_id for e in entries] == sorted(m.mission_id for m in missions)
    for mission in missions:
        relative = mission.log_path.relative_to(root).as_posix()
        match = LAYOUT.match(relative)
        assert match, relative
        assert match["vehicle"] == mission.vehicle and mission.mission_id == f"{mission.vehicle}_{match['start']}_" \
            f"{match['end']}"
        assert match["folder"][:8] == match["start"][:8] and match["d0"] <= match["start"][:8] <= match["d1"]
        assert (mission.log_path.parent / "syslog").is_file()
        with netCDF4.Dataset(mission.log_path) as dataset:
            assert dataset.getncattr("vehicle") == mission.vehicle


def test_demo_catalogue_and_truth_files_agree(demo):
    root, missions = demo
    catalogue = load_fault_catalogue(root / "faults.csv")
    labelled = [(m.mission_id, f) for m in missions for f in m.faults]
    assert len(catalogue) == len(labelled) >= 12
    by_mission: dict[str, list] = {}
    for row in catalogue:
        by_mission.setdefault(row.mission, []).append(row)
    for mission in missions:
        truth = json.loads((root / "truth" / f"{mission.mission_id}.json").read_text())
        assert truth["mission"] == mission.mission_id and truth["seed"] == mission.seed
        assert truth["hidden_effects"] == mission.extensions.in_units()
        rows = sorted(by_mission.get(mission.mission_id, []), key=lambda r: r.start_s)
        truths = sorted(((f, label) for f in truth["faults"] for label in f["labels"]),
                        key=lambda item: item[1]["start_s"])
        assert [r.kind for r in rows] == [f["kind"] for f, _ in truths]
        for row, (fault, label) in zip(rows, truths):
            assert row.start_s == pytest.approx(label["start_s"], abs=1e-3)
            assert row.end_s == pytest.approx(label["end_s"], abs=1e-3)
            assert fault["label_start_s"] <= row.start_s < row.end_s <= fault["label_end_s"] + 1e-3
            assert fault["start_s"] <= row.start_s < row.end_s <= fault["end_s"] + 1e-3
            assert row.note == fault["note"]
    # every fault the demo asks for reached the catalogue (the seafloors were all reached), a stuck battery
    # in one row per stretch it acted
    requested = sorted(r.kind for spec in load_archive_definition(demo_definition_path()).missions for r in spec.faults)
    assert sorted({(row.mission, row.kind, row.note) for row in catalogue}) == sorted(
        {(m.mission_id, f.fault.kind, f.note) for m in missions for f in m.faults})
    assert sorted(f.fault.kind for m in missions for f in {id(f.fault): f for f in m.faults}.values()) == requested


def logged_on_rows(mission, truth, variable: str, rate_hz: float) -> tuple[np.ndarray, np.ndarray]:
    """Values of a logged variable and the flight-record rows they were sampled at (good stamps only)."""
    *groups, name = variable.split("/")
    with netCDF4.Dataset(mission.log_path) as dataset:
        group = dataset.groups[groups[0]] if groups else dataset
        time_s = group.variables[f"{name}_time"][:].filled(np.nan)
        values = group.variables[name][:].filled(np.nan)
    bad = truth["log_defects"]["bad_timestamps"][f"{'/'.join(groups) or '/'}@{rate_hz:g} Hz"]
    good = np.ones(time_s.shape, dtype=bool)
    for positions in bad.values():
        good[positions] = False
    return values[good], np.round((time_s[good] - mission.start_s) * rate_hz).astype(int)


def test_demo_logs_are_the_flights_their_truth_files_replay(demo, settings):
    root, missions = demo
    rates = settings.logging.rates_hz
    for mission in missions[::3]:
        truth = json.loads(mission.truth_path.read_text())
        record = replay_flight(mission.truth_path)
        pitch, rows = logged_on_rows(mission, truth, "platform_pitch_angle", rates["platform_pitch_angle"])
        np.testing.assert_array_equal(pitch, record.fast_column("pitch")[rows])
        for variable, column in (("depth", "depth"), ("ElevatorServo/platform_elevator_angle", "elevator"),
                                 ("VerticalControl/massPositionCmd", "mass_position_cmd")):
            values, rows = logged_on_rows(mission, truth, variable, rates[variable])
            np.testing.assert_array_equal(values, record.slow_column(column)[rows])


def test_demo_faults_show_in_the_written_logs(demo, settings):
    root, missions = demo
    rates = settings.logging.rates_hz
    seen = set()
    for mission in missions:
        truth = json.loads(mission.truth_path.read_text())
        for index, fault in enumerate(truth["faults"]):
            if not fault["labelled"]:
                continue
            a, b = fault["label_start_s"] + 1.0, fault["label_end_s"]
            if fault["kind"] in ("elevator_stuck", "battery_stuck"):
                logged, command = (("ElevatorServo/platform_elevator_angle", "VerticalControl/elevatorAngleCmd")
                                   if fault["kind"] == "elevator_stuck"
                                   else ("MassServo/platform_mass_position", "VerticalControl/massPositionCmd"))
                t, v = read(mission.log_path, logged)
                tc, vc = read(mission.log_path, command)
                inside, inside_c = (t > a) & (t < b), (tc > a) & (tc < b)
                assert np.ptp(v[inside]) == 0.0 and np.ptp(vc[inside_c]) > 0.0
            elif fault["kind"] == "bottoming":
                t, depth = read(mission.log_path, "depth")
                inside = (t > a) & (t < b)
                assert depth[inside].max() < fault["value"] < depth[inside].min() + 1.5
                events = read_syslog(mission.syslog_path).events
                assert any(e.component == "VerticalControl" and a - 1 <= e.time_s <= b for e in events)
            else:
                # against the same mission flown without this fault (identical up to its start)
                clean = replay_flight(mission.truth_path, without=[index])
                if fault["kind"] == "collision":
                    variable = "platform_pitch_angle"
                    pitch, rows = logged_on_rows(mission, truth, variable, rates[variable])
                    t = mission.start_s + rows / rates[variable]
                    near = (t > a - 1.0) & (t < b + 30.0)
                    kick = pitch[near] - clean.fast_column("pitch")[rows[near]]
                    assert np.degrees(np.abs(kick).max()) > 2.0
                else:
                    variable = "ElevatorServo/platform_elevator_angle"
                    elevator, rows = logged_on_rows(mission, truth, variable, rates[variable])
                    t = mission.start_s + rows / rates[variable]
                    inside = (t > a) & (t < b)
                    without = clean.slow_column("elevator")[rows[inside]]
                    assert np.median(np.abs(elevator[inside])) > 1.15 * np.median(np.abs(without))
            seen.add(fault["kind"])
    assert seen == set(FAULT_KINDS)


def tree_digest(root: Path) -> dict[str, str]:
    return {p.relative_to(root).as_posix(): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(root.rglob("*")) if p.is_file()}


@pytest.fixture
def small_definition(tmp_path) -> Path:
    configs = demo_definition_path().parent
    path = tmp_path / "small.yaml"
    path.write_text(SMALL_DEFINITION.format(settings=configs / "synth.yaml", vehicles=configs / "vehicles"))
    return path


def test_same_seed_same_files_other_seed_other_draws(tmp_path, small_definition):
    first, second, other = tmp_path / "a", tmp_path / "b", tmp_path / "c"
    a = synthesise_archive(small_definition, first)
    synthesise_archive(small_definition, second)
    c = synthesise_archive(small_definition, other, seed=12)
    assert tree_digest(first) == tree_digest(second)
    digest_a, digest_c = tree_digest(first), tree_digest(other)
    logs = [k for k in digest_a if k.endswith(".nc4")]
    assert len(logs) == 2 and all(digest_a[k] != digest_c[k] for k in logs)
    assert [m.seed for m in a] != [m.seed for m in c]
    assert a[1].extensions.elevator_offset != c[1].extensions.elevator_offset
    assert a[1].extensions.elevator_offset != NEUTRAL.elevator_offset
    truth_a = json.loads(a[0].truth_path.read_text())
    truth_c = json.loads(c[0].truth_path.read_text())
    assert truth_a["plan"] != truth_c["plan"] and truth_a["faults"][0]["start_s"] != truth_c["faults"][0]["start_s"]
    assert truth_a["provenance"]["archive_seed"] == 11 and truth_c["provenance"]["archive_seed"] == 12


def test_archive_rewrites_its_catalogue_and_a_mission_keeps_other_rows(tmp_path, small_definition, tethys):
    root = tmp_path / "archive"
    root.mkdir()
    (root / "faults.csv").write_text("mission,start,end,kind,note\nold_mission,2015-01-01T00:00:00Z,"
                                     "2015-01-01T00:01:00Z,collision,stale\n")
    missions = synthesise_archive(small_definition, root)
    rows = load_fault_catalogue(root / "faults.csv")
    assert {r.mission for r in rows} == {missions[0].mission_id}  # the stale row is gone
    spec = MissionSpec(tethys, missions[-1].end_s + 3600.0, 3600.0, load_synth_settings(),
                       faults=(FaultRequest("elevator_stuck", start_s=1200.0, duration_s=600.0,
                                            value=math.radians(15.0)),))  # a limit this wide jams at once
    extra = synthesise_mission(spec, root, np.random.default_rng(5))
    rows = load_fault_catalogue(root / "faults.csv")
    assert {r.mission for r in rows} == {missions[0].mission_id, extra.mission_id}
    (row,) = [r for r in rows if r.mission == extra.mission_id]
    assert row.kind == "elevator_stuck" and row.start_s == pytest.approx(spec.start_s + 1200.0, abs=0.1)
    assert row.end_s == pytest.approx(spec.start_s + 1800.0, abs=1e-3)


@pytest.mark.parametrize("edit, message", [
    (lambda d: d["deployments"][0].update(vehicle="nereus"), "is not in vehicles"),
    (lambda d: d["deployments"][0]["missions"][0].update(faults=[{"kind": "fin_loss"}]), "kind"),
    (lambda d: d["deployments"][0]["missions"][0].update(hidden_effects={"fin_offset": 1.0}), "unknown effect"),
    (lambda d: d.update(seed="eleven"), "seed"),
    (lambda d: d["deployments"][0]["missions"][1].update(duration_h=-1), "duration_h"),
    (lambda d: d["deployments"][0].update(start="June 2015"), "ISO-8601"),
    (lambda d: d["deployments"][0]["missions"][0].update(commissioning=["depth"]), "commissioning"),
    (lambda d: d["deployments"][0]["missions"][0].update(commissioning=["buoyancy"]), "needs a plant"),
])
def test_bad_definitions_are_config_errors_naming_the_file(tmp_path, small_definition, edit, message):
    data = yaml.safe_load(small_definition.read_text())
    edit(data)
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError, match=message) as error:
        load_archive_definition(path)
    assert str(path) in str(error.value)


def test_bad_settings_are_config_errors_naming_the_file(tmp_path):
    source = demo_definition_path().parent / "synth.yaml"
    data = yaml.safe_load(source.read_text())
    data["flight"]["gains"]["pitch_kq"] = 1.0
    path = tmp_path / "synth.yaml"
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError, match=r"flight\.gains: unknown key\(s\) \['pitch_kq'\]") as error:
        load_synth_settings(path)
    assert str(path) in str(error.value)
    shutil.copy(source, path)
    assert load_synth_settings(path).flight.gains.pitch_kp > 0

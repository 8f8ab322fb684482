"""Archive layouts, mission ids, the fault catalogue and syslog CRITICAL labels."""
from __future__ import annotations

import re
import shutil
from pathlib import Path

import numpy as np
import pytest

from pipeline.archive import (
    FaultInterval,
    SyslogEvent,
    SyslogLabels,
    build_tables,
    discover_logs,
    find_fault_catalogue,
    ingest_logs,
    load_fault_catalogue,
    mission_identity,
    read_log,
    read_syslog,
    read_tables,
)
from pipeline.errors import ArchiveError

DATA = Path(__file__).resolve().parents[1] / "data" / "lrauv-app-csv"
REAL_CSV = DATA / "testYoYoCircle" / "202108110022_202108110032.csv"
BOTTOMING = "201309121813_201309140344"
PARTITION_KEY = re.compile(r"^[A-Za-z0-9_-]+$")
HEADER = "mission,start,end,kind,note\n"


def mbari_folder(root: Path, vehicle: str, stem: str) -> Path:
    """``<vehicle>/missionlogs/YYYY/YYYYMMDD_YYYYMMDD/YYYYMMDDTHHMMSS`` for a log stem."""
    start, end = stem.split("_")
    deployment = f"{start[:8]}_{end[:8]}"
    folder = root / vehicle / "missionlogs" / start[:4] / deployment / f"{start[:8]}T{start[8:]}00"
    folder.mkdir(parents=True)
    return folder


@pytest.fixture
def mbari_archive(tmp_path, write_log) -> Path:
    tethys = mbari_folder(tmp_path, "tethys", BOTTOMING)
    # The archive path names the vehicle even when the file's attribute disagrees.
    write_log(tethys / f"{BOTTOMING}.nc4", attrs={"vehicle": "daphne"})
    (tethys / "syslog").write_text("2013-09-12T14:15:13.000Z,CBIT [CRITICAL]: bottom detected\n")
    daphne = mbari_folder(tmp_path, "daphne", REAL_CSV.stem)
    shutil.copy(REAL_CSV, daphne / REAL_CSV.name)
    (tmp_path / "faults.csv").write_text("mission,start,end,kind,note\n")
    return tmp_path


def test_mbari_layout(mbari_archive):
    entries = discover_logs(mbari_archive)
    assert [e.mission_id for e in entries] == [f"daphne_{REAL_CSV.stem}", f"tethys_{BOTTOMING}"]
    daphne, tethys = entries
    assert tethys.vehicle == "tethys" and tethys.vehicle_known
    assert tethys.syslog == tethys.path.parent / "syslog"
    assert daphne.syslog is None
    assert find_fault_catalogue(mbari_archive) == mbari_archive / "faults.csv"
    assert read_log(tethys.path).mission.vehicle_source == "archive path"


def test_flat_folder(tmp_path, write_log):
    write_log(tmp_path / "a.nc4", attrs={"vehicle": "Tethys"})
    shutil.copy(REAL_CSV, tmp_path / "b.csv")
    (tmp_path / "faults.csv").write_text("mission,start,end,kind,note\n")
    (tmp_path / "._a.nc4").write_bytes(b"\x00\x05\x16\x07")  # a macOS resource fork, hidden
    a, b = discover_logs(tmp_path)
    assert (a.mission_id, a.vehicle, a.vehicle_known) == ("tethys_a", "tethys", True)
    assert (b.mission_id, b.vehicle, b.vehicle_known) == ("unknown_b", None, False)
    a, b = discover_logs(tmp_path, vehicle="makai")
    assert (a.mission_id, b.mission_id) == ("tethys_a", "makai_b")  # the argument is the last resort


def test_unknown_vehicle_is_flagged_in_table_metadata(tmp_path):
    log = tmp_path / "logs" / "b.csv"
    log.parent.mkdir()
    shutil.copy(REAL_CSV, log)
    (outcome,) = ingest_logs([log], tmp_path / "out")
    assert outcome.ok and outcome.mission_id == "unknown_b"
    meta = read_tables(*outcome.outputs).metadata
    assert meta["vehicle_known"] is False and meta["vehicle"] is None


def test_mission_ids_are_partition_keys():
    identity = mission_identity("/x/2013 09.12+log.nc4", "Tethys LRAUV")
    assert identity.mission_id == "tethys-lrauv_2013-09-12-log"
    assert PARTITION_KEY.match(identity.mission_id)
    assert mission_identity("/x/y.csv").mission_id == "unknown_y"


def test_duplicate_mission_ids_are_refused(tmp_path, write_log):
    (tmp_path / "one").mkdir()
    (tmp_path / "two").mkdir()
    write_log(tmp_path / "one" / "log.nc4")
    write_log(tmp_path / "two" / "log.nc4")
    with pytest.raises(ArchiveError, match="unknown_log given to both"):
        discover_logs(tmp_path)


def test_missing_archive_root(tmp_path):
    with pytest.raises(ArchiveError, match="archive folder not found"):
        discover_logs(tmp_path / "absent")


def test_fault_catalogue_is_parsed(tmp_path):
    path = tmp_path / "faults.csv"
    path.write_text(
        "mission,start,end,kind,note\n"
        f"tethys_{BOTTOMING},2013-09-12T20:15:00Z,2013-09-12T20:16:00+00:00,bottoming,hit the seabed\n"
        "tethys_x,2013-09-12T20:15:00,2013-09-12T21:00:00Z,elevator_stuck,\n"
    )
    first, second = load_fault_catalogue(path)
    expected = FaultInterval(
        f"tethys_{BOTTOMING}", 1379016900.0, 1379016960.0, "bottoming", "hit the seabed"
    )
    assert first == expected
    assert second.start_s == 1379016900.0  # no offset means UTC
    assert second.note == ""


@pytest.mark.parametrize(
    "body, problem",
    [
        ("mission,start,end,note\n", "lacks column(s) kind"),
        (f"{HEADER}m,yesterday,2013-09-12T20:16:00Z,k,\n", "line 2: start/end not ISO-8601"),
        (f"{HEADER}m,2013-09-12T20:16:00Z,2013-09-12T20:15:00Z,k,\n", "line 2: fault ends before"),
        (f"{HEADER}m,2013-09-12T20:15:00Z,2013-09-12T20:16:00Z,,\n", "line 2: empty mission or kind"),
    ],
)
def test_bad_fault_catalogue(tmp_path, body, problem):
    path = tmp_path / "faults.csv"
    path.write_text(body)
    with pytest.raises(ArchiveError) as caught:
        load_fault_catalogue(path)
    assert str(caught.value).startswith(f"{path}: ") and problem in str(caught.value)


def test_syslog_critical_lines(tmp_path):
    path = tmp_path / "syslog"
    path.write_text(
        "2013-09-12T20:15:03.123Z,CBIT [CRITICAL]: bottom detected\n"
        "2020-03-06T00:10:13.771Z,1583453413.771 [CBIT](CRITICAL):"
        " Communications Fault in component: RDI_Pathfinder\n"
        "2020-03-06T00:09:26.051Z,1583453366.051 [RDI_Pathfinder](FAULT): DVL failed to acquire valid data\n"
        "no time here [CRITICAL]: cannot be placed\n"
        "2013-09-12T20:15:04Z,Depth [INFO]: the word CRITICAL alone is not a level\n"
    )
    labels = read_syslog(path)
    assert labels.events == (
        SyslogEvent(1379016903.123, "CBIT", "bottom detected"),
        SyslogEvent(1583453413.771, "CBIT", "Communications Fault in component: RDI_Pathfinder"),
    )
    assert labels.unparsed_lines == 1


def test_labels_land_in_their_own_columns(tmp_path, write_log):
    raw = read_log(write_log(tmp_path / "log.nc4"), vehicle="tethys")
    start = raw.series["pitch"].time[0]
    faults = [
        FaultInterval("tethys_log", start + 10.0, start + 20.0, "bottoming", ""),
        FaultInterval("tethys_log", start + 18.0, start + 22.0, "elevator_stuck", ""),
        FaultInterval("daphne_log", start, start + 60.0, "other_mission", ""),
    ]
    syslog = SyslogLabels("syslog", (SyslogEvent(start + 40.0, "CBIT", "bottom"),), 0)
    tables = build_tables(raw, faults=faults, syslog_labels=syslog)
    state = tables.state
    tau = state["time"] - start
    np.testing.assert_array_equal(state["fault"], (tau >= 10.0) & (tau <= 22.0))
    assert set(state.loc[(tau > 10.5) & (tau < 17.5), "fault_kind"]) == {"bottoming"}
    assert set(state.loc[(tau > 18.5) & (tau < 19.5), "fault_kind"]) == {"bottoming;elevator_stuck"}
    assert set(state.loc[~state["fault"], "fault_kind"]) == {""}
    np.testing.assert_array_equal(state["syslog_critical"], (tau >= 35.0) & (tau <= 45.0))
    assert not state.loc[state["syslog_critical"], "fault"].any()  # kept apart from the catalogue
    labels = tables.metadata["labels"]
    assert [f["kind"] for f in labels["catalogue"]] == ["bottoming", "elevator_stuck"]
    assert labels["syslog"]["events"][0]["text"] == "bottom"


def test_ingest_uses_catalogue_and_syslog(mbari_archive):
    catalogue = mbari_archive / "faults.csv"
    catalogue.write_text(
        "mission,start,end,kind,note\n"
        f"tethys_{BOTTOMING},2013-09-12T14:15:30Z,2013-09-12T14:15:40Z,bottoming,\n"
    )
    entries = discover_logs(mbari_archive)
    outcomes = ingest_logs([e.path for e in entries], mbari_archive / "out", faults_csv=catalogue)
    assert all(o.ok for o in outcomes)
    state = read_tables(*outcomes[1].outputs).state
    syslog_time = 1_378_995_313.0  # 2013-09-12T14:15:13Z
    fault_start = 1_378_995_330.0
    np.testing.assert_array_equal(state["syslog_critical"], (state["time"] - syslog_time).abs() <= 5.0)
    np.testing.assert_array_equal(
        state["fault"], (state["time"] >= fault_start) & (state["time"] <= fault_start + 10.0)
    )
    assert not read_tables(*outcomes[0].outputs).state["fault"].any()

"""Crashes, clashing ids and broken files in the archive stage: nothing left behind, nothing silently wrong.

Killed writers are real processes killed with SIGKILL; every other case is a real file.
"""
from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from pipeline.archive import (MissionTables, check_mission_id, find_log, ingest_logs, read_log, read_tables,
                              scan_archive, discover_logs, write_tables)
from pipeline.archive.store import table_paths
from pipeline.errors import ArchiveError
from pipeline.package import code_version
from pipeline.runner import current_tables
from pipeline.archive.discover import log_entry

ROOT = Path(__file__).resolve().parents[2]
REAL_CSV = ROOT / "tests" / "data" / "lrauv-app-csv" / "testPitchMass" / "202108110141_202108110152.csv"
WRITER = """
import sys, time
from pipeline.atomic import atomic_path
with atomic_path(sys.argv[1]) as tmp:
    tmp.write_bytes(b"PAR1" + bytes(100_000))
    print(tmp, flush=True)
    time.sleep(600)
"""


def killed_writer(target: Path) -> Path:
    """Start a real process writing ``target`` through `atomic_path`, SIGKILL it mid-write; its temporary file."""
    child = subprocess.Popen([sys.executable, "-c", WRITER, str(target)], stdout=subprocess.PIPE, text=True,
                             env={**os.environ, "PYTHONPATH": str(ROOT)})
    temporary = Path(child.stdout.readline().strip())
    child.send_signal(signal.SIGKILL)
    assert child.wait() == -signal.SIGKILL
    return temporary


def test_a_killed_ingest_leaves_no_temporary_for_ever(tmp_path, write_log):
    log = write_log(tmp_path / "log.nc4", attrs={"vehicle": "tethys"})
    out = tmp_path / "out"
    state, control = table_paths(out, "tethys_log")
    leftovers = [killed_writer(state), killed_writer(control)]
    assert all(p.exists() and p.name.startswith(f".{p.name.split('.')[1]}") for p in leftovers)
    (outcome,) = ingest_logs([log], out)
    assert outcome.ok
    assert sorted(p.name for p in out.iterdir()) == ["tethys_log.control.parquet", "tethys_log.state.parquet"]


def test_a_live_writers_temporary_is_left_alone(tmp_path, write_log):
    log = write_log(tmp_path / "log.nc4", attrs={"vehicle": "tethys"})
    out = tmp_path / "out"
    state, _ = table_paths(out, "tethys_log")
    child = subprocess.Popen([sys.executable, "-c", WRITER, str(state)], stdout=subprocess.PIPE, text=True,
                             env={**os.environ, "PYTHONPATH": str(ROOT)})
    try:
        temporary = Path(child.stdout.readline().strip())
        assert ingest_logs([log], out)[0].ok
        assert temporary.exists()  # its writer is still running
    finally:
        child.kill()
        child.wait()


def test_a_pair_from_two_writes_is_refused_and_ingested_again(tmp_path, write_log):
    """What a death between the two renames leaves: the new control table beside the old state table."""
    archive = tmp_path / "archive"
    log = write_log(archive / "log.nc4", attrs={"vehicle": "tethys"}, duration_s=60.0)
    out = tmp_path / "tables"
    (first,) = ingest_logs([log], out)
    newer = tmp_path / "newer"
    write_log(newer / "log.nc4", attrs={"vehicle": "tethys"}, duration_s=30.0)
    (second,) = ingest_logs([newer / "log.nc4"], tmp_path / "other")
    shutil.copyfile(second.outputs[1], first.outputs[1])
    with pytest.raises(ArchiveError) as caught:
        read_tables(*first.outputs)
    assert str(caught.value) == (f"{first.outputs[1]}: not the control table committed with {first.outputs[0]} "
                                 "(an interrupted write?): ingest the log again")
    entry = log_entry(log)
    assert current_tables(entry, out, None) is None  # the evaluate cache checks both tables
    assert ingest_logs([log], out)[0].ok
    assert len(current_tables(entry, out, None).state) > 140


def test_the_evaluate_cache_follows_the_log_and_its_labels(tmp_path, write_log):
    log = write_log(tmp_path / "archive" / "log.nc4", attrs={"vehicle": "tethys"})
    out = tmp_path / "tables"
    ingest_logs([log], out)
    entry = log_entry(log)
    assert current_tables(entry, out, None) is not None
    catalogue = tmp_path / "archive" / "faults.csv"
    catalogue.write_text("mission,start,end,kind,note\n")
    os.utime(catalogue, (os.path.getmtime(out / "tethys_log.state.parquet") + 10,) * 2)
    assert current_tables(entry, out, catalogue) is None  # a newer catalogue relabels the mission
    write_log(log, attrs={"vehicle": "tethys"}, duration_s=30.0)  # the log itself changed
    assert current_tables(entry, out, None) is None


def test_the_evaluate_cache_refuses_tables_another_code_version_built(tmp_path, write_log):
    log = write_log(tmp_path / "archive" / "log.nc4", attrs={"vehicle": "tethys"})
    out = tmp_path / "tables"
    (outcome,) = ingest_logs([log], out)
    entry = log_entry(log)
    tables = current_tables(entry, out, None)
    assert tables is not None and tables.metadata["code_version"] == code_version()
    older = MissionTables(tables.state, tables.control, {**tables.metadata, "code_version": "0.0+000000000000"})
    write_tables(older, out)
    assert read_tables(*outcome.outputs).metadata["code_version"] == "0.0+000000000000"
    assert current_tables(entry, out, None) is None


def test_a_second_source_for_an_ingested_mission_is_refused_naming_both(tmp_path, write_log):
    first = write_log(tmp_path / "a" / "log.nc4", attrs={"vehicle": "tethys"})
    second = write_log(tmp_path / "b" / "log.nc4", attrs={"vehicle": "tethys"}, duration_s=30.0)
    out = tmp_path / "out"
    assert ingest_logs([first], out)[0].ok
    (refused,) = ingest_logs([second], out)  # a separate call into the same folder
    assert refused.error == (f"{second}: mission id tethys_log already ingested into {out} from {first}: "
                             "a second source for the same mission is refused")
    assert len(read_tables(*table_paths(out, "tethys_log")).state) > 140  # still the first log's tables
    assert ingest_logs([first], out)[0].ok  # the same log again is fine


def test_two_logs_with_one_id_skip_the_second_and_the_others_go_on(tmp_path, write_log):
    root = tmp_path / "archive"
    a = write_log(root / "中文.nc4", attrs={"vehicle": "tethys"})
    b = write_log(root / "日本.nc4", attrs={"vehicle": "tethys"})
    other = write_log(root / "other log.nc4", attrs={"vehicle": "tethys"})
    first, second = sorted([a, b])
    scan = scan_archive(root)
    assert sorted(e.mission_id for e in scan.entries) == ["tethys_", "tethys_other-log"]
    assert [str(c) for c in scan.conflicts] == [
        f"mission id tethys_ given to both {first} and {second}: {second} skipped"]
    assert find_log(root, "tethys_other-log", mbari_layout=False).path == other  # walks the archive, no raise
    with pytest.raises(ArchiveError, match="given to both"):
        discover_logs(root)  # the strict listing still refuses


@pytest.mark.parametrize("key", ["../../../x/evil", "/etc/passwd", "a/b", "tethys_a.b", "nounderscore", ""])
def test_mission_ids_are_one_pattern(key, tmp_path):
    with pytest.raises(ArchiveError, match="not a mission id"):
        check_mission_id(key)
    with pytest.raises(ArchiveError, match="not a mission id"):
        find_log(tmp_path, key, mbari_layout=True)  # what the raw_log asset looks a partition up with


def test_a_mission_id_is_accepted():
    assert check_mission_id("tethys_201309121813_201309140344") == "tethys_201309121813_201309140344"


def test_a_csv_with_a_repeated_column_is_one_line(tmp_path):
    lines = REAL_CSV.read_text().splitlines()
    lines = [line + "," + line.split(",")[2] for line in lines]  # depth twice
    path = tmp_path / "log.csv"
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(ArchiveError) as caught:
        read_log(path)
    assert str(caught.value) == f"{path}: column name(s) depth repeated in the header"


def test_an_unreadable_log_is_one_line(tmp_path):
    folder = tmp_path / "log.nc4"  # a folder where a log should be: unreadable as a file, also for root
    folder.mkdir()
    (outcome,) = ingest_logs([folder], tmp_path / "out")
    assert outcome.error == f"{folder}: is a folder, not a log file"


def test_out_that_is_a_file_is_one_line(tmp_path, write_log):
    log = write_log(tmp_path / "log.nc4")
    out = tmp_path / "out"
    out.write_text("a file")
    with pytest.raises(ArchiveError) as caught:
        ingest_logs([log], out)
    assert str(caught.value) == f"{out}: output folder exists and is not a folder"


def test_a_truncated_table_is_one_line_naming_it(tmp_path, write_log):
    (outcome,) = ingest_logs([write_log(tmp_path / "log.nc4")], tmp_path / "out")
    state, control = outcome.outputs
    state.write_bytes(state.read_bytes()[: state.stat().st_size // 2])
    with pytest.raises(ArchiveError) as caught:
        read_tables(state, control)
    assert str(caught.value).startswith(f"{state}: cannot read Parquet table") and "\n" not in str(caught.value)

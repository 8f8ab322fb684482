"""ingest_logs: every log processed on its own, no partial output, outcomes reported."""
from __future__ import annotations

import shutil
from pathlib import Path

import pyarrow as pa
import pytest

from pipeline.archive import (
    MissionTables,
    build_tables,
    ingest_logs,
    read_log,
    read_tables,
    write_tables,
)
from pipeline.errors import ArchiveError

DATA = Path(__file__).resolve().parents[1] / "data" / "lrauv-app-csv"
REAL_CSV = DATA / "testDepthVBS" / "202108110212_202108110222.csv"


def test_one_bad_log_does_not_stop_the_good_ones(tmp_path, write_log):
    logs = tmp_path / "logs"
    logs.mkdir()
    bad = write_log(logs / "bad.nc4", duration_s=600.0)
    bad.write_bytes(bad.read_bytes()[: bad.stat().st_size // 2])
    good_nc4 = write_log(logs / "good.nc4", attrs={"vehicle": "tethys"})
    good_csv = logs / "good_csv.csv"
    shutil.copy(REAL_CSV, good_csv)
    out = tmp_path / "out"

    first, second, third = ingest_logs([bad, good_nc4, good_csv], out, vehicle="daphne")

    assert (first.ok, first.mission_id, first.outputs) == (False, "daphne_bad", None)
    assert first.error.startswith(f"{bad}: cannot read as NetCDF")
    assert second.ok and second.error is None and second.mission_id == "tethys_good"
    assert third.ok and third.mission_id == "daphne_good_csv"
    expected = {
        "tethys_good.state.parquet", "tethys_good.control.parquet",
        "daphne_good_csv.state.parquet", "daphne_good_csv.control.parquet",
    }
    assert {p.name for p in out.iterdir()} == expected  # nothing from the bad log, no temporaries
    tables = read_tables(*second.outputs)
    assert tables.metadata["mission_id"] == "tethys_good"
    assert len(tables.state) == len(tables.control) > 100


def test_a_repeated_mission_id_fails_instead_of_overwriting(tmp_path, write_log):
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    first_path = write_log(tmp_path / "a" / "log.nc4", attrs={"vehicle": "tethys"})
    second_path = write_log(tmp_path / "b" / "log.nc4", attrs={"vehicle": "tethys"}, duration_s=30.0)
    first, second = ingest_logs([first_path, second_path], tmp_path / "out")
    assert first.ok and not second.ok
    assert second.error == f"{second_path}: mission id tethys_log already produced from {first_path}"
    assert len(read_tables(*first.outputs).state) > 140  # the 60 s log, not the 30 s one


def test_bad_settings_and_catalogue_stop_before_any_log(tmp_path, write_log):
    log = write_log(tmp_path / "log.nc4")
    with pytest.raises(ValueError):
        ingest_logs([log], tmp_path / "out", grid_s=-0.4)
    with pytest.raises(ArchiveError, match="cannot read fault catalogue"):
        ingest_logs([log], tmp_path / "out", faults_csv=tmp_path / "absent.csv")
    assert not (tmp_path / "out").exists()


def test_read_tables_refuses_mismatched_pairs(tmp_path, write_log):
    a = write_log(tmp_path / "a.nc4")
    b = write_log(tmp_path / "b.nc4")
    first, second = ingest_logs([a, b], tmp_path / "out")
    with pytest.raises(ArchiveError, match="not the same mission"):
        read_tables(first.outputs[0], second.outputs[1])
    with pytest.raises(ArchiveError, match="cannot read Parquet"):
        read_tables(a, second.outputs[1])


def test_a_failed_write_leaves_neither_table(tmp_path, write_log):
    tables = build_tables(read_log(write_log(tmp_path / "log.nc4")))
    unwritable = tables.control.assign(elevator=[object()] * len(tables.control))
    out = tmp_path / "out"
    with pytest.raises(pa.ArrowException):  # the state table is complete by then; it must go too
        write_tables(MissionTables(tables.state, unwritable, tables.metadata), out)
    assert list(out.iterdir()) == []

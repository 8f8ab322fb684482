"""Every kind of bad input: a one-line ArchiveError naming the file, and no output left behind."""
from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import netCDF4
import numpy as np
import pytest

from pipeline.archive import build_tables, ingest_logs, read_log
from pipeline.errors import ArchiveError

DATA = Path(__file__).resolve().parents[1] / "data" / "lrauv-app-csv"
REAL_CSV = DATA / "testPitchMass" / "202108110141_202108110152.csv"
PITCH = "platform_pitch_angle"
ELEVATOR = "ElevatorServo/platform_elevator_angle"
START = 1_378_995_303.0


def series(values, *, units="radian", time=None):
    values = np.asarray(values, dtype=float)
    return (START + 0.4 * np.arange(values.size) if time is None else time, values, units)


def empty(tmp, write_log):
    (tmp / "log.nc4").write_bytes(b"")
    return tmp / "log.nc4"


def empty_csv(tmp, write_log):
    (tmp / "log.csv").write_bytes(b"")
    return tmp / "log.csv"


def truncated_nc4(tmp, write_log):
    path = write_log(tmp / "log.nc4", duration_s=600.0)
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    return path


def truncated_csv(tmp, write_log):
    data = REAL_CSV.read_bytes()
    (tmp / "log.csv").write_bytes(data[: len(data) // 2])  # cut mid-row
    return tmp / "log.csv"


def short_csv_row(tmp, write_log):
    lines = REAL_CSV.read_text().splitlines()
    lines[2] = ",".join(lines[2].split(",")[:3])
    (tmp / "log.csv").write_text("\n".join(lines) + "\n")
    return tmp / "log.csv"


def png_named_nc4(tmp, write_log):
    (tmp / "log.nc4").write_bytes(b"\x89PNG\r\n\x1a\n" + bytes(100))
    return tmp / "log.nc4"


def other_csv(tmp, write_log):
    (tmp / "log.csv").write_text("time,depth\n1,2\n")
    return tmp / "log.csv"


def missing_pitch(tmp, write_log):
    return write_log(tmp / "log.nc4", drop=[PITCH])


def missing_elevator(tmp, write_log):
    return write_log(tmp / "log.nc4", drop=[ELEVATOR])


def all_nan_pitch(tmp, write_log):
    return write_log(tmp / "log.nc4", replace={PITCH: series(np.full(150, np.nan))})


def all_nan_pitch_csv(tmp, write_log):
    lines = REAL_CSV.read_text().splitlines()
    column = lines[0].split(",").index(PITCH)
    rows = [lines[0]]
    for line in lines[1:]:
        cells = line.split(",")
        cells[column] = "nan"
        rows.append(",".join(cells))
    (tmp / "log.csv").write_text("\n".join(rows) + "\n")
    return tmp / "log.csv"


def unknown_unit(tmp, write_log):
    return write_log(tmp / "log.nc4", replace={ELEVATOR: series(np.zeros(150), units="furlongs")})


def wrong_quantity_unit(tmp, write_log):
    # Some sources label the buoyancy position in m; a length is not a volume, so it is refused.
    buoyancy = series(np.zeros(150), units="m")
    return write_log(tmp / "log.nc4", replace={"BuoyancyServo/platform_buoyancy_position": buoyancy})


def unknown_unit_csv(tmp, write_log):
    text = REAL_CSV.read_text().replace(" arcdeg", " gradians")
    (tmp / "log.csv").write_text(text)
    return tmp / "log.csv"


def mixed_units_csv(tmp, write_log):
    lines = REAL_CSV.read_text().splitlines()
    lines[7] = lines[7].replace(" arcdeg", " rad")
    (tmp / "log.csv").write_text("\n".join(lines) + "\n")
    return tmp / "log.csv"


def unparsable_cell_csv(tmp, write_log):
    lines = REAL_CSV.read_text().splitlines()
    fields = lines[5].split(",")
    fields[2] = "zero m"  # the depth cell
    lines[5] = ",".join(fields)
    (tmp / "log.csv").write_text("\n".join(lines) + "\n")
    return tmp / "log.csv"


def pitch_times_all_bad(tmp, write_log):
    return write_log(tmp / "log.nc4", replace={PITCH: series(np.zeros(150), time=np.zeros(150))})


def every_time_bad(tmp, write_log):
    zeros = np.zeros(150)
    required = {"depth": "m", PITCH: "rad", ELEVATOR: "rad", "MassServo/platform_mass_position": "m"}
    return write_log(
        tmp / "log.nc4",
        replace={name: series(zeros, units=unit, time=zeros) for name, unit in required.items()},
    )


def unknown_time_units(tmp, write_log):
    path = write_log(tmp / "log.nc4")
    with netCDF4.Dataset(path, "a") as dataset:
        dataset.variables[f"{PITCH}_time"].units = "fortnights since 1970-01-01"
    return path


def disjoint_required(tmp, write_log):
    late = START + 10_000.0 + 0.4 * np.arange(150)
    return write_log(tmp / "log.nc4", replace={PITCH: series(np.zeros(150), time=late)})


CASES: dict[str, tuple[Callable[[Path, Callable], Path], str]] = {
    "empty nc4": (empty, "empty file"),
    "empty csv": (empty_csv, "empty file"),
    "truncated nc4": (truncated_nc4, "cannot read as NetCDF (truncated or corrupt?)"),
    "truncated csv": (truncated_csv, "last row does not end with a newline (truncated file?)"),
    "short csv row": (short_csv_row, "row 3 has 3 fields, the header 15 (truncated file?)"),
    "not NetCDF": (png_named_nc4, "not an LRAUV NetCDF4 or unserialize CSV log"),
    "not an LRAUV CSV": (other_csv, "not an LRAUV NetCDF4 or unserialize CSV log"),
    "missing pitch": (missing_pitch, "missing required variable(s): platform_pitch_angle"),
    "missing elevator": (missing_elevator, f"missing required variable(s): {ELEVATOR}"),
    "all-NaN pitch": (all_nan_pitch, "required variable platform_pitch_angle: all values NaN"),
    "all-NaN pitch csv": (all_nan_pitch_csv, "required variable platform_pitch_angle: no values (all NaN)"),
    "unknown unit": (unknown_unit, "unknown unit 'furlongs' for ElevatorServo/platform_elevator_angle"),
    "length as volume": (wrong_quantity_unit, "unknown unit 'm' for BuoyancyServo/platform_buoyancy"),
    "unknown unit csv": (unknown_unit_csv, "unknown unit 'gradians'"),
    "mixed units csv": (mixed_units_csv, "column platform_pitch_angle mixes units 'arcdeg', 'rad'"),
    "unparsable cell": (unparsable_cell_csv, "column depth row 6: cannot parse 'zero m'"),
    "pitch times all bad": (pitch_times_all_bad, f"required variable {PITCH}: all 150 timestamps bad"),
    "every time bad": (every_time_bad, "required variable depth: all 150 timestamps bad"),
    "unknown time units": (unknown_time_units, "unknown time units 'fortnights since 1970-01-01'"),
    "required series disjoint": (disjoint_required, "required variables do not overlap in time"),
}


@pytest.mark.parametrize("case", CASES, ids=str)
def test_bad_input_is_one_line_naming_file_and_problem(case, tmp_path, write_log):
    build, problem = CASES[case]
    logs = tmp_path / "logs"
    logs.mkdir()
    path = build(logs, write_log)
    with pytest.raises(ArchiveError) as caught:
        build_tables(read_log(path))
    message = str(caught.value)
    assert message.startswith(f"{path}: ")
    assert "\n" not in message
    assert problem in message

    out = tmp_path / "out"
    (outcome,) = ingest_logs([path], out)
    assert not outcome.ok and outcome.outputs is None
    assert outcome.error == message
    assert not out.exists() or not any(out.iterdir())


def test_missing_file(tmp_path):
    with pytest.raises(ArchiveError, match="file not found"):
        read_log(tmp_path / "absent.nc4")

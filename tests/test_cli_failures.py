"""What a careless or hostile user meets on the command line: one line naming the file and the problem,
exit status 2, never a traceback. Each case runs ``lrauv-fdd`` as a real process on real files."""
from __future__ import annotations

import os
import pickle
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
REAL_CSV = ROOT / "tests" / "data" / "lrauv-app-csv" / "testPitchMass" / "202108110141_202108110152.csv"


def lrauv_fdd(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "pipeline.cli", *args], capture_output=True, text=True, cwd=cwd,
                          env={**os.environ, "PYTHONPATH": str(ROOT), "LRAUV_FDD_MLFLOW_URI": f"sqlite:///{cwd}/m.db"})


def one_line_error(proc: subprocess.CompletedProcess, expected: str) -> None:
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr
    errors = [line for line in proc.stderr.splitlines() if line.startswith("lrauv-fdd: error: ")]
    assert errors == [f"lrauv-fdd: error: {expected}"], proc.stderr


class Unpickled:
    """A crafted "model": unpickling it creates a file (it could run any command)."""

    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self):
        return (Path.touch, (self.marker,))


def test_score_refuses_a_local_model_without_trust(tmp_path):
    model = tmp_path / "model"
    model.mkdir()
    (model / "MLmodel").write_text("flavors:\n  statsmodels:\n    data: model.statsmodels\n    statsmodels_version: 0.14.0\n")
    marker = tmp_path / "ran"
    (model / "model.statsmodels").write_bytes(pickle.dumps(Unpickled(marker)))
    proc = lrauv_fdd("score", str(REAL_CSV), "--model", str(model), cwd=tmp_path)
    one_line_error(proc, f"{model}: not a registry URI (models:/... or runs:/...): loading a local model unpickles "
                         "it, which can run any code; pass --trust-local-model if you trust it")
    assert not marker.exists()


def test_diagnose_with_a_binary_vehicle_file(tmp_path):
    vehicle = tmp_path / "vehicle.yaml"
    vehicle.write_bytes(b"\x89PNG\r\n\x1a\n\xff\xfe" + bytes(64))
    proc = lrauv_fdd("diagnose", str(REAL_CSV), "--vehicle", str(vehicle), cwd=tmp_path)
    one_line_error(proc, f"{vehicle}: not a text (UTF-8) YAML file")


def test_synth_into_a_file(tmp_path):
    out = tmp_path / "archive"
    out.write_text("not a folder")
    one_line_error(lrauv_fdd("synth", str(out), cwd=tmp_path), f"{out}: output folder exists and is not a folder")


def test_ingest_out_a_file(tmp_path):
    out = tmp_path / "tables"
    out.write_text("not a folder")
    proc = lrauv_fdd("ingest", str(REAL_CSV), "--out", str(out), cwd=tmp_path)
    one_line_error(proc, f"{out}: output folder exists and is not a folder")


@pytest.mark.parametrize("kind", ["folder as log", "repeated column"])
def test_ingest_an_unusable_log(tmp_path, kind):
    if kind == "folder as log":
        log = tmp_path / "log.nc4"
        log.mkdir()
        expected = f"{log}: is a folder, not a log file"
    else:
        log = tmp_path / "log.csv"
        lines = REAL_CSV.read_text().splitlines()
        log.write_text("\n".join(line + "," + line.split(",")[2] for line in lines) + "\n")
        expected = f"{log}: column name(s) depth repeated in the header"
    one_line_error(lrauv_fdd("ingest", str(log), "--out", str(tmp_path / "out"), cwd=tmp_path), expected)

from pathlib import Path
import subprocess
import sys

import pandas as pd
import pytest

from pipeline.cli import main


def test_version(capsys):
    with pytest.raises(SystemExit) as info:
        main(["--version"])
    assert info.value.code == 0
    assert capsys.readouterr().out.startswith("lrauv-fdd 0.")


def test_simulate_constant_writes_parquet(tmp_path, capsys):
    out = tmp_path / "trim.parquet"
    assert main(["simulate", "--elevator", "-1", "--force-speed", "--duration", "600", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "final pitch      +16.3" in text
    frame = pd.read_parquet(out)
    assert len(frame) == 1501 and {"time", "u", "w", "q", "z", "theta", "elevator", "depth_rate"} <= set(frame)
    assert frame["u"].eq(1.0).all()


def test_simulate_script_with_extension_writes_csv(tmp_path):
    script = tmp_path / "script.csv"
    script.write_text("time,elevator_deg,rudder_deg,speed,mass_position\n0,0,0,1.0,0.005\n300,3,0,1.2,0.005\n")
    base, shifted = tmp_path / "base.csv", tmp_path / "shifted.csv"
    assert main(["simulate", "--script", str(script), "--force-speed", "--out", str(base)]) == 0
    assert main(["simulate", "--script", str(script), "--force-speed", "--set", "elevator_offset=-2",
                 "--out", str(shifted)]) == 0
    a, b = pd.read_csv(base), pd.read_csv(shifted)
    assert len(a) == 751 and a["time"].iloc[-1] == pytest.approx(300.0)
    assert b["theta"].iloc[-1] > a["theta"].iloc[-1] + 0.05  # negative offset: less nose-down elevator


@pytest.mark.parametrize("args, message", [
    (["simulate", "--vehicle", "/no/such.yaml"], "/no/such.yaml: cannot read file"),
    (["simulate", "--set", "rudder_offset=1"], "--set: expected NAME=VALUE"),
    (["simulate", "--set", "elevator_lag=-1"], "cannot be negative"),
    (["simulate", "--out", "trajectory.txt", "--duration", "10"], "output must end in .csv or .parquet"),
])
def test_errors_are_one_line_with_exit_2(args, message):
    proc = subprocess.run([sys.executable, "-m", "pipeline.cli", *args], capture_output=True, text=True)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0] and "Traceback" not in proc.stderr


def test_ingest_real_csvs_and_a_bad_file(tmp_path):
    data = Path(__file__).parent / "data" / "lrauv-app-csv" / "testYoYoCircle"
    bad = tmp_path / "202108110000_202108110010.csv"
    bad.write_text("not a log\n")
    logs = sorted(data.glob("*.csv")) + [bad]
    out = tmp_path / "tables"
    proc = subprocess.run([sys.executable, "-m", "pipeline.cli", "ingest", *map(str, logs), "--out", str(out),
                           "--vehicle", "gazebo"], capture_output=True, text=True)
    assert proc.returncode == 2
    errors = proc.stderr.strip().splitlines()
    assert len(errors) == 1 and str(bad) in errors[0]
    assert "ingested 2 of 3 logs" in proc.stdout
    written = sorted(p.name for p in out.iterdir())
    assert written == ["gazebo_202108110022_202108110032.control.parquet", "gazebo_202108110022_202108110032.state.parquet",
                       "gazebo_202108110104_202108110113.control.parquet", "gazebo_202108110104_202108110113.state.parquet"]

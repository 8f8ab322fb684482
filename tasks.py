#!/usr/bin/env python3
"""Set up the project's environment and run its main job or its tests, with nothing but Python 3.11.

    python3 tasks.py demo    # create .venv if needed, install, run the Dagster main job on the demo archive
    python3 tasks.py test    # create .venv if needed, install, run the test suite

The virtual environment is (re)installed when pyproject.toml is newer than the last install.
"""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent
VENV = ROOT / ".venv"
STAMP = VENV / ".installed"
BIN = VENV / ("Scripts" if os.name == "nt" else "bin")


def ensure_environment() -> None:
    pyproject = ROOT / "pyproject.toml"
    if STAMP.exists() and STAMP.stat().st_mtime >= pyproject.stat().st_mtime:
        return
    if not (BIN / "python").exists():
        print("creating .venv ...", flush=True)
        subprocess.run([sys.executable, "-m", "venv", str(VENV)], check=True)
    print("installing the project and its dependencies into .venv (a few minutes the first time) ...", flush=True)
    pip = [str(BIN / "python"), "-m", "pip", "install", "--disable-pip-version-check", "-q"]
    subprocess.run(pip + ["--upgrade", "pip"], check=True)
    subprocess.run(pip + ["-e", f"{ROOT}[dev]"], check=True)
    STAMP.touch()


def ensure_chromium() -> None:
    """Debian's chromium for the end-to-end test's screenshot of the Dagster UI, when apt can install it."""
    if Path("/usr/bin/chromium").exists() or not shutil.which("apt-get"):
        return
    print("installing Debian's chromium for the UI screenshot test ...", flush=True)
    env = {**os.environ, "DEBIAN_FRONTEND": "noninteractive"}
    subprocess.run(["apt-get", "update", "-qq"], env=env, check=False)
    subprocess.run(["apt-get", "install", "-y", "-qq", "chromium"], env=env, check=False)


def main(argv: list[str]) -> int:
    if len(argv) < 1 or argv[0] not in ("demo", "test"):
        print(__doc__)
        return 2
    ensure_environment()
    if argv[0] == "demo":
        # the Dagster main job (assets/main_job.py): demo archive → every mission asset → pooled classifiers
        command = [str(BIN / "python"), "-m", "assets.main_job", *argv[1:]]
    else:
        ensure_chromium()
        # one worker per core: the hidden-effect tests synthesise and diagnose missions, minutes each
        command = [str(BIN / "python"), "-m", "pytest", "-n", "auto", "--dist", "loadgroup", *argv[1:]]
    return subprocess.run(command, cwd=ROOT).returncode


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

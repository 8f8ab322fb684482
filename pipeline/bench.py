"""Benchmarks: ``python -m pipeline.bench simulate``.

Prints figures and ratios measured in one run; the last line is one JSON object so that runs can be
compared. Timings are wall-clock on whatever core the process gets; nothing here is a pass/fail test.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time

import numpy as np

from pipeline.simulate import DEFAULT_FORCED_STATES, simulate, simulate_windows
from pipeline.vehicle.config import default_vehicle_path, load_vehicle_config
from pipeline.vehicle.extensions import ModelExtensions
from pipeline.manoeuvres import yoyo_manoeuvre

STEP_S = 0.4


def _yoyo(duration_s: float):
    vc = load_vehicle_config(default_vehicle_path()).coefficients
    return yoyo_manoeuvre(vc, duration_s, STEP_S)


def _partial_run_seconds(duration_s: float) -> tuple[float, int]:
    """Wall time of one partial simulation (u, p, φ forced) of ``duration_s`` and its step count."""
    vehicle = load_vehicle_config(default_vehicle_path())
    m = _yoyo(duration_s)
    start = time.perf_counter()
    simulate(vehicle, m.controls, m.measured[0], measured=m.measured, forced_states=DEFAULT_FORCED_STATES)
    return time.perf_counter() - start, m.controls.n - 1


def _plain_python_steps_per_s(duration_s: float) -> float:
    """Steps per second of the same equations run by the interpreter (numba disabled in a child)."""
    env = dict(os.environ, NUMBA_DISABLE_JIT="1")
    out = subprocess.run([sys.executable, "-m", "pipeline.bench", "_plain", str(duration_s)], env=env,
                         capture_output=True, text=True, check=True)
    seconds, steps = json.loads(out.stdout.strip().splitlines()[-1])
    return steps / seconds


def bench_simulate() -> dict[str, float]:
    vehicle = load_vehicle_config(default_vehicle_path())
    _partial_run_seconds(60.0)  # compile (or load the cache) outside the timings

    one_hour, steps_1h = min(_partial_run_seconds(3600.0) for _ in range(3))
    compiled = steps_1h / one_hour
    print(f"compiled RK4, 1 h yo-yo, u/p/phi forced : {steps_1h} steps in {one_hour:.4f} s "
          f"= {compiled:,.0f} steps/s (target >= 1,000,000)")

    python = _plain_python_steps_per_s(60.0)
    print(f"plain Python, same functions (NUMBA_DISABLE_JIT) : {python:,.0f} steps/s")
    print(f"ratio compiled / plain Python : {compiled / python:,.0f}x")

    mission_24h, steps_24h = _partial_run_seconds(24 * 3600.0)
    print(f"24 h mission at {STEP_S} s ({steps_24h} steps) : {mission_24h:.3f} s (target < 0.5 s)")

    m = _yoyo(3600.0)
    rng = np.random.default_rng(0)
    batch = [ModelExtensions(elevator_offset=rng.uniform(-3, 3), elevator_lag=rng.uniform(0, 1.5),
                             cg_x_offset=rng.uniform(-0.004, 0.004), pitch_damping_scale=rng.uniform(0.5, 2.0))
             for _ in range(64)]
    simulate_windows(vehicle, m.controls, m.measured, extensions=batch[:2])
    start = time.perf_counter()
    simulate_windows(vehicle, m.controls, m.measured, extensions=batch)
    batch64 = time.perf_counter() - start
    print(f"batch of 64 parameter sets x 1 h, 240 s windows : {batch64:.3f} s (target < 2 s), "
          f"{64 * steps_1h / batch64:,.0f} steps/s")
    return {"steps_per_s_compiled": round(compiled), "steps_per_s_python": round(python),
            "ratio": round(compiled / python, 1), "mission_24h_s": round(mission_24h, 4),
            "batch64_1h_s": round(batch64, 4)}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m pipeline.bench")
    parser.add_argument("which", choices=["simulate", "_plain"])
    parser.add_argument("duration", nargs="?", type=float, default=60.0)
    args = parser.parse_args(argv)
    if args.which == "_plain":
        print(json.dumps(_partial_run_seconds(args.duration)))
        return 0
    print(json.dumps(bench_simulate()))
    return 0


if __name__ == "__main__":
    sys.exit(main())

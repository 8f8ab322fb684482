"""Open-loop input scripts for the simulator: constant inputs, a scripted yo-yo, or a CSV script.

A manoeuvre is a `ControlSeries` plus the speed history that the partial simulation forces (the
reference takes u from the log). Thrust is set to the hull's axial drag at the scripted speed, the
reference's propulsion model.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from pipeline.errors import SimulationError
from pipeline.simulate import ControlSeries
from pipeline.vehicle.coefficients import VehicleCoefficients
from pipeline.vehicle.model import STATE_INDEX, STATE_NAMES, axial_drag_thrust

SCRIPT_COLUMNS = ("time", "elevator_deg", "rudder_deg", "speed", "mass_position")
"""Columns of a manoeuvre script CSV: time [s], fin angles [deg], speed [m/s], battery position [m]."""


@dataclass(frozen=True)
class Manoeuvre:
    """Inputs and the speed the vehicle is forced to (when the simulation forces u).

    ``measured`` is an (N, 12) state series holding the scripted speed in the u column and zeros
    elsewhere, so that it serves `simulate` as the source of forced u, p and φ.
    """

    time: np.ndarray
    controls: ControlSeries
    measured: np.ndarray

    @property
    def speed(self) -> np.ndarray:
        return self.measured[:, STATE_INDEX["u"]]


def _build(vc: VehicleCoefficients, time: np.ndarray, elevator: np.ndarray, rudder: np.ndarray,
           speed: np.ndarray, mass_position: np.ndarray) -> Manoeuvre:
    dt = float(time[1] - time[0])
    propeller_on = np.abs(speed) > 0
    controls = ControlSeries(dt, elevator, rudder, np.asarray(axial_drag_thrust(vc, speed), dtype=float),
                             np.where(propeller_on, vc.propeller_torque, 0.0), mass_position,
                             np.zeros_like(time))
    measured = np.zeros((time.shape[0], len(STATE_NAMES)))
    measured[:, STATE_INDEX["u"]] = speed
    return Manoeuvre(time, controls, measured)


def constant_manoeuvre(vc: VehicleCoefficients, duration_s: float, dt: float, *, elevator_deg: float = 0.0,
                       rudder_deg: float = 0.0, speed: float = 1.0, mass_position: float = 0.0) -> Manoeuvre:
    """Constant inputs for ``duration_s`` [s] at step ``dt`` [s]."""
    time = np.arange(int(round(duration_s / dt)) + 1) * dt
    full = lambda value: np.full(time.shape, float(value))  # noqa: E731
    return _build(vc, time, np.radians(full(elevator_deg)), np.radians(full(rudder_deg)), full(speed),
                  full(mass_position))


def yoyo_manoeuvre(vc: VehicleCoefficients, duration_s: float, dt: float, *, elevator_amplitude_deg: float = 2.0,
                   period_s: float = 300.0, speeds: tuple[float, ...] = (0.8, 1.0, 1.3),
                   speed_period_s: float = 1800.0, mass_positions: tuple[float, ...] = (0.002, 0.005, 0.008),
                   mass_period_s: float = 1200.0, rudder_deg: float = 3.0) -> Manoeuvre:
    """A scripted open-loop yo-yo: square-wave elevator with smoothed edges, stepped speed and battery.

    The elevator alternates between ±``elevator_amplitude_deg`` every half ``period_s``; speed cycles
    through ``speeds`` every ``speed_period_s``; the battery through ``mass_positions`` every
    ``mass_period_s``; a small rudder angle turns the vehicle slowly.
    """
    time = np.arange(int(round(duration_s / dt)) + 1) * dt
    elevator = np.radians(elevator_amplitude_deg) * np.tanh(4.0 * np.sin(2 * np.pi * time / period_s))
    speed = np.asarray(speeds, dtype=float)[(time // speed_period_s).astype(int) % len(speeds)]
    mass = np.asarray(mass_positions, dtype=float)[(time // mass_period_s).astype(int) % len(mass_positions)]
    return _build(vc, time, elevator, np.full(time.shape, np.radians(rudder_deg)), speed, mass)


def script_manoeuvre(vc: VehicleCoefficients, path: str | Path, dt: float) -> Manoeuvre:
    """Inputs from a CSV script with the columns `SCRIPT_COLUMNS`, linearly interpolated to step ``dt``."""
    try:
        table = pd.read_csv(path)
    except (OSError, ValueError) as exc:
        raise SimulationError(path, f"cannot read manoeuvre script ({exc})") from None
    missing = [c for c in SCRIPT_COLUMNS if c not in table.columns]
    if missing:
        raise SimulationError(path, f"manoeuvre script lacks column(s) {missing}")
    values = table[list(SCRIPT_COLUMNS)].to_numpy(dtype=float)
    if not np.all(np.isfinite(values)):
        raise SimulationError(path, "manoeuvre script has empty or non-numeric cells")
    t = values[:, 0]
    if t.shape[0] < 2 or np.any(np.diff(t) <= 0):
        raise SimulationError(path, "manoeuvre script times must increase")
    time = t[0] + np.arange(int(np.floor((t[-1] - t[0]) / dt)) + 1) * dt
    column = lambda i: np.interp(time, t, values[:, i])  # noqa: E731
    return _build(vc, time, np.radians(column(1)), np.radians(column(2)), column(3), column(4))

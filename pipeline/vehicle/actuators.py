"""Actuators between a command and the water: the rate-limited servo of the fins and the battery.

A servo moves its output towards the commanded position at no more than its rate and within its travel
(the rates and travels of Tethys are in the vehicle configuration: ``elevator_rate``, ``elevator_limit``,
``rudder_rate``, ``rudder_limit``, ``mass_position_rate``, ``mass_position_min``/``max``). The one step is
compiled so that the closed-loop synthesiser and the array function below share it.
"""
from __future__ import annotations

import math

import numpy as np

from pipeline.jit import kernel


@kernel
def servo_step(position: float, target: float, max_step: float) -> float:
    """One step of a rate-limited servo: ``position`` moved towards ``target`` by at most ``max_step``.

    Parameters
    ----------
    position : float
        Output before the step [rad or m].
    target : float
        Commanded position [rad or m].
    max_step : float
        Rate times step, the most the output moves in one step [rad or m].
    """
    return position + min(max(target - position, -max_step), max_step)


@kernel
def _servo_track(command: np.ndarray, max_step: float, limit: float, initial: float) -> np.ndarray:
    """Output of `servo_step` over ``command`` clipped to ±``limit``, starting from ``initial``."""
    out = np.empty_like(command)
    position = initial
    for i in range(command.shape[0]):
        position = servo_step(position, min(max(command[i], -limit), limit), max_step)
        out[i] = position
    return out


def servo_response(command: np.ndarray, dt: float, rate: float, *, limit: float = math.inf,
                   initial: float | None = None) -> np.ndarray:
    """Position of a rate-limited servo following ``command``, clipped to ±``limit``.

    Parameters
    ----------
    command : ndarray
        Commanded position on a uniform grid [rad or m]; NaN samples are not allowed (fill them first).
    dt : float
        Sample step [s].
    rate : float
        Slew rate [rad/s or m/s].
    limit : float
        Travel either side of zero [rad or m].
    initial : float, optional
        Position at the first sample [rad or m] (default the first command).

    Returns
    -------
    ndarray
        The servo position at every sample [rad or m].
    """
    command = np.ascontiguousarray(command, dtype=np.float64)
    if command.size == 0:
        return command.copy()
    start = float(command[0] if initial is None else initial)
    return _servo_track(command, float(rate) * float(dt), float(limit), start)

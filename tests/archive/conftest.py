"""Shared fixtures: real LRAUV-layout files written with the project's own writer."""
from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from pathlib import Path

import numpy as np
import pytest

from pipeline.archive import write_lrauv_nc4

# 2013-09-12T14:15:03Z, during the reference's Tethys bottoming log 201309121813_201309140344.
T0 = 1_378_995_303.0

WriteLog = Callable[..., Path]


@pytest.fixture
def write_log() -> WriteLog:
    """Write a minimal valid ``.nc4`` (the four required variables at 2.5 Hz), with edits.

    Call as ``write_log(path, drop=[...], replace={...}, attrs={...}, duration_s=...)``.
    """

    def write(
        path: Path,
        *,
        drop: Iterable[str] = (),
        replace: Mapping[str, tuple[np.ndarray, np.ndarray, str]] | None = None,
        attrs: Mapping[str, str] | None = None,
        duration_s: float = 60.0,
    ) -> Path:
        tau = np.arange(0.0, duration_s, 0.4)
        time = T0 + tau
        variables = {
            "depth": (time, 10.0 + 0.01 * tau, "m"),
            "platform_pitch_angle": (time, 0.1 * np.sin(tau / 5.0), "radian"),
            "ElevatorServo/platform_elevator_angle": (time, 0.05 * np.sin(tau / 3.0), "radian"),
            "MassServo/platform_mass_position": (time, np.full_like(tau, 0.01), "m"),
        }
        for key in drop:
            del variables[key]
        variables.update(replace or {})
        write_lrauv_nc4(path, variables, attrs=attrs or {})
        return path

    return write

"""Named model extensions: the effects that calibration fits and diagnosis names.

Each extension is a departure of the real vehicle from the configured model, with a fixed name, unit and
sign (the catalogue of the calibration issue). The neutral value leaves the model as configured.

| name                  | unit | meaning                                                              |
|-----------------------|------|----------------------------------------------------------------------|
| elevator_offset       | deg  | actual elevator = logged + offset                                    |
| elevator_backlash     | deg  | full width of the play between logged and actual elevator            |
| elevator_lag          | s    | actual elevator(t) = logged elevator(t − lag)                        |
| buoyancy_offset       | kg   | (B − W)/g; positive = vehicle light                                  |
| cg_x_offset           | m    | actual x_G − modelled x_G; positive forward                          |
| pitch_damping_scale   | –    | actual M_qq / modelled M_qq                                          |
| lift_slope_scale      | –    | actual fin lift slope / modelled                                     |

The first three act on the elevator signal (`actual_elevator`), the last four on the physics.
"""
from __future__ import annotations

import math
from dataclasses import astuple, dataclass, fields

import numpy as np

from pipeline.jit import kernel


@dataclass(frozen=True)
class ExtensionSpec:
    """Name, unit, neutral value and meaning of one model extension."""

    name: str
    unit: str
    neutral: float
    meaning: str


@dataclass(frozen=True)
class ModelExtensions:
    """Values of every model extension, in the catalogue's units (deg, s, kg, m, –)."""

    elevator_offset: float = 0.0
    elevator_backlash: float = 0.0
    elevator_lag: float = 0.0
    buoyancy_offset: float = 0.0
    cg_x_offset: float = 0.0
    pitch_damping_scale: float = 1.0
    lift_slope_scale: float = 1.0

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if not math.isfinite(value):
                raise ValueError(f"model extension {f.name} = {value!r} is not finite")
        if self.elevator_backlash < 0 or self.elevator_lag < 0:
            raise ValueError("elevator_backlash and elevator_lag cannot be negative")

    def as_dict(self) -> dict[str, float]:
        return {f.name: getattr(self, f.name) for f in fields(self)}

    def elevator_terms_si(self) -> tuple[float, float, float]:
        """(offset [rad], backlash width [rad], lag [s]) for `actual_elevator`."""
        return math.radians(self.elevator_offset), math.radians(self.elevator_backlash), self.elevator_lag

    def physical_terms(self) -> np.ndarray:
        """[buoyancy_offset kg, cg_x_offset m, pitch_damping_scale, lift_slope_scale] for the kernel."""
        return np.array(astuple(self)[3:], dtype=np.float64)


NEUTRAL = ModelExtensions()

CATALOGUE: tuple[ExtensionSpec, ...] = (
    ExtensionSpec("elevator_offset", "deg", 0.0, "actual elevator = logged + offset"),
    ExtensionSpec("elevator_backlash", "deg", 0.0,
                  "full width of the play between logged and actual elevator (direction-dependent, with memory)"),
    ExtensionSpec("elevator_lag", "s", 0.0, "actual elevator(t) = logged elevator(t - lag)"),
    ExtensionSpec("buoyancy_offset", "kg", 0.0, "(B - W)/g; positive = vehicle light"),
    ExtensionSpec("cg_x_offset", "m", 0.0, "actual x_G - modelled x_G; positive forward"),
    ExtensionSpec("pitch_damping_scale", "-", 1.0, "actual Mqq / modelled Mqq"),
    ExtensionSpec("lift_slope_scale", "-", 1.0, "actual fin lift slope / modelled"),
)
assert tuple(s.name for s in CATALOGUE) == tuple(f.name for f in fields(ModelExtensions))


@kernel
def delayed_sample(history: np.ndarray, k: int, shift: float) -> float:
    """The signal ``shift`` samples before sample ``k``: linear interpolation between samples, held at the
    first sample before the record starts. ``history`` is the whole record or a ring buffer holding at
    least the last ``shift + 2`` samples (index modulo its length), so the same delay serves offline and
    in a closed loop."""
    source = k - shift
    if source <= 0.0:
        return history[0]
    j = int(math.floor(source))
    frac = source - j
    n = history.shape[0]
    if frac == 0.0:
        return history[j % n]
    return (1.0 - frac) * history[j % n] + frac * history[(j + 1) % n]


@kernel
def play_step(position: float, driver: float, half_width: float) -> float:
    """One step of a play (backlash) operator: the output moves only once the driver has taken up the
    play of ``half_width`` on either side of it."""
    if driver > position + half_width:
        return driver - half_width
    if driver < position - half_width:
        return driver + half_width
    return position


@kernel
def actual_elevator(logged: np.ndarray, dt: float, offset: float, backlash: float, lag: float) -> np.ndarray:
    """The elevator angle that acts on the water [rad] from the logged one [rad] on a uniform grid.

    In the order the signal passes through the actuator: a pure delay of ``lag`` [s] (`delayed_sample`),
    then a play (backlash) operator of full width ``backlash`` [rad] (`play_step`) — the output moves only
    once the input has taken up the play, so its offset depends on the direction of the last movement —
    then the constant ``offset`` [rad]. The play starts centred on the first sample.
    """
    n = logged.shape[0]
    out = np.empty(n)
    shift = lag / dt
    position = logged[0]
    for i in range(n):
        position = play_step(position, delayed_sample(logged, i, shift), 0.5 * backlash)
        out[i] = position + offset
    return out

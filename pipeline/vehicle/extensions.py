"""Named model extensions: the effects that calibration fits and diagnosis names.

Each extension is a departure of the real vehicle from the configured model, with a fixed name, unit and
sign. Inside the library every value is in SI (angles in rad); the catalogue's unit is the one of the
settings files, reports and JSON (degrees for elevator angles), converted by `ExtensionSpec` at those edges
only. The neutral value leaves the model as configured.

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
from dataclasses import dataclass, fields
from typing import TYPE_CHECKING, Callable, Mapping

import numpy as np

from pipeline.jit import kernel

if TYPE_CHECKING:
    from pipeline.vehicle.coefficients import VehicleCoefficients


@dataclass(frozen=True)
class ExtensionSpec:
    """Name, unit, neutral value and meaning of one model extension.

    ``si_per_unit`` turns a value in ``unit`` (settings files, reports, JSON) into SI: a value of 1 deg is
    ``si_per_unit`` = π/180 rad inside the library.
    """

    name: str
    unit: str
    si_per_unit: float
    neutral: float
    meaning: str

    def to_si(self, value: float) -> float:
        return float(value) * self.si_per_unit

    def from_si(self, value: float) -> float:
        return float(value) / self.si_per_unit


DEGREE = math.pi / 180.0

CATALOGUE: tuple[ExtensionSpec, ...] = (
    ExtensionSpec("elevator_offset", "deg", DEGREE, 0.0, "actual elevator = logged + offset"),
    ExtensionSpec("elevator_backlash", "deg", DEGREE, 0.0,
                  "full width of the play between logged and actual elevator (direction-dependent, with memory)"),
    ExtensionSpec("elevator_lag", "s", 1.0, 0.0, "actual elevator(t) = logged elevator(t - lag)"),
    ExtensionSpec("buoyancy_offset", "kg", 1.0, 0.0, "(B - W)/g; positive = vehicle light"),
    ExtensionSpec("cg_x_offset", "m", 1.0, 0.0, "actual x_G - modelled x_G; positive forward"),
    ExtensionSpec("pitch_damping_scale", "-", 1.0, 1.0, "actual Mqq / modelled Mqq"),
    ExtensionSpec("lift_slope_scale", "-", 1.0, 1.0, "actual fin lift slope / modelled"),
)
SPECS: Mapping[str, ExtensionSpec] = {spec.name: spec for spec in CATALOGUE}
EXTENSION_NAMES: tuple[str, ...] = tuple(SPECS)


@dataclass(frozen=True)
class ModelExtensions:
    """Values of every model extension in SI: elevator_offset and elevator_backlash [rad], elevator_lag [s],
    buoyancy_offset [kg], cg_x_offset [m], the two scales [–]."""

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

    @classmethod
    def from_units(cls, values: Mapping[str, float]) -> "ModelExtensions":
        """Extensions from values in the catalogue's units (deg, s, kg, m, –), e.g. from a settings file."""
        unknown = set(values) - set(SPECS)
        if unknown:
            raise ValueError(f"unknown model extension(s) {sorted(unknown)}; known: {list(SPECS)}")
        return cls(**{name: SPECS[name].to_si(value) for name, value in values.items()})

    def as_dict(self) -> dict[str, float]:
        """Every value in SI, by name."""
        return {f.name: getattr(self, f.name) for f in fields(self)}

    def in_units(self) -> dict[str, float]:
        """Every value in the catalogue's units (deg, s, kg, m, –), for reports and JSON."""
        return {name: SPECS[name].from_si(value) for name, value in self.as_dict().items()}

    def elevator_terms(self) -> tuple[float, float, float]:
        """(offset [rad], backlash width [rad], lag [s]) for `actual_elevator`."""
        return self.elevator_offset, self.elevator_backlash, self.elevator_lag

    def physical_terms(self) -> np.ndarray:
        """[buoyancy_offset kg, cg_x_offset m, pitch_damping_scale, lift_slope_scale] for the kernel."""
        return np.array([self.buoyancy_offset, self.cg_x_offset, self.pitch_damping_scale, self.lift_slope_scale],
                        dtype=np.float64)


NEUTRAL = ModelExtensions()
assert EXTENSION_NAMES == tuple(f.name for f in fields(ModelExtensions))
assert all(SPECS[name].neutral == value for name, value in NEUTRAL.as_dict().items())


_CARRIERS: Mapping[str, tuple[str, Callable[[VehicleCoefficients, float], float]]] = {
    "Mqq": ("pitch_damping_scale", lambda c, scale: c.Mqq * scale),
    "fin_lift_slope": ("lift_slope_scale", lambda c, scale: c.fin_lift_slope * scale),
    "x_g_fixed": ("cg_x_offset", lambda c, offset: c.x_g_fixed + offset),
    "elevator_delay": ("elevator_lag", lambda c, lag: c.elevator_delay + lag),
    "rho": ("buoyancy_offset", lambda c, offset: c.rho + offset / c.volume),
}

CARRIED_BY: Mapping[str, str] = {name: extension for name, (extension, _) in _CARRIERS.items()}
"""The extension each coefficient of `coefficients_absorbing` carries."""


def coefficients_absorbing(coefficients: VehicleCoefficients, extensions: Mapping[str, float]) -> dict[str, float]:
    """The vehicle coefficients [SI] that carry ``extensions``' physical terms (values in SI by name), so that
    the model with them at neutral flies as ``coefficients`` with them did: M_q|q| × pitch_damping_scale,
    dCL × lift_slope_scale, x_G,fixed + cg_x_offset, the elevator delay + elevator_lag (exact: the model sees only
    the product or the sum; two pure delays are one), and
    ρ + buoyancy_offset / V (in the buoyancy to within the engine's and the depth term's share of V, a few per
    mille of the offset; the fins' ½ρ changes by 0.3 % per 0.4 kg)."""
    return {name: carry(coefficients, extensions[extension]) for name, (extension, carry) in _CARRIERS.items()}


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

"""A second plant for tests: a Gazebo-like Tethys written apart from the fitted model.

The mission synthesiser's first plant (`pipeline.synth.flight`) integrates the very equations, actuator
chain and vehicle file that calibration fits, so its data always lie inside the fitted family. This plant
does not: it calls nothing of `pipeline.vehicle.model`, of the actuator chain in
`pipeline.vehicle.extensions`, of calibration or of diagnosis, and its parameters live in
``configs/plants/*.yaml``, which calibration never reads. Its structure is that of osrf/lrauv's Gazebo
Tethys (osrf/lrauv, Apache-2.0; the files are named in ``configs/plants/gazebo_tethys.yaml``):

* hull (``HydrodynamicsPlugin.cc`` with ``enable_coriolis`` false): diagonal added mass M_A and diagonal
  quadratic damping D(ν_r) only; no added-mass Coriolis and centripetal terms, hence no Munk moment and no
  hull lift (the fitted model's Z_uw, M_uw, Z_uq, M_uq have no counterpart), no M_w|w|;
* rigid body with the movable battery as a moving mass: x_G and the pitch and yaw inertia about the origin
  follow the battery position (parallel axes), the Newton–Euler rigid-body Coriolis terms use them;
* hydrostatics: weight at r_G, hull buoyancy at the origin, the buoyancy engine's volume at its own x,
  all with the local sea-water density ρ(z) (a pycnocline, `sea_water_density`);
* fins: one gz-sim LiftDrag surface per pair at 1.05 m aft (`lift_drag_force`): lift slope, linear drag
  slope and a post-stall branch of their own, the sweep factor cos²Λ, and the local flow at the fin
  including ω × r_fin;
* thrust of the gz-sim Thruster law, T = C_t ρ D⁴ ω|ω|, with the propeller turning at its command;
* disturbances the fitted model has no term for: internal-wave vertical water velocity and a horizontal
  current (the hydrodynamic forces act on the velocity relative to the water, the added mass on the
  acceleration relative to it, as HydrodynamicsPlugin.cc differentiates the relative velocity: a current
  fixed in the Earth turns in body axes as the hull rotates, ν̇_c = −ω × ν_c), a pitch-sensor bias, and the
  density step; the water's own acceleration in the Earth (Froude–Krylov forces, the waves' ∂w/∂t, below
  10⁻³ m/s² for these waves) is neglected;
* its own actuators: a rate-limited first-order elevator (and rudder) servo, and a battery drive whose
  velocity is proportional to its position error, limited to the joint's speed, at rest within a dead band.

Equation of motion (SNAME body axes: x forward, y starboard, z down; origin at the hull's centre of
buoyancy; Euler angles zyx, pitch positive nose up)::

    (M_RB(r_G, I_O) + M_A) ν̇ = −C_RB(ν) ν + D(ν_r) ν_r + g(η, ρ(z)) + τ_fins(ν_r, δ) + τ_thrust(ω) + M_A ν̇_c

with ν_c = [Rᵀ v_water; 0], ν_r = ν − ν_c and ν̇_c = −ω × ν_c. A positive elevator angle gives a nose-down moment, a positive rudder a
negative yaw moment (the project's conventions).

A hidden catalogue effect (names of `pipeline.vehicle.extensions.CATALOGUE`) acts in the plant's own terms:
``elevator_offset`` [deg] sets the fin off its reported angle, ``elevator_backlash`` [deg] is a play between
the servo and the fin, ``elevator_lag`` [s] a delay between them; ``buoyancy_offset`` [kg] adds g·Δm to the
buoyancy, ``cg_x_offset`` [m] shifts x_G, ``pitch_damping_scale`` scales the hull's M_q|q|,
``lift_slope_scale`` the fins' lift slopes (both pairs, as the catalogue's lift slope is every fin's).

Controller: the yo-yo depth envelope, the depth and pitch loops, the battery trim, the heading loop and the
propeller ramp are those of `pipeline.synth.flight` with the same settings (``configs/synth.yaml``
``flight.gains``), re-implemented compactly in `_fly_kernel`: the first plant's controller is written
inline in its compiled loop around the fitted model's equations and servos, so it cannot be called
without them, and reworking the existing synthesiser is out of scope here. The servo and battery settings
of ``flight.gains`` (rates, dead band, encoder) are the first plant's actuators and are not used: the
plant file's ``elevator_*`` and ``battery_*`` entries describe this plant's.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, NamedTuple, Sequence

import gsw
import numpy as np
import yaml

from pipeline.atomic import atomic_path
from pipeline.errors import ConfigError, SimulationError
from pipeline.jit import kernel
from pipeline.synth.flight import (
    FAST_COLUMNS,
    SLOW_COLUMNS,
    FlightPlan,
    FlightRecord,
    FlightSettings,
    _faults_in_step,
    _quantise,
    _wrap_pi,
)
from pipeline.synth.faults import Fault
from pipeline.vehicle.extensions import CATALOGUE, ModelExtensions
from pipeline.yaml_file import read_yaml_mapping

STATE_ORDER: tuple[str, ...] = ("u", "v", "w", "p", "q", "r", "north", "east", "z", "phi", "theta", "psi")
"""The plant's state: absolute body velocities [m/s, rad/s], Earth position [m] and Euler angles [rad]."""
_EXPECTED_SLOW = (
    "depth", "speed", "north", "east", "elevator", "elevator_actual", "rudder", "propeller_rate",
    "mass_position", "pitch_cmd", "depth_cmd", "elevator_cmd", "mass_position_cmd", "vertical_mode",
    "speed_cmd", "heading_cmd", "z", "u", "w", "q", "theta", "contact_force", "buoyancy_volume",
)
if SLOW_COLUMNS != _EXPECTED_SLOW or FAST_COLUMNS != ("pitch", "roll", "heading"):
    raise ImportError("pipeline.synth.flight's FlightRecord columns changed; update _fly_kernel's rows")

STATUS_OK, STATUS_NOT_FINITE, STATUS_PITCH_LIMIT = 0, 1, 2
_CONVERTED_UNITS = {"deg": ("rad", math.pi / 180.0), "deg/s": ("rad/s", math.pi / 180.0)}
"""Units converted on loading: given unit → (SI unit, factor); every other unit must be the field's own."""


class PlantCoefficients(NamedTuple):
    """Every coefficient of the second plant, SI; ``configs/plants/*.yaml`` holds each with its source.

    Glossary: ``hull_*`` is the vehicle less the movable battery (Gazebo's base link); ``added_mass_*`` are
    X_u̇, Y_v̇, Z_ẇ, K_ṗ, M_q̇, N_ṙ; ``damping_*`` are X_u|u|, Y_v|v|, Z_w|w|, K_p|p|, M_q|q|, N_r|r|;
    ``fin_*`` describe one LiftDrag surface (a fin pair); ``engine_*`` the buoyancy engine.
    """

    g: float
    density_top: float
    density_bottom: float
    pycnocline_depth: float
    pycnocline_thickness: float
    salinity: float
    hull_mass: float
    hull_x_g: float
    z_g: float
    hull_inertia_xx: float
    hull_inertia_yy: float
    hull_inertia_zz: float
    battery_mass: float
    battery_x: float
    battery_inertia_xx: float
    battery_inertia_yy: float
    battery_inertia_zz: float
    hull_volume: float
    engine_x: float
    engine_neutral_volume: float
    engine_rate: float
    added_mass_x: float
    added_mass_y: float
    added_mass_z: float
    added_mass_roll: float
    added_mass_pitch: float
    added_mass_yaw: float
    damping_x: float
    damping_y: float
    damping_z: float
    damping_roll: float
    damping_pitch: float
    damping_yaw: float
    fin_lift_slope: float
    fin_lift_slope_stall: float
    fin_drag_slope: float
    fin_drag_slope_stall: float
    fin_stall_angle: float
    fin_area: float
    fin_x: float
    fin_speed_cutoff: float
    thrust_coefficient: float
    propeller_diameter: float
    elevator_limit: float
    elevator_rate: float
    elevator_time_constant: float
    elevator_encoder_quantum: float
    battery_min: float
    battery_max: float
    battery_speed: float
    battery_gain: float
    battery_deadband: float
    rudder_limit: float
    speed_per_prop_rate: float


COEFFICIENT_UNITS: dict[str, str] = {
    "g": "m/s2", "density_top": "kg/m3", "density_bottom": "kg/m3", "pycnocline_depth": "m",
    "pycnocline_thickness": "m", "salinity": "1e-3", "hull_mass": "kg", "hull_x_g": "m", "z_g": "m", "hull_inertia_xx": "kg*m2",
    "hull_inertia_yy": "kg*m2", "hull_inertia_zz": "kg*m2", "battery_mass": "kg", "battery_x": "m",
    "battery_inertia_xx": "kg*m2", "battery_inertia_yy": "kg*m2", "battery_inertia_zz": "kg*m2",
    "hull_volume": "m3", "engine_x": "m", "engine_neutral_volume": "m3", "engine_rate": "m3/s",
    "added_mass_x": "kg",
    "added_mass_y": "kg", "added_mass_z": "kg", "added_mass_roll": "kg*m2", "added_mass_pitch": "kg*m2",
    "added_mass_yaw": "kg*m2", "damping_x": "kg/m", "damping_y": "kg/m", "damping_z": "kg/m",
    "damping_roll": "kg*m2", "damping_pitch": "kg*m2", "damping_yaw": "kg*m2", "fin_lift_slope": "1/rad",
    "fin_lift_slope_stall": "1/rad", "fin_drag_slope": "1/rad", "fin_drag_slope_stall": "1/rad",
    "fin_stall_angle": "rad", "fin_area": "m2", "fin_x": "m", "fin_speed_cutoff": "m/s",
    "thrust_coefficient": "-", "propeller_diameter": "m", "elevator_limit": "rad", "elevator_rate": "rad/s",
    "elevator_time_constant": "s", "elevator_encoder_quantum": "rad", "battery_min": "m", "battery_max": "m",
    "battery_speed": "m/s", "battery_gain": "1/s", "battery_deadband": "m", "rudder_limit": "rad",
    "speed_per_prop_rate": "m/s per rad/s",
}
"""The SI unit of every `PlantCoefficients` field (a file may give angles in deg and deg/s)."""
assert tuple(COEFFICIENT_UNITS) == PlantCoefficients._fields


@dataclass(frozen=True)
class DisturbanceSettings:
    """Ranges of the disturbances drawn per mission (see `draw_water_column`).

    Attributes
    ----------
    internal_wave_periods, internal_wave_amplitudes : tuple of float
        Periods [s] and vertical-velocity amplitudes at the mode's maximum [m/s] of the internal waves.
    internal_wave_mode_depth : float
        Depth H of the first baroclinic mode, w ∝ sin(π z / H) for 0 ≤ z ≤ H [m].
    current_speed_range : tuple of float
        Horizontal current speed [m/s] (direction uniform).
    pitch_bias_range : tuple of float
        Magnitude of the pitch-sensor bias [rad] (sign drawn).
    """

    internal_wave_periods: tuple[float, ...]
    internal_wave_amplitudes: tuple[float, ...]
    internal_wave_mode_depth: float
    current_speed_range: tuple[float, float]
    pitch_bias_range: tuple[float, float]


_DISTURBANCE_UNITS = {"internal_wave_periods": "s", "internal_wave_amplitudes": "m/s",
                      "internal_wave_mode_depth": "m", "current_speed_range": "m/s", "pitch_bias_range": "rad"}


@dataclass(frozen=True)
class PlantConfig:
    """One second-plant file: the vehicle name its logs carry, the coefficients and the disturbances."""

    name: str
    vehicle: str
    description: str
    coefficients: PlantCoefficients
    disturbances: DisturbanceSettings
    sources: dict[str, str]
    file: Path


def default_plant_path() -> Path:
    """``configs/plants/gazebo_tethys.yaml`` of this checkout."""
    return Path(__file__).resolve().parents[2] / "configs" / "plants" / "gazebo_tethys.yaml"


def _si_entry(path: Path, section: str, name: str, entry: Any, unit: str) -> tuple[Any, str]:
    """Value (a number or a list of numbers) in the SI ``unit`` and the source of one entry."""
    where = f"{section}.{name}"
    if not isinstance(entry, dict) or set(entry) != {"value", "unit", "source"}:
        raise ConfigError(path, f"{where}: expected {{value, unit, source}}")
    raw, given = entry["value"], str(entry["unit"])
    si_unit, scale = _CONVERTED_UNITS.get(given, (given, 1.0))
    if si_unit != unit:
        raise ConfigError(path, f"{where}: unit {given!r}, expected {unit!r}")
    values = raw if isinstance(raw, list) else [raw]
    if not values or not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
                             for v in values):
        raise ConfigError(path, f"{where}: value {raw!r} is not a finite number or list of numbers")
    scaled = [float(v) * scale for v in values]
    return (scaled if isinstance(raw, list) else scaled[0]), str(entry["source"])


DISTURBANCES = ("waves", "current", "bias", "pycnocline")
"""The plant file's disturbances by name: internal waves, the current, the pitch-sensor bias, the pycnocline."""


def write_plant_with(disturbances: Iterable[str], path: str | Path, base: str | Path | None = None,
                     **coefficients: float) -> Path:
    """A copy of the plant file ``base`` (default `default_plant_path`) at ``path`` with only ``disturbances``
    (of `DISTURBANCES`) on and the ``coefficients`` given replaced (each in the unit the file gives it). Without
    the pycnocline the water has the mean of its two densities throughout."""
    on = set(disturbances)
    unknown = on - set(DISTURBANCES)
    if unknown:
        raise ValueError(f"unknown disturbance(s) {sorted(unknown)}; known: {DISTURBANCES}")
    document = read_yaml_mapping(Path(base) if base is not None else default_plant_path())
    d, c = document["disturbances"], document["coefficients"]
    if "waves" not in on:
        d["internal_wave_amplitudes"]["value"] = [0.0] * len(d["internal_wave_amplitudes"]["value"])
    if "current" not in on:
        d["current_speed_range"]["value"] = [0.0, 0.0]
    if "bias" not in on:
        d["pitch_bias_range"]["value"] = [0.0, 0.0]
    if "pycnocline" not in on:
        c["density_top"]["value"] = c["density_bottom"]["value"] = 0.5 * (c["density_top"]["value"]
                                                                          + c["density_bottom"]["value"])
    for name, value in coefficients.items():
        c[name]["value"] = float(value)
    path = Path(path)
    with atomic_path(path) as tmp:
        tmp.write_text(yaml.safe_dump(document, sort_keys=False))
    return path


def load_plant_config(path: str | Path | None = None) -> PlantConfig:
    """Read a second-plant file (default `default_plant_path`).

    Raises
    ------
    ConfigError
        One line naming the file and the entry: a missing or unknown key, a unit other than the field's,
        a value that is not finite, or disturbance lists of different lengths.
    """
    source = Path(path) if path is not None else default_plant_path()
    data = read_yaml_mapping(source)
    unknown = sorted(set(data) - {"name", "vehicle", "description", "coefficients", "disturbances"})
    if unknown:
        raise ConfigError(source, f"unknown top-level key(s) {unknown}")
    sources: dict[str, str] = {}
    sections = {}
    for section, units in (("coefficients", COEFFICIENT_UNITS), ("disturbances", _DISTURBANCE_UNITS)):
        entries = data.get(section)
        if not isinstance(entries, dict) or set(entries) != set(units):
            missing = sorted(set(units) - set(entries or {}))
            extra = sorted(set(entries or {}) - set(units))
            raise ConfigError(source, f"{section}: missing {missing}, unknown {extra}")
        values = {}
        for name, unit in units.items():
            values[name], sources[name] = _si_entry(source, section, name, entries[name], unit)
        sections[section] = values
    d = sections["disturbances"]
    if len(d["internal_wave_periods"]) != len(d["internal_wave_amplitudes"]):
        raise ConfigError(source, "disturbances: internal_wave_periods and internal_wave_amplitudes differ in length")
    for name in ("current_speed_range", "pitch_bias_range"):
        if len(d[name]) != 2 or d[name][0] > d[name][1]:
            raise ConfigError(source, f"disturbances.{name}: expected [low, high]")
    if not isinstance(data.get("vehicle"), str):
        raise ConfigError(source, "vehicle: the vehicle name the logs carry is missing")
    disturbances = DisturbanceSettings(
        tuple(d["internal_wave_periods"]), tuple(d["internal_wave_amplitudes"]), d["internal_wave_mode_depth"],
        (d["current_speed_range"][0], d["current_speed_range"][1]),
        (d["pitch_bias_range"][0], d["pitch_bias_range"][1]))
    return PlantConfig(str(data.get("name", source.stem)), data["vehicle"], str(data.get("description", "")),
                       PlantCoefficients(**sections["coefficients"]), disturbances, sources, source)


class WaterColumn(NamedTuple):
    """The disturbances of one mission, as the compiled kernel reads them.

    Attributes
    ----------
    current_north, current_east : float
        Horizontal current [m/s], Earth axes.
    wave_amplitude, wave_frequency, wave_phase : ndarray
        Internal waves: vertical velocity amplitude at the mode's maximum [m/s], angular frequency
        [rad/s], phase [rad].
    mode_depth : float
        H of the mode shape sin(π z / H) [m].
    pitch_bias : float
        Added to the true pitch by the attitude sensor [rad].
    """

    current_north: float
    current_east: float
    wave_amplitude: np.ndarray
    wave_frequency: np.ndarray
    wave_phase: np.ndarray
    mode_depth: float
    pitch_bias: float


def draw_water_column(settings: DisturbanceSettings, rng: np.random.Generator) -> WaterColumn:
    """Draw wave phases, the current's speed and direction, and the pitch bias's size and sign."""
    speed = rng.uniform(*settings.current_speed_range)
    direction = rng.uniform(0.0, 2.0 * math.pi)
    periods = np.asarray(settings.internal_wave_periods, dtype=np.float64)
    phases = rng.uniform(0.0, 2.0 * math.pi, size=periods.shape)
    bias = rng.uniform(*settings.pitch_bias_range) * (1.0 if rng.random() < 0.5 else -1.0)
    return WaterColumn(float(speed * math.cos(direction)), float(speed * math.sin(direction)),
                       np.asarray(settings.internal_wave_amplitudes, dtype=np.float64), 2.0 * math.pi / periods,
                       phases, float(settings.internal_wave_mode_depth), float(bias))


def still_water(settings: DisturbanceSettings) -> WaterColumn:
    """No current, no waves, no sensor bias (for tests of the hull alone)."""
    zeros = np.zeros(len(settings.internal_wave_periods))
    return WaterColumn(0.0, 0.0, zeros, zeros + 1.0, zeros, float(settings.internal_wave_mode_depth), 0.0)


# --- physics: pure functions, compiled ---------------------------------------------------------------------

@kernel
def sea_water_density(pc: PlantCoefficients, depth: float) -> float:
    """ρ(z) [kg/m³]: a tanh step from ``density_top`` to ``density_bottom`` at the pycnocline."""
    step = 0.5 * (1.0 + math.tanh((depth - pc.pycnocline_depth) / pc.pycnocline_thickness))
    return pc.density_top + (pc.density_bottom - pc.density_top) * step


PA_PER_DBAR = 1e4


def ctd_readings(pc: PlantCoefficients, depth: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """What the vehicle's CTD logs at true ``depth`` [m]: in-situ temperature [°C, ITS-90] and practical
    salinity [PSS-78].

    The water column holds ``salinity`` everywhere, so its pycnocline is a thermocline: the temperature is
    the one at which TEOS-10 (``gsw``) gives the in-situ density `sea_water_density`, at the sea pressure of the
    column above [dbar]. No sensor noise: a CTD's 0.002 °C moves ρ by 0.0005 kg/m³."""
    depth = np.asarray(depth, dtype=float)
    density = np.array([sea_water_density(pc, float(z)) for z in depth])
    pressure = pc.g * depth * 0.5 * (pc.density_top + density) / PA_PER_DBAR  # trapezoid over the column
    salinity = np.full(depth.shape, pc.salinity)
    reference = gsw.SR_from_SP(salinity)
    conservative = gsw.CT_from_rho(density, reference, pressure)[0]
    return np.asarray(gsw.t_from_CT(reference, conservative, pressure), dtype=float), salinity


@kernel
def vertical_water_velocity(water: WaterColumn, depth: float, time_s: float) -> float:
    """Internal-wave vertical water velocity [m/s, positive down] at ``depth`` [m] and ``time_s`` [s].

    w = sin(π z / H) Σ a_i sin(ω_i t + φ_i) for 0 ≤ z ≤ H, else 0 (first baroclinic mode).
    """
    if depth <= 0.0 or depth >= water.mode_depth:
        return 0.0
    total = 0.0
    for i in range(water.wave_amplitude.shape[0]):
        total += water.wave_amplitude[i] * math.sin(water.wave_frequency[i] * time_s + water.wave_phase[i])
    return math.sin(math.pi * depth / water.mode_depth) * total


@kernel
def center_of_gravity(pc: PlantCoefficients, battery_position: float, cg_x_offset: float) -> float:
    """x_G [m] with the battery ``battery_position`` [m] forward of its joint's zero, plus ``cg_x_offset``."""
    mass = pc.hull_mass + pc.battery_mass
    return (pc.hull_mass * pc.hull_x_g + pc.battery_mass * (pc.battery_x + battery_position)) / mass + cg_x_offset


@kernel
def inertia_about_origin(pc: PlantCoefficients, battery_position: float) -> tuple[float, float, float]:
    """(I_xx, I_yy, I_zz) about the origin [kg·m²]: hull and battery, each moved by its x (parallel axes).

    Products of inertia from the small z offsets are left out (below 0.2 kg·m²).
    """
    x_battery = pc.battery_x + battery_position
    arm = pc.hull_mass * pc.hull_x_g ** 2 + pc.battery_mass * x_battery ** 2
    return (pc.hull_inertia_xx + pc.battery_inertia_xx,
            pc.hull_inertia_yy + pc.battery_inertia_yy + arm,
            pc.hull_inertia_zz + pc.battery_inertia_zz + arm)


@kernel
def mass_matrix(pc: PlantCoefficients, x_g: float, inertia: tuple[float, float, float]) -> np.ndarray:
    """M = M_RB + M_A (6×6) [kg, kg·m, kg·m²].

    M_RB = [[m I, −m S(r_G)], [m S(r_G), I_O]] with r_G = (x_G, 0, z_G) (Fossen 2011, Eq. 3.44);
    M_A = −diag(X_u̇, Y_v̇, Z_ẇ, K_ṗ, M_q̇, N_ṙ), diagonal as in HydrodynamicsPlugin.cc.
    """
    m = pc.hull_mass + pc.battery_mass
    out = np.zeros((6, 6))
    out[0, 0] = m - pc.added_mass_x
    out[1, 1] = m - pc.added_mass_y
    out[2, 2] = m - pc.added_mass_z
    out[3, 3] = inertia[0] - pc.added_mass_roll
    out[4, 4] = inertia[1] - pc.added_mass_pitch
    out[5, 5] = inertia[2] - pc.added_mass_yaw
    # m S(r_G) in the lower left, its transpose (−m S(r_G)) in the upper right
    coupling = ((0.0, -pc.z_g, 0.0), (pc.z_g, 0.0, -x_g), (0.0, x_g, 0.0))
    for i in range(3):
        for j in range(3):
            out[3 + i, j] = m * coupling[i][j]
            out[j, 3 + i] = m * coupling[i][j]
    return out


@kernel
def restoring_forces(weight: float, hull_buoyancy: float, engine_buoyancy: float, x_g: float, z_g: float,
                     engine_x: float, down: tuple[float, float, float]) -> tuple[float, float, float, float, float, float]:
    """Weight at r_G, hull buoyancy at the origin, engine buoyancy at (x_e, 0, 0) [N, N·m], body axes.

    ``down`` is the Earth's down axis in body axes, k = Rᵀ e_z = (−sin θ, cos θ sin φ, cos θ cos φ).
    Force (W − B) k; moment r_G × W k − r_e × B_e k.
    """
    net = weight - hull_buoyancy - engine_buoyancy
    kx, ky, kz = down
    return (net * kx, net * ky, net * kz,
            -weight * z_g * ky,
            weight * (z_g * kx - x_g * kz) + engine_buoyancy * engine_x * kz,
            weight * x_g * ky - engine_buoyancy * engine_x * ky)


@kernel
def rigid_body_coriolis(mass: float, x_g: float, z_g: float, inertia: tuple[float, float, float], u: float,
                        v: float, w: float, p: float, q: float,
                        r: float) -> tuple[float, float, float, float, float, float]:
    """−C_RB(ν) ν [N, N·m] from the Newton–Euler equations about the origin (Fossen 2011, Eq. 3.57):

    force −m [ω × v + ω × (ω × r_G)], moment −[ω × (I_O ω) + m r_G × (ω × v)], r_G = (x_G, 0, z_G).
    """
    wx, wy, wz = q * w - r * v, r * u - p * w, p * v - q * u            # ω × v
    gx, gy, gz = q * z_g, r * x_g - p * z_g, -q * x_g                    # ω × r_G
    cx, cy, cz = q * gz - r * gy, r * gx - p * gz, p * gy - q * gx       # ω × (ω × r_G)
    hx, hy, hz = inertia[0] * p, inertia[1] * q, inertia[2] * r          # I_O ω
    return (-mass * (wx + cx), -mass * (wy + cy), -mass * (wz + cz),
            -((q * hz - r * hy) + mass * (-z_g * wy)),
            -((r * hx - p * hz) + mass * (z_g * wx - x_g * wz)),
            -((p * hy - q * hx) + mass * (x_g * wy)))


@kernel
def hull_damping(pc: PlantCoefficients, pitch_damping_scale: float, u: float, v: float, w: float, p: float,
                 q: float, r: float) -> tuple[float, float, float, float, float, float]:
    """D(ν_r) ν_r: diagonal quadratic damping on the velocity relative to the water [N, N·m].

    ``pitch_damping_scale`` multiplies M_q|q| (the hidden ``pitch_damping_scale``).
    """
    return (pc.damping_x * u * abs(u), pc.damping_y * v * abs(v), pc.damping_z * w * abs(w),
            pc.damping_roll * p * abs(p), pitch_damping_scale * pc.damping_pitch * q * abs(q),
            pc.damping_yaw * r * abs(r))


@kernel
def lift_drag_force(pc: PlantCoefficients, lift_slope_scale: float, density: float, deflection: float,
                    along: float, across: float, spanwise: float) -> tuple[float, float]:
    """Force of one LiftDrag surface [N] in its plane, as (along, across) components.

    The surface's velocity relative to the water has components ``along`` (forward), ``across`` (normal
    to the surface in its lift–drag plane) and ``spanwise`` [m/s]. As gz-sim's LiftDrag: the angle of
    attack α = δ + atan2(across, along), folded into ±90°; C_L = c_Lα α below the stall angle α_s and
    c_Lα α_s + c_Lα,stall (α − α_s) beyond (never changing sign); C_D = |c_Dα α| below stall and
    |c_Dα α_s + c_Dα,stall (α − α_s)| beyond; both times the sweep factor cos²Λ = 1 − (spanwise/|v|)²;
    dynamic pressure ½ρ|v_plane|². Lift is normal to the in-plane velocity (towards −across for
    positive α), drag opposes it. No force at or below the speed cut-off.
    """
    plane_sq = along * along + across * across
    total_sq = plane_sq + spanwise * spanwise
    if total_sq <= pc.fin_speed_cutoff * pc.fin_speed_cutoff or plane_sq == 0.0:
        return 0.0, 0.0
    sweep = plane_sq / total_sq
    alpha = deflection + math.atan2(across, along)
    while abs(alpha) > 0.5 * math.pi:
        alpha = alpha - math.pi if alpha > 0.0 else alpha + math.pi
    slope = lift_slope_scale * pc.fin_lift_slope
    stall = pc.fin_stall_angle
    if alpha > stall:
        lift_coef = max(0.0, slope * stall + pc.fin_lift_slope_stall * (alpha - stall))
        drag_coef = pc.fin_drag_slope * stall + pc.fin_drag_slope_stall * (alpha - stall)
    elif alpha < -stall:
        lift_coef = min(0.0, -slope * stall + pc.fin_lift_slope_stall * (alpha + stall))
        drag_coef = -pc.fin_drag_slope * stall + pc.fin_drag_slope_stall * (alpha + stall)
    else:
        lift_coef = slope * alpha
        drag_coef = pc.fin_drag_slope * alpha
    speed = math.sqrt(plane_sq)
    scale = 0.5 * density * plane_sq * pc.fin_area * sweep / speed
    lift, drag = scale * lift_coef, scale * abs(drag_coef)
    return lift * across - drag * along, -lift * along - drag * across


@kernel
def fin_forces(pc: PlantCoefficients, lift_slope_scale: float, density: float, elevator: float, rudder: float,
               u: float, v: float, w: float, p: float, q: float, r: float,
               elevator_lift_factor: float) -> tuple[float, float, float, float, float, float]:
    """Both fin pairs at (x_fin, 0, 0) on the relative velocity ν_r [N, N·m].

    ``elevator_lift_factor`` [-] multiplies the horizontal pair's lift slope only (a damaged elevator:
    the ``elevator_loss`` fault); ``lift_slope_scale`` both pairs' (the hidden effect).

    Local flow at the fins v_r + ω × r_fin = (u, v + r x_fin, w − q x_fin). The horizontal pair's plane
    is x–z (spanwise y), the vertical pair's x–y with ``across`` = −v so that a positive rudder pushes
    the tail to starboard (negative yaw moment).
    """
    x_f = pc.fin_x
    v_f, w_f = v + r * x_f, w - q * x_f
    ex, ez = lift_drag_force(pc, lift_slope_scale * elevator_lift_factor, density, elevator, u, w_f, v_f)
    rx, r_across = lift_drag_force(pc, lift_slope_scale, density, rudder, u, -v_f, w_f)
    ry = -r_across
    return ex + rx, ry, ez, 0.0, -x_f * ez, x_f * ry


@kernel
def thruster_force(pc: PlantCoefficients, density: float, propeller_rate: float) -> float:
    """Thrust [N] of gz-sim's Thruster: C_t ρ D⁴ ω|ω| for ``propeller_rate`` ω [rad/s]."""
    return pc.thrust_coefficient * density * pc.propeller_diameter ** 4 * propeller_rate * abs(propeller_rate)


@kernel
def body_to_earth(phi: float, theta: float, psi: float) -> np.ndarray:
    """Rotation matrix R(φ, θ, ψ) from body to Earth (north, east, down) axes, zyx Euler angles."""
    sf, cf, st, ct, sp, cp = math.sin(phi), math.cos(phi), math.sin(theta), math.cos(theta), math.sin(psi), math.cos(psi)
    out = np.empty((3, 3))
    out[0, 0], out[0, 1], out[0, 2] = cp * ct, cp * st * sf - sp * cf, cp * st * cf + sp * sf
    out[1, 0], out[1, 1], out[1, 2] = sp * ct, sp * st * sf + cp * cf, sp * st * cf - cp * sf
    out[2, 0], out[2, 1], out[2, 2] = -st, ct * sf, ct * cf
    return out


@kernel
def plant_derivative(pc: PlantCoefficients, water: WaterColumn, x: np.ndarray, time_s: float, elevator: float,
                     rudder: float, propeller_rate: float, engine_volume: float, x_g: float,
                     inertia: tuple[float, float, float], inverse_mass: np.ndarray, buoyancy_offset: float,
                     pitch_damping_scale: float,
                     lift_slope_scale: float, elevator_lift_factor: float, pitch_moment: float,
                     out: np.ndarray) -> None:
    """ẋ of the second plant into ``out`` (the module's equation of motion and the zyx kinematics).

    ``inverse_mass`` is the inverse of `mass_matrix` at ``x_g`` and ``inertia``; ``elevator`` and
    ``rudder`` are the fins' angles in the water [rad]; ``engine_volume`` [m³] is the buoyancy engine's
    displacement, acting at ``engine_x``; ``buoyancy_offset`` [kg] adds g·Δm at the origin;
    ``elevator_lift_factor`` [-] scales the horizontal fins' lift (`fin_forces`) and ``pitch_moment``
    [N·m, positive nose up] is an external moment (the ``elevator_loss`` and ``collision`` faults).
    """
    u, v, w, p, q, r = x[0], x[1], x[2], x[3], x[4], x[5]
    depth = x[8]
    rot = body_to_earth(x[9], x[10], x[11])
    water_down = vertical_water_velocity(water, depth, time_s)
    # water velocity in body axes, Rᵀ v_water
    wn, we, wd = water.current_north, water.current_east, water_down
    ur = u - (rot[0, 0] * wn + rot[1, 0] * we + rot[2, 0] * wd)
    vr = v - (rot[0, 1] * wn + rot[1, 1] * we + rot[2, 1] * wd)
    wr = w - (rot[0, 2] * wn + rot[1, 2] * we + rot[2, 2] * wd)
    density = sea_water_density(pc, depth)
    mass = pc.hull_mass + pc.battery_mass
    hs = restoring_forces(mass * pc.g, density * pc.g * pc.hull_volume + pc.g * buoyancy_offset,
                          density * pc.g * engine_volume, x_g, pc.z_g, pc.engine_x,
                          (rot[2, 0], rot[2, 1], rot[2, 2]))
    rb = rigid_body_coriolis(mass, x_g, pc.z_g, inertia, u, v, w, p, q, r)
    dp = hull_damping(pc, pitch_damping_scale, ur, vr, wr, p, q, r)
    fn = fin_forces(pc, lift_slope_scale, density, elevator, rudder, ur, vr, wr, p, q, r, elevator_lift_factor)
    thrust = thruster_force(pc, density, propeller_rate)
    # The added mass acts on the acceleration relative to the water, ν̇_r = ν̇ − ν̇_c: a current fixed in the
    # Earth turns in body axes as the hull rotates, ν̇_c = −ω × ν_c, so M_A ν̇_c joins the forces. Without it a
    # current of 0.05–0.25 m/s changed the pitch damping a fitted model sees by −30 to +25 % between missions.
    uc, vc, wc = u - ur, v - vr, w - wr
    added = (-pc.added_mass_x * (r * vc - q * wc), -pc.added_mass_y * (p * wc - r * uc),
             -pc.added_mass_z * (q * uc - p * vc))
    tau = (hs[0] + rb[0] + dp[0] + fn[0] + thrust + added[0], hs[1] + rb[1] + dp[1] + fn[1] + added[1],
           hs[2] + rb[2] + dp[2] + fn[2] + added[2],
           hs[3] + rb[3] + dp[3] + fn[3], hs[4] + rb[4] + dp[4] + fn[4] + pitch_moment,
           hs[5] + rb[5] + dp[5] + fn[5])
    for i in range(6):
        acc = 0.0
        for j in range(6):
            acc += inverse_mass[i, j] * tau[j]
        out[i] = acc
    for i in range(3):
        out[6 + i] = rot[i, 0] * u + rot[i, 1] * v + rot[i, 2] * w
    sf, cf, ct, tt = math.sin(x[9]), math.cos(x[9]), math.cos(x[10]), math.tan(x[10])
    out[9] = p + (q * sf + r * cf) * tt
    out[10] = q * cf - r * sf
    out[11] = (q * sf + r * cf) / ct


# --- actuators: the plant's own ---------------------------------------------------------------------------

@kernel
def fin_servo_step(position: float, command: float, time_constant: float, rate_limit: float, dt: float) -> float:
    """One step of the fin servo: first-order approach to ``command`` [rad] with time constant
    ``time_constant`` [s], its speed limited to ``rate_limit`` [rad/s]."""
    speed = (command - position) / max(time_constant, dt)
    return position + dt * min(max(speed, -rate_limit), rate_limit)


@kernel
def battery_drive_step(position: float, command: float, pc: PlantCoefficients, dt: float) -> float:
    """One step of the battery drive [m]: velocity gain × error, limited to the joint's speed, at rest
    while the error is within the dead band, within the joint's travel."""
    error = command - position
    if abs(error) <= pc.battery_deadband:
        return position
    speed = min(max(pc.battery_gain * error, -pc.battery_speed), pc.battery_speed)
    return min(max(position + speed * dt, pc.battery_min), pc.battery_max)


@kernel
def linkage_step(play_position: float, servo: float, backlash: float) -> float:
    """The fin's position in a linkage with ``backlash`` [rad] of free play: the servo arm pushes the fin
    only once it has crossed the gap on the side it moves to."""
    gap = 0.5 * backlash
    return min(max(play_position, servo - gap), servo + gap)


@kernel
def delayed_servo(delay_line: np.ndarray, k: int, lag_steps: float) -> float:
    """The servo position ``lag_steps`` steps before step ``k`` (linearly interpolated; the first position
    before the flight starts) from a ring buffer holding at least the last ``ceil(lag_steps) + 1``."""
    source = max(k - lag_steps, 0.0)
    older = int(math.floor(source))
    part = source - older
    n = delay_line.shape[0]
    if part == 0.0:
        return delay_line[older % n]
    return (1.0 - part) * delay_line[older % n] + part * delay_line[(older + 1) % n]


# --- the closed-loop flight ------------------------------------------------------------------------------

@kernel
def _fly_kernel(pc, gains, noise, water, effect, depth_min, depth_max, speed_step, speed_values, heading_step,
                heading_values, engine_step, engine_values, fault_kind, fault_start, fault_end, fault_value, x0,
                battery0, n_steps, dt, fast_every, slow_every, pitch_guard, seed, fast_out, slow_out, acting_first,
                acting_last):
    """The closed-loop flight of the second plant; fills the FlightRecord streams.

    ``effect`` = [elevator offset rad, backlash rad, lag s, buoyancy offset kg, cg_x offset m, pitch damping
    scale, lift slope scale]. Faults (kind codes of `pipeline.synth.faults.FAULT_KINDS`, start and end in
    steps, values) are scheduled by the synthesiser's `_faults_in_step` and act in this plant's terms: a
    lost elevator scales the horizontal fins' lift, a jammed linkage is driven at the servo's rate limit to
    the jam angle and stays there (its encoder reports it), a collision is an external pitch moment, a stuck
    battery drive does not move; no seafloor (`fly_second_plant` refuses bottoming). The buoyancy engine
    pumps at ``engine_rate`` towards the plan's setting (``engine_values``, relative to neutral). Fills, per
    fault, the first and last step it acted. Returns (status, step reached).
    """
    np.random.seed(seed)
    g = gains
    offset, backlash, lag_steps = effect[0], effect[1], effect[2] / dt
    buoyancy_offset, cg_x_offset, damping_scale, lift_scale = effect[3], effect[4], effect[5], effect[6]
    delay_line = np.empty(int(math.ceil(lag_steps)) + 1)
    x = x0.copy()
    stage = np.empty(12)
    slopes = np.empty((4, 12))
    descending = True
    pitch_integral = heading_integral = 0.0
    servo_e = servo_r = 0.0
    fin_linkage = 0.0
    elevator_filtered = 0.0
    trim = battery = battery_cmd = battery0
    propeller = speed_values[0] / pc.speed_per_prop_rate
    speed_cmd, heading_cmd = speed_values[0], heading_values[0]
    next_speed, next_heading, next_engine = 1, 1, 1
    engine_cmd = engine = engine_values[0]
    last_battery = math.nan
    x_g = 0.0
    inertia = (0.0, 0.0, 0.0)
    inverse_mass = np.empty((6, 6))
    armed = np.zeros(fault_kind.shape[0], dtype=np.bool_)
    jam_angle = np.zeros(fault_kind.shape[0])
    for k in range(n_steps):
        t = k * dt
        # --- sensors (the pitch sensor is biased)
        depth_m = _quantise(x[8] + noise.depth * np.random.standard_normal(), noise.depth_quantum)
        rot = body_to_earth(x[9], x[10], x[11])
        water_down = vertical_water_velocity(water, x[8], t)
        u_rel = x[0] - (rot[0, 0] * water.current_north + rot[1, 0] * water.current_east + rot[2, 0] * water_down)
        speed_m = u_rel + noise.speed * np.random.standard_normal()
        pitch_m = _quantise(x[10] + water.pitch_bias + noise.pitch * np.random.standard_normal(), noise.angle_quantum)
        roll_m = _quantise(x[9] + noise.roll * np.random.standard_normal(), noise.angle_quantum)
        heading_m = _quantise(_wrap_pi(x[11] + noise.heading * np.random.standard_normal()) % (2.0 * math.pi),
                              noise.angle_quantum)
        q_m = x[4] + noise.rate * np.random.standard_normal()
        r_m = x[5] + noise.rate * np.random.standard_normal()

        jammed, jam_target, battery_stuck, lift_factor, moment, _ = _faults_in_step(
            k, x, servo_e, 1.0, 0.0, fault_kind, fault_start, fault_end, fault_value, armed, jam_angle,
            acting_first, acting_last)

        # --- schedules
        while next_speed < speed_step.shape[0] and speed_step[next_speed] <= k:
            speed_cmd = speed_values[next_speed]
            next_speed += 1
        while next_heading < heading_step.shape[0] and heading_step[next_heading] <= k:
            heading_cmd = heading_values[next_heading]
            next_heading += 1
        while next_engine < engine_step.shape[0] and engine_step[next_engine] <= k:
            engine_cmd = engine_values[next_engine]
            next_engine += 1
        engine += min(max(engine_cmd - engine, -pc.engine_rate * dt), pc.engine_rate * dt)

        # --- controller (as pipeline.synth.flight): yo-yo → depth loop → pitch PID → elevator command
        if descending and depth_m >= depth_max - g.flip_margin:
            descending = False
        elif not descending and depth_m <= depth_min + g.flip_margin:
            descending = True
        depth_cmd = depth_max if descending else depth_min
        pitch_cmd = min(max(-g.depth_gain * (depth_cmd - depth_m), -g.pitch_limit), g.pitch_limit)
        pitch_error = pitch_m - pitch_cmd
        wanted = g.pitch_kp * pitch_error + g.pitch_ki * pitch_integral + g.pitch_kd * q_m
        elevator_cmd = min(max(wanted, -pc.elevator_limit), pc.elevator_limit)
        if wanted == elevator_cmd or wanted * pitch_error < 0.0:
            pitch_integral = min(max(pitch_integral + pitch_error * dt, -g.pitch_integral_limit),
                                 g.pitch_integral_limit)
        # battery trim on the mean reported elevator, pitch feed-forward and a share of the pitch error
        elevator_filtered += dt / g.trim_filter_time * (servo_e - elevator_filtered)
        if abs(battery_cmd - battery) <= g.trim_hold_error:
            trim = min(max(trim + g.trim_gain * elevator_filtered * dt, pc.battery_min), pc.battery_max)
        battery_cmd = min(max(trim + g.mass_pitch_feedforward * pitch_cmd + g.mass_pitch_gain * pitch_error,
                              pc.battery_min), pc.battery_max)
        heading_error = _wrap_pi(heading_m - heading_cmd)
        wanted = g.heading_kp * heading_error + g.heading_ki * heading_integral + g.heading_kd * r_m
        rudder_cmd = min(max(wanted, -pc.rudder_limit), pc.rudder_limit)
        if wanted == rudder_cmd or wanted * heading_error < 0.0:
            heading_integral = min(max(heading_integral + heading_error * dt, -g.heading_integral_limit),
                                   g.heading_integral_limit)
        propeller += dt / g.speed_time_constant * (speed_cmd / pc.speed_per_prop_rate - propeller)

        # --- the plant's actuators: servo → (delay, play, offset: the hidden elevator effects) → fin
        limit = pc.elevator_limit
        if jammed:
            servo_e += min(max(jam_target - servo_e, -pc.elevator_rate * dt), pc.elevator_rate * dt)
        else:
            servo_e = min(max(fin_servo_step(servo_e, elevator_cmd, pc.elevator_time_constant, pc.elevator_rate,
                                             dt), -limit), limit)
        servo_r = min(max(fin_servo_step(servo_r, rudder_cmd, pc.elevator_time_constant, pc.elevator_rate, dt),
                          -limit), limit)
        delay_line[k % delay_line.shape[0]] = servo_e
        driving = delayed_servo(delay_line, k, lag_steps)
        fin_linkage = driving if k == 0 else linkage_step(fin_linkage, driving, backlash)
        fin_e = fin_linkage + offset
        if not battery_stuck:
            battery = battery_drive_step(battery, battery_cmd, pc, dt)
        if battery != last_battery:
            x_g = center_of_gravity(pc, battery, cg_x_offset)
            inertia = inertia_about_origin(pc, battery)
            inverse_mass = np.linalg.inv(mass_matrix(pc, x_g, inertia))
            last_battery = battery

        reported_e = _quantise(servo_e, pc.elevator_encoder_quantum)
        if k % fast_every == 0:
            i = k // fast_every
            fast_out[0, i] = pitch_m
            fast_out[1, i] = roll_m
            fast_out[2, i] = heading_m
        if k % slow_every == 0:
            row = (depth_m, speed_m, x[6], x[7], reported_e, fin_e, servo_r, propeller, battery, pitch_cmd,
                   depth_cmd, elevator_cmd, battery_cmd, g.descend_mode if descending else g.ascend_mode,
                   speed_cmd, heading_cmd, x[8], x[0], x[2], x[4], x[10], 0.0, engine)
            i = k // slow_every
            for j in range(len(row)):
                slow_out[j, i] = row[j]

        # --- RK4 with the inputs held over the step
        for s in range(4):
            weight_s = 0.0 if s == 0 else (0.5 * dt if s < 3 else dt)
            for j in range(12):
                stage[j] = x[j] + weight_s * slopes[s - 1, j] if s > 0 else x[j]
            plant_derivative(pc, water, stage, t + weight_s, fin_e, servo_r, propeller,
                             pc.engine_neutral_volume + engine, x_g, inertia, inverse_mass,
                             buoyancy_offset, damping_scale, lift_scale, lift_factor, moment, slopes[s])
        finite = True
        for j in range(12):
            x[j] += dt / 6.0 * (slopes[0, j] + 2.0 * slopes[1, j] + 2.0 * slopes[2, j] + slopes[3, j])
            finite = finite and math.isfinite(x[j])
        if not finite:
            return STATUS_NOT_FINITE, k
        if abs(x[10]) > pitch_guard:
            return STATUS_PITCH_LIMIT, k
    return STATUS_OK, n_steps


def effect_terms(effect: ModelExtensions) -> np.ndarray:
    """The hidden effect as `_fly_kernel` reads it: elevator terms in rad and s, then the physical ones.

    Raises
    ------
    SimulationError
        If more than one catalogue effect departs from neutral (the plant hides one at most).
    """
    active = [spec.name for spec in CATALOGUE if getattr(effect, spec.name) != spec.neutral]
    if len(active) > 1:
        raise SimulationError("second plant", f"one hidden effect at most, got {active}")
    offset, backlash, lag = effect.elevator_terms()
    return np.array([offset, backlash, lag, *effect.physical_terms()], dtype=np.float64)


def _steps(times_s: np.ndarray, dt: float) -> np.ndarray:
    """Times [s] as step indices (the first step at or after each time)."""
    return np.ceil(np.asarray(times_s, dtype=np.float64) / dt - 1e-9).astype(np.int64)


def fly_second_plant(plant: PlantConfig, plan: FlightPlan, water: WaterColumn, effect: ModelExtensions,
                     settings: FlightSettings, seed: int, faults: Sequence[Fault] = ()) -> FlightRecord:
    """Fly ``plan`` closed-loop on the second plant in ``water`` with one hidden ``effect`` and ``faults``.

    Parameters
    ----------
    plant : PlantConfig
    plan : FlightPlan
    water : WaterColumn
        Current, internal waves and pitch-sensor bias (`draw_water_column`, or `still_water`).
    effect : ModelExtensions
        At most one effect away from neutral, in the catalogue's units.
    settings : FlightSettings
        Step, stream rates, controller gains, sensor noise, initial battery position and pitch guard
        (``configs/synth.yaml``); the contact model is not used (this plant has no seafloor).
    seed : int
        Seed of the sensor noise, in [0, 2³²).
    faults : sequence of Fault
        Faults with their times [s after the start] and values (`pipeline.synth.faults`; see `_fly_kernel`
        for how each acts here). This plant has no seafloor: bottoming is refused.

    Returns
    -------
    FlightRecord
        ``elevator`` is the servo's report on its encoder grid, ``elevator_actual`` the fin in the water,
        ``speed`` the measured speed through the water, ``pitch`` the measured (biased) pitch;
        ``acting_s`` per fault from when to when it acted [s] (None if never).

    Raises
    ------
    SimulationError
        If the state becomes non-finite or the pitch passes the guard, or with more than one effect.
    ConfigError
        If a fault is bottoming.
    """
    if any(f.kind == "bottoming" for f in faults):
        raise ConfigError(plant.file, "the second plant has no seafloor: it cannot fly a bottoming fault")
    dt = settings.step_s
    n_steps = int(round(plan.duration_s / dt))
    fast_every, slow_every = settings.fast_every, settings.slow_every
    fast = np.full((len(FAST_COLUMNS), -(-n_steps // fast_every)), np.nan)
    slow = np.full((len(SLOW_COLUMNS), -(-n_steps // slow_every)), np.nan)
    x0 = np.zeros(len(STATE_ORDER))
    x0[STATE_ORDER.index("u")] = plan.speed_values[0]
    x0[STATE_ORDER.index("z")] = plan.depth_min
    x0[STATE_ORDER.index("psi")] = plan.heading_values[0]
    first = np.full(len(faults), -1, dtype=np.int64)
    last = np.full(len(faults), -1, dtype=np.int64)
    status, reached = _fly_kernel(
        plant.coefficients, settings.gains, settings.noise, water, effect_terms(effect), float(plan.depth_min),
        float(plan.depth_max), _steps(plan.speed_change_s, dt), np.asarray(plan.speed_values, dtype=np.float64),
        _steps(plan.heading_change_s, dt), np.asarray(plan.heading_values, dtype=np.float64),
        _steps(plan.buoyancy_change_s, dt), np.asarray(plan.buoyancy_values, dtype=np.float64),
        np.array([f.code for f in faults], dtype=np.int64), _steps([f.start_s for f in faults], dt),
        _steps([f.end_s for f in faults], dt), np.array([f.value for f in faults], dtype=np.float64), x0,
        float(settings.initial_mass_position), n_steps, float(dt), fast_every, slow_every,
        float(settings.pitch_guard), int(seed), fast, slow, first, last)
    if status != STATUS_OK:
        problem = "the state became non-finite" if status == STATUS_NOT_FINITE else "pitch passed the guard"
        raise SimulationError(str(plant.file), f"{problem} at t = {reached * dt:.1f} s")
    acting = tuple((float(a * dt), float((b + 1) * dt)) if a >= 0 else None for a, b in zip(first, last))
    return FlightRecord(fast_every * dt, slow_every * dt, fast, slow, acting)

"""Static trim of logs that flight diagnosis refuses: propeller-off buoyancy-engine tests, battery tests.

With the propeller off there is no thrust and no fin lift: the vehicle is held by weight, buoyancy and heave
drag alone, and where it moves slowly those balance (quasi-statically). Two balances follow.

Pitch (hydrostatic moment, Eq. 2.5 of the reference with q = w = 0 and level roll; SNAME axes, pitch positive
nose up, origin at the centre of buoyancy). The weight W = m g acts at (x_G, z_G), a buoyancy increment
ρ g ΔV of the buoyancy engine at x_V:

    −z_G W sin θ − x_G W cos θ + x_V ρ g ΔV cos θ = 0
    ⇒  tan θ = −x_G / z_G + x_V ρ ΔV / (m z_G),   x_G = x_G0 + (m_batt / m) x_batt.

So d tan θ / d x_batt = −m_batt / (m z_G): a battery test identifies x_G per metre of battery travel only as a
ratio to z_G (and x_G0 / z_G); z_G is taken from the vehicle file with a stated uncertainty. A buoyancy-engine
test identifies x_V / z_G the same way.

Heave (Eq. 2.3 with u = q = 0; z down, w ≈ ż / cos θ):

    (m − Z_ẇ) ẇ = W − B + Z_ww w|w| = ρ g (V_n − V) + Z_ww w|w|
    ⇒  V + (m − Z_ẇ) ẇ / (ρ g) = V_n + (Z_ww / (ρ g)) w|w|,

a regression of the buoyancy-engine volume V on w|w| whose intercept is the neutral volume V_n and whose slope
is the hull's heave drag Z_ww; the small inertial term is moved to the left with the vehicle file's m − Z_ẇ.

Both are fitted by least squares with Newey–West (HAC) standard errors over a lag window longer than the pitch
period, so that the intervals count independent plateaus, not correlated samples. Settings, thresholds and
the public values compared with: ``configs/static_trim.yaml``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import numpy as np
import statsmodels.api as sm

from pipeline.archive.grid import MissionTables
from pipeline.mission_data import smooth_ignoring_gaps
from pipeline.errors import ConfigError, LrauvFddError
from pipeline.vehicle.config import VehicleConfig
from pipeline.package import config_path
from pipeline.yaml_file import read_yaml_mapping, typed_section

Z95 = 1.959963984540054  # two-sided 95 % quantile of the standard normal


def fixed_b_critical_95(bandwidth_ratio: float) -> float:
    """Two-sided 95 % critical value of a Newey–West (Bartlett) t-statistic whose lag window is the fraction
    ``bandwidth_ratio`` = b of the sample: Kiefer & Vogelsang (2005), Econometric Theory 21, 1130–1164, fixed-b
    polynomial for the 97.5 % quantile, 1.96 + 2.9694 b + 0.4160 b² − 0.5324 b³. With a lag window of 120 s over
    a 1800 s test (b ≈ 0.07) it is 2.16, over a 10 min Gazebo run (b ≈ 0.2) ~2.6: the normal quantile treats the
    HAC variance as known, which with ~15 plateaus it is not (on the test's plant, 17 of 160 noise replicates of
    the neutral volume fell outside the normal-quantile interval, 10.6 % against 5 %; 5 of 160 outside this one)."""
    b = min(max(float(bandwidth_ratio), 0.0), 1.0)
    return Z95 + 2.9694 * b + 0.4160 * b ** 2 - 0.5324 * b ** 3

TEST_KINDS: Mapping[str, str] = {
    "buoyancy_engine": "propeller-off buoyancy-engine test",
    "surface_battery": "surface battery (pitch-mass) test, propeller off",
    "submerged_battery": "submerged battery (pitch-mass) test, propeller off",
    "battery_and_buoyancy_engine": "propeller-off trim test moving the battery and the buoyancy engine",
    "surface_buoyancy_engine": "buoyancy-engine test that never left the surface",
    "drift": "propeller-off drift with neither trim actuator moving",
    "powered": "powered run",
}


class StaticTrimError(LrauvFddError):
    """A log's tables cannot be turned into a static-trim analysis."""


@dataclass(frozen=True)
class KindThresholds:
    """Thresholds that tell what kind of test a log is (``classify:``)."""

    propeller_off_rad_s: float
    battery_travel_m: float
    buoyancy_travel_m3: float
    surface_depth_m: float


@dataclass(frozen=True)
class QuasiStaticSettings:
    """Which samples are quasi-static, and the regression's lag window (``quasi_static:``)."""

    smoothing_s: float
    max_pitch_rate_deg_s: float
    min_samples: int
    hac_max_lag_s: float


@dataclass(frozen=True)
class UncertaintySettings:
    """Systematic terms added to the regression intervals (``uncertainty:``)."""

    z_g_relative_sd: float
    heave_smoothing_bias_fraction: float


PUBLIC_KEYS = ("battery_mass", "neutral_volume", "Zww", "buoyancy_engine_x", "buoyancy_engine_x_older")


@dataclass(frozen=True)
class StaticTrimSettings:
    """The contents of ``configs/static_trim.yaml`` (see that file for each meaning and unit)."""

    classify: KindThresholds
    quasi_static: QuasiStaticSettings
    uncertainty: UncertaintySettings
    public: Mapping[str, Mapping[str, Any]]


def default_static_trim_path() -> Path:
    return config_path("static_trim.yaml")


def load_static_trim_settings(path: str | Path | None = None) -> StaticTrimSettings:
    """Read the static-trim settings; a missing, unknown or mistyped key is a one-line `ConfigError`."""
    path = Path(path) if path is not None else default_static_trim_path()
    data = read_yaml_mapping(path)
    public = data.get("public")
    if not isinstance(public, dict):
        raise ConfigError(path, "public: missing section")
    for key in PUBLIC_KEYS:
        entry = public.get(key)
        if not (isinstance(entry, dict) and {"value", "unit", "source"} <= set(entry)):
            raise ConfigError(path, f"public.{key}: expected value, unit and source")
    return StaticTrimSettings(typed_section(data, "classify", KindThresholds, path),
                              typed_section(data, "quasi_static", QuasiStaticSettings, path),
                              typed_section(data, "uncertainty", UncertaintySettings, path), public)


@dataclass(frozen=True)
class TrimSeries:
    """The samples a static-trim analysis reads, on the tables' uniform grid (SI).

    Attributes
    ----------
    dt : float
        Grid step [s].
    depth, depth_rate : ndarray
        Depth [m] and its rate [m/s], positive down.
    pitch, pitch_rate : ndarray
        θ [rad] and q [rad/s].
    battery : ndarray
        Logged battery (movable mass) position [m].
    buoyancy_volume : ndarray
        Logged buoyancy-engine volume [m³] (NaN where never logged).
    propeller_rate : ndarray
        Propeller rate [rad/s].
    valid : ndarray of bool
        No gap in state or controls.
    """

    mission: str
    dt: float
    depth: np.ndarray
    depth_rate: np.ndarray
    pitch: np.ndarray
    pitch_rate: np.ndarray
    battery: np.ndarray
    buoyancy_volume: np.ndarray
    propeller_rate: np.ndarray
    valid: np.ndarray


def trim_series(tables: MissionTables) -> TrimSeries:
    """The static-trim samples of a mission's state and control tables."""
    state, control = tables.state, tables.control
    mission = str(tables.metadata.get("mission_id", "mission"))
    if len(state) < 3 or len(control) != len(state):
        raise StaticTrimError(mission, "state and control tables must share one grid of ≥ 3 samples")
    column = lambda frame, name: (frame[name].to_numpy(float) if name in frame  # noqa: E731
                                  else np.full(len(frame), np.nan))
    time = state["time"].to_numpy(float)
    valid = state["valid"].to_numpy(bool) & control["valid"].to_numpy(bool)
    return TrimSeries(mission, float(np.median(np.diff(time))), column(state, "z"), column(state, "depth_rate"),
                      column(state, "theta"), column(state, "q"), column(control, "mass_position"),
                      column(control, "buoyancy_volume"), column(control, "propeller_rate"), valid)


def _range(values: np.ndarray) -> float:
    finite = values[np.isfinite(values)]
    return float(finite.max() - finite.min()) if finite.size else 0.0


def classify_test(series: TrimSeries, settings: StaticTrimSettings) -> str:
    """What kind of test a log is (a key of `TEST_KINDS`), from what moved and where.

    Parameters
    ----------
    series
        The log's samples.
    settings
        ``classify`` thresholds: propeller rate [rad/s], battery travel [m], buoyancy-engine travel [m³],
        surface depth [m].
    """
    c = settings.classify
    propeller = np.abs(series.propeller_rate[np.isfinite(series.propeller_rate)])
    if propeller.size and propeller.max() >= c.propeller_off_rad_s:
        return "powered"
    battery = _range(series.battery) > c.battery_travel_m
    engine = _range(series.buoyancy_volume) > c.buoyancy_travel_m3
    surface = not np.nanmax(series.depth) >= c.surface_depth_m
    if battery and engine:
        return "battery_and_buoyancy_engine"
    if battery:
        return "surface_battery" if surface else "submerged_battery"
    if engine:
        return "surface_buoyancy_engine" if surface else "buoyancy_engine"
    return "drift"


@dataclass(frozen=True)
class HacFit:
    """Least-squares coefficients with Newey–West covariance."""

    params: np.ndarray
    cov: np.ndarray
    samples: int
    max_lag: int = 0

    @property
    def critical(self) -> float:
        """Two-sided 95 % critical value for this fit's lag window (fixed-b, `fixed_b_critical_95`)."""
        return fixed_b_critical_95((self.max_lag + 1) / self.samples)

    def ci95(self, index: int) -> tuple[float, float]:
        half = self.critical * math.sqrt(self.cov[index, index])
        return float(self.params[index] - half), float(self.params[index] + half)


def hac_regression(y: np.ndarray, regressors: np.ndarray, max_lag: int) -> HacFit:
    """OLS of ``y`` on a constant and ``regressors`` (columns) with HAC (Newey–West, Bartlett) covariance.

    Parameters
    ----------
    y : ndarray, shape (n,)
        Response.
    regressors : ndarray, shape (n, k)
        Regressors; a constant is prepended (coefficient 0).
    max_lag : int
        Lag window of the error autocorrelation [samples].
    """
    design = np.column_stack([np.ones(y.size), regressors])
    fit = sm.OLS(y, design).fit(cov_type="HAC", cov_kwds={"maxlags": int(max_lag), "use_correction": True})
    return HacFit(np.asarray(fit.params, float), np.asarray(fit.cov_params(), float), int(y.size), int(max_lag))


@dataclass(frozen=True)
class Estimate:
    """One identified quantity in the unit it is reported in, its interval, and what it is compared with."""

    name: str
    value: float
    unit: str
    ci95: tuple[float, float]
    meaning: str
    compared_with: tuple[Mapping[str, Any], ...] = ()

    def as_json(self) -> dict[str, Any]:
        return {"name": self.name, "estimate": self.value, "unit": self.unit, "ci95": list(self.ci95),
                "meaning": self.meaning, "compared_with": [dict(c) for c in self.compared_with]}


def _scaled(fit: HacFit, index: int, scale: float, relative_sd: float) -> tuple[float, tuple[float, float]]:
    """``scale`` × coefficient, with the coefficient's HAC variance and a relative s.d. of ``scale`` combined
    (the fit's fixed-b critical value is applied to both: a conservative choice for the relative part)."""
    value = scale * fit.params[index]
    sd = math.hypot(scale * math.sqrt(fit.cov[index, index]), value * relative_sd)
    return float(value), (float(value - fit.critical * sd), float(value + fit.critical * sd))


def _public(settings: StaticTrimSettings, key: str, scale: float = 1.0) -> dict[str, Any]:
    entry = settings.public[key]
    return {"value": float(entry["value"]) * scale, "source": str(entry["source"])}


def _vehicle_source(vehicle: VehicleConfig, names: str) -> str:
    return f"{vehicle.files[-1] if vehicle.files else vehicle.name}: {names}"


def pitch_balance_samples(series: TrimSeries, settings: StaticTrimSettings) -> np.ndarray:
    """Quasi-static samples of the pitch balance: valid, and |q| (smoothed over ``smoothing_s``) below
    ``max_pitch_rate_deg_s``, where the damping and inertial moments are small beside the restoring one."""
    qs = settings.quasi_static
    q = smooth_ignoring_gaps(series.pitch_rate, max(1, int(round(qs.smoothing_s / series.dt))))
    with np.errstate(invalid="ignore"):
        slow = np.abs(q) < math.radians(qs.max_pitch_rate_deg_s)
    return series.valid & np.isfinite(series.pitch) & np.isfinite(series.battery) & slow


def pitch_balance(series: TrimSeries, vehicle: VehicleConfig, settings: StaticTrimSettings, *,
                  battery_moved: bool, engine_moved: bool) -> tuple[Estimate, ...]:
    """x_G per metre of battery travel, x_G at battery zero and the buoyancy engine's x, from tan θ.

    tan θ = −x_G0 / z_G − (m_batt / m) x_batt / z_G + x_V ρ ΔV / (m z_G) (module docstring), fitted over the
    quasi-static samples (the logged pitch less the vehicle's ``pitch_sensor_bias``); the regressors are the
    actuators that moved. Each coefficient is scaled by the vehicle file's z_G (and m / ρ), whose relative
    uncertainty ``uncertainty.z_g_relative_sd`` widens the interval.

    Returns
    -------
    tuple of Estimate
        ``x_g_per_battery_travel`` [mm/mm] and ``x_g_at_battery_zero`` [mm] when the battery moved,
        ``buoyancy_engine_x`` [m] when the buoyancy engine moved.
    """
    vc = vehicle.coefficients
    use = pitch_balance_samples(series, settings)
    columns, names = [], []
    if battery_moved:
        columns.append(series.battery)
        names.append("battery")
    if engine_moved:
        use &= np.isfinite(series.buoyancy_volume)
        columns.append(series.buoyancy_volume - np.nanmedian(series.buoyancy_volume))
        names.append("engine")
    if use.sum() < settings.quasi_static.min_samples:
        return ()
    fit = hac_regression(np.tan(series.pitch[use] - vc.pitch_sensor_bias),
                         np.column_stack([c[use] for c in columns]),
                         int(round(settings.quasi_static.hac_max_lag_s / series.dt)))
    sd = settings.uncertainty.z_g_relative_sd
    estimates = []
    if battery_moved:
        index = 1 + names.index("battery")
        value, ci = _scaled(fit, index, -vc.z_g, sd)
        estimates.append(Estimate(
            "x_g_per_battery_travel", value, "mm/mm", ci,
            "shift of the centre of gravity per millimetre of logged battery travel, -z_G d(tan theta)/dx_batt "
            "(positive: the logged position moves the battery forward, the project's convention)",
            ({**_public(settings, "battery_mass", 1.0 / vc.mass),
              "note": "osrf/lrauv battery mass over the vehicle file's mass"},
             {"value": vc.movable_mass / vc.mass, "source": _vehicle_source(vehicle, "movable_mass / mass")})))
        value, ci = _scaled(fit, 0, -vc.z_g * 1e3, sd)
        estimates.append(Estimate(
            "x_g_at_battery_zero", value, "mm", ci,
            "x of the centre of gravity with the battery at 0, -z_G tan(theta_0), counting the buoyancy engine's "
            "moment at the log's median volume as a shift of x_G",
            ({"value": 1e3 * (vc.x_g_fixed + vc.drop_weight_mass * vc.drop_weight_x / vc.mass),
              "source": _vehicle_source(vehicle, "x_g_fixed + drop_weight_mass drop_weight_x / mass")},)))
    if engine_moved:
        value, ci = _scaled(fit, 1 + names.index("engine"), vc.mass * vc.z_g / vc.rho, sd)
        estimates.append(Estimate(
            "buoyancy_engine_x", value, "m", ci,
            "x of the buoyancy engine's volume change (SNAME, forward positive), m z_G / rho d(tan theta)/dV",
            (_public(settings, "buoyancy_engine_x"), _public(settings, "buoyancy_engine_x_older"),
             {"value": 0.0, "source": _vehicle_source(vehicle, "the model adds the volume at the centre of buoyancy")})))
    return tuple(estimates)


def heave_balance(series: TrimSeries, vehicle: VehicleConfig, settings: StaticTrimSettings) -> tuple[Estimate, ...]:
    """Neutral volume V_n, W − B at the public neutral volume and the heave drag Z_ww.

    V + (m − Z_ẇ) ẇ / (ρ g) = V_n + (Z_ww / (ρ g)) w|w| (module docstring), fitted over the valid samples below
    ``classify.surface_depth_m`` (a surfaced hull is held by its waterplane, not by drag), w = ż / cos θ
    smoothed over ``quasi_static.smoothing_s``.

    Returns
    -------
    tuple of Estimate
        ``neutral_volume`` [cm³], ``weight_minus_buoyancy`` [N] at the public neutral volume, ``Zww`` [kg/m].
    """
    vc = vehicle.coefficients
    smoothing = max(1, int(round(settings.quasi_static.smoothing_s / series.dt)))
    w = smooth_ignoring_gaps(series.depth_rate / np.cos(series.pitch), smoothing)
    w_dot = np.gradient(w, series.dt)
    use = (series.valid & (series.depth >= settings.classify.surface_depth_m) & np.isfinite(w_dot)
           & np.isfinite(series.buoyancy_volume))
    if use.sum() < settings.quasi_static.min_samples:
        return ()
    rho_g = vc.rho * vc.g
    y = series.buoyancy_volume + (vc.mass - vc.Zwdot) * w_dot / rho_g
    fit = hac_regression(y[use], (w * np.abs(w))[use, None],
                         int(round(settings.quasi_static.hac_max_lag_s / series.dt)))
    public_volume = float(settings.public["neutral_volume"]["value"])
    volume, volume_ci = _scaled(fit, 0, 1e6, 0.0)
    offset = rho_g * (fit.params[0] - public_volume)
    half = rho_g * (fit.ci95(0)[1] - fit.params[0])
    zww, zww_ci = _scaled(fit, 1, rho_g, settings.uncertainty.heave_smoothing_bias_fraction)
    return (
        Estimate("neutral_volume", volume, "cm3", volume_ci,
                 "buoyancy-engine volume at which weight and buoyancy balance (intercept of the heave balance)",
                 (_public(settings, "neutral_volume", 1e6),)),
        Estimate("weight_minus_buoyancy", float(offset), "N", (float(offset - half), float(offset + half)),
                 "W - B with the buoyancy engine at the public neutral volume (positive: heavy)",
                 ({"value": 0.0, "source": str(settings.public["neutral_volume"]["source"])},)),
        Estimate("Zww", zww, "kg/m", zww_ci, "hull heave drag coefficient Z_w|w| (slope of the heave balance)",
                 (_public(settings, "Zww"), {"value": vc.Zww, "source": _vehicle_source(vehicle, "Zww")})),
    )


@dataclass(frozen=True)
class StaticTrim:
    """What a refused log is and what its quasi-static balances identify (see `as_json`)."""

    mission: str
    test_kind: str
    refusal: str
    estimates: tuple[Estimate, ...] = ()
    why_not: str = ""
    samples: Mapping[str, int] = field(default_factory=dict)

    def as_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {"mission": self.mission, "refused": self.refusal, "test_kind": self.test_kind,
                               "test_description": TEST_KINDS[self.test_kind]}
        if self.why_not:
            out["why_not"] = self.why_not
        else:
            out["static_trim"] = {"estimates": [e.as_json() for e in self.estimates], "samples": dict(self.samples)}
        return out


_WHY_NOT = {
    "powered": "The propeller turned, so thrust and fin lift enter every balance and no quasi-static trim "
               "relation holds; the flight diagnosis needs windows of normal flight this log does not have.",
    "drift": "Neither the battery nor the buoyancy engine moved, so the log holds one trim point and no slope "
             "of pitch or depth rate against an actuator can be identified.",
    "surface_buoyancy_engine": "The buoyancy engine moved but the vehicle never left the surface, where the "
                               "waterplane, not heave drag, balances buoyancy, so the neutral volume is not "
                               "identified.",
}


def static_trim(tables: MissionTables, vehicle: VehicleConfig, settings: StaticTrimSettings, *,
                refusal: str = "") -> StaticTrim:
    """Classify a log refused by window selection and fit the quasi-static balances its test allows.

    Parameters
    ----------
    tables
        The log's state and control tables.
    vehicle
        The vehicle file whose m, ρ, g, z_G, Z_ẇ scale the estimates and whose values they are compared with.
    settings
        ``configs/static_trim.yaml``.
    refusal
        Why flight diagnosis refused the log (carried into the output).
    """
    series = trim_series(tables)
    kind = classify_test(series, settings)
    if kind in _WHY_NOT:
        return StaticTrim(series.mission, kind, refusal, why_not=_WHY_NOT[kind])
    battery = kind in ("surface_battery", "submerged_battery", "battery_and_buoyancy_engine")
    engine = kind in ("buoyancy_engine", "battery_and_buoyancy_engine")
    estimates = pitch_balance(series, vehicle, settings, battery_moved=battery, engine_moved=engine)
    if engine:
        estimates += heave_balance(series, vehicle, settings)
    samples = {"quasi_static_pitch": int(pitch_balance_samples(series, settings).sum()),
               "submerged": int((series.valid & (series.depth >= settings.classify.surface_depth_m)).sum())}
    if not estimates:
        return StaticTrim(series.mission, kind, refusal, samples=samples,
                          why_not=f"Fewer than {settings.quasi_static.min_samples} quasi-static samples: the "
                                  "vehicle never pitched or sank slowly enough for the trim balances to hold.")
    return StaticTrim(series.mission, kind, refusal, estimates, samples=samples)


__all__ = ["Estimate", "HacFit", "StaticTrim", "StaticTrimError", "StaticTrimSettings", "TEST_KINDS", "TrimSeries",
           "classify_test", "hac_regression", "heave_balance", "load_static_trim_settings", "pitch_balance",
           "pitch_balance_samples", "static_trim", "trim_series"]

"""From a raw log to ``state`` and ``control`` tables on one uniform grid: resampling, body rates,
columns with their units and conventions, and fault and syslog labels.

:func:`build_tables` resamples onto one grid shared by both tables, derives body rates and labels, and
records every assumption in the tables' metadata (stored with them by `pipeline.archive.store`).
"""
from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd

from pipeline.archive.discover import FaultInterval, SyslogLabels
from pipeline.archive.raw_log import RawLog, Series
from pipeline.archive.units import VARIABLES
from pipeline.errors import ArchiveError
from pipeline.package import code_version
from pipeline.vehicle.config import shipped_vehicle

DEFAULT_GRID_S = 0.4
"""Grid step [s]: the LRAUV control cycle (2.5 Hz), the step the reference's simulator used."""
DEFAULT_MAX_GAP_S = 5.0
"""Longest interval between samples that is interpolated across [s]."""
DEFAULT_SYSLOG_WINDOW_S = 5.0
"""Half-width of the label around a syslog CRITICAL line [s], as in MBARI's labelling."""

TIME_UNITS = "seconds since 1970-01-01T00:00:00Z"

STATE_UNITS: dict[str, str] = {
    "time": "s", "u": "m/s", "p": "rad/s", "q": "rad/s", "r": "rad/s", "z": "m", "depth_rate": "m/s",
    "phi": "rad", "theta": "rad", "psi": "rad", "temperature": "degC", "salinity": "1e-3",
    "valid": "bool", "fault": "bool", "fault_kind": "text", "syslog_critical": "bool",
}
#: The water the vehicle is in (its CTD): NaN where not logged, never part of ``valid``.
WATER_COLUMNS = ("temperature", "salinity")
#: The fault catalogue's columns of the state table: labels for scoring, never read by calibration.
CATALOGUE_COLUMNS = ("fault", "fault_kind")
#: Control columns are named after the canonical variables: measured actuator states, then commands.
CONTROL_MEASURED = ("elevator", "rudder", "propeller_rate", "mass_position", "buoyancy_volume")
CONTROL_COMMANDS = (
    "pitch_cmd", "depth_cmd", "elevator_cmd", "mass_position_cmd", "speed_cmd", "vertical_mode"
)
_QUANTITY = {spec.name: spec.quantity for spec in VARIABLES}
CONTROL_UNITS: dict[str, str] = {
    "time": "s",
    **{name: _QUANTITY[name].value for name in CONTROL_MEASURED + CONTROL_COMMANDS},
    "valid": "bool",
}
_STATE_INPUTS = ("depth", "depth_rate", "pitch", "roll", "heading", "speed", "speed_cmd", "propeller_rate")
_TABLE_INPUTS = frozenset(_STATE_INPUTS + WATER_COLUMNS + CONTROL_MEASURED + CONTROL_COMMANDS)
_HELD = frozenset({"vertical_mode"})  # integer modes: the last value holds until the next
_CIRCULAR = frozenset({"heading"})  # unwrapped before interpolation so ±π crossings stay smooth

COLUMN_MEANINGS: dict[str, str] = {
    "time": f"sample time on the uniform grid, {TIME_UNITS} (UTC)",
    "u": "forward speed through the water (logged, else the speed command, else propeller rate x advance ratio)",
    "p": "roll rate about x forward (SNAME body axes), derived from the Euler angles",
    "q": "pitch rate about y starboard (SNAME body axes), derived from the Euler angles",
    "r": "yaw rate about z down (SNAME body axes), derived from the Euler angles",
    "z": "depth, positive down",
    "depth_rate": "rate of change of depth, positive descending",
    "phi": "roll angle, as the LRAUV logs it (0 where roll is not logged)",
    "theta": "pitch angle, positive nose up, as the LRAUV logs it",
    "psi": "heading, as the LRAUV logs it",
    "temperature": "in-situ sea-water temperature (ITS-90) from the CTD; NaN where no CTD is logged",
    "salinity": "practical salinity (PSS-78) from the CTD; NaN where no CTD is logged",
    "valid": "every measured column of the row is finite; command columns may still be NaN",
    "fault": "inside an interval of the fault catalogue (faults.csv) for this mission",
    "fault_kind": "the catalogued fault kind(s) there, ';'-separated; empty in normal flight",
    "syslog_critical": "within the syslog window of a CRITICAL line of the mission's syslog",
    "elevator": "measured elevator angle, positive = nose down (LRAUV convention)",
    "rudder": "measured rudder angle",
    "propeller_rate": "measured propeller rotation rate",
    "mass_position": "measured position of the movable battery (mass shifter) along x",
    "buoyancy_volume": "measured volume of the variable buoyancy engine",
    "pitch_cmd": "pitch commanded by the vertical controller",
    "depth_cmd": "depth commanded by the vertical controller",
    "elevator_cmd": "elevator angle commanded by the vertical controller",
    "mass_position_cmd": "battery position commanded by the vertical controller",
    "speed_cmd": "speed commanded by the speed controller",
    "vertical_mode": "vertical controller mode code, held until the next logged value",
}
"""What each column of the state and control tables means (units in `STATE_UNITS`, `CONTROL_UNITS`); recorded
in the tables' metadata and shown as their column schemas in the Dagster UI."""


@dataclass(frozen=True)
class MissionTables:
    """The ``state`` and ``control`` tables of one mission on one grid, with their metadata."""

    state: pd.DataFrame
    control: pd.DataFrame
    metadata: dict[str, Any] = field(default_factory=dict)


def uniform_grid(raw: RawLog, step_s: float) -> np.ndarray:
    """Grid times [s since 1970]: multiples of ``step_s`` where every required variable is logged.

    Raises
    ------
    ArchiveError
        If the required variables do not overlap in time.
    """
    required = [raw.series[spec.name] for spec in VARIABLES if spec.required]
    start = max(s.time[0] for s in required)
    end = min(s.time[-1] for s in required)
    grid = np.arange(np.ceil(start / step_s), np.floor(end / step_s) + 1) * step_s
    if len(grid) == 0:
        raise ArchiveError(raw.path, "required variables do not overlap in time")
    return grid


def resample(
    time: np.ndarray, values: np.ndarray, grid: np.ndarray, max_gap_s: float, *, hold: bool = False
) -> np.ndarray:
    """Resample a series onto grid times, never across a gap longer than ``max_gap_s``.

    Parameters
    ----------
    time
        Strictly increasing sample times [s].
    values
        Sample values [any unit].
    grid
        Output times [s].
    max_gap_s
        Longest interval between the samples around a grid point that is bridged [s].
    hold
        Hold the last sample (for integer modes) instead of interpolating linearly.

    Returns
    -------
    numpy.ndarray
        Values on the grid; NaN where the grid point is outside the series or inside a longer gap.
    """
    before = np.searchsorted(time, grid, side="right") - 1
    after = np.searchsorted(time, grid, side="left")
    inside = (before >= 0) & (after < len(time))
    before_c, after_c = np.clip(before, 0, len(time) - 1), np.clip(after, 0, len(time) - 1)
    bridged = inside & (time[after_c] - time[before_c] <= max_gap_s)
    out = values[before_c] if hold else np.interp(grid, time, values)
    return np.where(bridged, out, np.nan)


def body_rates(
    phi: np.ndarray, theta: np.ndarray, psi: np.ndarray, step_s: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Body angular rates from Euler angles sampled on a uniform grid.

    Euler-angle rates are centred differences (one-sided at the ends); the body rates follow from the
    inverse of the Euler-angle attitude transformation (Fossen 2021, Sec. 2.2.1)::

        p = φ̇ − ψ̇ sin θ
        q = θ̇ cos φ + ψ̇ cos θ sin φ
        r = −θ̇ sin φ + ψ̇ cos θ cos φ

    Parameters
    ----------
    phi, theta, psi
        Roll, pitch and unwrapped heading [rad].
    step_s
        Grid step [s].

    Returns
    -------
    p, q, r
        Body rates [rad/s]; NaN next to a NaN angle.
    """
    phi_dot, theta_dot, psi_dot = (np.gradient(a, step_s) for a in (phi, theta, psi))
    p = phi_dot - psi_dot * np.sin(theta)
    q = theta_dot * np.cos(phi) + psi_dot * np.cos(theta) * np.sin(phi)
    r = -theta_dot * np.sin(phi) + psi_dot * np.cos(theta) * np.cos(phi)
    return p, q, r


def _described(series: Series) -> str:
    """``<name in log> [<logged unit>]`` for the sources metadata."""
    return f"{series.source} [{series.unit}]"


def _speed(
    raw: RawLog, on_grid: Mapping[str, np.ndarray], speed_per_prop_rate: float
) -> tuple[np.ndarray | None, str, str | None]:
    """Surge speed [m/s] on the grid, its source and the assumption made (None if measured)."""
    if "speed" in on_grid:
        return on_grid["speed"], _described(raw.series["speed"]), None
    if "speed_cmd" in on_grid:
        source = _described(raw.series["speed_cmd"])
        assumption = f"u is the commanded speed {source}: no speed through water logged"
        return on_grid["speed_cmd"], source, assumption
    if "propeller_rate" in on_grid:
        source = f"{_described(raw.series['propeller_rate'])} x {speed_per_prop_rate:.6g} m/s per rad/s"
        return (
            on_grid["propeller_rate"] * speed_per_prop_rate,
            source,
            f"u = propeller rate x speed_per_prop_rate ({speed_per_prop_rate:.6g} m/s per rad/s):"
            " no speed through water or speed command logged",
        )
    return None, "none", "u unknown: no speed through water, speed command or propeller rate logged"


def _state_columns(
    raw: RawLog, on_grid: Mapping[str, np.ndarray], n: int, step_s: float, speed_per_prop_rate: float
) -> tuple[dict[str, np.ndarray], dict[str, str], list[str], list[str]]:
    """State columns, their sources, the columns that are missing and the assumptions made."""
    nan = np.full(n, np.nan)
    assumptions: list[str] = []
    sources: dict[str, str] = {}
    missing: list[str] = []

    u, sources["u"], speed_assumption = _speed(raw, on_grid, speed_per_prop_rate)
    if speed_assumption:
        assumptions.append(speed_assumption)
    if u is None:
        u = nan
        missing.append("u")

    theta = on_grid["pitch"]
    sources["theta"] = _described(raw.series["pitch"])
    if "roll" in on_grid:
        phi = on_grid["roll"]
        sources["phi"] = _described(raw.series["roll"])
    else:
        phi = np.zeros(n)
        sources["phi"] = "assumed 0"
        assumptions.append("phi = 0: roll not logged, vehicle assumed level in roll")
    heading_logged = "heading" in on_grid
    # Without heading, psi_dot is unknown: q is computed with psi_dot = 0 (exact when phi = 0).
    psi = on_grid["heading"] if heading_logged else np.zeros(n)
    p, q, r = body_rates(phi, theta, psi, step_s)
    rates = "derived: Euler-rate kinematics from centred differences of phi, theta, psi on the grid"
    sources.update(p=rates, q=rates, r=rates)
    if heading_logged:
        sources["psi"] = _described(raw.series["heading"])
        psi = np.mod(psi + np.pi, 2 * np.pi) - np.pi
    else:
        psi, p, r = nan, nan, nan
        missing += ["psi", "p", "r"]
        sources["psi"] = "none"
        assumptions.append(
            "heading not logged: psi, p and r are NaN; q = theta_dot cos(phi) (psi_dot term dropped)"
        )

    z = on_grid["depth"]
    sources["z"] = _described(raw.series["depth"])
    if "depth_rate" in on_grid:
        depth_rate = on_grid["depth_rate"]
        sources["depth_rate"] = _described(raw.series["depth_rate"])
    else:
        depth_rate = np.gradient(z, step_s)
        sources["depth_rate"] = "derived: centred difference of z on the grid"
    columns = {
        "u": u, "p": p, "q": q, "r": r, "z": z, "depth_rate": depth_rate,
        "phi": phi, "theta": theta, "psi": psi,
    }
    return columns, sources, missing, assumptions


def _logged_columns(
    raw: RawLog, on_grid: Mapping[str, np.ndarray], names: Sequence[str], n: int
) -> tuple[dict[str, np.ndarray], dict[str, str], list[str]]:
    """Columns taken as logged (NaN when not logged), their sources and the missing columns."""
    columns: dict[str, np.ndarray] = {}
    sources: dict[str, str] = {}
    missing: list[str] = []
    for name in names:
        if name in on_grid:
            columns[name] = on_grid[name]
            sources[name] = _described(raw.series[name])
        else:
            columns[name] = np.full(n, np.nan)
            sources[name] = "none"
            missing.append(name)
    return columns, sources, missing


def _all_finite(columns: Mapping[str, np.ndarray], names: Sequence[str], n: int) -> np.ndarray:
    """Rows where every named column is finite."""
    valid = np.ones(n, dtype=bool)
    for name in names:
        valid &= np.isfinite(columns[name])
    return valid


def _within(time: np.ndarray, start_s: float, end_s: float) -> np.ndarray:
    """Grid points in the closed interval [start_s, end_s] [s]."""
    return (time >= start_s) & (time <= end_s)


def _labels(
    time: np.ndarray,
    mission_id: str,
    faults: Sequence[FaultInterval],
    syslog: SyslogLabels | None,
    window_s: float,
) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """Label columns (catalogue faults and syslog CRITICAL kept apart) and their metadata."""
    fault = np.zeros(len(time), dtype=bool)
    kinds = np.full(len(time), "", dtype=object)
    matched = [f for f in faults if f.mission == mission_id]
    for interval in matched:
        inside = _within(time, interval.start_s, interval.end_s)
        fault |= inside
        kinds[inside] = np.where(kinds[inside] == "", interval.kind, kinds[inside] + ";" + interval.kind)
    critical = np.zeros(len(time), dtype=bool)
    events = [
        e for e in (syslog.events if syslog else ())
        if time[0] - window_s <= e.time_s <= time[-1] + window_s
    ]
    for event in events:
        critical |= _within(time, event.time_s - window_s, event.time_s + window_s)
    metadata = {
        "catalogue": [
            {"start_s": f.start_s, "end_s": f.end_s, "kind": f.kind, "note": f.note} for f in matched
        ],
        "syslog": None if syslog is None else {
            "source": syslog.source,
            "window_s": window_s,
            "unparsed_lines": syslog.unparsed_lines,
            "events": [{"time_s": e.time_s, "component": e.component, "text": e.text} for e in events],
        },
        "fault_rows": int(fault.sum()),
        "syslog_critical_rows": int(critical.sum()),
    }
    columns = {"fault": fault, "fault_kind": kinds.astype(str), "syslog_critical": critical}
    return columns, metadata


def vehicle_speed_per_prop_rate(vehicle: str | None) -> float:
    """The propeller advance ratio [m/s per rad/s] of a vehicle's configuration (the shipped
    ``configs/vehicles/<vehicle>.yaml``, else the baseline Tethys)."""
    return shipped_vehicle(vehicle).coefficients.speed_per_prop_rate


def check_grid_settings(
    grid_s: float, max_gap_s: float, syslog_window_s: float = DEFAULT_SYSLOG_WINDOW_S
) -> None:
    """Raise ValueError unless the grid step, gap limit and syslog window [s] are all positive."""
    if not min(grid_s, max_gap_s, syslog_window_s) > 0:
        raise ValueError(
            "grid_s, max_gap_s and syslog_window_s must be positive,"
            f" got {grid_s}, {max_gap_s}, {syslog_window_s}"
        )


def build_tables(
    raw: RawLog,
    *,
    grid_s: float = DEFAULT_GRID_S,
    max_gap_s: float = DEFAULT_MAX_GAP_S,
    faults: Sequence[FaultInterval] | None = None,
    syslog_labels: SyslogLabels | None = None,
    speed_per_prop_rate: float | None = None,
    syslog_window_s: float = DEFAULT_SYSLOG_WINDOW_S,
) -> MissionTables:
    """Resample a raw log onto a uniform grid and assemble the ``state`` and ``control`` tables.

    Parameters
    ----------
    raw
        Log read by :func:`pipeline.archive.read_log`.
    grid_s
        Grid step [s].
    max_gap_s
        Longest gap between samples that is interpolated across [s]; grid points in longer gaps are
        NaN and invalid.
    faults
        Fault catalogue; intervals of other missions are ignored.
    syslog_labels
        CRITICAL lines of the log's syslog.
    speed_per_prop_rate
        Propeller advance ratio used for ``u`` when neither speed through water nor a speed command
        is logged [m/s per rad/s]; default the vehicle's (`vehicle_speed_per_prop_rate`).
    syslog_window_s
        Half-width of the ``syslog_critical`` label around each CRITICAL line [s].

    Returns
    -------
    MissionTables
        ``state`` (``STATE_UNITS`` columns) and ``control`` (``CONTROL_UNITS`` columns) on the same
        grid, and metadata: units, sources, missing columns, assumptions, dropped samples, labels.

    Raises
    ------
    ValueError
        If ``grid_s``, ``max_gap_s`` or ``syslog_window_s`` is not positive.
    ArchiveError
        If the required variables do not overlap in time.
    """
    check_grid_settings(grid_s, max_gap_s, syslog_window_s)
    if speed_per_prop_rate is None:
        speed_per_prop_rate = vehicle_speed_per_prop_rate(raw.mission.vehicle)
    time = uniform_grid(raw, grid_s)
    on_grid = {
        name: resample(
            s.time,
            np.unwrap(s.values) if name in _CIRCULAR else s.values,
            time,
            max_gap_s,
            hold=name in _HELD,
        )
        for name, s in raw.series.items()
        if name in _TABLE_INPUTS
    }
    state_cols, state_sources, state_missing, assumptions = _state_columns(
        raw, on_grid, len(time), grid_s, speed_per_prop_rate
    )
    control_cols, control_sources, control_missing = _logged_columns(
        raw, on_grid, CONTROL_MEASURED + CONTROL_COMMANDS, len(time)
    )
    water_cols, water_sources, water_missing = _logged_columns(raw, on_grid, WATER_COLUMNS, len(time))
    state_valid = _all_finite(state_cols, [c for c in state_cols if c not in state_missing], len(time))
    state_cols.update(water_cols)
    state_sources.update(water_sources)
    state_missing += water_missing
    control_valid = _all_finite(
        control_cols, [c for c in CONTROL_MEASURED if c not in control_missing], len(time)
    )
    label_cols, label_meta = _labels(
        time, raw.mission.mission_id, faults or (), syslog_labels, syslog_window_s
    )
    state = pd.DataFrame({"time": time, **state_cols, "valid": state_valid, **label_cols}, copy=False)
    control = pd.DataFrame({"time": time, **control_cols, "valid": control_valid}, copy=False)
    metadata = {
        "mission_id": raw.mission.mission_id,
        "code_version": code_version(),  # of the reader that built them (`pipeline.runner.current_tables`)
        "vehicle": raw.mission.vehicle,
        "vehicle_known": raw.mission.vehicle_known,
        "vehicle_source": raw.mission.vehicle_source,
        "source": {"path": raw.path, "attributes": dict(raw.attrs), **raw.provenance},
        "grid_s": grid_s,
        "max_gap_s": max_gap_s,
        "speed_per_prop_rate": speed_per_prop_rate,
        "time_units": TIME_UNITS,
        "rows": len(time),
        "valid_rows": {"state": int(state_valid.sum()), "control": int(control_valid.sum())},
        "units": {"state": STATE_UNITS, "control": CONTROL_UNITS},
        "sources": {"state": state_sources, "control": control_sources},
        "missing_columns": {"state": state_missing, "control": control_missing},
        "assumptions": assumptions,
        "meanings": COLUMN_MEANINGS,
        "labels": label_meta,
    }
    # A JSON round trip turns tuples into lists now, so read_tables returns an equal dict.
    return MissionTables(state, control, json.loads(json.dumps(metadata)))



"""From a raw log to uniform-grid ``state`` and ``control`` tables, and their Parquet files.

Both log readers hand their series to :func:`assemble_raw_log`, which converts units to SI, drops bad
samples (counting them per variable) and checks the required variables, so both formats obey the same
rules. :func:`build_tables` resamples onto one grid shared by both tables, derives body rates and
labels, and records every assumption in the metadata that :func:`write_tables` stores in the Parquet
schema under ``b"lrauv_fdd"``.

Time sanity rules (every timestamp is seconds since 1970-01-01T00:00:00Z):

* NaN, before 2000-01-01 or from 2100 on, or more than ``MAX_LOG_SPAN_S`` from the median time of the
  whole log: ``bad_time``.
* NaN or infinite value at a good time: ``non_finite_value``.
* The fewest remaining samples are dropped so that times strictly increase (the longest increasing
  subsequence is kept); duplicated times count here too: ``out_of_order``.
"""
from __future__ import annotations

import hashlib
import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from pipeline.archive.discover import FaultInterval, MissionIdentity, SyslogLabels
from pipeline.archive.units import VARIABLES, si_factor
from pipeline.atomic import atomic_path
from pipeline.jit import kernel
from pipeline.errors import ArchiveError

DEFAULT_GRID_S = 0.4
"""Grid step [s]: the LRAUV control cycle (2.5 Hz), the step the reference's simulator used."""
DEFAULT_MAX_GAP_S = 5.0
"""Longest interval between samples that is interpolated across [s]."""
DEFAULT_SPEED_PER_PROP_RATE = 1.0 / 31.4
"""Propeller advance ratio [m/s per rad/s]: Tethys cruises near 1.0 m/s at 31.4 rad/s (300 rpm)."""
DEFAULT_SYSLOG_WINDOW_S = 5.0
"""Half-width of the label around a syslog CRITICAL line [s], as in MBARI's labelling."""

PLAUSIBLE_TIME_S = (946_684_800.0, 4_102_444_800.0)
"""Timestamps outside [2000-01-01, 2100-01-01) are bogus (0, 1970, far future) [s since 1970]."""
MAX_LOG_SPAN_S = 10 * 86_400.0
"""A log file covers hours to a few days; a time further than this from its median is bogus [s]."""

METADATA_KEY = b"lrauv_fdd"
TIME_UNITS = "seconds since 1970-01-01T00:00:00Z"

STATE_UNITS: dict[str, str] = {
    "time": "s", "u": "m/s", "p": "rad/s", "q": "rad/s", "r": "rad/s", "z": "m", "depth_rate": "m/s",
    "phi": "rad", "theta": "rad", "psi": "rad",
    "valid": "bool", "fault": "bool", "fault_kind": "text", "syslog_critical": "bool",
}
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
_TABLE_INPUTS = frozenset(_STATE_INPUTS + CONTROL_MEASURED + CONTROL_COMMANDS)
_HELD = frozenset({"vertical_mode"})  # integer modes: the last value holds until the next
_CIRCULAR = frozenset({"heading"})  # unwrapped before interpolation so ±π crossings stay smooth

CONVENTIONS = {
    "time": f"{TIME_UNITS} (UTC)",
    "z": "depth, positive down",
    "depth_rate": "positive descending",
    "phi, theta, psi": "roll, pitch (positive nose up), heading, as the LRAUV logs them",
    "p, q, r": "body angular rates about x forward, y starboard, z down (SNAME)",
    "elevator": "positive = nose down (LRAUV convention)",
    "valid": "every measured column of the row is finite; command columns may still be NaN",
}


@dataclass(frozen=True)
class LoggedSeries:
    """One variable as a reader found it: times [s since 1970] and values in the logged ``unit``."""

    source: str
    unit: str
    time_s: np.ndarray
    values: np.ndarray


@dataclass(frozen=True)
class Series:
    """One variable after cleaning: strictly increasing ``time`` [s since 1970], ``values`` in SI."""

    time: np.ndarray
    values: np.ndarray
    source: str
    unit: str


@dataclass(frozen=True)
class RawLog:
    """A log read into canonical variables.

    Attributes
    ----------
    path
        Log file.
    format
        ``"nc4"`` or ``"csv"``.
    mission
        Mission id and vehicle.
    series
        Canonical name (see :data:`pipeline.archive.units.VARIABLES`) to cleaned series in SI.
    attrs
        Global attributes of the log (empty for CSV).
    provenance
        ``sha256``, per-variable ``dropped_samples``, ``ignored_inputs`` and reader-specific entries.
    """

    path: str
    format: str
    mission: MissionIdentity
    series: Mapping[str, Series]
    attrs: Mapping[str, str]
    provenance: Mapping[str, Any]


@dataclass(frozen=True)
class MissionTables:
    """The ``state`` and ``control`` tables of one mission on one grid, with their metadata."""

    state: pd.DataFrame
    control: pd.DataFrame
    metadata: dict[str, Any] = field(default_factory=dict)


def sha256_of(path: str | Path) -> str:
    """Hex SHA-256 checksum of a file."""
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


@kernel
def _longest_increasing_kernel(time: np.ndarray) -> np.ndarray:
    """Patience sort: indices of a longest strictly increasing subsequence, O(n log n), compiled because a
    three-week attitude stream has tens of millions of samples."""
    n = time.shape[0]
    tails = np.empty(n)
    tail_index = np.empty(n, np.int64)
    previous = np.empty(n, np.int64)
    length = 0
    for i in range(n):
        t = time[i]
        lo, hi = 0, length
        while lo < hi:
            mid = (lo + hi) // 2
            if tails[mid] < t:
                lo = mid + 1
            else:
                hi = mid
        tails[lo] = t
        tail_index[lo] = i
        previous[i] = tail_index[lo - 1] if lo > 0 else -1
        if lo == length:
            length += 1
    chain = np.empty(length, np.int64)
    k = tail_index[length - 1] if length else -1
    for j in range(length - 1, -1, -1):
        chain[j] = k
        k = previous[k]
    return chain


def _longest_increasing(time: np.ndarray) -> np.ndarray:
    """Indices of a longest strictly increasing subsequence of ``time``."""
    if np.all(np.diff(time) > 0):
        return np.arange(len(time))
    return _longest_increasing_kernel(np.ascontiguousarray(time, dtype=np.float64))


def clean_series(
    time_s: np.ndarray, values: np.ndarray, reference_s: float
) -> tuple[np.ndarray, np.ndarray, dict[str, int]]:
    """Drop bad samples by the module's time sanity rules.

    Parameters
    ----------
    time_s
        Sample times [s since 1970-01-01T00:00:00Z].
    values
        Sample values [SI].
    reference_s
        Median time of the whole log [s since 1970]; NaN makes every time bad.

    Returns
    -------
    time, values, dropped
        Kept samples with strictly increasing times, and the count dropped per reason.
    """
    low, high = PLAUSIBLE_TIME_S
    with np.errstate(invalid="ignore"):
        good_time = (time_s >= low) & (time_s < high) & (np.abs(time_s - reference_s) <= MAX_LOG_SPAN_S)
    finite = np.isfinite(values)
    kept_time, kept_values = time_s[good_time & finite], values[good_time & finite]
    order = _longest_increasing(kept_time)
    dropped = {
        "bad_time": int(np.count_nonzero(~good_time)),
        "non_finite_value": int(np.count_nonzero(good_time & ~finite)),
        "out_of_order": len(kept_time) - len(order),
    }
    return kept_time[order], kept_values[order], dropped


def _unusable_reason(total: int, dropped: Mapping[str, int], kept: int) -> str:
    """Why a series has fewer than two usable samples, for messages."""
    if total == 0:
        return "no values (all NaN)"
    if dropped["bad_time"] == total:
        return f"all {total} timestamps bad"
    if dropped["bad_time"] + dropped["non_finite_value"] == total:
        return "all values NaN"
    return f"only {kept} usable sample(s) of {total}"


MEDIAN_SAMPLES_PER_SERIES = 100_000
"""Timestamps per series that enter the log's median time: enough for a reference good to minutes, few
enough that a three-week log does not copy all its times at once."""


def shared_array(array: np.ndarray, pool: list[np.ndarray]) -> np.ndarray:
    """An array of ``pool`` equal to ``array`` if there is one, else ``array`` (added to the pool).

    Variables logged together carry equal time axes; sharing one array instead of a copy each keeps a
    long log's memory down.
    """
    for other in pool:
        if other.shape == array.shape and np.array_equal(other, array):
            return other
    pool.append(array)
    return array


def _log_median_time(logged: Mapping[str, LoggedSeries]) -> float:
    """Median of the plausible timestamps of a log (evenly strided per series) [s since 1970]; NaN when
    there are none."""
    times = np.concatenate([s.time_s[:: max(1, len(s.time_s) // MEDIAN_SAMPLES_PER_SERIES)] for s in logged.values()])
    low, high = PLAUSIBLE_TIME_S
    with np.errstate(invalid="ignore"):
        plausible = times[(times >= low) & (times < high)]
    return float(np.median(plausible)) if len(plausible) else float("nan")


def assemble_raw_log(
    path: str | Path,
    log_format: str,
    logged: dict[str, LoggedSeries],
    *,
    attrs: Mapping[str, str],
    mission: MissionIdentity,
    extra_provenance: Mapping[str, Any] | None = None,
) -> RawLog:
    """Convert a reader's series to SI, clean them and check the required variables.

    Parameters
    ----------
    path
        Log file (named in errors, checksummed in the provenance).
    log_format
        ``"nc4"`` or ``"csv"``.
    logged
        Canonical name to the series as found in the log. Consumed: each raw series is removed once it
        is cleaned, so that a long log is not held twice.
    attrs
        Global attributes of the log.
    mission
        Mission identity of the log.
    extra_provenance
        Reader-specific provenance entries.

    Raises
    ------
    ArchiveError
        If a required variable is absent or has fewer than two usable samples, or a unit is unknown
        (for any variable, optional ones included).
    """
    absent = [spec.paths[0] for spec in VARIABLES if spec.required and spec.name not in logged]
    if absent:
        raise ArchiveError(path, f"missing required variable(s): {', '.join(absent)}")
    reference_s = _log_median_time(logged)
    cleaned_times: list[np.ndarray] = []
    series: dict[str, Series] = {}
    dropped: dict[str, dict[str, int]] = {}
    ignored: dict[str, str] = {}
    for spec in VARIABLES:
        raw = logged.pop(spec.name, None)
        if raw is None:
            continue
        values = np.asarray(raw.values, dtype=float)
        if len(values):
            values *= si_factor(raw.unit, spec.quantity, source=path, variable=raw.source)
        time, values, dropped[spec.name] = clean_series(
            np.asarray(raw.time_s, dtype=float), values, reference_s
        )
        time = shared_array(time, cleaned_times)
        if len(time) >= 2:
            series[spec.name] = Series(time, values, raw.source, raw.unit)
            continue
        reason = _unusable_reason(len(raw.values), dropped[spec.name], len(time))
        if spec.required:
            raise ArchiveError(path, f"required variable {raw.source}: {reason}")
        ignored[spec.name] = f"{raw.source}: {reason}"
    provenance = {
        "format": log_format,
        "sha256": sha256_of(path),
        "dropped_samples": dropped,
        "ignored_inputs": ignored,
        **(extra_provenance or {}),
    }
    return RawLog(str(path), log_format, mission, series, dict(attrs), provenance)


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


def _control_columns(
    raw: RawLog, on_grid: Mapping[str, np.ndarray], n: int
) -> tuple[dict[str, np.ndarray], dict[str, str], list[str]]:
    """Control columns (NaN when not logged), their sources and the missing columns."""
    columns: dict[str, np.ndarray] = {}
    sources: dict[str, str] = {}
    missing: list[str] = []
    for name in CONTROL_MEASURED + CONTROL_COMMANDS:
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
    speed_per_prop_rate: float = DEFAULT_SPEED_PER_PROP_RATE,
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
        is logged [m/s per rad/s].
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
    control_cols, control_sources, control_missing = _control_columns(raw, on_grid, len(time))
    state_valid = _all_finite(state_cols, [c for c in state_cols if c not in state_missing], len(time))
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
        "conventions": CONVENTIONS,
        "labels": label_meta,
    }
    # A JSON round trip turns tuples into lists now, so read_tables returns an equal dict.
    return MissionTables(state, control, json.loads(json.dumps(metadata)))


def table_paths(out_dir: str | Path, mission_id: str) -> tuple[Path, Path]:
    """``<out_dir>/<mission>.state.parquet`` and ``<out_dir>/<mission>.control.parquet``."""
    out_dir = Path(out_dir)
    return out_dir / f"{mission_id}.state.parquet", out_dir / f"{mission_id}.control.parquet"


def _write_parquet(frame: pd.DataFrame, metadata: Mapping[str, Any], path: Path) -> None:
    """Write a table with the mission metadata as JSON under :data:`METADATA_KEY`."""
    table = pa.Table.from_pandas(frame, preserve_index=False)
    schema_metadata = {**(table.schema.metadata or {}), METADATA_KEY: json.dumps(metadata).encode()}
    pq.write_table(table.replace_schema_metadata(schema_metadata), path)


def write_tables(tables: MissionTables, out_dir: str | Path) -> tuple[Path, Path]:
    """Write both tables of a mission atomically.

    Parameters
    ----------
    tables
        Tables from :func:`build_tables`.
    out_dir
        Output folder, created if needed.

    Returns
    -------
    state_path, control_path
        ``<out_dir>/<mission>.state.parquet`` and ``<out_dir>/<mission>.control.parquet``.
    """
    state_path, control_path = table_paths(out_dir, tables.metadata["mission_id"])
    with atomic_path(state_path) as state_tmp, atomic_path(control_path) as control_tmp:
        _write_parquet(tables.state, tables.metadata, state_tmp)
        _write_parquet(tables.control, tables.metadata, control_tmp)
    return state_path, control_path


def _read_parquet(path: Path) -> tuple[pd.DataFrame, dict[str, Any]]:
    """One table and its mission metadata."""
    try:
        table = pq.read_table(path)
    except (OSError, pa.ArrowException) as error:
        raise ArchiveError(path, f"cannot read Parquet table: {error}") from None
    encoded = (table.schema.metadata or {}).get(METADATA_KEY)
    if encoded is None:
        raise ArchiveError(path, f"no {METADATA_KEY.decode()} metadata: not written by write_tables")
    return table.to_pandas(), json.loads(encoded)


def read_tables(state_path: str | Path, control_path: str | Path) -> MissionTables:
    """Read the tables written by :func:`write_tables`, metadata included.

    Raises
    ------
    ArchiveError
        If a file cannot be read, lacks the metadata, or the two files describe different missions.
    """
    state, state_meta = _read_parquet(Path(state_path))
    control, control_meta = _read_parquet(Path(control_path))
    if state_meta != control_meta:
        raise ArchiveError(control_path, f"metadata differ from {state_path}: not the same mission")
    return MissionTables(state, control, state_meta)

"""A log read into canonical variables in SI, with its bad samples dropped and counted.

Both log readers hand their series to :func:`assemble_raw_log`, which converts units to SI, drops bad
samples (counting them per variable) and checks the required variables, so both formats obey the same
rules.

Time sanity rules (every timestamp is seconds since 1970-01-01T00:00:00Z):

* NaN, before 2000-01-01 or from 2100 on, or more than ``MAX_LOG_SPAN_S`` from the median time of the
  whole log: ``bad_time``.
* NaN or infinite value at a good time: ``non_finite_value``.
* The fewest remaining samples are dropped so that times strictly increase (the longest increasing
  subsequence is kept); duplicated times count here too: ``out_of_order``. When more than
  ``max_out_of_order_fraction`` of a series would go (``configs/physical_ranges.yaml``), time runs backwards:
  the log is refused, saying so.

Value rules (`pipeline.archive.ranges`): a sample outside its variable's physical range is masked and counted
(``provenance["out_of_range_samples"]``); a series mostly outside, or an angle spanning more than its kind can, is refused.
"""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from pipeline.archive.discover import MissionIdentity, sha256_of
from pipeline.archive.ranges import PhysicalRanges, RangeSpec, check_span, load_physical_ranges, mask_out_of_range, variable_range
from pipeline.archive.units import VARIABLES, si_factor
from pipeline.errors import ArchiveError
from pipeline.jit import kernel
from pipeline.vehicle.coefficients import VehicleCoefficients
from pipeline.vehicle.config import shipped_vehicle

PLAUSIBLE_TIME_S = (946_684_800.0, 4_102_444_800.0)
"""Timestamps outside [2000-01-01, 2100-01-01) are bogus (0, 1970, far future) [s since 1970]."""
MAX_LOG_SPAN_S = 10 * 86_400.0
"""A log file covers hours to a few days; a time further than this from its median is bogus [s]."""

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


def _check_time_order(path: str | Path, variable: str, dropped: Mapping[str, int], kept: int,
                      max_fraction: float) -> None:
    """Refuse a series whose timestamps mostly run backwards (more than ``max_fraction`` out of order)."""
    ordered = kept + dropped["out_of_order"]
    if ordered and dropped["out_of_order"] > max_fraction * ordered:
        raise ArchiveError(path, f"{variable}: time decreases: {dropped['out_of_order']} of {ordered} samples "
                                 "are out of order (the clock runs backwards)")


def _screen(path: str | Path, raw: LoggedSeries, unit: str, values: np.ndarray, ranges: PhysicalRanges,
            spec: RangeSpec, coefficients: VehicleCoefficients) -> tuple[np.ndarray, int]:
    """Mask of the samples inside the variable's physical range and the count outside (see `pipeline.archive.ranges`)."""
    low, high = variable_range(spec, coefficients)
    keep, outside = mask_out_of_range(values, low, high, ranges.screening.max_outlier_fraction, source=path,
                                      variable=raw.source, unit=unit, logged_unit=raw.unit)
    check_span(values[keep], spec.max_span, source=path, variable=raw.source, unit=unit, logged_unit=raw.unit)
    return keep, outside


def assemble_raw_log(
    path: str | Path,
    log_format: str,
    logged: dict[str, LoggedSeries],
    *,
    attrs: Mapping[str, str],
    mission: MissionIdentity,
    extra_provenance: Mapping[str, Any] | None = None,
    sha256: str | None = None,
    ranges: PhysicalRanges | None = None,
) -> RawLog:
    """Convert a reader's series to SI, clean and screen them, and check the required variables.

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
    sha256
        The file's checksum when the caller has it already (else it is computed here).
    ranges
        Physical ranges (default ``configs/physical_ranges.yaml``), vehicle bounds from the shipped file of
        ``mission.vehicle``.

    Raises
    ------
    ArchiveError
        If a required variable is absent or has fewer than two usable samples, or a unit is unknown
        (for any variable, optional ones included), time runs backwards, or a series is out of its
        physical range (`pipeline.archive.ranges`).
    """
    absent = [spec.paths[0] for spec in VARIABLES if spec.required and spec.name not in logged]
    if absent:
        raise ArchiveError(path, f"missing required variable(s): {', '.join(absent)}")
    reference_s = _log_median_time(logged)
    ranges = ranges or load_physical_ranges()
    coefficients = shipped_vehicle(mission.vehicle).coefficients
    cleaned_times: list[np.ndarray] = []
    series: dict[str, Series] = {}
    dropped: dict[str, dict[str, int]] = {}
    out_of_range: dict[str, int] = {}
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
        _check_time_order(path, raw.source, dropped[spec.name], len(values), ranges.screening.max_out_of_order_fraction)
        if spec.name in ranges.ranges and len(values):
            keep, out_of_range[spec.name] = _screen(path, raw, spec.quantity.value, values,
                                                               ranges, ranges.ranges[spec.name], coefficients)
            time, values = time[keep], values[keep]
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
        "sha256": sha256 or sha256_of(path),
        "dropped_samples": dropped,
        "out_of_range_samples": out_of_range,
        "ignored_inputs": ignored,
        **(extra_provenance or {}),
    }
    return RawLog(str(path), log_format, mission, series, dict(attrs), provenance)



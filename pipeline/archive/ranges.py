"""Physical range screening of logged series: isolated outliers masked and counted, a series outside its
range refused (``configs/physical_ranges.yaml``, each range with its source).

The ranges are in SI and applied after unit conversion, so a series in another unit than it claims (pitch in
degrees labelled ``radian``) is caught here: most of its samples fall outside, or it spans more than an
angle of its kind can.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import Mapping

import numpy as np

from pipeline.errors import ArchiveError, ConfigError
from pipeline.package import config_path
from pipeline.vehicle.coefficients import VehicleCoefficients
from pipeline.yaml_file import read_yaml_mapping, typed_section


@dataclass(frozen=True)
class Screening:
    """Thresholds of the screening [-]: see ``configs/physical_ranges.yaml``."""

    max_outlier_fraction: float
    max_out_of_order_fraction: float


@dataclass(frozen=True)
class RangeSpec:
    """One variable's physical range as configured: fixed bounds, or bounds from the vehicle file."""

    unit: str
    source: str
    min: float = -math.inf
    max: float = math.inf
    symmetric_limit: str = ""
    vehicle_min: str = ""
    vehicle_max: str = ""
    margin: float = 0.0
    max_span: float = math.inf


@dataclass(frozen=True)
class PhysicalRanges:
    """The screening thresholds and the range of every screened variable (canonical names)."""

    screening: Screening
    ranges: Mapping[str, RangeSpec]
    path: Path


def default_ranges_path() -> Path:
    """The shipped ``configs/physical_ranges.yaml``."""
    return config_path("physical_ranges.yaml")


def load_physical_ranges(path: str | Path | None = None) -> PhysicalRanges:
    """Read ``configs/physical_ranges.yaml`` (or ``path``).

    Raises
    ------
    ConfigError
        One line naming the file and the key that is missing, unknown or mistyped.
    """
    path = Path(path) if path is not None else default_ranges_path()
    data = read_yaml_mapping(path)
    entries = data.get("ranges")
    if not isinstance(entries, dict):
        raise ConfigError(path, "ranges: missing section")
    ranges = {str(name): typed_section(entries, name, RangeSpec, path) for name in entries}
    return PhysicalRanges(typed_section(data, "screening", Screening, path), MappingProxyType(ranges), path)


def variable_range(spec: RangeSpec, coefficients: VehicleCoefficients) -> tuple[float, float]:
    """Lower and upper bound of a variable [SI]: fixed, or the vehicle's coefficients widened by the margin."""
    if spec.symmetric_limit:
        limit = float(getattr(coefficients, spec.symmetric_limit))
        return -limit - spec.margin, limit + spec.margin
    low = float(getattr(coefficients, spec.vehicle_min)) if spec.vehicle_min else spec.min
    high = float(getattr(coefficients, spec.vehicle_max)) if spec.vehicle_max else spec.max
    return low - spec.margin, high + spec.margin


def mask_out_of_range(values: np.ndarray, low: float, high: float, max_outlier_fraction: float, *,
                      source: str | Path, variable: str, unit: str, logged_unit: str) -> tuple[np.ndarray, int]:
    """Samples within ``[low, high]`` and how many were outside.

    Parameters
    ----------
    values
        Finite samples [SI].
    low, high
        Physical range [SI].
    max_outlier_fraction
        Largest fraction of samples that may be outside and be masked as isolated outliers [-].
    source, variable, unit, logged_unit
        Log file, variable as logged, SI unit and logged unit, for the error.

    Returns
    -------
    keep, outside
        Boolean mask of the samples kept, and the count outside the range.

    Raises
    ------
    ArchiveError
        If more than ``max_outlier_fraction`` of the samples are outside: the whole series is out of range.
    """
    keep = (values >= low) & (values <= high)
    outside = int(np.count_nonzero(~keep))
    if outside > max_outlier_fraction * len(values):
        raise ArchiveError(source, f"{variable}: {outside} of {len(values)} samples outside the physical range "
                                   f"[{low:.6g}, {high:.6g}] {unit} (the series spans {values.min():.6g} to "
                                   f"{values.max():.6g} {unit} as logged in {logged_unit!r}: wrong unit or broken sensor)")
    return keep, outside


def check_span(values: np.ndarray, max_span: float, *, source: str | Path, variable: str, unit: str,
               logged_unit: str) -> None:
    """Refuse a series whose range (max − min) exceeds ``max_span`` [SI], e.g. a pitch spanning more than π
    [rad] is not in radians.

    Raises
    ------
    ArchiveError
        Naming the file, the variable and the span.
    """
    span = float(values.max() - values.min()) if len(values) else 0.0
    if span > max_span:
        raise ArchiveError(source, f"{variable}: values span {values.min():.6g} to {values.max():.6g} {unit}, more "
                                   f"than {max_span:.6g} {unit}: not in {unit} (logged as {logged_unit!r})")

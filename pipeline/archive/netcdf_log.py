"""Reader and writer of the NetCDF4 (``.nc4``) layout that LRAUV's ``unserialize`` produces.

Layout: the root group holds the universal variables (``depth``, ``platform_pitch_angle``, ...), one
group per software component holds the others (``ElevatorServo/platform_elevator_angle``, ...). Each
variable ``X`` has its own unlimited dimension and coordinate ``X_time`` in the same group, in
``seconds since 1970-01-01 00:00:00Z``, and a ``units`` attribute. The variables read are listed in
:data:`pipeline.archive.units.VARIABLES`.
"""
from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import replace
from pathlib import Path
from types import MappingProxyType

import netCDF4
import numpy as np

from pipeline.archive.discover import mission_identity
from pipeline.archive.raw_log import LoggedSeries, RawLog, assemble_raw_log, shared_array
from pipeline.atomic import atomic_path
from pipeline.archive.units import VARIABLES, time_scale_and_offset
from pipeline.errors import ArchiveError

TIME_UNITS = "seconds since 1970-01-01 00:00:00Z"
#: File signatures of HDF5 (NetCDF4) and of classic NetCDF.
SIGNATURES = (b"\x89HDF\r\n\x1a\n", b"CDF\x01", b"CDF\x02", b"CDF\x05")
_VARIABLE_PATH = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*/)*[A-Za-z_][A-Za-z0-9_]*$")


def is_netcdf(head: bytes) -> bool:
    """Whether the first bytes of a file are a NetCDF (or HDF5) signature."""
    return head.startswith(SIGNATURES)


def _lookup(dataset: netCDF4.Dataset, path: str) -> tuple[netCDF4.Group, netCDF4.Variable] | None:
    """The group and variable at ``Group/.../name``, or None."""
    *groups, name = path.split("/")
    group = dataset
    for group_name in groups:
        group = group.groups.get(group_name)
        if group is None:
            return None
    variable = group.variables.get(name)
    return None if variable is None else (group, variable)


def _first_present(
    dataset: netCDF4.Dataset, paths: tuple[str, ...]
) -> tuple[str, netCDF4.Group, netCDF4.Variable] | None:
    """The first of ``paths`` present in the file, with its group and variable."""
    for path in paths:
        found = _lookup(dataset, path)
        if found is not None:
            return (path, *found)
    return None


def _time_coordinate(group: netCDF4.Group, dimension: str) -> netCDF4.Variable | None:
    """The coordinate variable of ``dimension``, in ``group`` or the group that defines it."""
    while group is not None:
        if dimension in group.variables:
            return group.variables[dimension]
        group = group.parent
    return None


def _as_float(variable: netCDF4.Variable) -> np.ndarray:
    """Values of a variable as float, fill values as NaN."""
    return np.ma.filled(np.ma.asarray(variable[:], dtype=float), np.nan)


def _logged_series(
    path: Path, group: netCDF4.Group, variable: netCDF4.Variable, name: str
) -> LoggedSeries:
    """Read one variable and its time coordinate, times converted to seconds since 1970."""
    if len(variable.dimensions) != 1:
        raise ArchiveError(path, f"{name} has dimensions {variable.dimensions}, expected one time axis")
    time_variable = _time_coordinate(group, variable.dimensions[0])
    if time_variable is None:
        raise ArchiveError(path, f"{name} has no time coordinate {variable.dimensions[0]}")
    scale, offset = time_scale_and_offset(
        getattr(time_variable, "units", ""), source=path, variable=time_variable.name
    )
    try:
        time_s, values = _as_float(time_variable) * scale + offset, _as_float(variable)
    except (TypeError, ValueError):
        raise ArchiveError(path, f"{name} is not numeric") from None
    return LoggedSeries(name, str(getattr(variable, "units", "")), time_s, values)


def read_nc4(path: str | Path, *, vehicle: str | None = None, sha256: str | None = None) -> RawLog:
    """Read an LRAUV ``.nc4`` log.

    Parameters
    ----------
    path
        Log file.
    vehicle
        Vehicle name used only when neither the archive path nor the ``vehicle`` attribute names one.
    sha256
        The file's checksum when the caller has it already (else it is computed).

    Returns
    -------
    RawLog
        Canonical series in SI with dropped-sample counts; global attributes as strings.

    Raises
    ------
    ArchiveError
        If the file is not readable NetCDF (empty, truncated, corrupt), a variable lacks its time
        coordinate, a unit is unknown, or a required variable is missing or unusable.
    """
    path = Path(path)
    logged: dict[str, LoggedSeries] = {}
    times: list[np.ndarray] = []
    try:
        with netCDF4.Dataset(path) as dataset:
            attrs = {name: str(dataset.getncattr(name)) for name in dataset.ncattrs()}
            for spec in VARIABLES:
                found = _first_present(dataset, spec.paths)
                if found is not None:
                    source, group, variable = found
                    series = _logged_series(path, group, variable, source)
                    logged[spec.name] = replace(series, time_s=shared_array(series.time_s, times))
    except (OSError, RuntimeError) as error:
        raise ArchiveError(path, f"cannot read as NetCDF (truncated or corrupt?): {error}") from None
    mission = mission_identity(path, attrs.get("vehicle"), vehicle)
    return assemble_raw_log(path, "nc4", logged, attrs=attrs, mission=mission, sha256=sha256)


def write_lrauv_nc4(
    path: str | Path,
    variables: Mapping[str, tuple[np.ndarray, np.ndarray, str]],
    *,
    attrs: Mapping[str, str] = MappingProxyType({}),
) -> None:
    """Write series in the LRAUV ``.nc4`` layout, atomically.

    Parameters
    ----------
    path
        Output file; replaced only once it is completely written.
    variables
        ``"depth"`` (root group) or ``"ElevatorServo/platform_elevator_angle"`` style path to
        ``(time_s, values, units)``: times [s since 1970-01-01T00:00:00Z], values in ``units``.
        Integer values are stored as 64-bit integers, all others as doubles.
    attrs
        Global attributes (e.g. ``{"vehicle": "tethys"}``).

    Raises
    ------
    ValueError
        If a path is not ``[Group/]name`` or a series' time and values are not 1-D of equal length.
    """
    for key, (time_s, values, _) in variables.items():
        if not _VARIABLE_PATH.match(key):
            raise ValueError(f"{key!r} is not a [Group/]name variable path")
        if np.ndim(time_s) != 1 or np.shape(time_s) != np.shape(values):
            raise ValueError(f"{key}: time and values must be 1-D arrays of equal length")
    with atomic_path(path) as temporary:
        with netCDF4.Dataset(temporary, "w", format="NETCDF4") as dataset:
            for name, value in attrs.items():
                dataset.setncattr(name, value)
            for key, (time_s, values, units) in variables.items():
                *groups, name = key.split("/")
                group = dataset
                for group_name in groups:
                    group = group.groups.get(group_name) or group.createGroup(group_name)
                axis = f"{name}_time"
                group.createDimension(axis, None)
                time_variable = group.createVariable(axis, "f8", (axis,))
                time_variable.units = TIME_UNITS
                values = np.asarray(values)
                variable = group.createVariable(
                    name, "i8" if values.dtype.kind in "iu" else "f8", (axis,)
                )
                variable.units = units
                time_variable[:] = np.asarray(time_s, dtype=float)
                variable[:] = values

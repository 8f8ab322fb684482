"""Canonical log variables, their physical quantities, and conversion of logged units to SI.

Every variable the archive stage reads from an LRAUV log has one canonical name (``pitch``,
``elevator``, ...), one physical quantity and therefore one SI unit. Logged units are converted once,
here, by a multiplicative factor; a unit that is not listed for the variable's quantity is an
:class:`~pipeline.errors.ArchiveError`, never a guess.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass
from datetime import datetime, timezone
from enum import Enum
from pathlib import Path

from pipeline.errors import ArchiveError


class Quantity(Enum):
    """Physical quantity of a logged variable; the value is its SI unit as written in table metadata."""

    ANGLE = "rad"
    LENGTH = "m"
    SPEED = "m/s"
    ANGULAR_RATE = "rad/s"
    VOLUME = "m3"
    DIMENSIONLESS = "1"
    TEMPERATURE = "degC"  # sea-water temperature stays in Celsius, the unit of the equation of state
    SALINITY = "1e-3"  # practical salinity (PSS-78), the CF unit of sea_water_salinity


_DEGREE = math.pi / 180.0
_RPM = 2.0 * math.pi / 60.0
_CUBIC_CENTIMETRE = 1e-6

#: Accepted spellings (compared lower-case, inner whitespace collapsed) and their factor to SI.
UNIT_FACTORS: dict[Quantity, dict[str, float]] = {
    Quantity.ANGLE: {
        **dict.fromkeys(("rad", "radian", "radians"), 1.0),
        **dict.fromkeys(
            ("deg", "degree", "degrees", "arcdeg", "arcdegree", "arcdegrees",
             "degrees_north", "degrees_east", "degree_north", "degree_east"),
            _DEGREE,
        ),
    },
    Quantity.LENGTH: {
        **dict.fromkeys(("m", "meter", "meters", "metre", "metres"), 1.0),
        **dict.fromkeys(("cm", "centimeter", "centimeters", "centimetre", "centimetres"), 0.01),
    },
    Quantity.SPEED: {
        **dict.fromkeys(("m/s", "m s-1", "m.s-1", "meter/second", "meters/second", "metre/second"), 1.0),
        **dict.fromkeys(("cm/s", "cm s-1"), 0.01),
    },
    Quantity.ANGULAR_RATE: {
        **dict.fromkeys(
            ("rad/s", "radian/s", "radians/s", "rad s-1", "radian/second", "radians/second"), 1.0
        ),
        **dict.fromkeys(("deg/s", "degree/s", "degrees/s", "arcdeg/s", "degrees/second"), _DEGREE),
        **dict.fromkeys(("rpm", "rev/min", "revolutions/minute"), _RPM),
    },
    Quantity.VOLUME: {
        **dict.fromkeys(("m3", "m^3", "m**3", "cubic meter", "cubic metre"), 1.0),
        **dict.fromkeys(("cc", "ml", "cm3", "cm^3", "cm**3"), _CUBIC_CENTIMETRE),
    },
    # Only Celsius spellings: a temperature in kelvin is an offset, not a factor, away.
    Quantity.TEMPERATURE: dict.fromkeys(
        ("degc", "deg_c", "deg c", "celsius", "degree_celsius", "degrees_celsius", "degree celsius", "°c"), 1.0
    ),
    Quantity.SALINITY: dict.fromkeys(("1e-3", "0.001", "psu", "pss-78", "pss78", "practical salinity"), 1.0),
    # Modes and counters: LRAUV writes no unit, or a placeholder such as "n/a" or "enum".
    Quantity.DIMENSIONLESS: dict.fromkeys(
        ("", "1", "n/a", "na", "none", "count", "enum", "bool", "boolean", "dimensionless"), 1.0
    ),
}


@dataclass(frozen=True)
class VariableSpec:
    """One canonical variable of an LRAUV log.

    Attributes
    ----------
    name
        Canonical name used in :class:`~pipeline.archive.raw_log.RawLog` and the tables.
    quantity
        Physical quantity, which fixes the SI unit.
    paths
        NetCDF4 paths (``Group/variable`` or a root-group name), first match wins.
    required
        A log without this variable cannot be turned into tables.
    """

    name: str
    quantity: Quantity
    paths: tuple[str, ...]
    required: bool = False


#: The variables read from a log; names as MBARI's ``unserialize`` writes them (and as its public
#: readers, auv-python and the STOQS loaders, read them).
VARIABLES: tuple[VariableSpec, ...] = (
    VariableSpec("depth", Quantity.LENGTH, ("depth",), required=True),
    VariableSpec("depth_rate", Quantity.SPEED, ("depth_rate",)),
    VariableSpec("pitch", Quantity.ANGLE, ("platform_pitch_angle",), required=True),
    VariableSpec("roll", Quantity.ANGLE, ("platform_roll_angle",)),
    VariableSpec("heading", Quantity.ANGLE, ("platform_orientation",)),
    VariableSpec("speed", Quantity.SPEED, ("platform_speed_wrt_sea_water",)),
    VariableSpec("latitude", Quantity.ANGLE, ("latitude",)),
    VariableSpec("longitude", Quantity.ANGLE, ("longitude",)),
    VariableSpec(
        "elevator", Quantity.ANGLE, ("ElevatorServo/platform_elevator_angle",), required=True
    ),
    VariableSpec("rudder", Quantity.ANGLE, ("RudderServo/platform_rudder_angle",)),
    VariableSpec(
        "propeller_rate", Quantity.ANGULAR_RATE, ("ThrusterServo/platform_propeller_rotation_rate",)
    ),
    VariableSpec(
        "mass_position", Quantity.LENGTH, ("MassServo/platform_mass_position",), required=True
    ),
    VariableSpec("buoyancy_volume", Quantity.VOLUME, ("BuoyancyServo/platform_buoyancy_position",)),
    VariableSpec("pitch_cmd", Quantity.ANGLE, ("VerticalControl/pitchCmd",)),
    VariableSpec("depth_cmd", Quantity.LENGTH, ("VerticalControl/depthCmd",)),
    VariableSpec(
        "elevator_cmd",
        Quantity.ANGLE,
        ("VerticalControl/elevatorAngleCmd", "VerticalControl/elevatorAngleAction"),
    ),
    VariableSpec(
        "mass_position_cmd",
        Quantity.LENGTH,
        ("VerticalControl/massPositionCmd", "VerticalControl/massPositionAction"),
    ),
    VariableSpec("speed_cmd", Quantity.SPEED, ("SpeedControl/speedCmd",)),
    VariableSpec("vertical_mode", Quantity.DIMENSIONLESS, ("VerticalControl/verticalMode",)),
    # The science CTD: Seabird on later LRAUVs, Neil Brown on early ones (auv-python's LRAUV readers).
    VariableSpec("temperature", Quantity.TEMPERATURE,
                 ("CTD_Seabird/sea_water_temperature", "CTD_NeilBrown/sea_water_temperature")),
    VariableSpec("salinity", Quantity.SALINITY,
                 ("CTD_Seabird/sea_water_salinity", "CTD_NeilBrown/sea_water_salinity")),
)


def normalise_unit(unit: str) -> str:
    """Lower-case a unit string and collapse its whitespace, for table look-up."""
    return " ".join(unit.strip().lower().split())


def si_factor(unit: str, quantity: Quantity, *, source: str | Path, variable: str) -> float:
    """Factor that converts values logged in ``unit`` to the SI unit of ``quantity``.

    Parameters
    ----------
    unit
        Unit as logged (``units`` attribute or the unit part of a CSV cell).
    quantity
        Quantity of the variable.
    source
        Log file, named in the error.
    variable
        Variable name as logged, named in the error.

    Returns
    -------
    float
        Multiply logged values by this to obtain SI values [SI unit / logged unit].

    Raises
    ------
    ArchiveError
        If the unit is not an accepted spelling for the quantity.
    """
    factors = UNIT_FACTORS[quantity]
    try:
        return factors[normalise_unit(unit)]
    except KeyError:
        accepted = ", ".join(sorted(k for k in factors if k)) or "none"
        raise ArchiveError(
            source, f"unknown unit {unit!r} for {variable} (accepted for {quantity.value}: {accepted})"
        ) from None


_TIME_STEPS_S = {
    **dict.fromkeys(("seconds", "second", "secs", "sec", "s"), 1.0),
    **dict.fromkeys(("milliseconds", "millisecond", "ms"), 1e-3),
    **dict.fromkeys(("minutes", "minute", "min"), 60.0),
    **dict.fromkeys(("hours", "hour", "h"), 3600.0),
    **dict.fromkeys(("days", "day", "d"), 86400.0),
}
_SINCE = re.compile(r"^\s*(\w+)\s+since\s+(.+?)\s*$", re.IGNORECASE)


def parse_utc(text: str) -> float:
    """Convert an ISO-8601 time to seconds since 1970-01-01T00:00:00Z.

    A time without an offset is taken as UTC (the convention of CF time units, LRAUV syslogs and the
    fault catalogue); one with an offset is converted to UTC.

    Raises
    ------
    ValueError
        If ``text`` is not ISO-8601.
    """
    # CF units often separate date and time by a space and write "Z" after a space.
    stamp = datetime.fromisoformat(text.strip().replace(" Z", "Z"))
    if stamp.tzinfo is None:
        stamp = stamp.replace(tzinfo=timezone.utc)
    return stamp.timestamp()


def time_scale_and_offset(units: str, *, source: str | Path, variable: str) -> tuple[float, float]:
    """Decode CF-style time units (``"seconds since 1970-01-01 00:00:00Z"``).

    Returns
    -------
    scale, offset
        Epoch time is ``raw * scale + offset`` [s since 1970-01-01T00:00:00Z].

    Raises
    ------
    ArchiveError
        If the units are missing or not ``<step> since <ISO-8601 time>``.
    """
    match = _SINCE.match(units)
    step = _TIME_STEPS_S.get(match.group(1).lower()) if match else None
    if step is None:
        raise ArchiveError(source, f"unknown time units {units!r} for {variable}")
    try:
        offset = parse_utc(match.group(2))
    except ValueError:
        raise ArchiveError(source, f"unknown time origin in {units!r} for {variable}") from None
    return step, offset

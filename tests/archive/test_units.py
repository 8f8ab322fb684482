"""Unit conversion to SI and CF time units."""
from __future__ import annotations

import math

import pytest

from pipeline.archive.units import VARIABLES, Quantity, si_factor, time_scale_and_offset
from pipeline.errors import ArchiveError


@pytest.mark.parametrize(
    "unit, quantity, factor",
    [
        ("radian", Quantity.ANGLE, 1.0),
        ("arcdeg", Quantity.ANGLE, math.pi / 180),
        ("Degrees", Quantity.ANGLE, math.pi / 180),
        ("cm", Quantity.LENGTH, 0.01),
        ("m", Quantity.LENGTH, 1.0),
        ("rpm", Quantity.ANGULAR_RATE, 2 * math.pi / 60),
        ("rad/s", Quantity.ANGULAR_RATE, 1.0),
        ("cc", Quantity.VOLUME, 1e-6),
        ("m^3", Quantity.VOLUME, 1.0),
        ("m/s", Quantity.SPEED, 1.0),
        ("", Quantity.DIMENSIONLESS, 1.0),
    ],
)
def test_si_factors(unit, quantity, factor):
    assert si_factor(unit, quantity, source="log.nc4", variable="x") == pytest.approx(factor, rel=1e-15)


@pytest.mark.parametrize(
    "unit, quantity", [("cc", Quantity.ANGLE), ("furlongs", Quantity.LENGTH), ("", Quantity.ANGLE)]
)
def test_unknown_or_mismatched_unit_is_an_error(unit, quantity):
    with pytest.raises(ArchiveError) as caught:
        si_factor(unit, quantity, source="log.nc4", variable="platform_pitch_angle")
    assert str(caught.value).startswith(f"log.nc4: unknown unit {unit!r} for platform_pitch_angle")


@pytest.mark.parametrize(
    "units, scale, offset",
    [
        ("seconds since 1970-01-01 00:00:00Z", 1.0, 0.0),
        ("seconds since 1970-01-01T00:00:00Z", 1.0, 0.0),
        ("days since 2000-01-01", 86400.0, 946684800.0),
        ("milliseconds since 1970-01-01 01:00:00+01:00", 1e-3, 0.0),
    ],
)
def test_time_units(units, scale, offset):
    assert time_scale_and_offset(units, source="f", variable="t") == (scale, offset)


@pytest.mark.parametrize("units", ["", "seconds", "fortnights since 1970-01-01", "seconds since the dawn"])
def test_bad_time_units(units):
    with pytest.raises(ArchiveError, match="^f: unknown time"):
        time_scale_and_offset(units, source="f", variable="t")


def test_required_variables_are_the_documented_ones():
    required = {spec.name for spec in VARIABLES if spec.required}
    assert required == {"depth", "pitch", "elevator", "mass_position"}

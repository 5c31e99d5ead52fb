"""Unit strings in, SI floats out; SI in, the paper's units out.

Configs are written in the paper's units with explicit unit strings ("30 mm", "2.7 deg", "7975 kg/m^3");
everything inside the package is SI (m, kg, s, rad, N). Parsing and dimension checks are pint's; this module
turns pint's exceptions into one-line :class:`~pdm.core.errors.ConfigError` s and holds the one table of display
units (:data:`DISPLAY`) that reports, tables and messages use.
"""

from __future__ import annotations

import functools
import math

import pint

from .errors import ConfigError

__all__ = ["DIMENSIONS", "DISPLAY", "display", "display_unit", "format_quantity", "parse_quantity", "ureg"]

MAX_TEXT = 200  # characters: a longer "quantity" is refused before pint sees it


@functools.cache
def ureg() -> pint.UnitRegistry:
    return pint.UnitRegistry(autoconvert_offset_to_baseunit=True)


#: Dimension name -> (pint dimensionality string, SI unit used internally, example for messages).
DIMENSIONS = {
    "length": ("[length]", "m", "30 mm"),
    "angle": ("", "rad", "2.7 deg"),
    "density": ("[mass] / [length] ** 3", "kg/m^3", "7975 kg/m^3"),
    "mass": ("[mass]", "kg", "1.6 kg"),
    "time": ("[time]", "s", "6 s"),
    "velocity": ("[length] / [time]", "m/s", "0.1 m/s"),
    "acceleration": ("[length] / [time] ** 2", "m/s^2", "0.4 m/s^2"),
    "damping": ("[mass] / [time]", "N*s/m", "10 N*s/mm"),
    "force": ("[length] * [mass] / [time] ** 2", "N", "1e5 N"),
    "dimensionless": ("", "", "0.6"),
}

#: Dimension name -> (unit shown to people, factor from SI): the paper's units (mm, deg, s).
DISPLAY = {
    "length": ("mm", 1e3),
    "angle": ("deg", 180.0 / math.pi),
    "time": ("s", 1.0),
    "mass": ("kg", 1.0),
    "density": ("kg/m^3", 1.0),
    "velocity": ("mm/s", 1e3),
    "acceleration": ("m/s^2", 1.0),
    "damping": ("N s/mm", 1e-3),
    "force": ("N", 1.0),
    "dimensionless": ("", 1.0),
}

_ANGLE_UNITS = {"radian", "degree", "arcminute", "arcsecond", "turn", "milliradian", "microradian", "gradian"}


def display_unit(dimension: str) -> tuple[str, float]:
    """(unit, factor SI -> display) for a dimension name ('' and 1 for unknown ones)."""
    return DISPLAY.get(dimension, ("", 1.0))


def display(value_si, dimension: str):
    """``value_si`` (scalar or array) in the display unit of ``dimension``."""
    return value_si * display_unit(dimension)[1]


def format_quantity(value_si: float, dimension: str, digits: int = 4) -> str:
    """Human form in the paper's units (mm, deg, s): ``format_quantity(0.03, "length") == "30 mm"``."""
    unit, scale = display_unit(dimension)
    return f"{value_si * scale:.{digits}g} {unit}".strip()


def _percent_hint(q) -> str:
    grade = float(q.to("").magnitude)
    return f" (a {grade * 100:g}% grade is {math.degrees(math.atan(grade)):.3g} deg)"


def parse_quantity(value, dimension: str, field: str) -> float:
    """Parse ``value`` (a unit string, or a plain number for dimensionless fields) to SI.

    Angles need an angle unit: "2.7" could be degrees or radians, and "5 %" is a grade, not an angle (refused with
    the conversion as a hint). Returns a finite Python float in the SI unit of ``DIMENSIONS[dimension]``.
    """
    dim, si, example = DIMENSIONS[dimension]
    if isinstance(value, bool):
        raise ConfigError(field, value, f"must be a quantity like '{example}'")
    if isinstance(value, int | float):
        if dimension != "dimensionless":
            raise ConfigError(field, value, f"needs a unit string like '{example}' (SI is not assumed)")
        out = float(value)
    elif isinstance(value, str):
        if len(value) > MAX_TEXT:
            raise ConfigError(field, value, f"is not a quantity (longer than {MAX_TEXT} characters)")
        try:
            q = ureg().Quantity(value.strip())
        except Exception:
            raise ConfigError(field, value, f"is not a quantity pint can parse (expected e.g. '{example}')") from None
        if not isinstance(q, pint.Quantity):  # a bare number in a string
            q = ureg().Quantity(float(q), "")
        try:
            if dimension == "angle":
                units = {name for name, _ in q.unit_items()}
                if str(q.units) == "percent":
                    raise ConfigError(field, value, "must be an angle, not a grade" + _percent_hint(q))
                if q.dimensionless and (str(q.units) == "dimensionless" or not units <= _ANGLE_UNITS):
                    raise ConfigError(field, value, f"needs an angle unit like '{example}'")
                if not q.check(""):
                    raise ConfigError(field, value, f"must be an angle (e.g. '{example}'), got {q.dimensionality}")
                out = float(q.to("rad").magnitude)
            elif dimension == "dimensionless":
                if not q.dimensionless:
                    raise ConfigError(field, value, f"must be dimensionless, got {q.dimensionality}")
                out = float(q.to("").magnitude)
            else:
                if not q.check(dim):
                    raise ConfigError(
                        field, value, f"has the wrong dimension {q.dimensionality}: expected {dim} (e.g. '{example}')"
                    )
                out = float(q.to(si).magnitude)
        except ConfigError:
            raise
        except Exception:  # pint conversion errors, overflow
            raise ConfigError(field, value, f"is not a usable quantity (expected e.g. '{example}')") from None
    else:
        raise ConfigError(field, value, f"must be a quantity like '{example}'")
    if not math.isfinite(out):
        raise ConfigError(field, value, "must be finite")
    return out

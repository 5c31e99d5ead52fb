"""Unit strings in, SI floats out.

Configs are written in the paper's units with explicit unit strings ("30 mm", "2.7 deg", "7975 kg/m^3");
everything inside the package is SI (m, kg, s, rad, N). Parsing and dimension checks are pint's; this module
only turns pint's exceptions into the one-line errors the CLI prints.
"""

from __future__ import annotations

import functools
import math

import pint

__all__ = ["ConfigError", "format_quantity", "parse_quantity"]


class ConfigError(ValueError):
    """Bad input. ``str(err)`` is one line naming the field, the value and the rule it breaks."""

    def __init__(self, field: str, value, rule: str):
        self.field, self.value, self.rule = field, value, rule
        super().__init__(f"{field}: {value!r}: {rule}")


@functools.cache
def ureg() -> pint.UnitRegistry:
    reg = pint.UnitRegistry(autoconvert_offset_to_baseunit=True)
    return reg


# Dimension name -> (pint dimensionality string, SI unit used internally, example for messages)
DIMENSIONS = {
    "length": ("[length]", "m", "30 mm"),
    "angle": ("", "rad", "2.7 deg"),
    "density": ("[mass] / [length] ** 3", "kg/m^3", "7975 kg/m^3"),
    "mass": ("[mass]", "kg", "1.6 kg"),
    "time": ("[time]", "s", "6 s"),
    "dimensionless": ("", "", "0.6"),
}


def parse_quantity(value, dimension: str, field: str) -> float:
    """Parse ``value`` (a unit string, or a plain number for dimensionless/angle-free fields) to SI.

    Angles given as plain numbers are refused: "2.7" could be degrees or radians, so a unit is required.
    Returns a Python float in the SI unit of ``DIMENSIONS[dimension]``.
    """
    dim, si, example = DIMENSIONS[dimension]
    if isinstance(value, bool):
        raise ConfigError(field, value, f"must be a quantity like '{example}'")
    if isinstance(value, int | float):
        if dimension == "dimensionless":
            out = float(value)
        else:
            raise ConfigError(field, value, f"needs a unit string like '{example}' (SI is not assumed)")
    elif isinstance(value, str):
        try:
            q = ureg().Quantity(value.strip())
        except Exception:
            raise ConfigError(field, value, f"is not a quantity pint can parse (expected e.g. '{example}')") from None
        if not isinstance(q, pint.Quantity):  # a bare number in a string
            q = ureg().Quantity(float(q), "")
        if dimension == "angle":
            if q.dimensionless and str(q.units) == "dimensionless":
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
                    field,
                    value,
                    f"has the wrong dimension {q.dimensionality}: expected {dim} (e.g. '{example}')",
                )
            out = float(q.to(si).magnitude)
    else:
        raise ConfigError(field, value, f"must be a quantity like '{example}'")
    if not math.isfinite(out):
        raise ConfigError(field, value, "must be finite")
    return out


_DISPLAY = {"length": ("mm", 1e3), "angle": ("deg", 180 / math.pi), "time": ("s", 1.0), "mass": ("kg", 1.0)}


def format_quantity(value_si: float, dimension: str, digits: int = 4) -> str:
    """Human form in the paper's units (mm, deg, s)."""
    unit, scale = _DISPLAY.get(dimension, ("", 1.0))
    return f"{value_si * scale:.{digits}g} {unit}".strip()

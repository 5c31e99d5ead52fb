"""Unit strings in, SI floats out; SI in, the paper's units out.

Configs are written in the paper's units with explicit unit strings ("30 mm", "2.7 deg", "7975 kg/m^3");
everything inside the package is SI (m, kg, s, rad, N). This module is the one reader of numbers and quantities
from text (configs, ``--set``, specs and their grid values, CSV headers and cells, ``--target``) and holds the one
table of display units (:data:`DISPLAY`) that reports, tables and messages use.

The grammar of a quantity is strict, because pint's expression parser is not: it multiplies juxtaposed numbers
(``7 975`` -> 6825), drops commas (``2,7`` -> 27) and the unicode minus, and evaluates arithmetic. So the number is
read here and pint sees the unit alone::

    quantity := [sign] decimal [unit]          sign    := '+' | '-' | U+2212 (the minus sign of PDFs)
    decimal  := digits ['.' [digits]] | '.' digits,  then optionally  ('e' | 'E') [sign] digits   (ASCII digits)
    unit     := names joined by spaces, '*', '/', parentheses; numbers only as exponents (m^3, m**3, s^-1)

Everything else is refused with one line and a hint: a decimal comma (``'2,7 deg': decimal comma -- write 2.7
deg``), digit groups (``7 975``, ``7_975``, ``7'975``), thin or non-breaking spaces, non-ASCII digits, arithmetic,
a repeated unit (``deg deg``), an angle that is not a plain angle (``deg^2``, ``deg/s``), a coefficient given an
angle (``0.6 rad``).

The common units (:data:`FAST_UNITS`: mm, m, deg, rad, s, kg, kg/m^3, g/cm^3, ...) are read from a table here, to
the bit what pint reads; pint, the reader of every other unit, is loaded only when one is met.
"""

from __future__ import annotations

import functools
import math
import re
import unicodedata
from typing import TYPE_CHECKING

from .errors import ConfigError

# pint costs ~0.5 s to import and ~1 s to build its registry: loaded only for a unit that is not in FAST_UNITS
if TYPE_CHECKING:
    import pint

__all__ = [
    "DIMENSIONS",
    "DISPLAY",
    "FAST_UNITS",
    "display",
    "display_unit",
    "format_quantity",
    "parse_number",
    "parse_quantity",
    "parse_unit",
    "ureg",
]

MAX_TEXT = 200  # characters: a longer "quantity" is refused before anything parses it


@functools.cache
def ureg() -> pint.UnitRegistry:
    import pint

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
    "inertia": ("[mass] * [length] ** 2", "kg*m^2", "0.002 kg*m^2"),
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
    "inertia": ("kg m^2", 1.0),
    "dimensionless": ("", 1.0),
}

#: The common unit spellings, read without pint: unit text -> (the dimension it is read for, factor to SI). pint's
#: registry costs 1-1.7 s of every process that reads a config on 2 cores (its definitions file parsed, dask and
#: scipy imported behind it), more than the rest of ``pdm-sim run`` with a warm cache. Each factor is the number
#: pint's own conversion multiplies by (its arithmetic, not the textbook value: g/cm^3 is 999.9999999999999), so
#: both paths give the same bits; tests/test_quantities.py checks every entry against pint. A unit not here, or
#: one read for another dimension (a refusal with pint's wording), goes to pint.
FAST_UNITS = {
    "m": ("length", 1.0),
    "mm": ("length", 0.001),
    "cm": ("length", 0.01),
    "um": ("length", 1e-06),
    "km": ("length", 1000.0),
    "deg": ("angle", 0.017453292519943295),
    "degree": ("angle", 0.017453292519943295),
    "degrees": ("angle", 0.017453292519943295),
    "rad": ("angle", 1.0),
    "mrad": ("angle", 0.001),
    "kg/m^3": ("density", 1.0),
    "kg/m**3": ("density", 1.0),
    "g/cm^3": ("density", 999.9999999999999),
    "g/cm**3": ("density", 999.9999999999999),
    "kg": ("mass", 1.0),
    "g": ("mass", 0.001),
    "s": ("time", 1.0),
    "ms": ("time", 0.001),
    "m/s": ("velocity", 1.0),
    "mm/s": ("velocity", 0.001),
    "m/s^2": ("acceleration", 1.0),
    "m/s**2": ("acceleration", 1.0),
    "mm/s^2": ("acceleration", 0.001),
    "N*s/m": ("damping", 1.0),
    "N s/m": ("damping", 1.0),
    "N*s/mm": ("damping", 1000.0),
    "N s/mm": ("damping", 1000.0),
    "N": ("force", 1.0),
    "%": ("dimensionless", 0.01),
}


def _fast_si(number: float, unit: str, dimension: str) -> float | None:
    """``number`` in ``unit`` as SI when the unit is a :data:`FAST_UNITS` spelling of ``dimension`` and the
    result is finite; None sends the text to pint (which reads it, or refuses it with its own message)."""
    hit = FAST_UNITS.get(unit)
    if hit is None or hit[0] != dimension:
        return None
    out = number * hit[1]
    return out if math.isfinite(out) else None


_ANGLE_UNITS = {"radian", "degree", "arcminute", "arcsecond", "turn", "milliradian", "microradian", "gradian"}
_RATIO_UNITS = {"percent", "permille", "ppm"}  # what a coefficient may carry besides nothing

_MINUS = "\u2212"
_NUMBER = re.compile(r"[+\-\u2212]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+\-\u2212]?[0-9]+)?")
_UNIT_TOKEN = re.compile(
    r"(?P<space>[ \t]+)|(?P<name>[A-Za-z_%\u00b5\u03bc\u00b0\u2126]+)|(?P<op>\*\*|[*/^()])|(?P<num>[0-9]+)"
)
_OK_NON_ASCII = {_MINUS, "\u00b5", "\u03bc", "\u00b0", "\u2126"}  # minus, micro (two spellings), degree, ohm
_DASHES = {"\u2010", "\u2011", "\u2012", "\u2013", "\u2014", "\u2015", "\ufe63", "\uff0d"}
_SUPERSCRIPTS = {"\u00b2": "2", "\u00b3": "3", "\u00b9": "1", "\u207b": "-"}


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


def _codepoint(c: str) -> str:
    return f"U+{ord(c):04X}"


def _check_characters(text: str, field: str, raw) -> None:
    """Refuse characters that change or hide the meaning of a number, each with its own hint."""
    for i, c in enumerate(text):
        if c.isascii() or c in _OK_NON_ASCII:
            if c in "\t\n\r\v\f" and not c == "\t":
                raise ConfigError(field, raw, f"control character {c!r} in a quantity")
            continue
        if unicodedata.category(c) == "Nd" or unicodedata.digit(c, None) is not None:
            ascii_form = "".join(
                str(unicodedata.digit(d)) if unicodedata.digit(d, None) is not None else d for d in text
            )
            if c in _SUPERSCRIPTS:
                raise ConfigError(field, raw, f"superscript {c!r} -- write ^{_SUPERSCRIPTS[c]} (e.g. kg/m^3)")
            hint = ascii_form if ascii_form.isascii() else "ASCII digits 0-9"
            raise ConfigError(field, raw, f"non-ASCII digit {c!r} ({_codepoint(c)}) -- write {hint}")
        if c.isspace() or unicodedata.category(c) in ("Zs", "Cf"):
            between_digits = 0 < i < len(text) - 1 and text[i - 1].isdigit() and text[i + 1].isdigit()
            if between_digits:
                raise ConfigError(field, raw, f"digit groups ({_codepoint(c)} space) -- write {_ungroup(text)}")
            raise ConfigError(field, raw, f"thin or non-breaking space ({_codepoint(c)}) -- use a plain space")
        if c in _DASHES:
            raise ConfigError(field, raw, f"{c!r} ({_codepoint(c)}) is not a minus sign -- write -")
        if c in _SUPERSCRIPTS:
            raise ConfigError(field, raw, f"superscript {c!r} -- write ^{_SUPERSCRIPTS[c]} (e.g. kg/m^3)")
        raise ConfigError(field, raw, f"character {c!r} ({_codepoint(c)}) does not belong in a quantity")


_GROUPED = re.compile(r"^([+\-\u2212]?[0-9]{1,3})((?:[ _'\u00a0\u2009\u202f\u2007][0-9]{3})+)(?![0-9])")


def _ungroup(text: str) -> str:
    """``'7 975 kg/m^3'`` -> ``'7975 kg/m^3'`` (for the hint only)."""
    m = _GROUPED.match(text)
    if m is None:
        return "one number without separators"
    rest = text[m.end() :]
    if re.match(r",[0-9]", rest):  # '7 975,5': groups and a decimal comma
        rest = "." + rest[1:]
    return m.group(1) + re.sub(r"[^0-9]", "", m.group(2)) + rest


def _split(text: str, field: str, raw, example: str) -> tuple[float, str]:
    """``'-2.7 deg'`` -> (-2.7, 'deg'): the number read by the grammar above, the unit text left for pint."""
    _check_characters(text, field, raw)
    m = _NUMBER.match(text)
    if m is None:
        low = text.lower().lstrip("+-" + _MINUS)
        if low.startswith(("nan", "inf")):
            raise ConfigError(field, raw, "must be finite")
        raise ConfigError(field, raw, f"is not a quantity: it must start with a number (e.g. '{example}')")
    num, rest = m.group(0), text[m.end() :]
    if re.match(r"[ _'][0-9]", rest):
        if _GROUPED.match(text):
            raise ConfigError(field, raw, f"digit groups -- write {_ungroup(text)}")
        raise ConfigError(field, raw, f"holds more than one number -- write one number and one unit (e.g. '{example}')")
    if rest.startswith(",") and rest[1:2].isdigit():
        after = re.match(r",([0-9]+)", rest).group(1)
        tail = rest[1 + len(after) :]
        if "." in num or "e" in num.lower() or tail.startswith(","):
            if _GROUPED.match(text.replace(",", " ")) and "." not in num:
                raise ConfigError(field, raw, f"digit groups -- write {_ungroup(text.replace(',', ' '))}")
            raise ConfigError(field, raw, f"a comma is not part of a number -- write one number (e.g. '{example}')")
        fixed = f"{num}.{after}{tail}"
        if len(after) == 3 and num.lstrip("+-" + _MINUS) not in ("0", ""):
            raise ConfigError(field, raw, f"decimal comma or digit group -- write {fixed} or {num}{after}{tail}")
        raise ConfigError(field, raw, f"decimal comma -- write {fixed}")
    value = float(num.replace(_MINUS, "-"))
    return value, rest.strip()


def _check_unit_text(unit: str, field: str, raw, example: str) -> None:
    """Numbers only as exponents, no operator first, no repeated unit, nothing pint would silently drop."""
    pos, prev, names = 0, None, []
    while pos < len(unit):
        m = _UNIT_TOKEN.match(unit, pos)
        if m is None:
            c = unit[pos]
            if c in "+-" and prev in ("^", "**") and unit[pos + 1 : pos + 2].isdigit():
                pos += 1  # a negative exponent: s^-1
                continue
            if c in "+-,":
                raise ConfigError(
                    field, raw, f"arithmetic is not a quantity -- write one number and one unit (e.g. '{example}')"
                )
            raise ConfigError(field, raw, f"character {c!r} does not belong in a unit (e.g. '{example}')")
        kind, tok = m.lastgroup, m.group(0)
        pos = m.end()
        if kind == "space":
            continue
        if kind == "num" and prev not in ("^", "**"):
            raise ConfigError(
                field,
                raw,
                f"a number inside the unit (arithmetic?) -- write one number and one unit (e.g. '{example}')",
            )
        if kind == "op" and tok in ("*", "/", "^", "**") and prev is None:
            raise ConfigError(
                field, raw, f"arithmetic is not a quantity -- write one number and one unit (e.g. '{example}')"
            )
        if kind == "name":
            if tok in names:
                raise ConfigError(field, raw, f"repeated unit {tok!r} -- write the unit once")
            names.append(tok)
        prev = tok if kind == "op" else kind
    if unit and not names:
        raise ConfigError(field, raw, f"has no unit name after the number (e.g. '{example}')")


def _units(unit: str, field: str, raw, example: str):
    _check_unit_text(unit, field, raw, example)
    try:
        return ureg().parse_units(unit)
    except Exception:
        raise ConfigError(field, raw, f"is not a quantity pint can parse (expected e.g. '{example}')") from None


def _to_si(q, dimension: str, field: str, raw) -> float:
    """A pint quantity of an already checked unit text -> SI float, with the rules of ``dimension``."""
    dim, si, example = DIMENSIONS[dimension]
    items = dict(q.unit_items())
    angle_like = {n for n in items if n in _ANGLE_UNITS}
    try:
        if dimension == "angle":
            if set(items) == {"percent"}:
                grade = float(q.to("").magnitude)
                hint = f" (a {grade * 100:g}% grade is {math.degrees(math.atan(grade)):.3g} deg)"
                raise ConfigError(field, raw, "must be an angle, not a grade" + hint)
            if not items or not angle_like:
                if q.dimensionless:
                    raise ConfigError(field, raw, f"needs an angle unit like '{example}'")
                raise ConfigError(field, raw, f"must be an angle (e.g. '{example}'), got {q.dimensionality}")
            if len(items) != 1 or next(iter(items.values())) != 1:
                raise ConfigError(field, raw, f"must be a plain angle like '{example}', not {q.units:~}")
            return float(q.to("rad").magnitude)
        if dimension == "dimensionless":
            if angle_like:
                raise ConfigError(field, raw, "is a coefficient (a plain number), not an angle")
            if not q.dimensionless:
                raise ConfigError(field, raw, f"must be dimensionless, got {q.dimensionality}")
            if not set(items) <= _RATIO_UNITS:
                raise ConfigError(field, raw, "must be a plain number or a percentage (e.g. '0.6' or '5 %')")
            return float(q.to("").magnitude)
        if angle_like or set(items) & _RATIO_UNITS:
            raise ConfigError(field, raw, f"must be a plain {dimension} (e.g. '{example}'), not {q.units:~}")
        if not q.check(dim):
            raise ConfigError(
                field, raw, f"has the wrong dimension {q.dimensionality}: expected {dim} (e.g. '{example}')"
            )
        return float(q.to(si).magnitude)
    except ConfigError:
        raise
    except Exception:  # pint conversion errors, overflow
        raise ConfigError(field, raw, f"is not a usable quantity (expected e.g. '{example}')") from None


def parse_number(text, field: str) -> float:
    """A plain number (``'-2.7'``, ``'1e-3'``, ``'−4'``; the grammar above without a unit) -> float.

    For CSV cells, whose unit is in the header. Refuses what :func:`parse_quantity` refuses (decimal commas, digit
    groups, non-ASCII digits, ...) and anything after the number; NaN and infinities are not numbers here.
    """
    if isinstance(text, bool) or not isinstance(text, str | int | float):
        raise ConfigError(field, text, "must be a number")
    if isinstance(text, int | float):
        out = float(text)
    else:
        if len(text) > MAX_TEXT:
            raise ConfigError(field, text, f"is not a number (longer than {MAX_TEXT} characters)")
        s = text.strip()
        out, rest = _split(s, field, text, "2.7")
        if rest:
            raise ConfigError(field, text, "must be a plain number (the unit belongs in the column header)")
    if not math.isfinite(out):
        raise ConfigError(field, text, "must be finite")
    return out


def parse_unit(unit: str, dimension: str, field: str) -> float:
    """The SI value of one ``unit`` (``'mm'`` -> 0.001) for a quantity of ``dimension``: a CSV header's unit.

    The same rules as :func:`parse_quantity` (``'deg^2'`` is not an angle unit, ``'rad'`` not a coefficient's)."""
    if not isinstance(unit, str) or len(unit) > MAX_TEXT:
        raise ConfigError(field, unit, "is not a unit")
    text = unit.strip()
    example = DIMENSIONS[dimension][2]
    _check_characters(text, field, unit)
    if dimension == "dimensionless" and text == "":
        return 1.0
    if _NUMBER.match(text):
        raise ConfigError(field, unit, f"a unit holds no number (e.g. '{example.split(' ', 1)[-1]}')")
    fast = _fast_si(1.0, text, dimension)
    if fast is not None:
        return fast
    q = ureg().Quantity(1.0, _units(text, field, unit, example))
    return _to_si(q, dimension, field, unit)


def parse_quantity(value, dimension: str, field: str) -> float:
    """Parse ``value`` (a unit string, or a plain number for dimensionless fields) to SI.

    The strict grammar of the module docstring: one number, then one unit expression. Angles need an angle unit
    and must be plain angles ("2.7" could be degrees or radians; "5 %" is a grade, refused with the conversion as
    a hint); a coefficient takes no angle. Returns a finite Python float in the SI unit of ``DIMENSIONS[dimension]``.
    """
    _, _, example = DIMENSIONS[dimension]
    if isinstance(value, bool):
        raise ConfigError(field, value, f"must be a quantity like '{example}'")
    if isinstance(value, int | float):
        if dimension != "dimensionless":
            raise ConfigError(field, value, f"needs a unit string like '{example}' (SI is not assumed)")
        out = float(value)
    elif isinstance(value, str):
        if len(value) > MAX_TEXT:
            raise ConfigError(field, value, f"is not a quantity (longer than {MAX_TEXT} characters)")
        number, unit = _split(value.strip(), field, value, example)
        if not math.isfinite(number):
            raise ConfigError(field, value, "must be finite")
        if unit == "":
            if dimension == "angle":
                raise ConfigError(field, value, f"needs an angle unit like '{example}'")
            if dimension != "dimensionless":
                raise ConfigError(field, value, f"needs a unit like '{example}' (SI is not assumed)")
            out = number
        else:
            out = _fast_si(number, unit, dimension)
            if out is None:
                out = _to_si(ureg().Quantity(number, _units(unit, field, value, example)), dimension, field, value)
    else:
        raise ConfigError(field, value, f"must be a quantity like '{example}'")
    if not math.isfinite(out):
        raise ConfigError(field, value, "must be finite")
    return out

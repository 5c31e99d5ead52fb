"""The strict quantity grammar (issue 21 item 1): a number means exactly what a person means, or it is refused.

pint alone multiplies juxtaposed numbers (``7 975`` -> 6825), drops commas (``2,7`` -> 27) and the unicode minus,
evaluates arithmetic; ``core.units`` reads the number itself and gives pint the unit alone. The hypothesis tests
generate numbers in many spellings and assert each is read as the number meant or refused -- never anything else.
"""

from __future__ import annotations

import json
import math
import re
import struct
import subprocess
import sys
from decimal import Decimal

import pytest
from conftest import CONFIGS
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pdm.cli import main
from pdm.core.errors import ConfigError
from pdm.core.units import parse_number, parse_quantity, parse_unit

BASIC = str(CONFIGS / "paper_basic.yaml")
SETTINGS = settings(
    derandomize=True, max_examples=300, deadline=None, database=None, suppress_health_check=[HealthCheck.too_slow]
)

# ---- the issue's table, through the real command line ---------------------------------------------------------

TABLE = [  # (--set, the one line expected on stderr)
    ("platform.slope=\u22122.7 deg", "platform.slope: '\u22122.7 deg': must be in (0, 90) deg"),  # read as -2.7 deg
    ("platform.slope=2,7 deg", "platform.slope: '2,7 deg': decimal comma -- write 2.7 deg"),
    ("object.axle_length=213,5 mm", "object.axle_length: '213,5 mm': decimal comma -- write 213.5 mm"),
    ("object.density=7 975 kg/m^3", "object.density: '7 975 kg/m^3': digit groups -- write 7975 kg/m^3"),
    ("contact.mu_static=0,6", "contact.mu_static: '0,6': decimal comma -- write 0.6"),
    ("contact.mu_static=0.6 rad", "contact.mu_static: '0.6 rad': is a coefficient (a plain number), not an angle"),
    ("contact.mu_static=34 deg", "contact.mu_static: '34 deg': is a coefficient (a plain number), not an angle"),
    ("platform.slope=2.7 deg deg", "platform.slope: '2.7 deg deg': repeated unit 'deg' -- write the unit once"),
    ("platform.slope=2.7 deg^2", "platform.slope: '2.7 deg^2': must be a plain angle like '2.7 deg', not deg ** 2"),
    ("object.r_small=30 mm*2", "a number inside the unit (arithmetic?) -- write one number and one unit"),
    ("object.r_small=15+15 mm", "arithmetic is not a quantity -- write one number and one unit"),
    ("object.r_small=\uff13\uff10 mm", "non-ASCII digit '\uff13' (U+FF13) -- write 30 mm"),
    ("platform.slope=2.7\u00a0deg", "thin or non-breaking space (U+00A0) -- use a plain space"),
    ("object.density=7\u2009975 kg/m^3", "digit groups (U+2009 space) -- write 7975 kg/m^3"),
    ("simulation.substeps=1_000", "simulation.substeps: '1_000': digit groups -- write 1000"),
    ("contact.mu_static=1:30", "contact.mu_static: '1:30': character ':' does not belong in a unit"),
]


@pytest.mark.parametrize(("override", "message"), TABLE, ids=[t[0] for t in TABLE])
def test_issue_table_through_the_cli(override, message, capsys):
    assert main(["run", BASIC, "--json", "--set", override]) == 2
    err = capsys.readouterr()
    assert err.out == ""
    assert message in err.err and err.err.count("\n") == 1 and "Traceback" not in err.err


def test_unicode_minus_is_a_minus_and_plain_spellings_are_read_as_written(capsys):
    for spelling in ("1.8 deg", "1.8deg", "+1.8 deg", "18e-1 deg", "0.018e2 deg", "1.8 \u00b0"):
        assert main(["run", BASIC, "--model", "paper", "--json", "--set", f"platform.slope={spelling}"]) == 0
        out = json.loads(capsys.readouterr().out)
        assert out["params"]["platform.slope"] == pytest.approx(math.radians(1.8), rel=1e-15)
    assert parse_quantity("\u22122.7 deg", "angle", "f") == -parse_quantity("2.7 deg", "angle", "f")


@pytest.mark.slow
def test_real_cli_process_refuses_a_decimal_comma():
    """The real entry point (a separate process), as the issue ran it."""
    r = subprocess.run(
        [sys.executable, "-m", "pdm.cli", "run", BASIC, "--json", "--set", "platform.slope=2,7 deg"],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 2 and r.stdout == ""
    assert r.stderr == "pdm-sim: error: platform.slope: '2,7 deg': decimal comma -- write 2.7 deg\n"


def test_design_target_with_a_decimal_comma(capsys):
    args = ["design", "--base", BASIC, "--free", "object.r_small", "--target", "R=1000,5 mm", "--no-twin"]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert "'1000,5 mm': decimal comma -- write 1000.5 mm" in err and err.count("\n") == 1


def test_spec_grid_value_with_a_decimal_comma(tmp_path, capsys):
    spec = tmp_path / "s.yaml"
    spec.write_text(
        f"base: {BASIC}\nmodel: paper\nmethod: grid\nparameters:\n  platform.slope: {{values: ['1.8 deg', '2,7 deg']}}\n"
    )
    assert main(["sweep", str(spec), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "'2,7 deg': decimal comma -- write 2.7 deg" in err and err.count("\n") == 1
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize(
    ("value", "message"),
    [
        ("1_000", "'1_000': digit groups -- write 1000"),  # YAML 1.1 reads 1000
        ("0x3e8", "'0x3e8'"),  # YAML 1.1 reads 1000 (hexadecimal)
        ("16:40", "'16:40'"),  # YAML 1.1 reads 1000 (base 60)
    ],
)
def test_yaml_file_numbers_are_plain_decimals(value, message, tmp_path, capsys):
    """A number in a YAML file is a plain decimal (YAML 1.2's core schema): YAML 1.1's digit groups, hexadecimal and
    base-60 spellings stay text and the quantity grammar refuses them in one line, as for --set (issue 21)."""
    cfg = tmp_path / "c.yaml"
    cfg.write_text(f"simulation:\n  n_frames: {value}\n")  # every other value from the defaults
    assert main(["run", str(cfg), "--model", "paper", "--json"]) == 2
    out, err = capsys.readouterr()
    assert not out and err.count("\n") == 1 and "simulation.n_frames" in err and message in err, err


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("t [s],x [mm],y [mm]\n0,0,0\n0.1,1,5\n0.2,2,7\n0.3,3,0\n0.4,4,0\n", None),  # fine
        ('t [s],x [mm],y [mm]\n0,0,0\n0.1,"1,5",0\n0.2,2,7\n0.3,3,0\n0.4,4,0\n', "decimal comma -- write 1.5"),
        ("t [s],x [mm],y [mm]\n0,0,0\n0.1,1_500,0\n0.2,2,7\n0.3,3,0\n0.4,4,0\n", "digit groups -- write 1500"),
        ("t [s],x [mm],y [mm]\n0,0,0\n0.1,\uff11,0\n0.2,2,7\n0.3,3,0\n0.4,4,0\n", "non-ASCII digit"),
        ("t [s],x [mm],y [mm],heading [deg^2]\n0,0,0,0\n1,0,0,0\n2,0,0,0\n3,0,0,0\n4,0,0,0\n", "plain angle"),
        ("t [s],x [mm mm],y [mm]\n0,0,0\n1,0,0\n2,0,0\n3,0,0\n4,0,0\n", "repeated unit 'mm'"),
        ("t [s],x [2 mm],y [mm]\n0,0,0\n1,0,0\n2,0,0\n3,0,0\n4,0,0\n", "a unit holds no number"),
    ],
)
def test_csv_header_units_and_cells(tmp_path, text, message):
    from pdm.io.measurements import read_trajectory

    f = tmp_path / "track.csv"
    f.write_text(text, encoding="utf-8")
    if message is None:
        assert read_trajectory(f).xy[1, 0] == pytest.approx(1e-3)
        return
    with pytest.raises(ConfigError) as e:
        read_trajectory(f)
    assert message in str(e.value) and "\n" not in str(e.value)


def test_summary_coefficient_cell_given_an_angle(tmp_path):
    from pdm.io.measurements import read_summary

    f = tmp_path / "s.csv"
    f.write_text("contact.mu_static,t_quarter [s]\n0.6 rad,3.3\n")
    with pytest.raises(ConfigError, match="not an angle"):
        read_summary(f)


# ---- hypothesis: many spellings of one number ------------------------------------------------------------------

UNITS = {"mm": ("length", Decimal("0.001")), "m": ("length", Decimal(1)), "deg": ("angle", None)}
GROUP_SEPARATORS = [" ", "\u2009", "\u202f", "\u00a0", "_", "'", ","]
OTHER_DIGITS = ["\uff10", "\u0660", "\u0966", "\u09e6", "\U0001d7ce"]  # full-width, Arabic-Indic, Devanagari, ...


def _meant(int_part: int, frac: str, exp: int | None, negative: bool, unit: str) -> float:
    """The SI value a person means, computed independently of the parser (Decimal arithmetic)."""
    d = Decimal(f"{int_part}.{frac or '0'}") * (Decimal(10) ** (exp or 0))
    d = -d if negative else d
    dim, factor = UNITS[unit]
    return float(d * factor) if dim == "length" else math.radians(float(d))


@st.composite
def spellings(draw):
    """(text, dimension, meant value or None when the text must be refused)."""
    int_part = draw(st.integers(0, 10**7))
    frac = draw(st.text("0123456789", max_size=4))
    exp = draw(st.none() | st.integers(-5, 5))
    negative = draw(st.booleans())
    unit = draw(st.sampled_from(sorted(UNITS)))
    dim = UNITS[unit][0]
    sign = draw(st.sampled_from(["-", "\u2212"])) if negative else draw(st.sampled_from(["", "+"]))
    mantissa = f"{int_part}" + (f".{frac}" if frac else draw(st.sampled_from(["", "."])))
    exponent = "" if exp is None else draw(st.sampled_from(["e", "E"])) + str(exp)
    space = draw(st.sampled_from([" ", "", "  "]))
    kind = draw(st.sampled_from(["plain", "comma", "groups", "digits", "arith", "repeat", "nbsp", "dash", "suffix"]))
    meant = _meant(int_part, frac, exp, negative, unit)
    if kind == "plain":
        return f"{sign}{mantissa}{exponent}{space}{unit}", dim, meant
    if kind == "comma":  # a decimal comma (with or without a fraction after it)
        return f"{sign}{int_part},{frac or '5'}{exponent}{space}{unit}", dim, None
    if kind == "groups":
        s = f"{int_part + 1000:,}".replace(",", draw(st.sampled_from(GROUP_SEPARATORS)))
        return f"{sign}{s}{space}{unit}", dim, None
    if kind == "digits":  # one ASCII digit replaced by another script's digit of the same value
        text = f"{sign}{mantissa}{exponent}"
        i = draw(st.sampled_from([k for k, c in enumerate(text) if c.isdigit()]))
        zero = draw(st.sampled_from(OTHER_DIGITS))
        return text[:i] + chr(ord(zero) + int(text[i])) + text[i + 1 :] + f"{space}{unit}", dim, None
    if kind == "arith":
        op = draw(st.sampled_from(["*", "+", "-", "/", " * ", " "]))
        other = draw(st.integers(1, 99))
        where = draw(st.booleans())
        text = f"{sign}{mantissa}{op}{other}{space}{unit}" if where else f"{sign}{mantissa} {unit}{op}{other}"
        return text, dim, None
    if kind == "repeat":
        return f"{sign}{mantissa}{exponent} {unit} {unit}", dim, None
    if kind == "nbsp":
        odd = draw(st.sampled_from(["\u00a0", "\u2009", "\u202f"]))
        return f"{sign}{mantissa}{exponent}{odd}{unit}", dim, None
    if kind == "dash":
        dash = draw(st.sampled_from(["\u2013", "\u2014", "\u2010"]))
        return f"{dash}{mantissa}{space}{unit}", dim, None
    junk = draw(st.sampled_from(["!", ",", ";", "=", "2", ")"]))
    return f"{sign}{mantissa}{exponent}{space}{unit}{junk}", dim, None


@SETTINGS
@given(spellings())
@pytest.mark.slow
def test_every_spelling_is_read_as_meant_or_refused(case):
    text, dim, meant = case
    if meant is None:
        with pytest.raises(ConfigError) as e:
            parse_quantity(text, dim, "f")
        assert "\n" not in str(e.value)
        return
    if not math.isfinite(meant):
        with pytest.raises(ConfigError):
            parse_quantity(text, dim, "f")
        return
    assert parse_quantity(text, dim, "f") == pytest.approx(meant, rel=1e-12, abs=1e-300)


_REFERENCE = re.compile(r"([+\-\u2212]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+\-\u2212]?[0-9]+)?) ?(mm|km|m)")
_FACTOR = {"mm": Decimal("0.001"), "m": Decimal(1), "km": Decimal(1000)}
PIECES = ["0", "1", "2", "5", "9", ".", ",", " ", "\u00a0", "\u2009", "-", "\u2212", "+", "e", "mm", "m", "*",
          "/", "deg", "\uff12", "\u0663", "_", "'", "km", "(", ")"]  # fmt: skip


@SETTINGS
@given(st.lists(st.sampled_from(PIECES), min_size=1, max_size=8).map("".join))
@pytest.mark.slow
def test_random_text_is_read_by_the_plain_grammar_or_refused(text):
    """Any text: accepted exactly when it is one plain number and one unit (an independent regex), with the value
    Decimal arithmetic gives; otherwise a one-line ConfigError."""
    m = _REFERENCE.fullmatch(text.strip())
    try:
        got = parse_quantity(text, "length", "f")
    except ConfigError as e:
        assert "\n" not in str(e)
        if m is not None:
            d = Decimal(m.group(1).replace("\u2212", "-"))
            assert not math.isfinite(float(d * _FACTOR[m.group(2)]))
        return
    assert m is not None, f"accepted {text!r} as {got}"
    d = Decimal(m.group(1).replace("\u2212", "-")) * _FACTOR[m.group(2)]
    assert got == pytest.approx(float(d), rel=1e-12, abs=1e-300)


@SETTINGS
@given(st.text(max_size=12))
def test_cells_and_units_never_raise_anything_else(text):
    for call in (lambda: parse_number(text, "c"), lambda: parse_unit(text, "angle", "u")):
        try:
            v = call()
        except ConfigError as e:
            assert "\n" not in str(e)
        else:
            assert math.isfinite(v)


def test_fast_units_read_the_bits_pint_reads():
    """Every unit of the pint-free table (:data:`pdm.core.units.FAST_UNITS`) gives, for the configs' numbers and
    awkward ones, the float pint's conversion gives, to the bit; read for another dimension it is refused with
    pint's path's message; pint stays the reader of everything else."""
    from pdm.core import units

    numbers = [30.0, 37.5, 2.7, 213.0, 1.5, 6.0, 7975.0, 0.1, -0.3, 1e-12, 123456.789, 5e300, 0.0, -0.0]
    for unit, (dim, _factor) in units.FAST_UNITS.items():
        for x in numbers:
            fast = parse_quantity(f"{x!r} {unit}", dim, "f")
            via_pint = units._to_si(units.ureg().Quantity(x, units._units(unit, "f", unit, "")), dim, "f", unit)
            assert struct.pack("<d", fast) == struct.pack("<d", via_pint), (unit, x, fast, via_pint)
        assert parse_unit(unit, dim, "f") == units._to_si(units.ureg().Quantity(1.0, unit), dim, "f", unit)
        other = "length" if dim != "length" else "angle"
        with pytest.raises(ConfigError):
            parse_quantity(f"1 {unit}", other, "f")
    with pytest.raises(ConfigError, match="must be an angle"):
        parse_quantity("30 mm", "angle", "f")
    assert parse_quantity("2 in", "length", "f") == 2 * 0.0254  # not in the table: pint reads it

"""Property tests over every reader of user files (issue 10): config YAML, sweep spec YAML, measurement CSVs and
a results folder's manifest.json. Any generated input gives either a valid object or a ConfigError / UsageError
whose message is one line -- never another exception, never a hang.

Strategies make structurally plausible inputs (real keys with random values, random unit strings, random
nesting, real column headers with random cells) as well as random text. Deterministic (``derandomize``).
"""

from __future__ import annotations

import json
import string
import tempfile
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from pdm.core.config import config_paths
from pdm.core.errors import ConfigError, UsageError
from pdm.core.params import Params, field_info, get
from pdm.core.units import DIMENSIONS
from pdm.io.config import load_config
from pdm.io.measurements import read_summary, read_trajectory
from pdm.io.specs import load_spec
from pdm.io.store import ResultsStore, read_folder
from pdm.sweep.spec import DEFAULT_OUTPUTS, METHODS, PARAM_KEYS, SPEC_KEYS

ROOT = Path(__file__).resolve().parents[1]
BASIC = str(ROOT / "configs" / "paper_basic.yaml")
PATHS = config_paths()

SETTINGS = settings(
    derandomize=True,
    max_examples=200,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
    database=None,
)

UNITS = ["mm", "m", "cm", "in", "deg", "rad", "%", "kg/m^3", "g/cm^3", "s", "ms", "kg", "N", "m/s", "", "parsec",
         "m**1000", "1/0", "mm mm", "degC", "(", "e", "nan", "inf", "°"]  # fmt: skip
NUMBERS = st.one_of(
    st.integers(min_value=-(10**30), max_value=10**30),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0, 1, -1, 1e-300, 1e300, 2**63, 0.5, 30, 213]),
)
QUANTITY = st.builds(
    lambda n, u, sep: f"{n}{sep}{u}", NUMBERS, st.sampled_from(UNITS), st.sampled_from([" ", "", "  "])
)
SCALAR = st.one_of(
    NUMBERS,
    QUANTITY,
    st.booleans(),
    st.none(),
    st.text(max_size=20),
    st.sampled_from(["steel", "wood", "brass", "mjx", "mujoco", "grid", "sobol", ".nan", "~", "0x1F"]),
)
VALUE = st.recursive(SCALAR, lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner, max_size=3), max_leaves=12)  # fmt: skip


def _plausible(path: str):
    """A value near the default of ``path``, written with its SI unit or a common one (often valid)."""
    if path == "object.material":
        return st.sampled_from(["steel", "wood", "brass", "copper", "gold"])
    info = field_info(path)
    default = get(Params(), path)
    if info["static"]:
        if info["kind"] == "str":
            return st.sampled_from([default, "mjx", "mujoco", "pyramidal", "elliptic", "implicitfast", "x"])
        return st.integers(0, 2 * int(default) + 2)
    unit = DIMENSIONS[info["dim"]][1]
    scaled = st.floats(0.8, 1.25).map(lambda f: float(default) * f)
    if info["dim"] == "length":
        return scaled.map(lambda v: f"{v * 1e3:.6g} mm")
    if info["dim"] == "angle":
        return scaled.map(lambda v: f"{v * 57.29577951308232:.6g} deg")
    return st.one_of(scaled.map(lambda v: f"{v:.6g} {unit}".strip()), scaled)


PLAUSIBLE = st.sampled_from(PATHS).flatmap(lambda p: st.tuples(st.just(p), _plausible(p)))


def _config_doc():
    leaf = st.one_of(
        PLAUSIBLE, PLAUSIBLE, st.tuples(st.sampled_from([*PATHS, "object.nope", "bogus.x", "platform"]), VALUE)
    )

    def nest(items):
        doc: dict = {}
        for path, v in items:
            sect, _, key = path.partition(".")
            if key:
                target = doc.setdefault(sect, {})
                if isinstance(target, dict):
                    target[key] = v
            else:
                doc[sect] = v
        return doc

    return st.lists(leaf, min_size=1, max_size=8).map(nest)


def _yaml_text(doc_strategy):
    """YAML text from mappings, plus random edits of it and plain random text."""
    dumped = doc_strategy.map(lambda d: yaml.safe_dump(d, allow_unicode=True))
    mutated = st.tuples(dumped, st.integers(0, 400), st.text(max_size=12)).map(
        lambda t: t[0][: t[1]] + t[2] + t[0][t[1] :]
    )
    nested = st.integers(1, 300).map(lambda n: "object: " + "[" * n + "]" * n + "\n")
    tricky = st.sampled_from(
        ["a: &x 1\nb: *x\n", "object: !!python/object/apply:os.system [ls]\n", "object: {a: 1, a: 2}\n",
         "? [a, b]\n: 1\n", "--- 1\n--- 2\n", "object:\n  r_small: !!binary aGVsbG8=\n", "\t\x00", "%YAML 9.9\n---\n"]
    )  # fmt: skip
    return st.one_of(dumped, dumped, dumped, mutated, nested, tricky, st.text(max_size=200))


def _one_line(e: Exception):
    msg = str(e)
    assert "\n" not in msg and "\r" not in msg and msg.strip(), repr(msg)
    assert len(msg) < 2000, len(msg)


def _check(call):
    try:
        return call()
    except (ConfigError, UsageError) as e:
        _one_line(e)
        return None


def _in_tmp(name: str, data: str | bytes, call):
    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / name
        (p.write_bytes if isinstance(data, bytes) else p.write_text)(data)
        return _check(lambda: call(p))


# ------------------------------------------------------------------------------------------------- configs
@SETTINGS
@given(_yaml_text(_config_doc()))
@pytest.mark.slow
def test_config_reader(text):
    _in_tmp("cfg.yaml", text, load_config)


@SETTINGS
@given(st.binary(max_size=300))
def test_config_reader_bytes(data):
    _in_tmp("cfg.yaml", data, load_config)


@SETTINGS
@given(st.lists(st.one_of(PLAUSIBLE, st.tuples(st.sampled_from(PATHS), SCALAR)), max_size=4))
@pytest.mark.slow
def test_config_overrides(over):
    _check(lambda: load_config(BASIC, [f"{k}={v}" for k, v in over]))


# --------------------------------------------------------------------------------------------- sweep specs
def _plausible_param(path: str):
    v = _plausible(path)
    return st.one_of(
        st.fixed_dictionaries({"values": st.lists(v, min_size=1, max_size=3, unique=True)}),
        st.fixed_dictionaries({"value": v}),
        st.fixed_dictionaries({"min": v, "max": v}, optional={"num": st.integers(1, 4)}),
    )


PLAUSIBLE_PARAMS = st.lists(
    st.sampled_from([p for p in PATHS if p == "object.material" or not field_info(p)["static"]]).flatmap(
        lambda p: st.tuples(st.just(p), _plausible_param(p))
    ),
    min_size=1,
    max_size=3,
).map(dict)


def _param_body():
    return st.one_of(
        st.dictionaries(st.sampled_from((*PARAM_KEYS, "step")), VALUE, max_size=4),
        st.fixed_dictionaries({"values": st.lists(QUANTITY, min_size=1, max_size=4)}),
        st.fixed_dictionaries({"min": QUANTITY, "max": QUANTITY, "num": st.integers(-3, 6) | NUMBERS}),
        VALUE,
    )


def _spec_doc():
    return st.fixed_dictionaries(
        {
            "base": st.sampled_from([BASIC, BASIC, BASIC, "missing.yaml", 3]),
            "parameters": st.one_of(
                PLAUSIBLE_PARAMS,
                PLAUSIBLE_PARAMS,
                st.dictionaries(st.sampled_from([*PATHS, "nope"]), _param_body(), max_size=3),
                VALUE,
            ),
        },
        optional={
            "method": st.sampled_from((*METHODS, "magic")) | VALUE,
            "model": st.sampled_from(["paper", "rolling", "twin", "adams"]),
            "n_samples": st.sampled_from([1, 4, 8, 16, 100]) | NUMBERS | VALUE,
            "seed": NUMBERS | VALUE,
            "chunk_size": NUMBERS,
            "outputs": st.lists(st.sampled_from((*DEFAULT_OUTPUTS, "status", "nope")), max_size=4) | VALUE,
            "sensitivity": st.dictionaries(st.sampled_from(["local", "global", "n_base", "seed", "x"]), VALUE),
            "name": st.text(alphabet=string.ascii_letters + "_-", min_size=1, max_size=10) | VALUE,
            **{k: VALUE for k in ("reference", "description") if k in SPEC_KEYS},
        },
    )


@SETTINGS
@given(_yaml_text(_spec_doc()))
@pytest.mark.slow
def test_spec_reader(text):
    _in_tmp("spec.yaml", text, load_spec)


# ------------------------------------------------------------------------------------------ measurement CSVs
TRACK_HEADERS = ["t", "x", "y", "heading", "weight", "time", "frame", "T"]
SUMMARY_HEADERS = ["platform.slope", "object.r_small", "object.material", "t_quarter", "R_max", "d_rel",
                   "sigma_t_quarter", "sigma_R_max", "run", "simulation.n_frames", "nope"]  # fmt: skip
CELL = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.integers(-5, 10**6).map(str),
    st.sampled_from(["", "nan", "inf", "-", "1e999", "steel", "unobtainium", "0.9 deg", "5 %", "x", '"', "1,2"]),
    st.text(alphabet=string.printable, max_size=6),
)


def _csv_text(headers):
    header = st.lists(
        st.builds(
            lambda h, u: h + (f" [{u}]" if u is not None else ""),
            st.sampled_from(headers),
            st.none() | st.sampled_from(UNITS),
        ),
        min_size=1,
        max_size=5,
    )

    def table(draw_header):
        return st.tuples(st.just(draw_header), st.lists(st.lists(CELL, min_size=len(draw_header), max_size=len(draw_header) + 1), max_size=8))  # fmt: skip

    rows = header.flatmap(table).map(lambda hr: "\n".join([",".join(hr[0]), *(",".join(r) for r in hr[1])]) + "\n")
    increasing = st.integers(5, 20).map(
        lambda n: "t [s],x [mm],y [mm]\n" + "".join(f"{0.1 * i},{i},{2 * i}\n" for i in range(n))
    )
    return st.one_of(rows, increasing, st.text(max_size=200), st.binary(max_size=100))


@SETTINGS
@given(_csv_text(TRACK_HEADERS))
@pytest.mark.slow
def test_trajectory_reader(text):
    _in_tmp("run.csv", text, read_trajectory)


@SETTINGS
@given(_csv_text(SUMMARY_HEADERS))
def test_summary_reader(text):
    _in_tmp("table.csv", text, read_summary)


REFERENCE_HEADERS = ["platform.slope", "object.r_small", "object.material", "R", "R_max", "d_max", "d_rel",
                     "t_quarter", "mass", "a0", "sample", "x", ""]  # fmt: skip


@settings(SETTINGS, max_examples=100)
@given(_csv_text(REFERENCE_HEADERS))
@example("x\x01garbage;;\n\n")
@example("a,b\n1,2\n")
@example("R_max [mm]\n")
def test_reference_reader(text):
    """The paper's reference tables (sweeps/*.csv, and the copy a results folder keeps)."""
    from pdm.io.tables import read_reference

    _in_tmp("ref.csv", text, read_reference)


# ------------------------------------------------------------------------------------------- manifest.json
_FRESH: dict = {}


def _real_manifest() -> dict:
    """The manifest of a real (tiny) finished run, made once."""
    if not _FRESH:
        from pdm.runner import run_sweep

        with tempfile.TemporaryDirectory() as d:
            spec = Path(d) / "s.yaml"
            spec.write_text(
                yaml.safe_dump(
                    {
                        "name": "h",
                        "base": BASIC,
                        "model": "paper",
                        "method": "grid",
                        "outputs": ["R"],
                        "parameters": {"platform.slope": {"values": ["1 deg", "2 deg"]}},
                    }
                )
            )
            run_sweep(spec, out=Path(d) / "o", progress=False)
            _FRESH.update(json.loads((Path(d) / "o" / "manifest.json").read_text()))
    return json.loads(json.dumps(_FRESH))


JSON_VALUE = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=10),
    lambda inner: st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=6), inner, max_size=3),
    max_leaves=10,
)


def _manifest_text():
    def mutate(edits):
        man = _real_manifest()
        for key, value in edits:
            if value is _DELETE:
                man.pop(key, None)
            else:
                man[key] = value
        return json.dumps(man, allow_nan=True)

    keys = st.sampled_from(["format", "n_rows", "n_chunks", "chunk_size", "chunks", "spec_hash", "table_hash",
                            "status", "spec", "base", "extra", "columns", "materials", "base_doc", "units"])  # fmt: skip
    edits = st.lists(st.tuples(keys, JSON_VALUE | st.just(_DELETE)), max_size=3).map(mutate)
    return st.one_of(edits, JSON_VALUE.map(lambda v: json.dumps(v)), st.text(max_size=100), st.binary(max_size=60))


_DELETE = object()


def _open_folder(text):
    with tempfile.TemporaryDirectory() as d:
        folder = Path(d) / "res"
        folder.mkdir()
        p = folder / "manifest.json"
        (p.write_bytes if isinstance(text, bytes) else p.write_text)(text)

        def opened(**changes):
            store, state = ResultsStore.open(folder, {**_real_manifest(), **changes}, resume=True)
            store.close()
            return state

        _check(opened)
        _check(lambda: opened(spec_hash="another spec"))  # the path that compares the two specs field by field
        _check(lambda: read_folder(folder))


@settings(SETTINGS, max_examples=250)
@given(_manifest_text())
@example('{"format": "pdm-sweep/1", "spec": "0"}')
@example('{"format": "pdm-sweep/1", "spec": true, "n_rows": 2, "chunk_size": 2, "n_chunks": 1, "chunks": {}}')
@example('{"format": "pdm-sweep/1", "n_rows": true, "chunk_size": 1, "n_chunks": 1, "chunks": {}, "spec": {}}')
@pytest.mark.slow
def test_manifest_reader(text):
    _open_folder(text)


# Every field of a real manifest replaced by a value of the wrong type, or of the right type but out of range:
# each must be a one-line error or a valid state -- explicit, so the cases that once raised AttributeError /
# TypeError (issue 21: "spec": "0" or true reached spec_differences) are run every time, whatever hypothesis draws.
TYPED_EDITS = [
    *((k, v) for k in ("spec", "base", "base_doc", "materials_table", "extra", "sensitivity", "columns", "files",
                       "checksums", "sensitivity_results", "chunks", "counts")
      for v in ("0", True, 0, 1.5, [1], None)),
    *((k, v) for k in ("n_rows", "n_chunks", "chunk_size") for v in ("3", True, 1.0, -1, 0, 10**9, 10**30, None)),
    *((k, v) for k in ("status", "spec_hash", "table_hash", "name", "model", "spec_file", "base_file", "reference",
                       "spec_dir", "format") for v in (0, True, ["complete"], {"a": 1}, "")),
    ("chunks", {"x": {}}), ("chunks", {"0": "done"}), ("chunks", {"99": {"sha256": "a"}}),
    ("chunks", {"0": {"sha256": 5}}), ("files", {"summary_parquet": "../../etc/passwd"}),
    ("files", {"reference": 3}), ("checksums", {"summary.csv": 7}), ("spec", {"parameters": "x"}),
    ("spec", {"parameters": {"platform.slope": 3}}), ("base", {"x": [1, 2]}), ("status", "done"),
]  # fmt: skip


@pytest.mark.parametrize("key, value", TYPED_EDITS, ids=lambda v: repr(v)[:30])
def test_manifest_reader_typed_fields(key, value):
    man = _real_manifest()
    man[key] = value
    _open_folder(json.dumps(man))

"""The paper's Tables 1-3 from files: the reference CSVs, the shipped table specs and finished results folders,
handed to :mod:`pdm.analysis.compare` for the numbers (``pdm-sim compare``, :func:`compare`)."""

from __future__ import annotations

import re
from collections.abc import Callable, Iterable
from pathlib import Path

import numpy as np

from ..analysis.compare import FIT_MODEL, Comparison, FindingKind, at_common_slope, compare_table, cross_table
from ..core import registry as _registry
from ..core.config import config_paths
from ..core.errors import ConfigError
from ..core.metrics import OUTPUT_DIMENSIONS
from ..core.params import field_info
from ..core.registry import names as model_names
from ..core.units import parse_number, parse_quantity, parse_unit
from .examples import shipped_table_specs
from .files import read_text
from .specs import load_spec
from .store import read_folder

__all__ = ["compare", "read_reference"]

_HEADER = re.compile(r"^\s*(?P<name>[^\[]+?)\s*(\[(?P<unit>[^\]]*)\])?\s*$")
#: Reference columns with a unit -> dimension: the metrics' from the one table (core.metrics), plus the mass.
_DIM = {**{m: OUTPUT_DIMENSIONS[m] for m in ("R", "R_max", "d_max", "t_quarter", "a0")}, "mass": "mass"}


def read_reference(path: str | Path):
    """A reference CSV (the paper's values as printed, units in the header: ``R_max [mm]``, ``d_rel [%]``,
    ``platform.slope [deg]``) -> DataFrame in SI with plain column names (``R_max``, ``platform.slope``)."""
    import io

    import pandas as pd

    try:
        raw = pd.read_csv(io.StringIO(read_text(path, "reference")), dtype=str, keep_default_na=False)
    except (ValueError, pd.errors.ParserError):  # EmptyDataError is a ValueError
        raise ConfigError("reference", str(path), "is not a CSV table with a header line") from None
    if raw.empty:
        raise ConfigError("reference", str(path), "has no rows under its header")
    out = {}
    for col in raw.columns:
        m = _HEADER.match(col)
        if m is None:
            raise ConfigError(f"{path}: {col}", col, "is not a column header like 'R_max [mm]'")
        name, unit = m.group("name").strip(), (m.group("unit") or "").strip()
        if name not in config_paths() and name not in _DIM and name != "d_rel":
            known = [*_DIM, "d_rel", "a parameter path"]
            raise ConfigError(f"{path}: {col}", name, f"is not a reference column (one of {', '.join(known)})")
        vals = raw[col].str.strip()
        try:
            if name == "object.material":
                out[name] = vals.to_numpy(dtype=object)
            elif name in config_paths():
                dim = field_info(name)["dim"]
                if unit:
                    scale = parse_unit(unit, dim, f"{path}: {col}")
                    out[name] = np.array([parse_number(v, f"{path}: {col}") * scale for v in vals])
                else:
                    out[name] = np.array([parse_quantity(parse_number(v, f"{path}: {col}"), dim, name) for v in vals])
            elif unit == "%":
                out[name] = np.array([parse_number(v, f"{path}: {col}") / 100.0 for v in vals])
            elif unit:
                dim = _DIM.get(name)
                if dim is None:
                    raise ConfigError(f"{path}: {col}", unit, "unknown reference quantity")
                scale = parse_unit(unit, dim, f"{path}: {col}")
                out[name] = np.array([parse_number(v, f"{path}: {col}") * scale for v in vals])
            else:
                out[name] = np.array([parse_number(v, f"{path}: {col}") for v in vals])
        except ValueError as e:
            if isinstance(e, ConfigError):
                raise
            raise ConfigError(f"{path}: {col}", "...", "must hold numbers") from None
    return pd.DataFrame(out)


def _result_dirs(paths: Iterable[Path]) -> list[Path]:
    out = []
    for p in paths:
        p = Path(p)
        if (p / "manifest.json").is_file():
            out.append(p)
        elif p.is_dir():
            out += sorted(d for d in p.iterdir() if (d / "manifest.json").is_file())
    return out


def default_models() -> list[str]:
    """The models a comparison evaluates when none are named: paper, rolling, the twin and the penalty model."""
    return list(model_names())


def _table(spec_path: Path, results, models, fit, tol_t, tol_R, extra=()):
    spec = load_spec(spec_path)
    if spec.reference is None:
        raise ConfigError("spec", str(spec_path), "has no reference: (the paper's values) to compare with")
    ref = read_reference(spec.reference)
    return compare_table(
        spec,
        ref,
        lambda overrides: load_spec(spec_path, overrides),
        results,
        models,
        fit,
        tol_t,
        tol_R,
        extra,
    )


def compare(
    paths: Iterable[str | Path] | None = None,
    models: Iterable[str] | None = None,
    fit: bool = True,
    tol_t: float = 0.02,
    tol_R: float = 0.005,
    progress: Callable[[str], None] | None = None,
) -> Comparison:
    """Compare the paper's tables with our models. ``paths``: results folders (a sweep's DIR, or a folder of
    them), sweep specs with a ``reference:``, or nothing (the shipped Tables 1-3). ``models`` are evaluated
    in-process on each table's rows at the stated settings; results folders add their model (and settings) as
    further sources. ``tol_t`` relative, ``tol_R`` in m. ``progress(text)`` is called as each table starts
    (``pdm-sim compare`` shows it on stderr when a table takes more than ~2 s)."""
    paths = [Path(p) for p in (paths or [])]
    specs: list[Path] = [p for p in paths if p.suffix in (".yaml", ".yml")]
    for p in paths:
        if not p.exists():
            raise ConfigError("compare", str(p), "does not exist")
    dirs = _result_dirs([p for p in paths if p not in specs])
    named = {p.resolve() for p in paths}
    results = []
    for d in dirs:
        try:
            folder = read_folder(d)
        except ConfigError:
            if d.resolve() in named:  # a folder the user named: say what is wrong with it
                raise
            continue  # unfinished runs inside a folder of results are not sources
        man = folder.manifest
        results.append((man, folder.summary))
        if man.get("reference"):
            sp = Path(man.get("spec_file") or "")
            if not sp.is_file():
                cand = [s for s in shipped_table_specs() if s.stem == man["name"]]
                sp = cand[0] if cand else None
            if sp is not None and sp.resolve() not in [s.resolve() for s in specs]:
                specs.append(sp)
    if not paths:
        specs = shipped_table_specs()
    if not specs:
        raise ConfigError("compare", ", ".join(map(str, paths)), "holds no paper-table sweep (a spec with reference:)")
    models = list(models) if models is not None else default_models()
    tables = {}
    for sp in specs:
        if progress is not None:
            fits = " and the fits" if fit else ""
            progress(f"compare: {Path(sp).stem}: the {', '.join(models)} models{fits}")
        t = _table(Path(sp), results, models, fit, tol_t, tol_R)
        if t.common_slope is not None and FIT_MODEL in models and "platform.slope" not in t.spec.swept_paths:
            # Re-run the table at the slope its rows point to, beside the stated one.
            first, slope = t.findings, t.common_slope
            over = (f"platform.slope={slope:g} deg",)
            again = tuple((m, over) for m in models if not _registry.get(m).has(_registry.Capability.PAPER_GEOMETRY))
            if progress is not None:
                progress(f"compare: {Path(sp).stem} again at {over[0]}")
            t = _table(Path(sp), results, models, fit, tol_t, tol_R, extra=again)
            common = [f for f in first if f.kind is FindingKind.COMMON_SLOPE]
            t.findings = (
                common + [at_common_slope(t, slope)] + [f for f in t.findings if f.kind is not FindingKind.COMMON_SLOPE]
            )
            t.common_slope = slope
        tables[t.name] = t
    return Comparison(tables, cross_table(tables))

"""Tolerance specs and folders: the file side of :mod:`pdm.sweep.tolerance`.

:func:`load_tolerance_spec` reads a tolerance spec (strict YAML), its base config and the materials table, and
validates it; :func:`tolerance_spec_from_manifest` rebuilds it from a results folder's manifest alone;
:func:`read_tolerance_folder` reads what ``pdm-sim report`` shows of a finished tolerance folder.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path

from ..core.errors import ConfigError
from ..sweep.spec import check_size
from ..sweep.tolerance import ToleranceSpec, build_tolerance_spec, is_tolerance_doc
from .config import load_materials, parse_overrides
from .files import read_yaml
from .specs import memory_budget

__all__ = [
    "TOLERANCE_FILES",
    "is_tolerance_folder",
    "load_tolerance_spec",
    "read_tolerance_folder",
    "tolerance_spec_from_manifest",
]

#: The tolerance stage's products in a results folder (written through :class:`pdm.io.store.ResultsStore`).
TOLERANCE_FILES = (
    "tolerance_stats.csv",
    "tolerance_yield.csv",
    "tolerance_shares.csv",
    "tolerance_halving.csv",
    "tolerance_bands.parquet",
    "tolerance_paths.parquet",
    "tolerance.json",
)


def load_tolerance_spec(spec, overrides=None, tolerance_flags=None) -> ToleranceSpec:
    """Read and validate a tolerance spec (a YAML path); ``overrides`` as ``--set``; ``tolerance_flags`` a mapping
    path -> tolerance (``--tolerance``). Every error is a one-line :class:`~pdm.ConfigError`; the table's size is
    bounded against the memory budget before anything is allocated."""
    source = Path(spec)
    doc = read_yaml(source, "spec", "a YAML mapping (base, tolerances, requirements, ...)")
    root = source.resolve().parent
    if not isinstance(doc, Mapping):
        raise ConfigError("spec", doc, "must be a YAML mapping (base, tolerances, requirements, ...)")
    base_path, base_doc = None, None
    if doc.get("base") is not None:
        if not isinstance(doc["base"], str):
            raise ConfigError("base", doc["base"], "must be a config path (relative to the spec)")
        base_path = (root / doc["base"]).resolve()
        if not base_path.is_file():
            raise ConfigError("base", doc["base"], f"file does not exist ({base_path})")
        base_doc = read_yaml(base_path, "base", "a YAML mapping of sections")
    if not tolerance_flags and not is_tolerance_doc(doc):
        raise ConfigError("spec", str(source), "has no tolerances: block (or give --tolerance PATH=VALUE)")
    out = build_tolerance_spec(
        doc,
        parse_overrides(overrides),
        dict(tolerance_flags or {}),
        root=root,
        base_doc=base_doc,
        base_path=base_path,
        materials=load_materials(base_path.parent if base_path else root),
        source=source,
    )
    check_size(out.sweep, memory_budget())
    return out


def is_tolerance_folder(man: Mapping) -> bool:
    return is_tolerance_doc(man.get("spec") or {})


def tolerance_spec_from_manifest(man: Mapping, results: str | Path) -> ToleranceSpec:
    """The tolerance spec of a results folder, rebuilt from its manifest alone (the spec as run, with the
    ``--tolerance`` flags already merged into its ``tolerances:``)."""
    doc = dict(man.get("spec") or {})
    return build_tolerance_spec(
        doc,
        None,
        None,
        root=Path(man.get("spec_dir") or results),
        base_doc=man.get("base_doc") or None,
        base_path=Path(man["base_file"]) if man.get("base_file") else None,
        materials=man.get("materials_table") or {},
        source=Path(man["spec_file"]) if man.get("spec_file") else None,
    )


def read_tolerance_folder(results: str | Path) -> dict:
    """The tolerance products of a finished folder: DataFrames ``stats``, ``yield``, ``shares``, ``halving``,
    ``bands``, ``paths`` and the ``info`` mapping (``tolerance.json``). A missing product is a one-line error."""
    import pandas as pd

    results = Path(results)
    out = {}
    for name in TOLERANCE_FILES:
        p = results / name
        if not p.is_file():
            raise ConfigError("results", str(results), f"has no {name}: the tolerance stage did not finish (--resume)")
        key = name.split(".")[0].removeprefix("tolerance_")
        if name.endswith(".csv"):
            out[key] = pd.read_csv(p)
        elif name.endswith(".parquet"):
            out[key] = pd.read_parquet(p)
        else:
            out["info"] = json.loads(p.read_text())
    return out

"""Tolerance specs and folders: the file side of :mod:`pdm.sweep.tolerance`.

:func:`load_tolerance_spec` reads a tolerance spec (strict YAML), its base config and the materials table, and
validates it; :func:`tolerance_spec_from_manifest` rebuilds it from a results folder's manifest alone;
:func:`read_tolerance_folder` reads what ``pdm-sim report`` shows of a finished tolerance folder.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any, NamedTuple

from ..core.errors import ConfigError
from ..core.names import check_choice, did_you_mean
from ..inverse.robust import OBJECTIVES, quantile_metric
from ..sweep.spec import check_size
from ..sweep.tolerance import ToleranceSpec, build_tolerance_spec, is_tolerance_doc
from .config import load_materials, parse_overrides
from .files import read_yaml
from .spec_files import memory_budget, read_base

__all__ = [
    "TOLERANCE_FILES",
    "Halving",
    "RobustPlan",
    "ToleranceFolder",
    "ToleranceInfo",
    "is_tolerance_folder",
    "load_robust",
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
    base_path, base_doc = read_base(doc, root)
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


class Halving(NamedTuple):
    """The tolerance whose halving buys the most yield, and the yield it buys (a fraction)."""

    parameter: str
    gain: float


class ToleranceInfo(NamedTuple):
    """``tolerance.json``, the tolerance stage's summary: sample counts by status (``ok``, ``slips``, ``invalid``,
    ``failed``), the Monte Carlo size, whether the nominal point slips, the first requirement's yield
    (``yield``, ``low``, ``high``), the best halving (or None), the nominal path's R (m; None without paths),
    the stage's seconds; ``raw`` the mapping as stored (what ``--json`` prints)."""

    counts: Mapping[str, int]
    n_samples: int
    nominal_slips: bool
    yield_: Mapping[str, float]
    best_halving: Halving | None
    R_nominal: float | None
    seconds: float | None
    raw: Mapping

    @classmethod
    def from_json(cls, doc: Mapping, where: str) -> ToleranceInfo:
        try:
            best = doc.get("best_halving")
            return cls(
                counts={str(k): int(v) for k, v in doc["counts"].items()},
                n_samples=int(doc["n_samples"]),
                nominal_slips=bool(doc.get("nominal_slips", False)),
                yield_={str(k): float(v) for k, v in (doc.get("yield") or {}).items()},
                best_halving=Halving(str(best["parameter"]), float(best["gain"])) if best else None,
                R_nominal=None if doc.get("R_nominal") is None else float(doc["R_nominal"]),
                seconds=None if doc.get("seconds") is None else float(doc["seconds"]),
                raw=dict(doc),
            )
        except (KeyError, TypeError, ValueError, AttributeError):
            raise ConfigError("results", where, "tolerance.json does not read: damaged? rerun with --resume") from None


class ToleranceFolder(NamedTuple):
    """The tolerance products of a finished folder (:data:`TOLERANCE_FILES`): DataFrames of the statistics, the
    yields, the variance shares, the halving gains, the path bands and the sampled paths, and the summary."""

    stats: Any
    yields: Any
    shares: Any
    halving: Any
    bands: Any
    paths: Any
    info: ToleranceInfo


def read_tolerance_folder(results: str | Path) -> ToleranceFolder:
    """The tolerance products of a finished folder (:class:`ToleranceFolder`). A missing or damaged product is a
    one-line error."""
    import pandas as pd

    results = Path(results)
    for name in TOLERANCE_FILES:
        if not (results / name).is_file():
            raise ConfigError("results", str(results), f"has no {name}: the tolerance stage did not finish (--resume)")

    def table(name):
        return pd.read_csv(results / name) if name.endswith(".csv") else pd.read_parquet(results / name)

    try:
        info = json.loads((results / "tolerance.json").read_text())
    except (OSError, ValueError, UnicodeDecodeError):
        raise ConfigError(
            "results", str(results), "tolerance.json does not read: damaged? rerun with --resume"
        ) from None
    if not isinstance(info, Mapping):
        raise ConfigError("results", str(results), "tolerance.json does not read: damaged? rerun with --resume")
    return ToleranceFolder(
        stats=table("tolerance_stats.csv"),
        yields=table("tolerance_yield.csv"),
        shares=table("tolerance_shares.csv"),
        halving=table("tolerance_halving.csv"),
        bands=table("tolerance_bands.parquet"),
        paths=table("tolerance_paths.parquet"),
        info=ToleranceInfo.from_json(info, str(results)),
    )


ROBUST_KEYS = (
    "objective",
    "tolerances",
    "correlation",
    "requirements",
    "free",
    "n_gradient",
    "n_check",
    "n_paths",
    "seed",
)


class RobustPlan(NamedTuple):
    """The ``robust:`` block of a design spec: the tolerances about the nominal design (a
    :class:`~pdm.sweep.tolerance.ToleranceSpec` whose ``n_samples`` is the check's size), the bounds of the
    parameters the robust stage may move (path -> (low, high), SI), the gradient's sample count and seed."""

    tspec: ToleranceSpec
    bounds: dict
    n_gradient: int
    seed: int
    objective: str = "yield"


def _robust_bounds(free) -> dict[str, tuple[float, float]]:
    """``robust.free``: parameter path -> (low, high) in SI, the box the robust stage may move the design in."""
    from ..core.params import field_info
    from ..core.units import parse_quantity

    if not isinstance(free, Mapping) or not free:
        raise ConfigError("robust.free", free, "must map the parameters the robust stage may move to [low, high]")
    bounds = {}
    for p, b in free.items():
        f = f"robust.free.{p}"
        try:
            dim = field_info(str(p))["dim"]
        except KeyError:
            raise ConfigError(f, b, "is not a continuous parameter") from None
        if not isinstance(b, list) or len(b) != 2:
            raise ConfigError(f, b, "must be [low, high]")
        lo, hi = (parse_quantity(v, dim, f) for v in b)
        if not lo < hi:
            raise ConfigError(f, b, "low must be below high")
        bounds[str(p)] = (lo, hi)
    return bounds


def load_robust(path: str | Path, overrides=None) -> RobustPlan | None:
    """The ``robust:`` block of a design spec (None when it has none), validated like a tolerance spec (one-line
    :class:`~pdm.ConfigError`): the base config and the spec's ``set:`` are the design's."""
    from ..sweep.tolerance import _int

    path = Path(path)
    doc = read_yaml(path, "spec")
    block = doc.get("robust") if isinstance(doc, Mapping) else None
    if block is None:
        return None
    if not isinstance(block, Mapping):
        raise ConfigError("robust", block, "must be a mapping (tolerances, requirements, free, ...)")
    for k in block:
        if k not in ROBUST_KEYS:
            raise ConfigError(f"robust.{k}", block[k], f"is not a robust key{did_you_mean(str(k), ROBUST_KEYS)}")
    if not block.get("requirements"):
        raise ConfigError("robust.requirements", block.get("requirements"), "must state what the yield counts")
    sets = dict(parse_overrides(doc.get("set") or {}))
    sets.update(parse_overrides(overrides))
    n_check = block.get("n_check", 1 << 17)
    tdoc = {
        "name": path.stem,
        "base": doc.get("base"),
        "model": doc.get("model", "rolling"),
        "parameters": {k: {"value": v} for k, v in sets.items()},
        "tolerances": block.get("tolerances"),
        "correlation": block.get("correlation"),
        "requirements": block.get("requirements"),
        "n_samples": n_check,
        "n_paths": block.get("n_paths", 128),
        "sobol_base": 0,
        "halving_rows": 0,
        "seed": block.get("seed", 0),
    }
    root = path.resolve().parent
    base_path = (root / str(tdoc["base"])).resolve() if tdoc["base"] else None
    if base_path is not None and not base_path.is_file():
        raise ConfigError("base", tdoc["base"], f"file does not exist ({base_path})")
    try:
        tspec = build_tolerance_spec(
            tdoc,
            root=root,
            base_doc=read_yaml(base_path, "base") if base_path else None,
            base_path=base_path,
            materials=load_materials(base_path.parent if base_path else root),
            source=path,
        )
    except ConfigError as e:
        field = f"robust.{e.field}" if e.field.startswith(("tolerances", "correlation", "requirements")) else e.field
        raise ConfigError(field, e.value, e.rule) from None
    bounds = _robust_bounds(block.get("free") or {})
    n_grad = _int("robust.n_gradient", block.get("n_gradient", 1024), 16, 1 << 16)
    objective = block.get("objective", "yield")
    check_choice("robust.objective", objective, OBJECTIVES)
    if objective == "p95":
        try:
            quantile_metric(tspec)
        except ValueError as e:
            raise ConfigError("robust.requirements", block.get("requirements"), str(e)) from None
    check_size(tspec.sweep, memory_budget())
    return RobustPlan(tspec, bounds, n_grad, int(tspec.sweep.seed), objective)

"""Spec files -> validated specs: the file side of :mod:`pdm.sweep.spec` (and of fit/design specs).

:func:`load_spec` reads a sweep spec (strict YAML), its base config, the materials table and checks the files it
names, then validates it with :func:`pdm.sweep.spec.build_spec` and bounds its size against the memory budget
(:func:`memory_budget`) before anything is allocated.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

from ..core.errors import ConfigError
from ..core.names import did_you_mean
from ..inverse.design import SPEC_KEYS as DESIGN_SPEC_KEYS
from ..inverse.design import build_design
from ..inverse.spec import SPEC_KEYS as FIT_SPEC_KEYS
from ..inverse.spec import as_bool, as_mapping, build_problem, check_data_entry
from ..sweep.spec import SweepSpec, build_spec, check_size
from .config import load_config, load_materials, parse_overrides
from .files import read_yaml
from .measurements import read_data
from .spec_files import memory_budget, read_base, resolve_file
from .tolerance import load_tolerance_spec

__all__ = ["load_spec", "memory_budget", "resolve_file"]


def load_spec(spec, overrides=None, base_dir: str | Path | None = None) -> SweepSpec:
    """Read and validate a sweep spec (a YAML path, or a mapping whose relative paths are taken from
    ``base_dir``). ``overrides``: ``["model=twin", "platform.slope=1.8 deg"]`` or a mapping (see ``--set``).
    Every error is a one-line :class:`~pdm.ConfigError`."""
    source = None
    if isinstance(spec, str | Path):
        source = Path(spec)
        doc = read_yaml(source, "spec", "a YAML mapping (name, base, method, parameters, ...)")
        root = source.resolve().parent
        if isinstance(doc, Mapping) and "tolerances" in doc:  # a tolerance spec: the sweep that runs its table
            return load_tolerance_spec(source, overrides).sweep
    else:
        doc = spec
        root = Path(base_dir or ".").resolve()
    if not isinstance(doc, Mapping):
        raise ConfigError("spec", doc, "must be a YAML mapping (name, base, method, parameters, ...)")
    base_path, base_doc = read_base(doc, root)
    materials = load_materials(base_path.parent if base_path else root)
    out = build_spec(
        doc,
        parse_overrides(overrides),
        root=root,
        base_doc=base_doc,
        base_path=base_path,
        materials=materials,
        source=source,
    )
    if out.reference is not None and not out.reference.is_file():
        raise ConfigError("reference", doc.get("reference"), f"file does not exist ({out.reference})")
    check_size(out, memory_budget())
    return out


# ------------------------------------------------------------------------------------------------- fit, design
def read_spec(path, keys, kind: str, csv_rule: str, overrides=None):
    """Read a fit or design spec: (the YAML mapping, its path, the base config with the spec's ``set:`` and the
    command line's ``--set`` applied). Unknown keys, data files given as specs and bad YAML are one-line errors."""

    path = Path(path)
    if path.suffix.lower() == ".csv" and path.is_file():
        raise ConfigError("spec", str(path), csv_rule)
    doc = read_yaml(path, "spec")
    if not doc:
        raise ConfigError("spec", str(path), f"is empty: a {kind} needs base:, free: and more (docs/fit_design.md)")
    for k in doc:
        if k not in keys:
            raise ConfigError(str(k), doc[k], f"is not a {kind} key{did_you_mean(k, keys)}")
    base_path = resolve_file(doc["base"], path.parent, "base") if doc.get("base") else None
    sets = {**parse_overrides(as_mapping(doc.get("set"), "set")), **parse_overrides(overrides)}
    return doc, path, load_config(base_path, sets)


def read_fit_data(entries, spec_dir: Path | None):
    """The ``data:`` entries of a fit, checked and read: a list of (entry, TrackedRun | SummaryTable, path)."""

    out = []
    for i, e in enumerate(entries):
        entry = check_data_entry(e, f"data[{i}]")
        path = resolve_file(entry["file"], spec_dir, f"data[{i}].file")
        out.append((entry, read_data(path, entry.get("kind")), path))
    return out


def build_fit_problem(
    base,
    data,
    free,
    model="rolling",
    optimizer=None,
    covariance="estimated",
    spec_dir=None,
    compare=(),
    intervals=None,
    derivatives="auto",
):
    """A :class:`~pdm.inverse.fit.FitProblem` from spec-like pieces, reading the data files (see
    :func:`pdm.inverse.spec.build_problem`): ``data`` a list of file names or mappings with ``file``."""

    if isinstance(data, str | Path | Mapping):
        data = [data]
    return build_problem(
        base,
        read_fit_data(list(data or []), spec_dir),
        free,
        model=model,
        optimizer=optimizer,
        covariance=covariance,
        compare=compare,
        intervals=intervals,
        derivatives=derivatives,
    )


def load_fit_spec(path: str | Path, overrides=None):
    """Read a fit spec YAML (``configs/fit_*.yaml``) into a :class:`~pdm.inverse.fit.FitProblem`; ``overrides``
    are ``--set`` items applied to the base config."""

    doc, path, base = read_spec(
        path, FIT_SPEC_KEYS, "fit-spec", "is a data file: give it with --data (plus --base and --free)", overrides
    )
    return build_fit_problem(
        base,
        doc.get("data") or [],
        as_mapping(doc.get("free"), "free"),
        model=str(doc.get("model", "rolling")),
        optimizer=as_mapping(doc.get("optimizer"), "optimizer"),
        covariance=str(doc.get("covariance", "estimated")),
        spec_dir=path.parent,
        compare=doc.get("compare") or (),
        intervals=as_mapping(doc.get("intervals"), "intervals"),
        derivatives=str(doc.get("derivatives", "auto")),
    )


def load_design_spec(path: str | Path, overrides=None):
    """Read a design spec YAML (``configs/design_*.yaml``) into a :class:`~pdm.inverse.design.DesignProblem`."""

    doc, path, base = read_spec(
        path, DESIGN_SPEC_KEYS, "design-spec", "is a data file, not a design spec (YAML)", overrides
    )
    targets = doc.get("targets") or []
    if isinstance(targets, Mapping | str):
        targets = [targets]
    outer = doc.get("outer_iterations", 12)
    if isinstance(outer, bool) or not isinstance(outer, int) or not 1 <= outer <= 1000:
        raise ConfigError("outer_iterations", outer, "must be an integer from 1 to 1000")
    return build_design(
        base,
        targets,
        as_mapping(doc.get("free"), "free"),
        model=str(doc.get("model", "rolling")),
        constraints=as_mapping(doc.get("constraints"), "constraints"),
        tolerance=doc.get("tolerance", "0.1%"),
        optimizer=as_mapping(doc.get("optimizer"), "optimizer"),
        twin_check=as_bool(doc.get("twin_check"), "twin_check", True),
        outer_iterations=outer,
    )


def respec_from_manifest(man: Mapping, results: str | Path):
    """``respec(overrides)``: the spec of a results folder, rebuilt from its manifest alone (the spec as run, the
    base config's mapping, the materials table), with ``--set`` overrides applied."""

    def respec(overrides=None):
        return build_spec(
            man.get("spec") or {},
            parse_overrides(overrides),
            root=Path(man.get("spec_dir") or results),
            base_doc=man.get("base_doc") or None,
            base_path=Path(man["base_file"]) if man.get("base_file") else None,
            materials=man.get("materials_table") or {},
            source=Path(man["spec_file"]) if man.get("spec_file") else None,
        )

    return respec


def spec_from_manifest(man: Mapping, results: str | Path) -> SweepSpec:
    """The spec of a results folder rebuilt from its manifest alone: editing or deleting the spec file afterwards
    changes nothing."""
    if "base_doc" not in man:  # a folder written before the manifest kept them: fall back to the files
        src = man.get("spec_file")
        if src and Path(src).is_file():
            return load_spec(src)
        return load_spec(man.get("spec") or {}, base_dir=results)
    return respec_from_manifest(man, results)()


# ------------------------------------------------------------------------------------------------ plan (task)
def load_plan_spec(path: str | Path, overrides=None):
    """Read a planning task YAML (``configs/plan_*.yaml``, docs/plan.md) into a
    :class:`~pdm.inverse.plan.PlanProblem`: strict YAML, the base config with ``set:`` and ``--set``, the materials
    table the task's ``materials:`` list names, every value with its unit; bad input is one :class:`ConfigError`."""
    from ..inverse.plan_spec import PLAN_KEYS, build_plan
    from .config import load_materials

    doc, path, base = read_spec(path, PLAN_KEYS, "task", "is a data file, not a planning task (YAML)", overrides)
    table = load_materials(path.parent) if doc.get("materials") is not None else None
    return build_plan({k: v for k, v in doc.items() if k not in ("base", "set")}, base, table)

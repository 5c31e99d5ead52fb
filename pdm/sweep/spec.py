"""Sweep specs: a validated mapping (pure; :mod:`pdm.io.specs` reads the files).

A sweep spec follows the conventions of W&B sweeps (see ``docs/sweeps.md`` for the full reference)::

    name: table1_slope
    base: ../configs/paper_basic.yaml        # a config, relative to the spec
    model: rolling                           # paper | rolling | twin
    method: grid                             # grid | random | lhs | sobol
    parameters:                              # keyed by dotted path
      platform.slope: {values: [0.9 deg, 1.8 deg, 2.7 deg]}
      object.r_small: {min: 27 mm, max: 32 mm, num: 5}          # grid: num points (linspace)
      contact.mu_static: {min: 0.2, max: 0.8}                   # random/lhs/sobol: uniform
      contact.rolling_resistance: {min: 1e-4, max: 1e-2, distribution: log_uniform_values}
      object.axle_length: {mu: 213 mm, sigma: 5 mm, distribution: normal}   # optional min/max truncate
      object.material: {values: [steel, wood]}                   # categorical (grid or sampled)
      simulation.duration: {value: 6 s}                          # fixed override
    n_samples: 1024          # random | lhs | sobol (sobol: a power of 2)
    seed: 0
    outputs: [R_max, d_max, t_quarter]
    chunk_size: 16384
    sensitivity: {local: true}               # what pdm-sim sensitivity (or sweep) adds: derivatives, Sobol/Morris

Sizes are bounded before anything is allocated: at most :data:`MAX_ROWS` combinations, chunks of at most
:data:`MAX_CHUNK` rows.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ..core import registry as _registry
from ..core.config import (
    MATERIAL_FIELDS,
    MATERIAL_PATH,
    config_paths,
    flatten,
    parse_value,
    resolve,
    resolved_inputs,
    split_vehicle,
    unknown_path_error,
    with_vehicle,
)
from ..core.errors import ConfigError
from ..core.metrics import DIFFERENTIABLE_OUTPUTS, METRIC_NAMES
from ..core.names import check_choice, did_you_mean
from ..core.params import Params, field_info, leaf_paths
from ..core.registry import Capability
from ..core.registry import get as model_info
from .parameters import DISTRIBUTIONS, PARAM_KEYS, ParamSpec, _as_int, parse_parameters

__all__ = [
    "DEFAULT_OUTPUTS",
    "DISTRIBUTIONS",
    "FORMAT",
    "MAX_ROWS",
    "PARAM_KEYS",
    "ParamSpec",
    "SweepSpec",
    "build_spec",
    "check_size",
    "digest",
    "estimated_bytes",
    "jsonable",
]

MAX_ROWS = 50_000_000  # combinations in one sweep (the sample table alone is ~8 bytes x columns per row)
MAX_CHUNK = 1 << 20

SPEC_KEYS = (
    "name",
    "description",
    "base",
    "model",
    "method",
    "parameters",
    "n_samples",
    "seed",
    "outputs",
    "chunk_size",
    "sensitivity",
    "reference",
)


METHODS = ("grid", "random", "lhs", "sobol")


#: Outputs written when a spec names none: every metric of ``pdm-sim run --json`` (same names).
DEFAULT_OUTPUTS = (
    *(o for o in DIFFERENTIABLE_OUTPUTS if o != "d_max_half_turn"),
    "slips",
    "d_max_half_turn",
    "window_limited",
)


OUTPUT_CHOICES = tuple(n for n in METRIC_NAMES if n != "status")


#: The ``sensitivity`` block is the next stage's (``pdm-sim sensitivity``); the sweep validates its shape and
#: stores it in the manifest. key -> (type, rule).
SENSITIVITY_KEYS = {
    "local": (bool, "must be true or false"),
    "with_respect_to": (list, "must be a list of parameter paths"),
    "global": ((str, type(None), bool), "must be sobol, morris or false"),
    "n_base": (int, "must be a positive integer"),
    "second_order": (bool, "must be true or false"),
    "num_levels": (int, "must be a positive integer"),
    "n_trajectories": (int, "must be a positive integer"),
    "seed": (int, "must be an integer"),
    "outputs": (list, "must be a list of outputs"),
}


DEFAULT_CHUNK = 16384  # analytical models; the twin defaults to twin.chunk_size


FORMAT = "pdm-sweep/1"


# ----------------------------------------------------------------------------------------------------------- spec
@dataclasses.dataclass(frozen=True, eq=False)
class SweepSpec:
    """A validated sweep spec (see the module docstring). ``base`` is the base config with every fixed value
    applied; ``doc`` the effective spec (after ``--set``) as written; ``spec_hash`` covers everything that
    determines the results (doc, resolved base parameters, the materials used)."""

    name: str
    model: str
    method: str
    parameters: tuple[ParamSpec, ...]
    fixed: Mapping[str, Any]
    base: Params
    n_samples: int | None
    seed: int
    outputs: tuple[str, ...]
    chunk_size: int
    sensitivity: Mapping[str, Any] | None
    reference: Path | None
    source: Path | None
    base_path: Path | None
    materials: Mapping[str, Mapping[str, float]]
    doc: Mapping[str, Any]
    spec_hash: str
    #: What the spec was built from, kept so that a results folder can rebuild it without the files: the base
    #: config's mapping as read and the whole materials table.
    base_doc: Mapping[str, Any] = dataclasses.field(default_factory=dict)
    materials_table: Mapping[str, Mapping] = dataclasses.field(default_factory=dict)

    @property
    def swept_paths(self) -> tuple[str, ...]:
        return tuple(p.path for p in self.parameters)

    @property
    def parameter_columns(self) -> tuple[str, ...]:
        """Parameter columns of the sample table and the summary: the swept paths, then the paths a swept
        material supplies (density, friction) when the spec does not sweep them itself."""
        cols = list(self.swept_paths)
        if MATERIAL_PATH in cols:
            cols += [p for _, p in MATERIAL_FIELDS if p not in cols and p not in self.fixed]
        return tuple(cols)

    @property
    def numeric_columns(self) -> tuple[str, ...]:
        return tuple(c for c in self.parameter_columns if c != MATERIAL_PATH)

    @property
    def n_rows(self) -> int:
        if self.method == "grid":
            return int(np.prod([len(p.grid_values()) for p in self.parameters], dtype=np.int64))
        return int(self.n_samples)

    def grid_shape(self) -> tuple[int, ...]:
        return tuple(len(p.grid_values()) for p in self.parameters)


def estimated_bytes(spec: SweepSpec) -> int:
    """Memory a sweep's sample table and summary need at their peak (8 bytes a value, every parameter and output
    column plus derivative columns, x3 for the Arrow/pandas copies): checked against a budget before allocating."""
    n_cols = len(spec.parameter_columns) + len(spec.outputs) + 4
    sens = spec.sensitivity or {}
    if sens.get("local"):
        n_wrt = len(sens.get("with_respect_to") or spec.parameters)
        n_cols += 2 * n_wrt * len(sens.get("outputs") or spec.outputs)
    return 3 * 8 * n_cols * spec.n_rows


def check_size(spec: SweepSpec, budget_bytes: int):
    """Refuse a sweep whose :func:`estimated_bytes` exceed ``budget_bytes`` (one line, before any allocation)."""
    need = estimated_bytes(spec)
    if need > budget_bytes:
        raise ConfigError(
            "spec",
            f"{spec.n_rows:,d} combinations",
            f"would need ~{need / 2**30:.1f} GiB, more than the {budget_bytes / 2**30:.1f} GiB allowed "
            "(set PDM_MAX_MEMORY_GB to raise the cap, or split the sweep)",
        )


def _apply_overrides(doc: dict, overrides) -> dict:
    """``--set`` on a spec: top-level spec keys (``model=twin``, ``seed=3``, ``chunk_size=64``) or dotted parameter
    paths (a fixed ``value:``; a path the spec sweeps cannot be fixed from the command line)."""
    items = dict(overrides or {})
    if not items:
        return doc
    doc = dict(doc)
    params = dict(doc.get("parameters") or {})
    sections = {p.split(".")[0] for p in config_paths()}
    for key, value in items.items():
        if key == "base":  # read (with its materials.yaml) before the overrides apply: it cannot change here
            raise ConfigError(
                "--set base",
                value,
                "the base config is read from the spec: edit base: in the spec, or --set its "
                "parameters (e.g. --set platform.slope='2 deg')",
            )
        if key in ("parameters", "sensitivity"):
            raise ConfigError(
                f"--set {key}", value, f"the {key} block is edited in the spec; --set PATH=VALUE fixes one parameter"
            )
        if key in SPEC_KEYS:
            doc[key] = value
        elif key.split(".")[0] in sections:
            if key not in config_paths():
                raise unknown_path_error(key, value)
            old = params.get(key)
            if isinstance(old, Mapping) and "value" not in old:
                raise ConfigError(f"--set {key}", value, "is swept by the spec: edit the spec to fix it")
            params[key] = {"value": value}
        else:
            raise ConfigError(
                "--set",
                key,
                f"is neither a spec key nor a parameter path{did_you_mean(key, [*SPEC_KEYS, *config_paths()])}",
            )
    doc["parameters"] = params
    return doc


def _check_sensitivity(block, outputs) -> dict | None:
    if block is None:
        return None
    if not isinstance(block, Mapping):
        raise ConfigError(
            "sensitivity", block, "must be a mapping (e.g. {local: true} or {global: sobol, n_base: 4096})"
        )
    out = dict(block)
    for k, v in out.items():
        if k not in SENSITIVITY_KEYS:
            raise ConfigError(f"sensitivity.{k}", v, f"is not a sensitivity key{did_you_mean(k, SENSITIVITY_KEYS)}")
        typ, rule = SENSITIVITY_KEYS[k]
        if not isinstance(v, typ) or (typ is int and isinstance(v, bool)):
            raise ConfigError(f"sensitivity.{k}", v, rule)
    g = out.get("global")
    if g not in (None, False, "sobol", "morris"):
        raise ConfigError("sensitivity.global", g, "must be sobol, morris or false")
    for k in ("n_base", "num_levels", "n_trajectories"):
        if k in out and out[k] < 1:
            raise ConfigError(f"sensitivity.{k}", out[k], "must be a positive integer")
    if g == "sobol" and "n_base" in out and out["n_base"] & (out["n_base"] - 1):
        raise ConfigError("sensitivity.n_base", out["n_base"], "must be a power of 2 for Sobol indices (e.g. 4096)")
    for p in out.get("with_respect_to", []):
        if p not in config_paths() or p == MATERIAL_PATH or field_info(p)["static"]:
            raise ConfigError(
                "sensitivity.with_respect_to", p, f"is not a continuous parameter{did_you_mean(p, leaf_paths())}"
            )
    for o in out.get("outputs", []):
        if o not in OUTPUT_CHOICES:
            raise ConfigError("sensitivity.outputs", o, f"is not an output{did_you_mean(o, OUTPUT_CHOICES)}")
    return out


def check_sensitivity_design(sens: Mapping, swept, outputs) -> None:
    """What the sensitivity stage needs of the spec, checked before anything runs: at least one swept continuous
    parameter (the indices and derivatives are with respect to those), at least one differentiable output, Morris
    levels >= 2, and a global design (N (D + 2) Sobol rows, r (D + 1) Morris rows) no larger than a sweep may be
    (:data:`MAX_ROWS`: SALib allocates it whole)."""
    continuous = [p for p in swept if not p.categorical]
    if not continuous and not sens.get("with_respect_to") and (sens.get("local", True) or sens.get("global")):
        raise ConfigError(
            "sensitivity",
            dict(sens),
            "needs at least one swept continuous parameter (parameters: PATH: {min:, max:} or values:)",
        )
    wanted = list(sens.get("outputs") or [o for o in outputs if o in DIFFERENTIABLE_OUTPUTS])
    for o in sens.get("outputs") or []:
        if o not in DIFFERENTIABLE_OUTPUTS:
            raise ConfigError(
                "sensitivity.outputs", o, f"has no derivative: one of {', '.join(DIFFERENTIABLE_OUTPUTS)}"
            )
    if not wanted:
        raise ConfigError(
            "outputs",
            list(outputs),
            f"has no output a sensitivity can be computed for (one of {', '.join(DIFFERENTIABLE_OUTPUTS)})",
        )
    if "num_levels" in sens and sens["num_levels"] < 2:
        raise ConfigError("sensitivity.num_levels", sens["num_levels"], "must be at least 2 (Morris grid levels)")
    g, d = sens.get("global"), len(continuous) or len(swept)
    if g in ("sobol", "morris"):
        key, n, factor = ("n_base", sens.get("n_base", 1024), d + 2) if g == "sobol" else (
            "n_trajectories", sens.get("n_trajectories", 64), d + 1)  # fmt: skip
        if n * factor > MAX_ROWS:
            raise ConfigError(
                f"sensitivity.{key}",
                n,
                f"makes a {g} design of {n * factor:,d} model runs ({n:,d} x {factor}), more than {MAX_ROWS:,d}",
            )


def jsonable(x):
    if isinstance(x, Mapping):
        return {str(k): jsonable(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [jsonable(v) for v in x]
    if isinstance(x, Path):
        return str(x)
    if isinstance(x, np.generic):
        return x.item()
    return x


def digest(obj) -> str:
    return hashlib.sha256(json.dumps(jsonable(obj), sort_keys=True, default=str).encode()).hexdigest()


def build_spec(
    doc: Mapping,
    overrides: Mapping[str, Any] | None = None,
    *,
    root: Path,
    base_doc: Mapping | None = None,
    base_path: Path | None = None,
    materials: Mapping[str, Mapping] | None = None,
    source: Path | None = None,
) -> SweepSpec:
    """Validate a sweep spec mapping (pure: :func:`pdm.io.specs.load_spec` reads the files). ``overrides`` are
    parsed ``--set`` items; ``root`` the folder relative paths are taken from; ``base_doc`` the base config's
    mapping (``base_path`` its file) and ``materials`` the materials table. Every error is a one-line
    :class:`~pdm.ConfigError`; the sections are checked in the order below, so a spec with several errors always
    gets the same first one."""
    _check_spec_keys(doc, source)
    doc = _apply_overrides(dict(doc), overrides)
    name = _parse_name(doc.get("name", source.stem if source else "sweep"))
    model = _parse_model(doc.get("model", "rolling"))
    method = _parse_method(doc.get("method", "grid"))
    seed = _as_int("seed", doc.get("seed", 0), 0)
    materials_all = dict(materials or {})
    raw_params = doc.get("parameters") or {}
    swept, fixed = parse_parameters(raw_params, method, materials_all)
    n_samples = _parse_size(doc.get("n_samples"), method, swept, raw_params)
    outputs = _parse_outputs(doc.get("outputs", list(DEFAULT_OUTPUTS)))
    sensitivity = _check_sensitivity(doc.get("sensitivity"), outputs)
    if sensitivity is not None:
        check_sensitivity_design(sensitivity, swept, outputs)
    reference = _parse_reference(doc.get("reference"), root)
    plain_doc, vehicle_doc = split_vehicle(base_doc) if base_doc else ({}, None)
    base = _resolve_base(flatten(plain_doc), fixed, swept, materials_all, vehicle_doc)
    materials_used = _materials_used(swept, fixed, materials_all)
    chunk_size = _parse_chunk_size(doc.get("chunk_size"), base, model)

    hashed = {k: v for k, v in doc.items() if k not in ("description", "base", "reference", "name")}
    identity = {
        "format": FORMAT,
        "spec": hashed,
        "base": resolved_inputs(base, static=True),
        "materials": materials_used,
    }
    if vehicle_doc is not None:  # only then: an object sweep's hash (stored in its folder) is unchanged
        identity["vehicle"] = jsonable(vehicle_doc)
    spec_hash = digest(identity)
    return SweepSpec(
        name=name,
        model=model,
        method=method,
        parameters=tuple(swept),
        fixed=fixed,
        base=base,
        n_samples=n_samples,
        seed=seed,
        outputs=tuple(outputs),
        chunk_size=chunk_size,
        sensitivity=sensitivity,
        reference=reference,
        source=source.resolve() if source else None,
        base_path=base_path,
        materials=materials_used,
        doc=jsonable(doc),
        spec_hash=spec_hash,
        base_doc=dict(base_doc or {}),
        materials_table=materials_all,
    )


def _check_spec_keys(doc, source: Path | None) -> None:
    """The spec as a whole: a non-empty mapping of known top-level keys."""
    if not isinstance(doc, Mapping):
        raise ConfigError("spec", doc, "must be a YAML mapping (name, base, method, parameters, ...)")
    if not doc:
        raise ConfigError("spec", str(source or "spec"), "is empty: give at least parameters: (see docs/sweeps.md)")
    for k in doc:
        if k not in SPEC_KEYS:
            raise ConfigError(str(k), doc[k], f"is not a sweep spec key{did_you_mean(k, SPEC_KEYS)}")


def _parse_name(name) -> str:
    """``name:``: usable as a folder name (the results folder's default)."""
    if (
        not isinstance(name, str)
        or not name
        or any(c in name for c in "/\\\0")
        or name.startswith(".")
        or len(name) > 100
    ):
        raise ConfigError("name", name, "must be a non-empty name usable as a folder name")
    return name


def _parse_model(model) -> str:
    """``model:``: one of the registered models."""
    check_choice("model", model, _registry.names())  # at call time: models registered later count
    return model


def _parse_method(method) -> str:
    """``method:``: grid, random, lhs or sobol."""
    check_choice("method", method, METHODS)
    return method


def _parse_size(raw_n, method: str, swept: list[ParamSpec], raw_params) -> int | None:
    """``n_samples:`` (random, lhs, sobol: required, sobol a power of 2; grid: none), and the grid's or the
    sample's size against :data:`MAX_ROWS`. Returns n_samples (None for a grid)."""
    if method == "grid":
        if raw_n is not None:
            raise ConfigError(
                "n_samples", raw_n, "only for methods random, lhs, sobol (grid size follows from the values)"
            )
        n_grid = 1
        for p in swept:
            n_grid *= len(p.values) if p.values is not None else int(p.num)
            if n_grid > MAX_ROWS:
                raise ConfigError(
                    f"parameters.{p.path}",
                    p.num if p.values is None else len(p.values),
                    f"makes the grid larger than {MAX_ROWS:,d} combinations",
                )
        return None
    if raw_n is None:
        raise ConfigError("n_samples", None, f"is required for method {method}")
    n_samples = _as_int("n_samples", raw_n, 1)
    if n_samples > MAX_ROWS:
        raise ConfigError("n_samples", n_samples, f"must be at most {MAX_ROWS:,d} (split larger studies)")
    if method == "sobol" and n_samples & (n_samples - 1):
        lo = 1 << (n_samples.bit_length() - 1)
        raise ConfigError("n_samples", n_samples, f"method sobol needs a power of 2 (e.g. {lo} or {lo * 2})")
    if not swept:
        raise ConfigError("parameters", dict(raw_params), f"method {method} needs at least one swept parameter")
    return n_samples


def _parse_outputs(outputs) -> list[str]:
    """``outputs:``: a non-empty list (or one name) of distinct metric names."""
    if isinstance(outputs, str):
        outputs = [outputs]
    if not isinstance(outputs, list) or not outputs:
        raise ConfigError("outputs", outputs, "must be a non-empty list of metric names")
    for o in outputs:
        if o not in OUTPUT_CHOICES:
            raise ConfigError(
                "outputs", o, f"is not an output (one of {', '.join(OUTPUT_CHOICES)}){did_you_mean(o, OUTPUT_CHOICES)}"
            )
    if len(set(outputs)) != len(outputs):
        raise ConfigError("outputs", outputs, "must be distinct")
    return outputs


def _parse_reference(raw, root: Path) -> Path | None:
    """``reference:``: the paper's values as a CSV path, relative to the spec's folder ``root``."""
    if raw is None:
        return None
    if not isinstance(raw, str):
        raise ConfigError("reference", raw, "must be a CSV path (relative to the spec)")
    return (root / str(raw)).resolve()


def _resolve_base(
    flat: dict, fixed: Mapping[str, Any], swept: list[ParamSpec], materials: Mapping, vehicle_doc=None
) -> Params:
    """The base config (flattened) with the spec's fixed values applied, resolved to :class:`Params` (with the
    base's ``vehicle:``, if any: then neither fixed nor swept values may be ones a vehicle does not read); a
    parameter may not be both fixed and swept."""
    # A material the spec names (fixed or swept) supplies its density and friction even where the base config
    # states them: the spec is the later, more specific statement.
    spec_material = MATERIAL_PATH in fixed or any(p.path == MATERIAL_PATH for p in swept)
    if spec_material:
        for _, p in MATERIAL_FIELDS:
            if p not in fixed:
                flat.pop(p, None)
        flat.pop(MATERIAL_PATH, None)
    flat.update(fixed)
    base = resolve(flat, materials)
    if vehicle_doc is not None:
        base = with_vehicle(base, {**flat, **{p.path: "(swept)" for p in swept}}, vehicle_doc, materials)
    swept_paths = {p.path for p in swept}
    if set(fixed) & swept_paths:
        raise ConfigError(f"parameters.{sorted(set(fixed) & swept_paths)[0]}", "...", "is both fixed and swept")
    return base


def _materials_used(swept: list[ParamSpec], fixed: Mapping[str, Any], materials: Mapping) -> dict[str, dict]:
    """The properties (SI, by path) each swept material supplies where the spec does not set them itself: part of
    the spec's hash, so that an edited materials.yaml is a different sweep."""
    swept_paths = {p.path for p in swept}
    used: dict[str, dict[str, float]] = {}
    for p in swept:
        if p.categorical:
            for m in p.values:
                props = materials[m]
                used[m] = {
                    path: parse_value(path, props[key])
                    for key, path in MATERIAL_FIELDS
                    if key in props and path not in fixed and path not in swept_paths
                }
    return used


def _parse_chunk_size(chunk_size, base: Params, model: str) -> int:
    """``chunk_size:`` (default: the twin's ``twin.chunk_size``, else :data:`DEFAULT_CHUNK`), 1..:data:`MAX_CHUNK`."""
    if chunk_size is None:
        chunk_size = int(base.twin.chunk_size) if model_info(model).has(Capability.BATCHED) else DEFAULT_CHUNK
    chunk_size = _as_int("chunk_size", chunk_size, 1)
    if chunk_size > MAX_CHUNK:
        raise ConfigError("chunk_size", chunk_size, f"must be at most {MAX_CHUNK:,d}")
    return chunk_size

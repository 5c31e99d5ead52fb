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
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ..core.config import (
    MATERIAL_FIELDS,
    MATERIAL_PATH,
    config_paths,
    flatten,
    parse_value,
    resolve,
    resolved_inputs,
    unknown_path_error,
)
from ..core.errors import ConfigError
from ..core.metrics import DIFFERENTIABLE_OUTPUTS, METRIC_NAMES
from ..core.names import did_you_mean
from ..core.params import Params, field_info, leaf_paths
from ..core.registry import Capability
from ..core.registry import get as model_info
from ..core.units import parse_quantity
from ..models.batch import MODELS

__all__ = [
    "DEFAULT_OUTPUTS",
    "FORMAT",
    "MAX_ROWS",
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


DISTRIBUTIONS = ("uniform", "log_uniform_values", "normal")


PARAM_KEYS = ("values", "value", "min", "max", "distribution", "mu", "sigma", "num")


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
@dataclasses.dataclass(frozen=True)
class ParamSpec:
    """One swept parameter. Numeric values and bounds are SI; ``values`` of ``object.material`` are names."""

    path: str
    values: tuple | None = None
    low: float | None = None
    high: float | None = None
    distribution: str = "uniform"
    mu: float | None = None
    sigma: float | None = None
    num: int | None = None

    @property
    def categorical(self) -> bool:
        return self.path == MATERIAL_PATH

    def grid_values(self) -> np.ndarray:
        """The grid points (grid method)."""
        if self.values is not None:
            return np.asarray(self.values, dtype=object if self.categorical else float)
        if self.distribution == "log_uniform_values":
            return np.geomspace(self.low, self.high, self.num)
        return np.linspace(self.low, self.high, self.num)

    def from_unit(self, u) -> np.ndarray:
        """Map uniform samples ``u`` in [0, 1) to values (inverse CDF of the distribution)."""
        u = np.asarray(u, dtype=float)
        if self.values is not None:
            k = len(self.values)
            idx = np.clip((u * k).astype(np.int64), 0, k - 1)
            return np.asarray(self.values, dtype=object if self.categorical else float)[idx]
        if self.distribution == "uniform":
            return self.low + u * (self.high - self.low)
        if self.distribution == "log_uniform_values":
            return np.exp(np.log(self.low) + u * (np.log(self.high) - np.log(self.low)))
        from scipy.stats import norm

        a = 0.0 if self.low is None else norm.cdf((self.low - self.mu) / self.sigma)
        b = 1.0 if self.high is None else norm.cdf((self.high - self.mu) / self.sigma)
        q = np.clip(a + u * (b - a), 1e-15, 1 - 1e-15)
        x = self.mu + self.sigma * norm.ppf(q)
        if self.low is not None or self.high is not None:
            x = np.clip(x, -np.inf if self.low is None else self.low, np.inf if self.high is None else self.high)
        return x

    def bounds(self) -> tuple[float, float]:
        """[low, high] of a range (for SALib's problem); for normal without bounds mu -/+ 3 sigma."""
        if self.values is not None:
            return (0.0, float(len(self.values)))
        if self.distribution == "normal":
            lo = self.mu - 3 * self.sigma if self.low is None else self.low
            hi = self.mu + 3 * self.sigma if self.high is None else self.high
            return (lo, hi)
        return (self.low, self.high)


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


def _as_int(field: str, v, minimum: int = 0) -> int:
    ok = isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v) and v == int(v) and v >= minimum
    if not ok or abs(v) > 2**62:
        raise ConfigError(field, v, f"must be an integer >= {minimum}")
    return int(v)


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


def _parse_param(path: str, body, method: str, materials: Mapping) -> ParamSpec | tuple[str, Any]:
    """One entry of ``parameters`` -> a ParamSpec, or ("fixed", raw value) for ``value:``."""
    field = f"parameters.{path}"
    if path not in config_paths():
        raise unknown_path_error(field, body, [f"parameters.{p}" for p in config_paths()])
    if not isinstance(body, Mapping):
        raise ConfigError(field, body, "must be a mapping with values:, value:, or min:/max: (and distribution:)")
    for k in body:
        if k not in PARAM_KEYS:
            raise ConfigError(f"{field}.{k}", body[k], f"is not a parameter key{did_you_mean(k, PARAM_KEYS)}")
    static = path != MATERIAL_PATH and field_info(path)["static"]
    kinds = [k for k in ("values", "value") if k in body] + (
        ["range"] if {"min", "max", "mu", "sigma"} & set(body) else []
    )
    if len(kinds) != 1:
        raise ConfigError(field, dict(body), "needs exactly one of values:, value:, or min:/max: (or mu:/sigma:)")

    def parse(key, raw):
        if path == MATERIAL_PATH:
            if not isinstance(raw, str) or raw not in materials:
                known = ", ".join(sorted(materials)) or "none found"
                raise ConfigError(f"{field}.{key}", raw, f"is not in materials.yaml (known: {known})")
            return raw
        if static:
            return parse_value(path, raw)
        return parse_quantity(raw, field_info(path)["dim"], f"{field}.{key}")

    if "value" in body:
        extra = set(body) - {"value"}
        if extra:
            raise ConfigError(f"{field}.{sorted(extra)[0]}", body[sorted(extra)[0]], "not allowed with value:")
        parse("value", body["value"])
        return ("fixed", body["value"])
    if static:
        raise ConfigError(field, dict(body), "is a static (compile-time) setting: only value: is allowed")
    if "values" in body:
        extra = set(body) - {"values"}
        if extra:
            raise ConfigError(f"{field}.{sorted(extra)[0]}", body[sorted(extra)[0]], "not allowed with values:")
        raw = body["values"]
        if not isinstance(raw, list) or not raw:
            raise ConfigError(f"{field}.values", raw, "must be a non-empty list")
        vals = tuple(parse(f"values[{i}]", r) for i, r in enumerate(raw))
        if len(set(vals)) != len(vals):
            raise ConfigError(f"{field}.values", raw, "must be distinct")
        return ParamSpec(path, values=vals)
    if path == MATERIAL_PATH:
        raise ConfigError(field, dict(body), "is categorical: give values: [names...] or value: name")
    dist = body.get("distribution", "uniform")
    if dist not in DISTRIBUTIONS:
        raise ConfigError(
            f"{field}.distribution",
            dist,
            f"must be one of {', '.join(DISTRIBUTIONS)}{did_you_mean(dist, DISTRIBUTIONS)}",
        )
    lo = parse("min", body["min"]) if "min" in body else None
    hi = parse("max", body["max"]) if "max" in body else None
    mu = sigma = None
    if dist == "normal":
        if "mu" not in body or "sigma" not in body:
            raise ConfigError(
                field, dict(body), "distribution normal needs mu: and sigma: (min:/max: optionally truncate)"
            )
        mu, sigma = parse("mu", body["mu"]), parse("sigma", body["sigma"])
        if not sigma > 0:
            raise ConfigError(f"{field}.sigma", body["sigma"], "must be positive")
        if method == "grid":
            raise ConfigError(f"{field}.distribution", dist, "normal cannot be gridded: use values: or min:/max:/num:")
    else:
        for k in ("mu", "sigma"):
            if k in body:
                raise ConfigError(f"{field}.{k}", body[k], "only for distribution: normal")
        if lo is None or hi is None:
            raise ConfigError(field, dict(body), "needs both min: and max:")
    if lo is not None and hi is not None and not lo < hi:
        raise ConfigError(f"{field}.max", body["max"], f"must be greater than min ({body['min']!r})")
    if dist == "log_uniform_values" and not lo > 0:
        raise ConfigError(f"{field}.min", body["min"], "must be positive for log_uniform_values")
    num = None
    if method == "grid":
        if "num" not in body:
            raise ConfigError(field, dict(body), "a grid over min:/max: needs num: (number of points), or give values:")
        num = _as_int(f"{field}.num", body["num"], 2)
    elif "num" in body:
        raise ConfigError(f"{field}.num", body["num"], f"only for method grid (method is {method})")
    return ParamSpec(path, low=lo, high=hi, distribution=dist, mu=mu, sigma=sigma, num=num)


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
    :class:`~pdm.ConfigError`."""
    if not isinstance(doc, Mapping):
        raise ConfigError("spec", doc, "must be a YAML mapping (name, base, method, parameters, ...)")
    if not doc:
        raise ConfigError("spec", str(source or "spec"), "is empty: give at least parameters: (see docs/sweeps.md)")
    for k in doc:
        if k not in SPEC_KEYS:
            raise ConfigError(str(k), doc[k], f"is not a sweep spec key{did_you_mean(k, SPEC_KEYS)}")
    doc = _apply_overrides(dict(doc), overrides)

    name = doc.get("name", source.stem if source else "sweep")
    if (
        not isinstance(name, str)
        or not name
        or any(c in name for c in "/\\\0")
        or name.startswith(".")
        or len(name) > 100
    ):
        raise ConfigError("name", name, "must be a non-empty name usable as a folder name")
    model = doc.get("model", "rolling")
    if model not in MODELS:
        raise ConfigError("model", model, f"must be one of {', '.join(MODELS)}{did_you_mean(model, MODELS)}")
    method = doc.get("method", "grid")
    if method not in METHODS:
        raise ConfigError("method", method, f"must be one of {', '.join(METHODS)}{did_you_mean(method, METHODS)}")
    seed = _as_int("seed", doc.get("seed", 0), 0)

    flat = flatten(base_doc) if base_doc else {}
    materials_all = dict(materials or {})

    raw_params = doc.get("parameters") or {}
    if not isinstance(raw_params, Mapping):
        raise ConfigError("parameters", raw_params, "must be a mapping: dotted path -> {values:|value:|min:/max:}")
    swept: list[ParamSpec] = []
    fixed: dict[str, Any] = {}
    for path, body in raw_params.items():
        r = _parse_param(str(path), body, method, materials_all)
        if isinstance(r, ParamSpec):
            swept.append(r)
        else:
            fixed[str(path)] = r[1]

    if method == "grid":
        if doc.get("n_samples") is not None:
            raise ConfigError(
                "n_samples", doc["n_samples"], "only for methods random, lhs, sobol (grid size follows from the values)"
            )
        n_samples = None
    else:
        if doc.get("n_samples") is None:
            raise ConfigError("n_samples", None, f"is required for method {method}")
        n_samples = _as_int("n_samples", doc["n_samples"], 1)
        if n_samples > MAX_ROWS:
            raise ConfigError("n_samples", n_samples, f"must be at most {MAX_ROWS:,d} (split larger studies)")
        if method == "sobol" and n_samples & (n_samples - 1):
            lo = 1 << (n_samples.bit_length() - 1)
            raise ConfigError("n_samples", n_samples, f"method sobol needs a power of 2 (e.g. {lo} or {lo * 2})")
        if not swept:
            raise ConfigError("parameters", dict(raw_params), f"method {method} needs at least one swept parameter")
    if method == "grid":
        n_grid = 1
        for p in swept:
            n_grid *= len(p.values) if p.values is not None else int(p.num)
            if n_grid > MAX_ROWS:
                raise ConfigError(
                    f"parameters.{p.path}",
                    p.num if p.values is None else len(p.values),
                    f"makes the grid larger than {MAX_ROWS:,d} combinations",
                )

    outputs = doc.get("outputs", list(DEFAULT_OUTPUTS))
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
    sensitivity = _check_sensitivity(doc.get("sensitivity"), outputs)
    if sensitivity is not None:
        check_sensitivity_design(sensitivity, swept, outputs)
    reference = None
    if doc.get("reference") is not None:
        if not isinstance(doc["reference"], str):
            raise ConfigError("reference", doc["reference"], "must be a CSV path (relative to the spec)")
        reference = (root / str(doc["reference"])).resolve()

    # Base config + fixed values. A material the spec names (fixed or swept) supplies its density and friction
    # even where the base config states them: the spec is the later, more specific statement.
    spec_material = MATERIAL_PATH in fixed or any(p.path == MATERIAL_PATH for p in swept)
    if spec_material:
        for _, p in MATERIAL_FIELDS:
            if p not in fixed:
                flat.pop(p, None)
        flat.pop(MATERIAL_PATH, None)
    flat.update(fixed)
    base = resolve(flat, materials_all)
    swept_paths = {p.path for p in swept}
    if set(fixed) & swept_paths:
        raise ConfigError(f"parameters.{sorted(set(fixed) & swept_paths)[0]}", "...", "is both fixed and swept")

    materials_used: dict[str, dict[str, float]] = {}
    for p in swept:
        if p.categorical:
            for m in p.values:
                props = materials_all[m]
                materials_used[m] = {
                    path: parse_value(path, props[key])
                    for key, path in MATERIAL_FIELDS
                    if key in props and path not in fixed and path not in swept_paths
                }

    chunk_size = doc.get("chunk_size")
    if chunk_size is None:
        chunk_size = int(base.twin.chunk_size) if model_info(model).has(Capability.BATCHED) else DEFAULT_CHUNK
    chunk_size = _as_int("chunk_size", chunk_size, 1)
    if chunk_size > MAX_CHUNK:
        raise ConfigError("chunk_size", chunk_size, f"must be at most {MAX_CHUNK:,d}")

    hashed = {k: v for k, v in doc.items() if k not in ("description", "base", "reference", "name")}
    spec_hash = digest(
        {"format": FORMAT, "spec": hashed, "base": resolved_inputs(base, static=True), "materials": materials_used}
    )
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

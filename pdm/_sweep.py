"""Parameter sweeps from YAML: spec, expansion, a chunked resumable runner, a results store, Dask.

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
    sensitivity: {local: true}               # passed through (stored in the manifest) for pdm-sim sensitivity

Run order: the spec is validated and expanded into a *sample table* (one row per combination, SI values by
dotted path, ``sample`` = row index; grid rows in C order of the parameters as written). The table is cut into
fixed-size chunks; the last is padded (by repeating its last row) to the chunk shape so that one compiled function
serves every chunk. Each finished chunk is written atomically as ``DIR/chunks/chunk-NNNNNN.parquet``; the chunk
files are the truth, ``DIR/manifest.json`` (spec hash, seed, versions, chunk status) is the record. At the end
``DIR/summary.parquet``, ``DIR/summary.csv`` and, for grid sweeps, ``DIR/grid.nc`` are assembled from the chunk files
-- the same way after an uninterrupted run and after any number of ``kill -9`` + ``--resume``.
"""

from __future__ import annotations

import dataclasses
import difflib
import functools
import hashlib
import io
import json
import math
import os
import sys
import time
from collections import deque
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from ._config import (
    _flatten,
    config_paths,
    load_materials,
    parse_overrides,
    parse_value,
    read_yaml,
    resolve,
    unknown_path_error,
)
from ._metrics import METRIC_NAMES, STATUS, describe_flags
from ._models import MODELS
from ._params import Params, batch, field_info
from ._units import DIMENSIONS, ConfigError, parse_quantity

__all__ = [
    "DEFAULT_OUTPUTS",
    "Expansion",
    "ParamSpec",
    "SweepSpec",
    "expand_spec",
    "from_unit",
    "load_results",
    "load_spec",
    "register_cli",
    "run_sweep",
    "salib_problem",
    "sample_table",
]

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
DEFAULT_OUTPUTS = ("R", "R_max", "d_max", "d_rel", "t_quarter", "a0", "mu_required_max", "slip_margin", "slips")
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
MATERIAL_PATH = "object.material"
#: What a material supplies (materials.yaml key -> dotted path).
MATERIAL_FIELDS = (
    ("density", "object.density"),
    ("mu_static", "contact.mu_static"),
    ("mu_dynamic", "contact.mu_dynamic"),
)
DEFAULT_CHUNK = 16384  # analytical models; the twin defaults to twin.chunk_size
FORMAT = "pdm-sweep/1"
OUTPUT_UNITS = {
    "R": "m",
    "R_max": "m",
    "d_max": "m",
    "d_rel": "1",
    "t_quarter": "s",
    "a0": "m/s^2",
    "mu_required_max": "1",
    "slip_margin": "1",
    "slips": "bool",
    "flags": "bitmask (pdm._metrics.FLAGS)",
}


def _usage_error(msg: str):
    from ._cli import UsageError

    return UsageError(msg)


def _closest(word: str, valid: Iterable[str], n: int = 3) -> str:
    near = difflib.get_close_matches(str(word), sorted(valid), n=n, cutoff=0.5)
    return f" (did you mean {', '.join(repr(x) for x in near)}?)" if near else ""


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
    if isinstance(v, bool) or not isinstance(v, int | float) or int(v) != v or v < minimum:
        raise ConfigError(field, v, f"must be an integer >= {minimum}")
    return int(v)


def _parse_param(path: str, body, method: str, materials: Mapping) -> ParamSpec | tuple[str, Any]:
    """One entry of ``parameters`` -> a ParamSpec, or ("fixed", raw value) for ``value:``."""
    field = f"parameters.{path}"
    if path not in config_paths():
        raise unknown_path_error(field, body, [f"parameters.{p}" for p in config_paths()])
    if not isinstance(body, Mapping):
        raise ConfigError(field, body, "must be a mapping with values:, value:, or min:/max: (and distribution:)")
    for k in body:
        if k not in PARAM_KEYS:
            raise ConfigError(f"{field}.{k}", body[k], f"is not a parameter key{_closest(k, PARAM_KEYS)}")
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
            f"{field}.distribution", dist, f"must be one of {', '.join(DISTRIBUTIONS)}{_closest(dist, DISTRIBUTIONS)}"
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
    items = parse_overrides(overrides)
    if not items:
        return doc
    doc = dict(doc)
    params = dict(doc.get("parameters") or {})
    sections = {p.split(".")[0] for p in config_paths()}
    for key, value in items.items():
        if key in SPEC_KEYS and key not in ("parameters", "sensitivity"):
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
                f"is neither a spec key nor a parameter path{_closest(key, [*SPEC_KEYS, *config_paths()])}",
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
            raise ConfigError(f"sensitivity.{k}", v, f"is not a sensitivity key{_closest(k, SENSITIVITY_KEYS)}")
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
            from ._params import leaf_paths

            raise ConfigError(
                "sensitivity.with_respect_to", p, f"is not a continuous parameter{_closest(p, leaf_paths())}"
            )
    for o in out.get("outputs", []):
        if o not in OUTPUT_CHOICES:
            raise ConfigError("sensitivity.outputs", o, f"is not an output{_closest(o, OUTPUT_CHOICES)}")
    return out


def _jsonable(x):
    if isinstance(x, Mapping):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_jsonable(v) for v in x]
    if isinstance(x, Path):
        return str(x)
    if isinstance(x, np.generic):
        return x.item()
    return x


def _digest(obj) -> str:
    return hashlib.sha256(json.dumps(_jsonable(obj), sort_keys=True, default=str).encode()).hexdigest()


def load_spec(spec, overrides=None, base_dir: str | Path | None = None) -> SweepSpec:
    """Read and validate a sweep spec (a YAML path, or a mapping whose relative paths are taken from
    ``base_dir``). ``overrides``: ``["model=twin", "platform.slope=1.8 deg"]`` or a mapping (see ``--set``).
    Every error is a one-line :class:`~pdm.ConfigError`."""
    from ._config import resolved_inputs

    source = None
    if isinstance(spec, str | Path):
        source = Path(spec)
        doc = read_yaml(source, "spec", "a YAML mapping (name, base, method, parameters, ...)")
        root = source.resolve().parent
    else:
        doc = spec
        root = Path(base_dir or ".").resolve()
    if not isinstance(doc, Mapping):
        raise ConfigError(
            "spec", str(spec) if source else doc, "must be a YAML mapping (name, base, method, parameters, ...)"
        )
    for k in doc:
        if k not in SPEC_KEYS:
            raise ConfigError(str(k), doc[k], f"is not a sweep spec key{_closest(k, SPEC_KEYS)}")
    doc = _apply_overrides(dict(doc), overrides)

    name = doc.get("name", source.stem if source else "sweep")
    if not isinstance(name, str) or not name or any(c in name for c in "/\\\0") or name.startswith("."):
        raise ConfigError("name", name, "must be a non-empty name usable as a folder name")
    model = doc.get("model", "rolling")
    if model not in MODELS:
        raise ConfigError("model", model, f"must be one of {', '.join(MODELS)}{_closest(model, MODELS)}")
    method = doc.get("method", "grid")
    if method not in METHODS:
        raise ConfigError("method", method, f"must be one of {', '.join(METHODS)}{_closest(method, METHODS)}")
    seed = _as_int("seed", doc.get("seed", 0), 0)

    base_path = None
    flat: dict[str, Any] = {}
    if doc.get("base") is not None:
        if not isinstance(doc["base"], str):
            raise ConfigError("base", doc["base"], "must be a config path (relative to the spec)")
        base_path = (root / doc["base"]).resolve()
        if not base_path.is_file():
            raise ConfigError("base", doc["base"], f"file does not exist ({base_path})")
        flat = _flatten(read_yaml(base_path, "base", "a YAML mapping of sections"), str(base_path))
    config_dir = base_path.parent if base_path else root
    materials_all = load_materials(config_dir)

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
        if method == "sobol" and n_samples & (n_samples - 1):
            lo = 1 << (n_samples.bit_length() - 1)
            raise ConfigError("n_samples", n_samples, f"method sobol needs a power of 2 (e.g. {lo} or {lo * 2})")
        if not swept:
            raise ConfigError("parameters", dict(raw_params), f"method {method} needs at least one swept parameter")

    outputs = doc.get("outputs", list(DEFAULT_OUTPUTS))
    if isinstance(outputs, str):
        outputs = [outputs]
    if not isinstance(outputs, list) or not outputs:
        raise ConfigError("outputs", outputs, "must be a non-empty list of metric names")
    for o in outputs:
        if o not in OUTPUT_CHOICES:
            raise ConfigError(
                "outputs", o, f"is not an output (one of {', '.join(OUTPUT_CHOICES)}){_closest(o, OUTPUT_CHOICES)}"
            )
    if len(set(outputs)) != len(outputs):
        raise ConfigError("outputs", outputs, "must be distinct")
    sensitivity = _check_sensitivity(doc.get("sensitivity"), outputs)
    reference = None
    if doc.get("reference") is not None:
        reference = (root / str(doc["reference"])).resolve()
        if not reference.is_file():
            raise ConfigError("reference", doc["reference"], f"file does not exist ({reference})")

    # Base config + fixed values. A material the spec names (fixed or swept) supplies its density and friction
    # even where the base config states them: the spec is the later, more specific statement.
    spec_material = MATERIAL_PATH in fixed or any(p.path == MATERIAL_PATH for p in swept)
    if spec_material:
        for _, p in MATERIAL_FIELDS:
            if p not in fixed:
                flat.pop(p, None)
        flat.pop(MATERIAL_PATH, None)
    flat.update(fixed)
    base = resolve(flat, config_dir)
    swept_paths = {p.path for p in swept}
    if set(fixed) & swept_paths:
        raise ConfigError(f"parameters.{sorted(set(fixed) & swept_paths)[0]}", "...", "is both fixed and swept")

    materials: dict[str, dict[str, float]] = {}
    for p in swept:
        if p.categorical:
            for m in p.values:
                props = materials_all[m]
                materials[m] = {
                    path: parse_value(path, props[key])
                    for key, path in MATERIAL_FIELDS
                    if key in props and path not in fixed and path not in swept_paths
                }

    chunk_size = doc.get("chunk_size")
    if chunk_size is None:
        chunk_size = int(base.twin.chunk_size) if model == "twin" else DEFAULT_CHUNK
    chunk_size = _as_int("chunk_size", chunk_size, 1)

    hashed = {k: v for k, v in doc.items() if k not in ("description", "base", "reference", "name")}
    spec_hash = _digest(
        {"format": FORMAT, "spec": hashed, "base": resolved_inputs(base, static=True), "materials": materials}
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
        materials=materials,
        doc=_jsonable(doc),
        spec_hash=spec_hash,
    )


# ------------------------------------------------------------------------------------------------------ expansion
def _qmc(engine, d: int, seed: int):
    from scipy.stats import qmc

    cls = {"lhs": qmc.LatinHypercube, "sobol": qmc.Sobol}[engine]
    try:
        return cls(d, rng=seed)
    except TypeError:  # scipy < 1.15
        return cls(d, seed=seed)


def unit_design(spec: SweepSpec) -> np.ndarray:
    """The (n_samples, n_swept) design in the unit hypercube for random | lhs | sobol (scipy.stats.qmc)."""
    d, n = len(spec.parameters), spec.n_samples
    if spec.method == "random":
        return np.random.default_rng(spec.seed).random((n, d))
    if spec.method == "lhs":
        return _qmc("lhs", d, spec.seed).random(n)
    if spec.method == "sobol":
        return _qmc("sobol", d, spec.seed).random_base2(int(math.log2(n)))
    raise ValueError(f"no unit design for method {spec.method}")


def _add_material_columns(spec: SweepSpec, cols: dict) -> dict:
    if MATERIAL_PATH in cols:
        names = cols[MATERIAL_PATH]
        for _, path in MATERIAL_FIELDS:
            if path in spec.parameter_columns and path not in spec.swept_paths:
                lut = {m: props[path] for m, props in spec.materials.items()}
                cols[path] = np.array([lut[m] for m in names], dtype=float)
    return {c: cols[c] for c in spec.parameter_columns}


def from_unit(spec: SweepSpec, u) -> dict[str, np.ndarray]:
    """Parameter columns (SI, by dotted path) for an (n, n_swept) array of unit-hypercube samples, columns in
    the order of ``spec.parameters`` -- e.g. a SALib design made with bounds [0, 1] for every parameter."""
    u = np.atleast_2d(np.asarray(u, dtype=float))
    if u.shape[1] != len(spec.parameters):
        raise ValueError(f"unit samples have {u.shape[1]} columns, the spec sweeps {len(spec.parameters)} parameters")
    cols = {p.path: p.from_unit(u[:, j]) for j, p in enumerate(spec.parameters)}
    return _add_material_columns(spec, cols)


def salib_problem(spec: SweepSpec) -> dict:
    """A SALib ``problem`` for the spec's swept parameters in the unit hypercube (``bounds`` [0, 1] each: map
    SALib's samples with :func:`from_unit`, which applies each parameter's distribution), plus the SI bounds."""
    return {
        "num_vars": len(spec.parameters),
        "names": list(spec.swept_paths),
        "bounds": [[0.0, 1.0]] * len(spec.parameters),
        "si_bounds": [list(p.bounds()) for p in spec.parameters],
        "distributions": [("categorical" if p.values is not None else p.distribution) for p in spec.parameters],
    }


def _columns(spec: SweepSpec) -> dict[str, np.ndarray]:
    if spec.method == "grid":
        axes = [p.grid_values() for p in spec.parameters]
        idx = np.indices([len(a) for a in axes]).reshape(len(axes), -1) if axes else np.zeros((0, 1), int)
        cols = {p.path: a[ix] for p, a, ix in zip(spec.parameters, axes, idx)}
        return _add_material_columns(spec, cols)
    return from_unit(spec, unit_design(spec))


def sample_table(spec: SweepSpec):
    """The sweep's combinations as a pandas DataFrame: ``sample`` (row index, the order SALib-style analyses
    rely on) and every parameter column by dotted path in SI (``object.material`` as names)."""
    import pandas as pd

    cols = _columns(spec)
    n = spec.n_rows
    data = {"sample": np.arange(n, dtype=np.int64)}
    for c, v in cols.items():
        data[c] = np.asarray(v, dtype=object if c == MATERIAL_PATH else float)
    return pd.DataFrame(data)


class Expansion(NamedTuple):
    """What a sweep evaluates: ``pdm.evaluate(params, in_axes, spec.model)`` gives one row per ``table`` row."""

    params: Params
    in_axes: Params
    table: Any  # pandas.DataFrame


def expand_spec(spec: SweepSpec, table=None) -> Expansion:
    """The whole sweep as one batch (``params``, ``in_axes``) plus the sample table (:func:`sample_table`).
    ``table`` may be given instead (e.g. rows from a SALib design, see :func:`from_unit`)."""
    table = sample_table(spec) if table is None else table
    numeric = {c: np.asarray(table[c], dtype=float) for c in spec.numeric_columns}
    params, axes = batch(spec.base, numeric) if numeric else _single_batch(spec.base, len(table))
    return Expansion(params, axes, table)


def _single_batch(base: Params, n: int):
    """A batch of ``n`` copies of the base (a sweep with nothing swept) -- batched along the slope."""
    return batch(base, {"platform.slope": np.full(n, float(base.platform.slope))})


def load_results(out: str | Path):
    """``DIR/summary.parquet`` of a finished sweep as a pandas DataFrame."""
    import pandas as pd

    path = Path(out) / "summary.parquet"
    if not path.is_file():
        raise ConfigError("results", str(out), "has no summary.parquet (run or --resume the sweep first)")
    return pd.read_parquet(path)


# ----------------------------------------------------------------------------------------------- chunk evaluation
@dataclasses.dataclass
class _ChunkJob:
    """One chunk: rows [start, stop) of the sample table, padded to ``size`` rows. Picklable (Dask)."""

    index: int
    start: int
    stop: int
    size: int
    model: str
    base: Params
    columns: dict[str, np.ndarray]
    extra: Any = None  # optional f(params, in_axes, model) -> {name: (size,) array}, see run_sweep(extra=...)
    extra_names: tuple[str, ...] = ()


def _make_job(
    spec: SweepSpec, numeric: Mapping[str, np.ndarray], index: int, size: int, n: int, extra=None, extra_names=()
) -> _ChunkJob:
    start, stop = index * size, min((index + 1) * size, n)
    cols = {}
    for c, a in numeric.items():
        part = a[start:stop]
        if stop - start < size:
            part = np.concatenate([part, np.full(size - (stop - start), part[-1])])
        cols[c] = part
    if not cols:
        cols = {"platform.slope": np.full(size, float(spec.base.platform.slope))}
    return _ChunkJob(index, start, stop, size, spec.model, spec.base, cols, extra, tuple(extra_names))


def _dispatch(job: _ChunkJob):
    """Start evaluating a chunk (asynchronous for the jitted analytical models)."""
    from ._models import evaluate

    try:
        b, ax = batch(job.base, job.columns)
        return evaluate(b, ax, job.model), None, (b, ax)
    except Exception as e:  # any failure becomes data (rows with status 'failed'), never a crash
        return None, e, None


def _one_line(e: BaseException) -> str:
    msg = str(e).strip().splitlines()
    return f"{type(e).__name__}: {msg[0] if msg else ''}".strip().rstrip(":")[:300]


def _collect(job: _ChunkJob, handle) -> dict[str, np.ndarray]:
    """Finish a chunk: numpy arrays (blocks until the computation is done) for the real rows; on an
    exception, the rows one at a time, so that only the rows that fail are marked failed."""
    m, err, batched = handle
    n = job.stop - job.start
    if err is None:
        try:
            res = {k: np.asarray(v)[:n] for k, v in m._asdict().items()}
            res["error"] = None
            if job.extra is not None:
                res["extra"] = _extra_columns(job, *batched, n)
            return res
        except Exception as e:
            err = e
    return _rows_one_by_one(job, err)


def _extra_columns(job: _ChunkJob, b, ax, n: int) -> dict[str, np.ndarray]:
    """The caller's extra columns for a chunk (NaN where the function fails: never a crash)."""
    try:
        d = job.extra(b, ax, job.model)
        return {k: np.asarray(d[k], dtype=float).reshape(-1)[:n] for k in job.extra_names}
    except Exception:
        return {k: np.full(n, np.nan) for k in job.extra_names}


def _rows_one_by_one(job: _ChunkJob, chunk_error) -> dict[str, np.ndarray]:
    from ._models import evaluate

    n = job.stop - job.start
    res = {k: np.full(n, np.nan) for k in METRIC_NAMES}
    res["slips"] = np.zeros(n, bool)
    res["status"] = np.full(n, 3, np.int32)
    res["flags"] = np.full(n, 256, np.int32)
    errors = np.full(n, None, dtype=object)
    extra = {k: np.full(n, np.nan) for k in job.extra_names}
    for i in range(n):
        try:
            b, ax = batch(job.base, {c: a[i : i + 1] for c, a in job.columns.items()})
            m = evaluate(b, ax, job.model)
            for k, v in m._asdict().items():
                res[k][i] = np.asarray(v)[0]
        except Exception as e:
            errors[i] = f"evaluation failed: {_one_line(e)}"
            continue
        if job.extra is not None:
            for k, v in _extra_columns(job, b, ax, 1).items():
                extra[k][i] = v[0]
    res["error"] = errors
    if job.extra is not None:
        res["extra"] = extra
    return res


def _evaluate_job(job: _ChunkJob) -> dict[str, np.ndarray]:
    """Evaluate one chunk synchronously (what a Dask worker runs)."""
    return _collect(job, _dispatch(job))


_WORKER_READY = False


def _worker_evaluate(job: _ChunkJob) -> dict[str, np.ndarray]:
    """Dask task: float64 and the shared persistent compilation cache, then the chunk."""
    global _WORKER_READY
    if not _WORKER_READY:
        from ._cli import setup_jax

        setup_jax()
        _WORKER_READY = True
    if job.model == "twin" and int(getattr(job.base.twin, "threads", 1)) == 0:
        # The native twin would start one thread per core in every worker: use the worker's own thread count.
        from ._params import replace

        try:
            from distributed import get_worker

            n = int(get_worker().state.nthreads)
        except Exception:
            n = 1
        job = dataclasses.replace(job, base=replace(job.base, {"twin.threads": max(1, n)}))
    return _evaluate_job(job)


# ---------------------------------------------------------------------------------------------------------- store
def _chunk_path(out: Path, index: int) -> Path:
    return out / "chunks" / f"chunk-{index:06d}.parquet"


def _chunk_arrow(spec: SweepSpec, cols: Mapping[str, np.ndarray], job: _ChunkJob, res: Mapping):
    """The chunk's rows as an Arrow table: sample, parameters (SI), outputs, status, reason."""
    import pyarrow as pa

    n = job.stop - job.start
    data: dict[str, Any] = {"sample": pa.array(np.arange(job.start, job.stop, dtype=np.int64))}
    for c in spec.parameter_columns:
        v = cols[c][job.start : job.stop]
        data[c] = pa.array(
            v.tolist() if c == MATERIAL_PATH else np.asarray(v, dtype=float),
            pa.string() if c == MATERIAL_PATH else pa.float64(),
        )
    for o in spec.outputs:
        v = np.asarray(res[o])
        if o == "slips":
            data[o] = pa.array(v.astype(bool))
        elif o == "flags":
            data[o] = pa.array(v.astype(np.int64))
        else:
            data[o] = pa.array(v.astype(np.float64))
    for k, v in (res.get("extra") or {}).items():
        data[k] = pa.array(np.asarray(v, dtype=np.float64))
    codes = np.asarray(res["status"]).astype(np.int64)
    flags = np.asarray(res["flags"]).astype(np.int64)
    uniq, inv = np.unique(flags, return_inverse=True)
    reasons = [describe_flags(int(f)) for f in uniq]
    inv = inv.reshape(-1).astype(np.int32)
    errors = res.get("error")
    failed = None if errors is None else np.array([e is not None for e in errors], bool)
    if failed is not None and failed.any():
        codes = np.where(failed, 3, codes)
        for i in np.flatnonzero(failed):  # one dictionary entry per distinct failure message
            if errors[i] not in reasons:
                reasons.append(errors[i])
            inv[i] = reasons.index(errors[i])
    data["status"] = pa.DictionaryArray.from_arrays(pa.array(codes.astype(np.int32)), pa.array(list(STATUS))).cast(
        pa.string()
    )
    data["reason"] = pa.DictionaryArray.from_arrays(pa.array(inv), pa.array(reasons, pa.string())).cast(pa.string())
    assert len(data["sample"]) == n
    return pa.table(data)


def _arrow_bytes(table) -> bytes:
    import pyarrow.parquet as pq

    buf = io.BytesIO()
    pq.write_table(table, buf, compression="none", use_dictionary=["status", "reason", MATERIAL_PATH])
    return buf.getvalue()


def _replace_into(path: Path, data: bytes | str, fsync: bool = False):
    """Write ``data`` to a temporary name beside ``path`` and rename it into place: atomic against the process
    being killed at any moment (``kill -9``). Without ``fsync`` a power loss can leave a truncated file behind;
    ``--resume`` reads every chunk file back and recomputes one that does not read (:func:`_chunk_ok`)."""
    if fsync:
        from ._cli import atomic_write

        return atomic_write(path, data)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    with open(tmp, "wb" if isinstance(data, bytes) else "w") as fh:
        fh.write(data)
    os.replace(tmp, path)


def _write_chunk(out: Path, index: int, table):
    _replace_into(_chunk_path(out, index), _arrow_bytes(table))


def _chunk_ok(path: Path, start: int, stop: int) -> bool:
    """A chunk file on disk is complete and holds rows [start, stop) (atomic writes make partial files impossible;
    this guards against foreign files)."""
    import pyarrow.parquet as pq

    try:
        s = pq.read_table(path, columns=["sample"]).column("sample").to_numpy()
    except Exception:
        return False
    return len(s) == stop - start and (len(s) == 0 or (s[0] == start and s[-1] == stop - 1))


@functools.cache
def _versions() -> dict[str, str]:
    """Versions of the packages that determine the results (module attributes: importlib.metadata is slow)."""
    import importlib
    import platform

    from . import __version__

    out = {"python": platform.python_version(), "pdm-sim": __version__}
    for mod in ("jax", "jaxlib", "numpy", "scipy", "pandas", "pyarrow", "mujoco", "dask", "distributed"):
        try:
            out[mod] = str(importlib.import_module(mod).__version__)
        except Exception:  # not installed: not used
            pass
    return out


def _now() -> str:
    return time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())


def _write_manifest(out: Path, manifest: dict, fsync: bool = False):
    manifest["updated"] = _now()
    _replace_into(out / "manifest.json", json.dumps(_jsonable(manifest), indent=1, allow_nan=False) + "\n", fsync)


def _spec_differences(old: Mapping, new: Mapping) -> list[str]:
    diffs = []
    so, sn = old.get("spec", {}), new.get("spec", {})
    for k in sorted(set(so) | set(sn)):
        if k == "parameters":
            po, pn = so.get(k) or {}, sn.get(k) or {}
            diffs += [f"parameters.{p}" for p in sorted(set(po) | set(pn)) if po.get(p) != pn.get(p)]
        elif k not in ("description", "name") and so.get(k) != sn.get(k):
            diffs.append(k)
    bo, bn = old.get("base", {}), new.get("base", {})
    diffs += [f"base {p}" for p in sorted(set(bo) | set(bn)) if bo.get(p) != bn.get(p)]
    if old.get("table_hash") != new.get("table_hash") and not diffs:
        diffs.append("the sample table (same spec, different expansion: scipy/numpy version?)")
    if not diffs and old.get("spec_hash") != new.get("spec_hash"):
        diffs.append("materials.yaml")
    return diffs


def _table_hash(cols: Mapping[str, np.ndarray]) -> str:
    h = hashlib.sha256()
    for c, v in cols.items():
        h.update(c.encode())
        a = np.asarray(v)
        h.update(
            ("\0".join(map(str, a.tolist()))).encode()
            if a.dtype == object
            else np.ascontiguousarray(a, dtype=float).tobytes()
        )
    return h.hexdigest()


def _new_manifest(spec: SweepSpec, n: int, size: int, n_chunks: int, table_hash: str, custom_table: bool) -> dict:
    from ._config import resolved_inputs

    return {
        "format": FORMAT,
        "name": spec.name,
        "model": spec.model,
        "method": spec.method,
        "seed": spec.seed,
        "spec_hash": spec.spec_hash,
        "table_hash": table_hash,
        "custom_table": custom_table,
        "spec_file": spec.source,
        "base_file": spec.base_path,
        "reference": spec.reference,
        "spec": spec.doc,
        "base": resolved_inputs(spec.base, static=True),
        "materials": spec.materials,
        "sensitivity": spec.sensitivity,
        "n_rows": n,
        "chunk_size": size,
        "n_chunks": n_chunks,
        "columns": {"parameters": list(spec.parameter_columns), "outputs": list(spec.outputs)},
        "units": {
            **{c: DIMENSIONS[field_info(c)["dim"]][1] or "1" for c in spec.numeric_columns},
            **{o: OUTPUT_UNITS[o] for o in spec.outputs},
        },
        "versions": _versions(),
        "created": _now(),
        "status": "running",
        "chunks": {},
    }


# ---------------------------------------------------------------------------------------------------------- runner
def _progress(total: int, initial: int, name: str, enabled):
    from tqdm.auto import tqdm

    return tqdm(
        total=total,
        initial=initial,
        desc=name,
        unit="comb",
        unit_scale=total >= 10_000,
        smoothing=0.1,
        file=sys.stderr,
        disable=(not enabled) if enabled is not None else None,
        dynamic_ncols=True,
    )


def _parse_scheduler(scheduler: str | None):
    if scheduler is None:
        return None
    if hasattr(scheduler, "submit") and hasattr(scheduler, "scheduler_info"):  # a distributed.Client of the caller's
        return ("client", scheduler)
    s = str(scheduler).strip()
    if s.startswith("local:"):
        n = s.split(":", 1)[1]
        if not n.isdigit() or int(n) < 1:
            raise _usage_error(f"--scheduler: {scheduler!r}: local:N needs a worker count N >= 1 (e.g. local:2)")
        return ("local", int(n))
    if not s or " " in s:
        raise _usage_error(f"--scheduler: {scheduler!r}: must be a scheduler address (tcp://host:8786) or local:N")
    return ("address", s if "://" in s else f"tcp://{s}")


def _worker_env() -> dict[str, str]:
    """Environment of LocalCluster workers: the driver's JAX cache (shared), one thread each."""
    cache = os.environ.get("PDM_JAX_CACHE", str(Path.home() / ".cache" / "pdm-sim" / "jax"))
    xla = os.environ.get("XLA_FLAGS", "")
    if "intra_op_parallelism_threads" not in xla:
        xla = f"{xla} --xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads=1".strip()
    env = {
        "PDM_JAX_CACHE": cache,
        "XLA_FLAGS": xla,
        "OMP_NUM_THREADS": "1",
        "MKL_NUM_THREADS": "1",
        "OPENBLAS_NUM_THREADS": "1",
    }
    for k in ("JAX_PLATFORMS", "PYTHONPATH"):
        if k in os.environ:
            env[k] = os.environ[k]
    return env


def _connect(scheduler):
    """(client, cluster or None) for ``("local", N)`` or ``("address", ADDRESS)``."""
    import logging

    import dask
    from distributed import Client, LocalCluster

    kind, arg = scheduler
    if kind == "client":
        return arg, "caller's"
    if kind == "local":
        # Spawned (never forked: JAX is imported here), one thread per worker process, shared compile cache.
        with dask.config.set({"distributed.worker.multiprocessing-method": "spawn"}):
            cluster = LocalCluster(
                n_workers=arg,
                threads_per_worker=1,
                processes=True,
                dashboard_address=None,
                env=_worker_env(),
                silence_logs=logging.ERROR,
            )
        return Client(cluster), cluster
    try:
        return Client(arg, timeout="20s"), None
    except OSError as e:
        raise _usage_error(f"--scheduler: {arg!r}: cannot reach the Dask scheduler ({_one_line(e)})") from None


def _run_dask(client, jobs: Iterable[_ChunkJob], on_done):
    from distributed import as_completed

    n_workers = max(1, len(client.scheduler_info().get("workers", {})))
    window = 2 * n_workers
    it = iter(jobs)
    pending: dict[str, _ChunkJob] = {}
    ac = as_completed()

    def submit(job):
        f = client.submit(
            _worker_evaluate, job, key=f"pdm-chunk-{job.index}-{os.urandom(4).hex()}", retries=1, pure=False
        )
        pending[f.key] = job
        ac.add(f)

    for job in it:
        submit(job)
        if len(pending) >= window:
            break
    for f in ac:
        job = pending.pop(f.key)
        try:
            res = f.result()
        except Exception as e:  # a worker died twice on this chunk: its rows become 'failed' rows
            res = _rows_failed(job, f"worker failed: {_one_line(e)}")
        f.release()
        on_done(job, res)
        nxt = next(it, None)
        if nxt is not None:
            submit(nxt)


def _close(conn):
    if conn is not None and conn[1] != "caller's":
        client, cluster = conn
        client.close()
        if cluster is not None:
            cluster.close()


def _rows_failed(job: _ChunkJob, message: str) -> dict:
    n = job.stop - job.start
    res = {k: np.full(n, np.nan) for k in METRIC_NAMES}
    res["slips"] = np.zeros(n, bool)
    res["status"] = np.full(n, 3)
    res["flags"] = np.full(n, 256)
    res["error"] = np.full(n, message, dtype=object)
    res["extra"] = {k: np.full(n, np.nan) for k in job.extra_names}
    return res


def _cleanup_tmp(out: Path):
    for d in (out, out / "chunks"):
        if d.is_dir():
            for f in d.glob(".*.tmp-*"):
                f.unlink(missing_ok=True)


def run_sweep(
    spec,
    out: str | Path | None = None,
    resume: bool = False,
    scheduler: str | None = None,
    overrides=None,
    progress: bool | None = None,
    table=None,
    extra=None,
    extra_names=None,
):
    """Run a sweep: ``spec`` a YAML path or a :class:`SweepSpec`; ``out`` the results folder (default
    ``results/<name>``); ``resume`` continues an interrupted run of the same spec (a changed spec is refused);
    ``scheduler`` a Dask scheduler address, ``"local:N"`` or a ``distributed.Client`` (left open);
    ``overrides`` as ``--set``; ``table`` a custom sample table (DataFrame with the spec's parameter columns,
    e.g. a SALib design; rows kept in order).

    ``extra``, ``extra_names``: more columns per combination, computed chunk by chunk beside the model (e.g. the
    derivatives ``grad.<output>.<param>`` of a sensitivity stage): ``extra(params, in_axes, model)`` gets the
    chunk's batch (padded to the chunk shape) and returns a mapping name -> array of shape (chunk,); the columns
    ``extra_names`` follow the outputs in the summary (float64; NaN where the function fails). It must be a
    module-level function (Dask pickles it by reference); its name and the column names are part of what
    ``--resume`` checks.

    Returns the summary as a pandas DataFrame (the content of ``DIR/summary.parquet``)."""
    from ._cli import setup_jax

    t_setup = time.perf_counter()
    if not isinstance(spec, SweepSpec):
        spec = load_spec(spec, overrides)
    elif overrides:
        raise ValueError("overrides apply to a spec path; pass load_spec(path, overrides) instead")
    sched = _parse_scheduler(scheduler)
    if spec.model == "twin":
        import importlib.util

        if importlib.util.find_spec("pdm._twin") is None:
            raise _usage_error("model twin: the contact twin (pdm._twin) is not installed in this version")
    out = Path(out) if out is not None else Path("results") / spec.name
    if (extra is None) != (extra_names is None):
        raise ValueError("extra and extra_names go together")
    extra_names = tuple(extra_names or ())
    taken = {"sample", "status", "reason", *spec.parameter_columns, *spec.outputs}
    if len(set(extra_names)) != len(extra_names) or taken & set(extra_names):
        raise ValueError(f"extra_names must be distinct and new columns, got {extra_names}")
    extra_id = (
        None
        if extra is None
        else {"function": f"{extra.__module__}.{extra.__qualname__}", "columns": list(extra_names)}
    )
    custom = table is not None
    if custom:
        missing = [c for c in spec.numeric_columns if c not in table]
        if missing:
            raise ConfigError("table", missing[0], "is a parameter column of the spec missing from the table")
        cols = {c: np.asarray(table[c], dtype=object if c == MATERIAL_PATH else float) for c in spec.parameter_columns}
        n = len(table)
    else:
        cols = _columns(spec)
        n = spec.n_rows
    numeric = {c: np.asarray(v, dtype=float) for c, v in cols.items() if c != MATERIAL_PATH}
    size = max(1, min(spec.chunk_size, n))
    n_chunks = math.ceil(n / size)
    table_hash = _table_hash(cols)

    fresh = _new_manifest(spec, n, size, n_chunks, table_hash, custom)
    man_path = out / "manifest.json"
    if man_path.exists():
        try:
            old = json.loads(man_path.read_text())
        except (OSError, ValueError):
            raise _usage_error(
                f"{out}: manifest.json is unreadable; move the folder away or choose another --out"
            ) from None
        if not resume:
            raise _usage_error(
                f"{out}: holds a sweep already (manifest.json): pass --resume to continue it, or choose another --out"
            )
        if old.get("extra") != extra_id:
            raise _usage_error(
                f"--resume: {out} was started with extra columns {old.get('extra')}, not {extra_id}; start a new --out"
            )
        if old.get("spec_hash") != spec.spec_hash or old.get("table_hash") != table_hash:
            diffs = _spec_differences(old, fresh)
            raise _usage_error(
                f"--resume: the spec differs from the one that started {out} (changed: {', '.join(diffs) or 'spec hash'});"
                " refusing to mix results: restore the spec, or start a new --out"
            )
        manifest = old
        manifest["versions_resumed"] = fresh["versions"]
    else:
        if (out / "chunks").is_dir() and any((out / "chunks").iterdir()):
            raise _usage_error(f"{out}: holds chunk files but no manifest.json; choose another --out")
        manifest = None
    # Reach the cluster before anything is written: a scheduler that cannot be reached leaves no folder behind.
    conn = _connect(sched) if sched is not None else None
    try:
        if manifest is None:
            manifest = fresh
            manifest["extra"] = extra_id
            manifest["columns"]["extra"] = list(extra_names)
            out.mkdir(parents=True, exist_ok=True)
            _write_manifest(out, manifest, fsync=True)
    except BaseException:
        _close(conn)
        raise
    _cleanup_tmp(out)
    (out / "chunks").mkdir(parents=True, exist_ok=True)

    # What is done is what is on disk (chunk files are written atomically, the manifest follows them).
    done: set[int] = set()
    for k in range(n_chunks):
        p = _chunk_path(out, k)
        if p.is_file():
            if _chunk_ok(p, k * size, min((k + 1) * size, n)):
                done.add(k)
            else:
                p.unlink()
    chunks = {int(k): v for k, v in manifest.get("chunks", {}).items() if int(k) in done}
    for k in done:
        chunks.setdefault(k, {"status": "done", "rows": [k * size, min((k + 1) * size, n)]})
    todo = [k for k in range(n_chunks) if k not in done]

    setup_jax()
    throttle = float(os.environ.get("PDM_SWEEP_THROTTLE", "0") or 0)  # testing aid: seconds of sleep per chunk
    done_rows = sum(min((k + 1) * size, n) - k * size for k in done)
    bar = _progress(n, done_rows, spec.name, progress)
    last_manifest = [time.monotonic()]
    t_start = {}

    sink = _Sink(out, spec, n_chunks, done, keep=n <= KEEP_IN_MEMORY_ROWS)

    def on_done(job: _ChunkJob, res):
        sink.put(job.index, _chunk_arrow(spec, cols, job, res))
        chunks[job.index] = {
            "status": "done",
            "rows": [job.start, job.stop],
            "seconds": round(time.monotonic() - t_start.get(job.index, time.monotonic()), 4),
        }
        bar.update(job.stop - job.start)
        now = time.monotonic()
        if now - last_manifest[0] > 2.0:
            manifest["chunks"] = {str(k): chunks[k] for k in sorted(chunks)}
            _write_manifest(out, manifest)
            last_manifest[0] = now
        if throttle:
            time.sleep(throttle)

    def jobs():
        for k in todo:
            t_start[k] = time.monotonic()
            yield _make_job(spec, numeric, k, size, n, extra, extra_names)

    t_chunks = time.perf_counter()
    complete = False
    try:
        if sched is None:
            # One chunk in flight while the previous one is stored: JAX dispatch is asynchronous.
            inflight: deque = deque()
            for job in jobs():
                inflight.append((job, _dispatch(job)))
                if len(inflight) > 1:
                    j, h = inflight.popleft()
                    on_done(j, _collect(j, h))
            while inflight:
                j, h = inflight.popleft()
                on_done(j, _collect(j, h))
        else:
            _run_dask(conn[0], jobs(), on_done)
        complete = True
    finally:
        _close(conn)
        bar.close()
        t_end = time.perf_counter()
        summary = sink.close(complete)
        manifest["chunks"] = {str(k): chunks[k] for k in sorted(chunks)}
        manifest["timing"] = {
            "setup_s": round(t_chunks - t_setup, 4),
            "chunks_s": round(t_end - t_chunks, 4),
            "store_tail_s": round(time.perf_counter() - t_end, 4),
        }
        if not complete:
            _write_manifest(out, manifest)
    return _finalize(out, spec, manifest, summary, sink.counts, grid=(spec.method == "grid" and not custom))


def _netcdf_engine() -> str | None:
    import importlib.util

    if importlib.util.find_spec("h5netcdf") and importlib.util.find_spec("h5py"):
        return "h5netcdf"
    if importlib.util.find_spec("netCDF4"):
        return "netcdf4"
    return None


def _write_grid(out: Path, spec: SweepSpec, summary):
    """``grid.nc``: one dimension per swept parameter (coordinates SI; a material's density and friction as
    coordinates along its dimension), every output plus sample, status and reason as variables."""
    import xarray as xr

    engine = _netcdf_engine()
    if engine is None:
        return None
    dims = list(spec.swept_paths)
    shape = spec.grid_shape()
    coords: dict[str, Any] = {}
    for p in spec.parameters:
        v = p.grid_values()
        coords[p.path] = (p.path, np.asarray(v, dtype=str) if p.categorical else np.asarray(v, dtype=float))
    if MATERIAL_PATH in dims:
        for path in spec.parameter_columns:
            if path not in dims:
                vals = [spec.materials[m][path] for m in spec.parameters[dims.index(MATERIAL_PATH)].values]
                coords[path] = (MATERIAL_PATH, np.asarray(vals, dtype=float))
    data = {}
    for name in [c for c in summary.column_names if c not in spec.parameter_columns]:
        col = summary.column(name).to_numpy(zero_copy_only=False)
        if name in ("status", "reason"):
            col = np.asarray(col, dtype=str)
        data[name] = (dims, col.reshape(shape))
    ds = xr.Dataset(data, coords=coords)
    for c in spec.numeric_columns:
        if c in ds:
            ds[c].attrs["units"] = DIMENSIONS[field_info(c)["dim"]][1] or "1"
    for o in spec.outputs:
        ds[o].attrs["units"] = OUTPUT_UNITS[o]
    ds.attrs.update({"sweep": spec.name, "model": spec.model, "spec_hash": spec.spec_hash, "producer": "pdm-sim sweep"})
    tmp = out / f".grid.nc.tmp-{os.getpid()}"
    ds.to_netcdf(tmp, engine=engine)
    data_bytes = tmp.read_bytes()
    tmp.unlink()
    _replace_into(out / "grid.nc", data_bytes)
    return out / "grid.nc"


KEEP_IN_MEMORY_ROWS = 4_000_000  # above this the summary is read back from summary.parquet instead of kept


def _fsync_replace(tmp: Path, dest: Path):
    """Rename a finished summary file into place (atomic against kill -9, like the chunk files)."""
    os.replace(tmp, dest)


class _Sink:
    """Stores finished chunks on a background thread, in the order they finish (chunk files, atomically), and
    streams them in sample order into summary.parquet / summary.csv (temporary names until :meth:`close`).
    Chunks finished by an earlier, interrupted run are read from their files when their turn comes, so an
    interrupted-and-resumed run writes exactly the bytes of an uninterrupted one."""

    def __init__(self, out: Path, spec: SweepSpec, n_chunks: int, on_disk: set[int], keep: bool):
        from concurrent.futures import ThreadPoolExecutor

        self.out, self.spec, self.n_chunks, self.on_disk, self.keep = out, spec, n_chunks, set(on_disk), keep
        self.pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="pdm-sweep-store")
        self.futures: deque = deque()
        self.pending: dict[int, Any] = {}
        self.tables: list = []
        self.next = 0
        self.rows = 0
        self.counts = dict.fromkeys(STATUS, 0)
        self.tmp_pq = out / f".summary.parquet.tmp-{os.getpid()}"
        self.tmp_csv = out / f".summary.csv.tmp-{os.getpid()}"
        self.pq_writer = self.csv_writer = None
        self.schema = None

    def put(self, index: int, table):
        """Queue a newly computed chunk (returns at once; errors surface in a later call)."""
        while self.futures and self.futures[0].done():
            self.futures.popleft().result()
        self.futures.append(self.pool.submit(self._store, index, table))

    def _store(self, index: int, table):
        _write_chunk(self.out, index, table)
        self.pending[index] = table
        self._drain()

    def _drain(self):
        import pyarrow.parquet as pq

        while self.next < self.n_chunks:
            if self.next in self.pending:
                t = self.pending.pop(self.next)
            elif self.next in self.on_disk:
                t = pq.read_table(_chunk_path(self.out, self.next))
            else:
                return
            self._append(t)
            self.next += 1

    def _append(self, t):
        import pyarrow.csv as pacsv
        import pyarrow.parquet as pq

        if self.schema is None:
            self.schema = t.schema.with_metadata({"pdm.spec_hash": self.spec.spec_hash, "pdm.name": self.spec.name})
            self.pq_writer = pq.ParquetWriter(
                self.tmp_pq, self.schema, compression="zstd", use_dictionary=["status", "reason", MATERIAL_PATH]
            )
            self.csv_writer = pacsv.CSVWriter(self.tmp_csv, self.schema)
        t = t.replace_schema_metadata(self.schema.metadata)
        sample = t.column("sample").to_numpy()
        if len(sample) and sample[0] != self.rows:
            raise RuntimeError(f"{self.out}: chunk {self.next} starts at sample {sample[0]}, expected {self.rows}")
        self.rows += len(sample)
        self.pq_writer.write_table(t)
        self.csv_writer.write_table(t)
        status = t.column("status").to_numpy(zero_copy_only=False)
        for st in STATUS:
            self.counts[st] += int(np.sum(status == st))
        if self.keep:
            self.tables.append(t)

    def close(self, complete: bool):
        """Wait for the store; with ``complete``, finish and rename the summary files and return the summary
        as an Arrow table. Without (an interruption), drop the partial summary."""
        try:
            while self.futures:
                self.futures.popleft().result()
            if complete:
                self.pool.submit(self._drain).result()
        finally:
            self.pool.shutdown(wait=True)
            for w in (self.pq_writer, self.csv_writer):
                if w is not None:
                    w.close()
        if not complete:
            self.tmp_pq.unlink(missing_ok=True)
            self.tmp_csv.unlink(missing_ok=True)
            return None
        if self.next != self.n_chunks:
            raise RuntimeError(f"{self.out}: chunk {self.next} missing after the run")
        _fsync_replace(self.tmp_pq, self.out / "summary.parquet")
        _fsync_replace(self.tmp_csv, self.out / "summary.csv")
        if self.keep:
            import pyarrow as pa

            return pa.concat_tables(self.tables) if self.tables else None
        import pyarrow.parquet as pq

        return pq.read_table(self.out / "summary.parquet")


def _finalize(out: Path, spec: SweepSpec, manifest: dict, summary, counts: Mapping[str, int], grid: bool):
    """After the sink closed: grid.nc for grid sweeps, the manifest marked complete; the summary as pandas."""
    if len(summary) != manifest["n_rows"] or not np.array_equal(
        summary.column("sample").to_numpy(), np.arange(len(summary))
    ):
        raise RuntimeError(f"{out}: chunk files do not cover samples 0..{manifest['n_rows'] - 1} exactly once")
    files = {"summary_parquet": "summary.parquet", "summary_csv": "summary.csv"}
    if grid and _write_grid(out, spec, summary) is not None:
        files["grid_netcdf"] = "grid.nc"
    manifest["counts"] = dict(counts)
    manifest["files"] = files
    manifest["status"] = "complete"
    _write_manifest(out, manifest)
    return summary.to_pandas()


# ------------------------------------------------------------------------------------------------------------- CLI
def register_cli(sub):
    p = sub.add_parser(
        "sweep",
        help="run a parameter sweep from a YAML spec (chunked, resumable, Dask-ready)",
        description="Expand SPEC.yaml into combinations, evaluate them in fixed-size chunks and write "
        "DIR/summary.parquet, DIR/summary.csv (and DIR/grid.nc for grids). See docs/sweeps.md.",
    )
    p.add_argument("spec", help="sweep spec (e.g. sweeps/table1_slope.yaml)")
    p.add_argument("--out", metavar="DIR", help="results folder (default results/<name>)")
    p.add_argument("--resume", action="store_true", help="continue an interrupted run in DIR (same spec only)")
    p.add_argument("--scheduler", metavar="ADDRESS|local:N", help="Dask scheduler address, or local:N worker processes")
    p.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="PATH=VALUE",
        help="model=twin, seed=1, platform.slope='1.8 deg', ...",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--dry-run", action="store_true", help="validate the spec and print the plan, run nothing")
    p.set_defaults(func=cmd_sweep)
    from ._compare import register_cli as register_compare

    register_compare(sub)


def cmd_sweep(args) -> int:
    spec = load_spec(args.spec, args.overrides)
    _parse_scheduler(args.scheduler)
    out = Path(args.out) if args.out else Path("results") / spec.name
    n = spec.n_rows
    size = max(1, min(spec.chunk_size, n))
    if args.dry_run:
        print(
            f"sweep {spec.name}: model {spec.model}, method {spec.method}, {n} combinations in {math.ceil(n / size)} chunks of {size}"
        )
        for p in spec.parameters:
            what = f"{len(p.values)} values" if p.values is not None else f"{p.distribution} [{p.low}, {p.high}]"
            print(f"  {p.path}: {what}")
        print(f"  outputs: {', '.join(spec.outputs)}; results -> {out}")
        return 0
    t0 = time.perf_counter()
    df = run_sweep(
        spec, out=out, resume=args.resume, scheduler=args.scheduler, progress=False if args.no_progress else None
    )
    counts = df["status"].value_counts()
    parts = ", ".join(f"{int(counts[s])} {s}" for s in STATUS if s in counts)
    print(f"{spec.name}: {len(df)} combinations ({parts}) in {time.perf_counter() - t0:.1f} s")
    files = ["summary.parquet", "summary.csv"] + (
        ["grid.nc"] if (out / "grid.nc").is_file() and spec.method == "grid" else []
    )
    print(f"wrote {', '.join(str(out / f) for f in files)}")
    if spec.sensitivity and (spec.sensitivity.get("local") or spec.sensitivity.get("global")):
        from ._report import add_sensitivity  # the spec asks for it: same products as pdm-sim sensitivity

        add_sensitivity(out, spec, df, progress=not args.no_progress)
    return 0

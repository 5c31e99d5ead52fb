"""A sweep spec expanded into its combinations (pure): the sample table and the batch that evaluates it.

The sample table has one row per combination, SI values by dotted path and ``sample`` = the row index (grid rows
in C order of the parameters as written; random/lhs/sobol designs from ``numpy``/``scipy.stats.qmc`` in the unit
hypercube, mapped through each parameter's distribution). Analyses (SALib) rely on that order.
"""

from __future__ import annotations

import hashlib
import math
from collections.abc import Mapping
from typing import Any, NamedTuple

import numpy as np

from ..core.config import MATERIAL_FIELDS, MATERIAL_PATH
from ..core.params import Params, batch
from .spec import SweepSpec

__all__ = [
    "Expansion",
    "columns",
    "expand_spec",
    "from_unit",
    "salib_problem",
    "sample_table",
    "table_hash",
    "unit_design",
]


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


def columns(spec: SweepSpec) -> dict[str, np.ndarray]:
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

    cols = columns(spec)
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


def table_hash(cols: Mapping[str, np.ndarray]) -> str:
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

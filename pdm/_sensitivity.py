"""Which parameters matter: local derivatives at every combination (forward-mode AD) and global variance shares
(Sobol indices and Morris screening through SALib).

Local: ``grad.<output>.<param>`` = d output / d param in SI, and ``elasticity.<output>.<param>`` =
(d y / d p) (p / y) = d ln y / d ln p -- dimensionless, comparable across parameters (undefined, NaN, where y or p
is 0; the raw derivative is kept for those). Derivatives come from one batched ``jacfwd`` over the chosen
parameters (k tangents in one pass), exact for the analytical models. For the twin they come from MJX's forward
mode and carry a reliability flag (see :mod:`pdm._twin`).

Global: SALib's Saltelli/Sobol design (N (D + 2) rows without second-order indices) or Morris trajectories
(r (D + 1) rows) in the unit hypercube, mapped through each parameter's distribution by the sweep spec, evaluated
in batch, analysed in sample order.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence

import jax
import jax.numpy as jnp
import numpy as np

from . import _models
from ._metrics import Metrics
from ._params import Params, get, leaf_paths, replace

__all__ = [
    "DIFFERENTIABLE_OUTPUTS",
    "global_indices",
    "local_sensitivity",
    "morris_indices",
    "sobol_indices",
]

DIFFERENTIABLE_OUTPUTS = ("R", "R_max", "d_max", "d_rel", "t_quarter", "a0", "mu_required_max", "slip_margin")


def _check_wrt(wrt: Sequence[str]):
    valid = set(leaf_paths())
    for p in wrt:
        if p not in valid:
            from ._config import unknown_path_error

            raise unknown_path_error(p, p, sorted(valid))


@functools.partial(jax.jit, static_argnames=("in_axes", "model", "outputs", "wrt"))
def _jac_chunk(params, in_axes, model: str, outputs: tuple, wrt: tuple, safe):
    def one(p):
        x0 = jnp.stack([jnp.asarray(get(p, w), dtype=float) for w in wrt])

        def f(x):
            q = replace(p, dict(zip(wrt, x)))
            m = _models._safe_metrics(q, safe, model)
            y = jnp.stack([jnp.asarray(getattr(m, o), dtype=float) for o in outputs])
            return y, y

        jac, y = jax.jacfwd(f, has_aux=True)(x0)
        return y, jac, x0

    return jax.vmap(one, in_axes=(in_axes,))(params)


def local_sensitivity(
    params: Params,
    in_axes,
    model: str = "rolling",
    outputs: Sequence[str] = DIFFERENTIABLE_OUTPUTS,
    wrt: Sequence[str] | None = None,
    chunk_size: int = 8192,
) -> dict[str, np.ndarray]:
    """Derivatives of ``outputs`` w.r.t. the parameters ``wrt`` (dotted paths; default: those varied in
    ``in_axes``) at every row of a batch. Returns columns ``grad.<out>.<param>`` and ``elasticity.<out>.<param>``,
    each of shape (N,). Invalid rows are NaN. Fixed-shape chunks (the last padded) reuse one compilation."""
    if model == "twin":
        from . import _twin

        return _twin.local_sensitivity(params, in_axes, outputs=outputs, wrt=wrt)
    outputs = tuple(o for o in outputs if o in DIFFERENTIABLE_OUTPUTS)
    flat_p, tree = jax.tree_util.tree_flatten(params)
    flat_a = jax.tree_util.tree_flatten(in_axes, is_leaf=lambda x: x is None)[0]
    if wrt is None:
        paths = leaf_paths()
        axes_by_path = {p: get(in_axes, p) for p in paths}
        wrt = [p for p in paths if axes_by_path[p] == 0]
    wrt = tuple(wrt)
    _check_wrt(wrt)
    sizes = {np.shape(x)[0] for x, a in zip(flat_p, flat_a) if a == 0}
    n = sizes.pop() if sizes else 1
    chunk = min(int(chunk_size), n)
    ys, js, xs = [], [], []
    safe = _models.stand_in(params)
    for start in range(0, n, chunk):
        idx = np.minimum(np.arange(start, start + chunk), n - 1)
        part = [np.asarray(x)[idx] if a == 0 else x for x, a in zip(flat_p, flat_a)]
        y, j, x = _jac_chunk(jax.tree_util.tree_unflatten(tree, part), in_axes, model, outputs, wrt, safe)
        ys.append(np.asarray(y))
        js.append(np.asarray(j))
        xs.append(np.asarray(x))
    y = np.concatenate(ys)[:n]  # (N, n_out)
    jac = np.concatenate(js)[:n]  # (N, n_out, n_wrt)
    x = np.concatenate(xs)[:n]  # (N, n_wrt)
    out = {}
    with np.errstate(divide="ignore", invalid="ignore"):
        for i, o in enumerate(outputs):
            for k, w in enumerate(wrt):
                g = jac[:, i, k]
                out[f"grad.{o}.{w}"] = g
                e = g * x[:, k] / y[:, i]
                out[f"elasticity.{o}.{w}"] = np.where((y[:, i] != 0) & (x[:, k] != 0) & np.isfinite(e), e, np.nan)
    return out


# ---------------------------------------------------------------------------------------------------- global
def _finite_or_mean(y: np.ndarray) -> tuple[np.ndarray, int]:
    """Sobol/Morris estimators need a value at every design point: non-finite outputs (invalid combinations,
    t_quarter = inf when the object never turns by pi/2) are replaced by the mean of the finite ones and counted."""
    bad = ~np.isfinite(y)
    if bad.all():
        return np.zeros_like(y), int(bad.sum())
    return np.where(bad, np.mean(y[~bad]), y), int(bad.sum())


def _analyse(func, X, names, outputs, analyze, keys):
    """Evaluate ``func`` on the design ``X`` and run one SALib ``analyze(y)`` per output; one row per
    (output, parameter) with the result fields ``keys`` (samples stay in SALib's order)."""
    Y = func(X)
    Y = Y if isinstance(Y, dict) else {"y": Y}
    rows = []
    for o, y in Y.items():
        if outputs is not None and o not in outputs:
            continue
        y, n_bad = _finite_or_mean(np.asarray(y, dtype=float))
        res = analyze(y)
        for j, name in enumerate(names):
            row = {"output": o, "parameter": name, **{k: float(res[k][j]) for k in keys}}
            rows.append(row | {"n_replaced": n_bad, "n_model_runs": len(X)})
    return rows


def sobol_indices(func, problem: dict, n_base: int, seed: int = 0, outputs: Sequence[str] | None = None):
    """First-order and total Sobol indices with 95% bootstrap intervals, SALib's Saltelli scheme.

    ``func(X)`` maps the (N (D + 2), D) design (in ``problem``'s bounds) to a dict of output arrays (or one array).
    Returns a list of rows {output, parameter, S1, S1_conf, ST, ST_conf, n_replaced, n_model_runs}.
    """
    from SALib.analyze import sobol as sobol_analyze
    from SALib.sample import sobol as sobol_sample

    X = sobol_sample.sample(problem, n_base, calc_second_order=False, seed=seed)

    def analyze(y):
        return sobol_analyze.analyze(problem, y, calc_second_order=False, print_to_console=False, seed=seed)

    return _analyse(func, X, problem["names"], outputs, analyze, ("S1", "S1_conf", "ST", "ST_conf"))


def morris_indices(func, problem: dict, n_trajectories: int, num_levels: int = 4, seed: int = 0, outputs=None):
    """Morris elementary effects (mu*, sigma, mu*_conf) -- the cheap screening alternative, r (D + 1) runs."""
    from SALib.analyze import morris as morris_analyze
    from SALib.sample import morris as morris_sample

    X = morris_sample.sample(problem, n_trajectories, num_levels=num_levels, seed=seed)

    def analyze(y):
        return morris_analyze.analyze(problem, X, y, num_levels=num_levels, print_to_console=False, seed=seed)

    return _analyse(func, X, problem["names"], outputs, analyze, ("mu_star", "mu_star_conf", "sigma"))


def global_indices(spec, method: str | None = None, outputs: Sequence[str] | None = None):
    """Sobol (or Morris) indices of a sweep spec's outputs over its swept ranges, the model evaluated in batch.

    The SALib design lives in the unit hypercube; ``pdm._sweep.from_unit`` maps it through each parameter's
    distribution (uniform, log-uniform, normal, categorical), so the indices are those of the spec's input law.
    Returns (method, rows as a pandas DataFrame).
    """
    import pandas as pd

    from . import _sweep

    sens = dict(spec.sensitivity or {})
    method = method or sens.get("global") or "sobol"
    outputs = list(outputs or sens.get("outputs") or [o for o in spec.outputs if o in DIFFERENTIABLE_OUTPUTS])
    problem = _sweep.salib_problem(spec)
    problem = {k: problem[k] for k in ("num_vars", "names", "bounds")}
    seed = int(spec.seed or 0)

    def func(X):
        cols = _sweep.from_unit(spec, X)
        table = pd.DataFrame({"sample": np.arange(len(X)), **cols})
        exp = _sweep.expand_spec(spec, table)
        m: Metrics = _models.evaluate(exp.params, exp.in_axes, spec.model)
        return {o: np.asarray(getattr(m, o), dtype=float) for o in outputs}

    if method == "sobol":
        rows = sobol_indices(func, problem, int(sens.get("n_base", 1024)), seed=seed, outputs=outputs)
    elif method == "morris":
        rows = morris_indices(
            func,
            problem,
            int(sens.get("n_trajectories", 64)),
            num_levels=int(sens.get("num_levels", 4)),
            seed=seed,
            outputs=outputs,
        )
    else:
        raise ValueError(f"unknown global method {method!r}")
    return method, pd.DataFrame(rows)

"""Robust design under fabrication tolerances: maximise the yield by gradients (pure numerics).

The yield is a probability, a step function of every sample: its Monte Carlo estimate has no useful gradient.
What is differentiated here is a *smoothed* Monte Carlo yield with common random numbers: ``n`` deviation
samples are drawn once (scrambled Sobol', the spec's copula and marginals: :func:`pdm.sweep.tolerance.deviations`)
and held fixed while the design moves, and each requirement's indicator is replaced by a product of logistic
steps of width ``smooth`` x its half-width,

    Y_s(x) = 1/n sum_k prod_req sigma((y_k(x) - low) / h) sigma((high - y_k(x)) / h),   y_k(x) = f(x + dev_k),

which is differentiable (reverse mode through the batch engine's traced call, :func:`pdm.models.batch.evaluate`)
and, with the samples fixed, a smooth deterministic function that L-BFGS-B (scipy, with the free parameters'
bounds) can climb. The alternative, the linearised variance (``J Sigma J^T``, a Gaussian yield), needs second
derivatives of the model and is exact only while the metric is linear over the band; the smoothed CRN yield works
for any requirement (one-sided, several at once, slip) and its bias (the logistic width) vanishes at the optimum
when the band is well inside the corridor. The other objective, ``p95``, minimises the 95th percentile of
|metric - centre| of the one two-sided requirement over the same fixed samples (``jnp.percentile``: piecewise
linear in the sorted values, differentiable almost everywhere). Either result is then *checked* by an independent
Monte Carlo with another seed (the runner: :func:`pdm.runner.run_robust`), never trusted on the optimiser's own
samples.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from ..core.flags import Status
from ..core.params import bounds_of, get, no_validation, replace
from ..models.batch import evaluate
from ..sweep.tolerance import Requirement, ToleranceSpec, deviations, mc_scores

__all__ = ["OBJECTIVES", "RobustResult", "quantile_metric", "robust_yield", "smoothed_yield"]

DEFAULT_GRADIENT_SAMPLES = 1024
SMOOTH = 0.1
#: ``yield``: maximise the smoothed yield; ``p95``: minimise the 95th percentile of |metric - centre| over the CRN
#: samples (the metric and centre of the one two-sided requirement, e.g. ``R_max: 1000 mm +/- 10 mm``).
OBJECTIVES = ("yield", "p95")


class RobustResult(NamedTuple):
    """The robust design: ``values`` (free path -> SI), the objective (smoothed yield, or p95 of the deviation in
    SI) on the gradient's samples at the start and at the end, the optimiser's iteration count and message."""

    values: dict
    start: dict
    smoothed_start: float
    smoothed_end: float
    iterations: int
    message: str
    objective: str = "yield"


def _traced_batch(base, cols: Mapping[str, object]):
    """A batch whose columns may be tracers (``core.params.batch`` converts to NumPy)."""
    params = replace(base, dict(cols))
    with no_validation():
        axes = jax.tree_util.tree_map(lambda _: None, base)
        axes = replace(axes, dict.fromkeys(cols, 0))
    return params, axes


def _indicator(req: Requirement, y, smooth: float):
    finite = jnp.isfinite(y)
    y = jnp.where(finite, y, 0.0)
    two = np.isfinite(req.low) and np.isfinite(req.high)
    scale = 0.5 * (req.high - req.low) if two else max(abs(req.low if np.isfinite(req.low) else req.high), 1e-3)
    h = smooth * scale
    s = jnp.ones_like(y)
    if np.isfinite(req.low):
        s = s * jax.nn.sigmoid((y - req.low) / h)
    if np.isfinite(req.high):
        s = s * jax.nn.sigmoid((req.high - y) / h)
    return jnp.where(finite, s, 0.0)


def smoothed_yield(tspec: ToleranceSpec, free: tuple[str, ...], dev: np.ndarray, model: str, smooth: float = SMOOTH):
    """``f(x)``: the smoothed yield (scalar) of the design with free parameters ``x`` (SI, order ``free``) over
    the fixed deviations ``dev`` (n, D). Pure JAX, differentiable."""
    base = tspec.sweep.base
    dev = jnp.asarray(dev)

    def f(x):
        cols = {}
        for p in free:
            cols[p] = jnp.full(dev.shape[0], x[free.index(p)])
        for i, p in enumerate(tspec.paths):
            centre = cols[p] if p in cols else jnp.full(dev.shape[0], float(get(base, p)))
            cols[p] = centre + dev[:, i]
        b, ax = _traced_batch(base, cols)
        m = evaluate(b, ax, model)
        ok = (m.status == Status.OK).astype(float)
        s = ok
        for r in tspec.requirements:
            s = s * _indicator(r, getattr(m, r.metric), smooth)
        return jnp.mean(s)

    return f


def quantile_metric(tspec: ToleranceSpec) -> Requirement:
    """The two-sided requirement whose deviation from its centre the ``p95`` objective minimises."""
    two = [r for r in tspec.requirements if np.isfinite(r.low) and np.isfinite(r.high)]
    if len(two) != 1:
        raise ValueError("the p95 objective needs exactly one two-sided requirement (e.g. R_max: 1000 mm +/- 10 mm)")
    return two[0]


def p95_deviation(tspec: ToleranceSpec, free: tuple[str, ...], dev: np.ndarray, model: str, q: float = 95.0):
    """``f(x)``: the ``q``-th percentile of |metric - centre| over the fixed deviations (rows that are not status
    ok count as 10 x the half-width: a slipping object is off the corridor). Pure JAX, differentiable a.e."""
    req = quantile_metric(tspec)
    centre, half = 0.5 * (req.low + req.high), 0.5 * (req.high - req.low)
    base = tspec.sweep.base
    dev = jnp.asarray(dev)

    def f(x):
        cols = {p: jnp.full(dev.shape[0], x[free.index(p)]) for p in free}
        for i, p in enumerate(tspec.paths):
            centre_p = cols[p] if p in cols else jnp.full(dev.shape[0], float(get(base, p)))
            cols[p] = centre_p + dev[:, i]
        m = evaluate(*_traced_batch(base, cols), model)
        y = getattr(m, req.metric)
        ok = (m.status == Status.OK) & jnp.isfinite(y)
        d = jnp.where(ok, jnp.abs(jnp.where(ok, y, centre) - centre), 10.0 * half)
        return jnp.percentile(d, q)

    return f


def _box(bounds: Mapping[str, tuple[float, float]]) -> tuple[np.ndarray, np.ndarray]:
    """The stated (low, high) [SI] of each free parameter, kept inside its validity rules
    (:func:`pdm.core.params.bounds_of`: the optimiser never proposes a design the rules refuse)."""
    lo, hi = [], []
    for p, (a, b) in bounds.items():
        rlo, rhi = bounds_of(p)
        lo.append(a if rlo is None else max(a, rlo))
        hi.append(b if rhi is None else min(b, rhi))
    return np.array(lo, dtype=float), np.array(hi, dtype=float)


def robust_yield(
    tspec: ToleranceSpec,
    bounds: Mapping[str, tuple[float, float]],
    start: Mapping[str, float],
    model: str = "rolling",
    n: int = DEFAULT_GRADIENT_SAMPLES,
    seed: int = 0,
    smooth: float = SMOOTH,
    max_iter: int = 60,
    objective: str = "yield",
) -> RobustResult:
    """Maximise the smoothed CRN yield (``objective`` 'yield') or minimise the p95 of the deviation from the
    two-sided requirement's centre ('p95') over the free parameters (``bounds`` path -> (low, high), SI) from
    ``start`` (path -> SI; the nominal design), by L-BFGS-B on the unit box with the exact gradient."""
    from scipy.optimize import minimize

    free = tuple(bounds)
    lo, hi = _box(bounds)
    x0 = np.clip(np.array([start[p] for p in free], dtype=float), lo, hi)
    dev = deviations(tspec, mc_scores(tspec, n, seed))
    if objective not in OBJECTIVES:
        raise ValueError(f"objective must be one of {OBJECTIVES}, got {objective!r}")
    if objective == "yield":
        f = smoothed_yield(tspec, free, dev, model, smooth)
        sign = -1.0  # maximise
    else:
        req = quantile_metric(tspec)
        scale = 0.5 * (req.high - req.low)  # the objective in half-widths: O(1) for the optimiser
        g = p95_deviation(tspec, free, dev, model)
        f = lambda x: g(x) / scale  # noqa: E731
        sign = 1.0
    vg = jax.jit(jax.value_and_grad(lambda t: sign * f(jnp.asarray(lo) + t * jnp.asarray(hi - lo))))

    def fun(t):
        v, g = vg(jnp.asarray(t))
        v, g = float(v), np.asarray(g, dtype=float)
        if not np.isfinite(v) or not np.all(np.isfinite(g)):
            return 1.0, np.zeros_like(g)
        return v, g

    t0 = (x0 - lo) / (hi - lo)
    y0 = fun(t0)[0]
    res = minimize(fun, t0, jac=True, method="L-BFGS-B", bounds=[(0.0, 1.0)] * len(free), options={"maxiter": max_iter})
    x = lo + np.asarray(res.x) * (hi - lo)
    unit = 1.0 if objective == "yield" else 0.5 * (quantile_metric(tspec).high - quantile_metric(tspec).low)
    return RobustResult(
        {p: float(v) for p, v in zip(free, x)},
        {p: float(v) for p, v in zip(free, x0)},
        float(sign * y0 * unit),
        float(sign * res.fun * unit),
        int(res.nit),
        str(res.message),
        objective,
    )

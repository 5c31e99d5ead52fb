"""Calibration: fit parameters of a model to tracked trajectories and summary tables (``pdm-sim fit``).

A fit is a weighted least-squares problem over the free parameters x (SI): residuals r(x) in units of each
datum's standard deviation, cost = 0.5 * sum r^2. Bounds are handled by a smooth transform to an unconstrained
vector z (sigmoid between two bounds, a scaled softplus above a lower bound, an affine map when unbounded), and
the cost is minimised in z by optax -- optionally a few Adam steps, then L-BFGS with a zoom line search -- in one
jitted ``lax.while_loop`` (:func:`minimize`). The model is one jitted function per problem structure returning
cost, gradient, residuals, their Jacobian and the predictions (:func:`_compiled`); data, base values and bounds
are its arguments, so fits that differ only in those compile nothing. The Jacobian is always forward mode
(``jax.jacfwd``): the problems have few parameters and long time integrations, and the MJX twin only supports
forward mode through its constraint solver.

Uncertainty: the Gauss-Newton covariance at the optimum, cov = s^2 (J^T J)^-1 with J = dr/dx in SI and
s^2 = RSS / (m - n) (``covariance: estimated``, the default) or s^2 = 1 (``covariance: known``: trust the stated
noise levels). Standard errors, Student-t 95% intervals and the correlation matrix follow from it. A fit
``converged`` when L-BFGS met its gradient tolerance (or stalled at the optimum, which the Gauss-Newton check
confirms) and a Gauss-Newton step from the solution would lower the cost by less than ``optimizer.gn_rtol``
relative; otherwise the result says so.

Time offsets: a tracked run's release time is known to about a frame, so each tracked run gets a free offset tau
(model time = data time - tau), reported as the parameter ``time_offset[<label>]``.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import math
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from ._measurements import MEASURABLE, SummaryTable, TrackedRun, read_data
from ._params import Params, field_info, get, replace
from ._units import ConfigError, format_quantity, parse_quantity

__all__ = [
    "Dataset",
    "FitProblem",
    "FitResult",
    "FreeParam",
    "Optimizer",
    "build_problem",
    "fit",
    "fit_spec",
    "load_fit_spec",
    "minimize",
    "register_cli",
]

_BIG = 1e6  # residual (in sigmas) given to a non-finite model output, so that line searches back off


# ------------------------------------------------------------------------------------------- free parameters
@dataclasses.dataclass(frozen=True)
class FreeParam:
    """One free parameter: ``name`` a dotted path or ``time_offset[<label>]``; values SI; ``lower``/``upper`` may be
    None (unbounded on that side); ``scale`` the typical size of a change (sets the unconstrained units)."""

    name: str
    initial: float
    lower: float | None = None
    upper: float | None = None
    dim: str = "dimensionless"
    scale: float = 1.0

    def __post_init__(self):
        lo, hi, x0 = self.lower, self.upper, self.initial
        if lo is not None and hi is not None and not lo < hi:
            raise ConfigError(f"free.{self.name}.bounds", [lo, hi], "lower bound must be below the upper bound")
        if (lo is not None and not x0 > lo) or (hi is not None and not x0 < hi):
            raise ConfigError(f"free.{self.name}.initial", x0, f"must lie strictly inside the bounds [{lo}, {hi}]")


def default_bounds(path: str) -> tuple[float | None, float | None]:
    """Physical bounds of a parameter when the user gives none: sizes, masses, times > 0, slope in (0, 90) deg,
    friction and rolling resistance >= 0, MuJoCo's solimp in (0, 1)."""
    if path.startswith("time_offset"):
        return -0.2, 0.2
    if path == "platform.slope":
        return 0.0, 0.5 * math.pi
    if path in ("twin.solimp_dmin", "twin.solimp_dmax"):
        return 0.0, 1.0
    if path in ("object.axle_mass", "contact.rolling_resistance", "contact.mu_static", "contact.mu_dynamic"):
        return 0.0, None
    dim = field_info(path).get("dim")
    if dim in ("length", "density", "mass", "time"):
        return 0.0, None
    return None, None


def _typical_scale(fp_initial: float, lower, upper, dim: str) -> float:
    floors = {"length": 1e-3, "angle": 1e-3, "time": 1e-2, "mass": 1e-3, "density": 1.0, "dimensionless": 1e-3}
    ref = abs(fp_initial - lower) if lower is not None else abs(fp_initial)
    if upper is not None:
        ref = min(ref, abs(upper - fp_initial)) if ref > 0 else abs(upper - fp_initial)
    return max(ref, floors.get(dim, 1e-3))


def make_free(name: str, initial: float, lower=None, upper=None, dim: str | None = None) -> FreeParam:
    """A :class:`FreeParam` with default bounds and scale filled in."""
    if dim is None:
        dim = "time" if name.startswith("time_offset") else field_info(name).get("dim", "dimensionless")
    dlo, dhi = default_bounds(name)
    lo = dlo if lower is None else lower
    hi = dhi if upper is None else upper
    return FreeParam(name, float(initial), lo, hi, dim, _typical_scale(float(initial), lo, hi, dim))


class Transform:
    """x = T(z) elementwise for a list of :class:`FreeParam`; jittable, differentiable, bounds never crossed."""

    def __init__(self, free: Sequence[FreeParam]):
        self.free = tuple(free)
        self.kind = np.array([(f.lower is not None) + 2 * (f.upper is not None) for f in free], dtype=int)
        self.lo = np.array([f.lower if f.lower is not None else 0.0 for f in free], dtype=float)
        self.hi = np.array([f.upper if f.upper is not None else 0.0 for f in free], dtype=float)
        self.s = np.array([f.scale for f in free], dtype=float)
        self.x0 = np.array([f.initial for f in free], dtype=float)

    def arrays(self):
        """(kind, lower, upper, scale, initial) as arrays: the transform's data for :func:`_to_x`."""
        return tuple(jnp.asarray(a) for a in (self.kind, self.lo, self.hi, self.s, self.x0))

    def to_x(self, z):
        """Unconstrained z (n,) -> physical x (n,) [SI]."""
        return _to_x(z, self.arrays())

    def to_z(self, x):
        """Physical x (n,) strictly inside the bounds -> z (n,) (NumPy)."""
        x = np.asarray(x, dtype=float)
        z = np.empty_like(x)
        for i, k in enumerate(self.kind):
            if k == 3:
                u = (x[i] - self.lo[i]) / (self.hi[i] - self.lo[i])
                z[i] = math.log(u / (1 - u))
            elif k == 1:
                v = (x[i] - self.lo[i]) / self.s[i]
                z[i] = v + math.log(-math.expm1(-v))  # inverse softplus
            elif k == 2:
                v = (self.hi[i] - x[i]) / self.s[i]
                z[i] = -(v + math.log(-math.expm1(-v)))
            else:
                z[i] = (x[i] - self.x0[i]) / self.s[i]
        return z


# ------------------------------------------------------------------------------------------------- optimiser
@dataclasses.dataclass(frozen=True)
class Optimizer:
    """Settings of :func:`minimize`: ``adam_steps`` Adam steps at ``adam_learning_rate`` (in unconstrained units)
    first, then up to ``max_iter`` L-BFGS iterations (``memory_size`` pairs, zoom line search of at most
    ``max_linesearch_steps``) until the gradient's largest component is <= ``gtol`` * (1 + cost) or the relative
    cost change is <= ``ftol`` for 3 iterations in a row; ``gn_rtol`` is the Gauss-Newton optimality check
    (fits only)."""

    adam_steps: int = 0
    adam_learning_rate: float = 0.02
    max_iter: int = 200
    memory_size: int = 10
    max_linesearch_steps: int = 30
    gtol: float = 1e-9
    ftol: float = 1e-14
    gn_rtol: float = 1e-6

    @classmethod
    def from_mapping(cls, d: Mapping | None, field: str = "optimizer") -> Optimizer:
        d = dict(d or {})
        names = {f.name: f for f in dataclasses.fields(cls)}
        kw = {}
        for k, v in d.items():
            if k not in names:
                raise ConfigError(f"{field}.{k}", v, f"is not an optimizer setting{_closest(k, names)}")
            typ = int if names[k].type in ("int", int) else float
            try:
                kw[k] = typ(v)
            except (TypeError, ValueError):
                raise ConfigError(f"{field}.{k}", v, f"must be a number ({typ.__name__})") from None
            if kw[k] < 0 or (k in ("max_iter", "memory_size", "max_linesearch_steps") and kw[k] < 1):
                raise ConfigError(f"{field}.{k}", v, "must be positive")
        return cls(**kw)


def _closest(name, valid) -> str:
    import difflib

    near = difflib.get_close_matches(str(name), sorted(valid), n=1, cutoff=0.5)
    return f" (did you mean {near[0]!r}?)" if near else ""


_OBJECTIVES: dict[int, Callable] = {}
_TOKENS = iter(range(1, 1 << 62))


def minimize(value_and_grad: Callable, z0, opt: Optimizer) -> dict:
    """Minimise a smooth scalar function with optax: Adam warm-up, then L-BFGS with a zoom line search.

    ``value_and_grad(z) -> (f, g)`` is a host function of a NumPy vector z (n,) -- typically a jitted JAX
    function compiled once per problem structure. The optimiser itself (optax's ``adam`` in a ``lax.scan`` and
    ``lbfgs`` + ``scale_by_zoom_linesearch`` in a ``lax.while_loop``) is one jitted program, compiled once per
    (settings, n) and reused by every fit and design: it reaches the objective through ``jax.pure_callback``, so the
    model is never traced into it (which would compile one copy of the model's Jacobian per line-search branch).

    Stops when the gradient's largest component is <= gtol * (1 + |f|), when the relative change of f stays
    <= ftol for 3 iterations, when the line search finds no decrease, or after ``max_iter`` iterations.
    Returns NumPy values: ``z`` (n,), ``cost``, ``grad_inf``, ``iterations``, ``reason`` ('gtol', 'ftol',
    'max_iter', 'linesearch', 'nonfinite'), ``history`` (iterations + 1, 2) of (f, |g|_inf) per L-BFGS iteration
    and ``adam_history`` (adam_steps,) of f.
    """
    token = next(_TOKENS)
    _OBJECTIVES[token] = value_and_grad
    try:
        out = _lbfgs_program(opt)(jnp.asarray(z0, dtype=float), jnp.asarray(float(token)))
        out = jax.tree_util.tree_map(np.asarray, out)
    finally:
        del _OBJECTIVES[token]
    k = int(out["iterations"])
    reasons = ("running", "gtol", "ftol", "max_iter", "linesearch", "nonfinite")
    return {
        "z": out["z"],
        "cost": float(out["cost"]),
        "grad_inf": float(out["grad_inf"]),
        "iterations": k,
        "reason": reasons[int(out["reason"])],
        "history": out["history"][: k + 1],
        "adam_history": out["adam_history"],
    }


def _host_value_and_grad(token, z):
    # A callback runs with the default device pinned; unpin it so that the objective's jitted functions hit the
    # compilation cache of calls made outside the optimiser (same tracing context).
    with jax.default_device(None):
        f, g = _OBJECTIVES[int(token)](np.asarray(z))
    return np.asarray(f, dtype=np.float64), np.asarray(g, dtype=np.float64).reshape(np.shape(z))


def _callback(z, token):
    shapes = (jax.ShapeDtypeStruct((), jnp.float64), jax.ShapeDtypeStruct(z.shape, jnp.float64))
    return jax.pure_callback(_host_value_and_grad, shapes, token, z)


@jax.custom_vjp
def _objective(z, token):
    return _callback(z, token)[0]


def _objective_fwd(z, token):
    f, g = _callback(z, token)
    return f, g


def _objective_bwd(g, ct):
    return ct * g, jnp.zeros(())


_objective.defvjp(_objective_fwd, _objective_bwd)


@functools.lru_cache(maxsize=8)
def _lbfgs_program(opt: Optimizer):
    import optax

    def run(z0, token):
        def f(z):
            return _objective(z, token)

        n_adam = opt.adam_steps
        adam_hist = jnp.zeros((0,))
        if n_adam > 0:
            adam = optax.adam(opt.adam_learning_rate)

            def adam_step(carry, _):
                z, st, best_z, best_f = carry
                val, g = _callback(z, token)
                better = val < best_f
                best_z = jnp.where(better, z, best_z)
                best_f = jnp.where(better, val, best_f)
                upd, st = adam.update(g, st, z)
                return (optax.apply_updates(z, upd), st, best_z, best_f), val

            init = (z0, adam.init(z0), z0, jnp.inf)
            (_, _, z0, _), adam_hist = jax.lax.scan(adam_step, init, None, length=n_adam)
        solver = optax.lbfgs(
            memory_size=opt.memory_size,
            linesearch=optax.scale_by_zoom_linesearch(
                max_linesearch_steps=opt.max_linesearch_steps, initial_guess_strategy="one"
            ),
        )
        n_max = opt.max_iter
        f0, g0 = _callback(z0, token)
        g0inf = jnp.max(jnp.abs(g0))
        hist = jnp.full((n_max + 1, 2), jnp.nan).at[0].set(jnp.stack([f0, g0inf]))

        def body(c):
            # The line search leaves value and gradient at the new point in the state: carry them (what
            # optax.value_and_grad_from_state does).
            z, st, val, g = c["z"], c["state"], c["cost"], c["grad"]
            upd, st = solver.update(g, st, z, value=val, grad=g, value_fn=f)
            zn = optax.apply_updates(z, upd)
            fn = optax.tree_utils.tree_get(st, "value")
            gn = optax.tree_utils.tree_get(st, "grad")
            info = optax.tree_utils.tree_get(st, "info")
            k = c["k"] + 1
            ginf = jnp.max(jnp.abs(gn))
            rel = jnp.abs(val - fn) / jnp.maximum(jnp.abs(fn), 1e-300)
            small = jnp.where(rel <= opt.ftol, c["small"] + 1, 0)
            ls_failed = (info.decrease_error > 0) & (fn >= val)
            finite = jnp.isfinite(fn) & jnp.all(jnp.isfinite(zn))
            keep = finite & ~ls_failed
            reason = jnp.where(
                ~finite,
                5,
                jnp.where(
                    ginf <= opt.gtol * (1 + jnp.abs(fn)),
                    1,
                    jnp.where(small >= 3, 2, jnp.where(ls_failed, 4, jnp.where(k >= n_max, 3, 0))),
                ),
            )
            return {
                "z": jnp.where(keep, zn, z),
                "state": st,
                "k": k,
                "small": small,
                "cost": jnp.where(keep, fn, val),
                "grad": jnp.where(keep, gn, g),
                "grad_inf": jnp.where(keep, ginf, jnp.max(jnp.abs(g))),
                "reason": reason,
                "history": c["history"].at[k].set(jnp.stack([fn, ginf])),
            }

        r0 = jnp.where(g0inf <= opt.gtol * (1 + jnp.abs(f0)), 1, jnp.where(jnp.isfinite(f0), 0, 5))
        c0 = {
            "z": z0,
            "state": solver.init(z0),
            "k": jnp.asarray(0),
            "small": jnp.asarray(0),
            "cost": f0,
            "grad": g0,
            "grad_inf": g0inf,
            "reason": r0,
            "history": hist,
        }
        c = jax.lax.while_loop(lambda c: c["reason"] == 0, body, c0)
        return {
            "z": c["z"],
            "cost": c["cost"],
            "grad_inf": c["grad_inf"],
            "iterations": c["k"],
            "reason": c["reason"],
            "history": c["history"],
            "adam_history": adam_hist,
        }

    return jax.jit(run)


def _twice(r):
    return r, r


# -------------------------------------------------------------------------------------------------- datasets
@dataclasses.dataclass(frozen=True)
class Dataset:
    """One data file in a fit. ``data`` a :class:`TrackedRun` or :class:`SummaryTable`; ``label`` names it;
    ``overrides`` settings for this run (SI, by dotted path); tracked runs: ``sigma_xy`` [m], ``sigma_heading``
    [rad], ``use_heading``, ``offset`` the name of its time-offset parameter (None: fixed at ``offset_value``);
    summaries: ``sigma`` (metric -> (n_runs,) standard deviations, SI) and ``metrics`` (the ones fitted)."""

    kind: str
    label: str
    data: Any
    overrides: dict = dataclasses.field(default_factory=dict)
    sigma_xy: float = 1e-3
    sigma_heading: float = math.radians(1.0)
    use_heading: bool = True
    offset: str | None = None
    offset_value: float = 0.0
    sigma: dict = dataclasses.field(default_factory=dict)
    metrics: tuple = ()

    @property
    def n_residuals(self) -> int:
        if self.kind == "trajectory":
            return self.data.n * (2 + (self.use_heading and self.data.heading is not None))
        return int(sum(np.isfinite(self.data.measured[m]).sum() for m in self.metrics))


def _frames_for(duration: float, dt_frame: float = 0.01) -> int:
    return max(101, math.ceil(duration / dt_frame) + 1)


@dataclasses.dataclass(frozen=True)
class _DataStatic:
    """The compile-time structure of one dataset (everything that changes shapes or code)."""

    kind: str
    use_heading: bool
    offset_index: int | None
    ov_paths: tuple
    ov_static: tuple
    settings_paths: tuple
    metrics: tuple
    finite_idx: tuple
    spf: int = 0  # twin: MuJoCo steps per frame


@dataclasses.dataclass(frozen=True)
class _Static:
    model: str
    names: tuple
    sets: tuple


def _run_params(static: _Static, ds: _DataStatic, x, base: Params, ov) -> Params:
    upd = {n: x[i] for i, n in enumerate(static.names) if not n.startswith("time_offset")}
    upd.update({k: ov[i] for i, k in enumerate(ds.ov_paths)})
    upd.update(dict(ds.ov_static))
    return replace(base, upd) if upd else base


def _track_pred(static: _Static, ds: _DataStatic, x, base: Params, a, times):
    """Model heading [rad] (k,) and small-centre xy [m] (k, 2) at data times ``times`` [s] (model time = t - tau)."""
    from ._models import state_at

    p = _run_params(static, ds, x, base, a["ov"])
    tau = a["offset"] if ds.offset_index is None else x[ds.offset_index]
    if static.model == "twin":
        return _twin_state(a["mx"], p, times - tau, ds.spf)
    heading, xyz = state_at(p, times - tau, static.model)
    return heading, xyz[..., :2]


def _twin_run(mx, p: Params, spf: int):
    """(Trajectory, TwinSlip, Metrics) of one twin run on MJX, traceable in ``p`` (forward-mode AD); ``mx`` the
    compiled template of :func:`pdm._twin_mjx.template` (built from concrete settings outside the trace)."""
    from ._twin import analyse
    from ._twin_mjx import record_row

    return analyse(p, record_row(mx, p, spf, int(p.simulation.n_frames)))


def _twin_state(mx, p: Params, times, spf: int):
    """Twin heading [rad] and small-centre xy [m] at ``times`` [s]: Hermite in the heading (with its rate), linear
    in position, between the twin's frames (as :func:`pdm.state_at` does for the twin)."""
    from ._models import trajectory_state

    heading, xyz = trajectory_state(_twin_run(mx, p, spf)[0], times)
    return heading, xyz[..., :2]


def _summary_pred(static: _Static, ds: _DataStatic, x, base: Params, a):
    """Model metrics {name: (n_runs,)} of a summary table's runs (blank setting cells keep the run's base value)."""
    p = _run_params(static, ds, x, base, a["ov"])
    paths, vals = ds.settings_paths, a["settings"]
    if static.model == "twin":

        def metrics_of(q):
            return _twin_run(a["mx"], q, ds.spf)[2]
    else:
        from ._models import ANALYTIC_MODELS

        metrics_of = ANALYTIC_MODELS[static.model].metrics

    def one(row):
        q = replace(p, {k: jnp.where(jnp.isnan(row[i]), get(p, k), row[i]) for i, k in enumerate(paths)})
        m = metrics_of(q)
        return {n: getattr(m, n) for n in ds.metrics}

    return jax.vmap(one)(vals)


def _residuals_and_predictions(static: _Static, x, base: Params, arrays):
    """Weighted residuals r (m,) [sigmas] (non-finite model values become _BIG, so line searches back off) and the
    model's predictions per dataset (tracked: (heading, xy) at the data times; summary: {metric: (n_runs,)})."""
    parts, preds = [], []
    for ds, a in zip(static.sets, arrays):
        if ds.kind == "trajectory":
            heading, xy = _track_pred(static, ds, x, base, a, a["t"])
            parts.append(((xy - a["xy"]) / a["sigma_xy"] * a["sw"][:, None]).ravel())
            if ds.use_heading:
                parts.append((heading - a["heading"]) / a["sigma_h"] * a["sw"])
            preds.append((heading, xy))
        else:
            pred = _summary_pred(static, ds, x, base, a)
            for name, idx in zip(ds.metrics, ds.finite_idx):
                idx = np.asarray(idx, dtype=int)
                parts.append((pred[name][idx] - a["measured"][name][idx]) / a["sigma"][name][idx])
            preds.append(pred)
    r = jnp.concatenate(parts)
    return jnp.where(jnp.isfinite(r), r, _BIG), preds


def _residuals(static: _Static, x, base: Params, arrays):
    """Weighted residuals r (m,) [sigmas] at free values x (n,) SI."""
    return _residuals_and_predictions(static, x, base, arrays)[0]


def _to_x(z, tr):
    kind, lo, hi, s, x0 = tr
    both = lo + (hi - lo) * jax.nn.sigmoid(z)
    lower = lo + s * jax.nn.softplus(z)
    upper = hi - s * jax.nn.softplus(-z)
    free = x0 + s * z
    return jnp.where(kind == 3, both, jnp.where(kind == 1, lower, jnp.where(kind == 2, upper, free)))


def _dx_dz(z, tr):
    """Elementwise derivative of the bounds transform (n,)."""
    return jax.jvp(lambda u: _to_x(u, tr), (z,), (jnp.ones_like(z),))[1]


@functools.lru_cache(maxsize=16)
def _compiled(static: _Static):
    """The jitted functions of one problem structure, compiled once and reused for every fit with the same structure
    and data shapes (data, base values and bounds are arguments, not constants):

    * ``full(z, tr, data) -> (f, g, r, J, x, predictions)``: normalised cost f = 0.5 |r|^2 / m, its gradient
      w.r.t. z, the residuals r (m,), their forward-mode Jacobian J (m, n) w.r.t. the SI parameters x, x, and the
      model's predictions at the data;
    * ``predict(x, data)``: per dataset the model at the data (tracked: heading, xy; summary: metrics);
    * ``dense(x, data, i, times)``: tracked dataset ``i`` at other times (plots).
    """

    def full(z, tr, data):
        x = _to_x(z, tr)

        def res(y):
            r, preds = _residuals_and_predictions(static, y, *data)
            return r, (r, preds)

        J, (r, preds) = jax.jacfwd(res, has_aux=True)(x)
        m = r.shape[0]
        f = 0.5 * jnp.sum(r**2) / m  # ~0.5 at a good fit with correct sigmas
        g = (J.T @ r / m) * _dx_dz(z, tr)
        return f, g, r, J, x, preds

    def predict(x, data):
        base, arrays = data
        out = []
        for ds, a in zip(static.sets, arrays):
            if ds.kind == "trajectory":
                out.append(_track_pred(static, ds, x, base, a, a["t"]))
            else:
                out.append(_summary_pred(static, ds, x, base, a))
        return out

    def dense(x, data, i, times):
        base, arrays = data
        return _track_pred(static, static.sets[i], x, base, arrays[i], times)

    return jax.jit(full), jax.jit(predict), jax.jit(dense, static_argnums=2)


@dataclasses.dataclass
class FitProblem:
    """Everything a fit needs: ``base`` Params (fixed values), ``model``, ``free`` parameters, ``datasets``,
    ``optimizer`` settings, ``covariance`` ('estimated' or 'known') and ``compare``: other models whose misfit at
    the base values is reported next to the fit's (how much of the gap the calibration explains)."""

    base: Params
    model: str
    free: list[FreeParam]
    datasets: list[Dataset]
    optimizer: Optimizer = dataclasses.field(default_factory=Optimizer)
    covariance: str = "estimated"
    compare: tuple = ()

    @property
    def names(self) -> list[str]:
        return [f.name for f in self.free]

    @property
    def m(self) -> int:
        return sum(d.n_residuals for d in self.datasets)

    def _concrete(self, d: Dataset) -> Params:
        """The parameter set of dataset ``d`` at the initial values (concrete: for the twin's template)."""
        return self.params_at(np.array([f.initial for f in self.free]), d.overrides)

    def params_at(self, x, overrides: Mapping | None = None) -> Params:
        """The full parameter set at free values ``x`` (n,) SI, plus a dataset's ``overrides``."""
        upd = {f.name: float(x[i]) for i, f in enumerate(self.free) if not f.name.startswith("time_offset")}
        upd.update(overrides or {})
        return replace(self.base, upd)

    def static(self) -> _Static:
        sets = []
        for d in self.datasets:
            cont = {k: v for k, v in d.overrides.items() if not field_info(k)["static"]}
            stat = tuple(sorted((k, v) for k, v in d.overrides.items() if field_info(k)["static"]))
            spf = 0
            if self.model == "twin":
                from ._mjcf import frame_timestep

                spf = frame_timestep(self._concrete(d))[1]
            if d.kind == "trajectory":
                sets.append(
                    _DataStatic(
                        "trajectory",
                        bool(d.use_heading and d.data.heading is not None),
                        None if d.offset is None else self.names.index(d.offset),
                        tuple(sorted(cont)),
                        stat,
                        (),
                        (),
                        (),
                        spf,
                    )
                )
            else:
                idx = tuple(tuple(np.flatnonzero(np.isfinite(d.data.measured[m])).tolist()) for m in d.metrics)
                sets.append(
                    _DataStatic(
                        "summary",
                        False,
                        None,
                        tuple(sorted(cont)),
                        stat,
                        tuple(sorted(d.data.settings)),
                        tuple(d.metrics),
                        idx,
                        spf,
                    )
                )
        return _Static(self.model, tuple(self.names), tuple(sets))

    def arrays(self) -> tuple:
        """The numeric data of every dataset (a pytree passed to the compiled functions)."""
        out = []
        for d, ds in zip(self.datasets, self.static().sets):
            ov = jnp.asarray([float(d.overrides[k]) for k in ds.ov_paths], dtype=float)
            extra = {}
            if self.model == "twin":
                from ._twin_mjx import template

                extra["mx"] = template(self._concrete(d))
            if d.kind == "trajectory":
                run: TrackedRun = d.data
                out.append(
                    {
                        "t": jnp.asarray(run.t),
                        "xy": jnp.asarray(run.xy),
                        "heading": jnp.asarray(run.heading if run.heading is not None else np.zeros(run.n)),
                        "sw": jnp.sqrt(jnp.asarray(run.weight)),
                        "sigma_xy": jnp.asarray(d.sigma_xy),
                        "sigma_h": jnp.asarray(d.sigma_heading),
                        "offset": jnp.asarray(d.offset_value),
                        "ov": ov,
                        **extra,
                    }
                )
            else:
                tab: SummaryTable = d.data
                paths = ds.settings_paths
                settings = np.stack([tab.settings[k] for k in paths], -1) if paths else np.zeros((tab.n, 0))
                out.append(
                    {
                        "settings": jnp.asarray(settings),
                        "measured": {m: jnp.asarray(tab.measured[m]) for m in d.metrics},
                        "sigma": {m: jnp.asarray(d.sigma[m]) for m in d.metrics},
                        "ov": ov,
                        **extra,
                    }
                )
        return tuple(out)

    def data(self):
        return (self.base, self.arrays())

    def residuals(self, x):
        """Weighted residuals r (m,) [sigmas] at free values ``x`` (n,) SI."""
        return _residuals(self.static(), jnp.asarray(x, dtype=float), *self.data())

    def predict(self, x) -> list:
        """Per dataset: (heading (n,), xy (n, 2)) at the data times, or {metric: (n_runs,)}, at free values ``x``."""
        return _compiled(self.static())[1](jnp.asarray(x, dtype=float), self.data())

    def track_prediction(self, x, i: int, times):
        """Heading [rad] and xy [m] of tracked dataset ``i`` at data times ``times`` [s]."""
        return _compiled(self.static())[2](jnp.asarray(x, dtype=float), self.data(), i, jnp.asarray(times))

    def transform(self) -> Transform:
        return Transform(self.free)


# --------------------------------------------------------------------------------------------------- results
@dataclasses.dataclass
class FitResult:
    """A finished fit (all SI). ``values``/``stderr``/``ci95`` by parameter name; ``correlation`` (n, n) in the
    order of ``names``; ``cost`` = 0.5 * RSS (RSS in squared sigmas); ``s2`` = RSS / (m - n); ``residual_stats``
    per dataset label; ``history`` list of {iteration, cost, grad_inf} (cost normalised by m)."""

    model: str
    names: list[str]
    dims: list[str]
    initial: dict[str, float]
    values: dict[str, float]
    stderr: dict[str, float]
    ci95: dict[str, tuple[float, float]]
    correlation: np.ndarray
    covariance: np.ndarray
    cost: float
    rss: float
    m: int
    n: int
    s2: float
    converged: bool
    message: str
    iterations: int
    history: list[dict]
    residual_stats: dict[str, dict]
    at_bound: list[str]
    covariance_mode: str
    comparison: dict = dataclasses.field(default_factory=dict)
    problem: FitProblem | None = dataclasses.field(default=None, repr=False)
    predictions: list | None = dataclasses.field(default=None, repr=False)
    x: np.ndarray | None = dataclasses.field(default=None, repr=False)

    def to_json(self) -> dict:
        """The ``--json`` object: {"params", "stderr", "ci95", "cost", "converged", ...} (SI; NaN -> null)."""

        def num(v):
            v = float(v)
            return v if math.isfinite(v) else None

        return {
            "model": self.model,
            "params": {k: num(v) for k, v in self.values.items()},
            "stderr": {k: num(v) for k, v in self.stderr.items()},
            "ci95": {k: [num(a), num(b)] for k, (a, b) in self.ci95.items()},
            "initial": {k: num(v) for k, v in self.initial.items()},
            "correlation": {"names": self.names, "matrix": [[num(v) for v in row] for row in self.correlation]},
            "cost": num(self.cost),
            "rss": num(self.rss),
            "s2": num(self.s2),
            "n_data": self.m,
            "n_free": self.n,
            "dof": self.m - self.n,
            "covariance": self.covariance_mode,
            "converged": bool(self.converged),
            "message": self.message,
            "iterations": self.iterations,
            "at_bound": self.at_bound,
            "residuals": self.residual_stats,
            "comparison": self.comparison,
            "history": [{k: (num(v) if isinstance(v, float) else v) for k, v in h.items()} for h in self.history],
        }


def fit(problem: FitProblem) -> FitResult:
    """Run a fit: optimise, then the Gauss-Newton covariance, residual statistics and convergence verdict."""
    from scipy import stats

    n, m = len(problem.free), problem.m
    if n == 0:
        raise ConfigError("free", [], "name at least one free parameter")
    if m <= n:
        raise ConfigError("data", m, f"too few data: {m} residuals for {n} free parameters (need more than {n})")
    full = _compiled(problem.static())[0]
    tr = problem.transform()
    tra, data = tr.arrays(), problem.data()
    opt = problem.optimizer
    res = minimize(lambda z: full(jnp.asarray(z), tra, data)[:2], tr.to_z(tr.x0), opt)
    _, _, r, J, x, preds = full(jnp.asarray(res["z"]), tra, data)
    J, r, x = np.asarray(J), np.asarray(r), np.asarray(x)
    if not np.all(np.isfinite(J)):
        bad = [problem.names[j] for j in range(n) if not np.all(np.isfinite(J[:, j]))]
        J = np.where(np.isfinite(J), J, 0.0)
        res = {**res, "reason": "nonfinite", "nonfinite_jacobian": bad}
    rss = float(r @ r)
    dof = m - n
    s2 = rss / dof if problem.covariance == "estimated" else 1.0
    # Column-scaled normal equations (the parameters' units differ by orders of magnitude).
    colscale = np.linalg.norm(J, axis=0)
    colscale = np.where(colscale > 0, colscale, 1.0)
    Js = J / colscale
    JtJ = Js.T @ Js
    inv = np.linalg.pinv(JtJ, rcond=1e-13, hermitian=True)
    cov = s2 * inv / np.outer(colscale, colscale)
    se = np.sqrt(np.clip(np.diag(cov), 0, None))
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov / np.outer(se, se)
    tq = float(stats.t.ppf(0.975, dof))
    names = problem.names
    # Parameters at a bound whose gradient pushes outwards are held by the bound (KKT): they are left out of the
    # optimality check, which then tests the remaining (free) directions.
    gx = J.T @ r
    at_bound, held = [], np.zeros(n, bool)
    for i, f in enumerate(problem.free):
        for bnd, sign in ((f.lower, 1.0), (f.upper, -1.0)):
            if bnd is not None and abs(x[i] - bnd) <= 1e-6 * max(f.scale, abs(bnd), 1e-12):
                at_bound.append(f.name)
                held[i] = sign * gx[i] >= 0
    # Gauss-Newton optimality: the decrease a full GN step in the free directions predicts, relative to the cost.
    keep = ~held
    g = Js[:, keep].T @ r
    sub = Js[:, keep].T @ Js[:, keep]
    pred = 0.5 * float(g @ np.linalg.pinv(sub, rcond=1e-13, hermitian=True) @ g) if keep.any() else 0.0
    gn_ok = pred <= opt.gn_rtol * max(0.5 * rss, 1e-300) or pred <= 1e-24
    rank_ok = bool(np.linalg.matrix_rank(JtJ, tol=1e-12 * max(np.abs(JtJ).max(), 1e-300)) == n)
    finite = bool(np.isfinite(rss) and np.all(np.isfinite(x)) and not np.any(np.abs(r) >= _BIG))
    converged = finite and gn_ok and rank_ok and res["reason"] in ("gtol", "ftol", "linesearch")
    msg = _verdict(res, finite, gn_ok, rank_ok, pred, rss, at_bound)
    if res["reason"] == "nonfinite" and problem.model == "twin" and problem.base.twin.cone == "elliptic":
        msg += " -- MJX's derivatives through the elliptic friction cone are not finite: use twin.cone=pyramidal"
    hist = [
        {"iteration": i, "cost": float(h[0]), "grad_inf": float(h[1])} for i, h in enumerate(res["history"].tolist())
    ]
    return FitResult(
        model=problem.model,
        names=names,
        dims=[f.dim for f in problem.free],
        initial={f.name: f.initial for f in problem.free},
        values={k: float(v) for k, v in zip(names, x)},
        stderr={k: float(v) for k, v in zip(names, se)},
        ci95={k: (float(v - tq * s), float(v + tq * s)) for k, v, s in zip(names, x, se)},
        correlation=corr,
        covariance=cov,
        cost=0.5 * rss,
        rss=rss,
        m=m,
        n=n,
        s2=rss / dof,
        converged=bool(converged),
        message=msg,
        iterations=res["iterations"],
        history=hist,
        residual_stats=_residual_stats(problem, x, r, preds),
        at_bound=at_bound,
        covariance_mode=problem.covariance,
        comparison=_comparison(problem, x),
        problem=problem,
        predictions=preds,
        x=x,
    )


def _verdict(res, finite, gn_ok, rank_ok, pred, rss, at_bound) -> str:
    if not finite:
        return "did not converge: the model gave non-finite values (check the initial values and bounds)"
    if not rank_ok and res["reason"] != "nonfinite":
        return "did not converge: the parameters are not identifiable from these data (J^T J is singular)"
    base = {
        "gtol": "converged (gradient tolerance)",
        "ftol": "converged (cost no longer changes)",
        "linesearch": "stopped: the line search found no lower cost",
        "max_iter": f"did not converge: stopped after the maximum of {res['iterations']} iterations",
        "nonfinite": "did not converge: non-finite cost or derivatives"
        + (f" (d residuals / d {', '.join(res['nonfinite_jacobian'])})" if res.get("nonfinite_jacobian") else ""),
    }[res["reason"]]
    if res["reason"] in ("gtol", "ftol", "linesearch"):
        base = (
            "converged" + base.split("converged", 1)[-1]
            if gn_ok
            else f"did not converge: a Gauss-Newton step would still lower the cost by {pred:.3g} (of {0.5 * rss:.3g})"
        )
        if gn_ok and res["reason"] == "linesearch":
            base = "converged (line search at the optimum; Gauss-Newton check passed)"
    if at_bound:
        base += f"; at a bound: {', '.join(at_bound)} (its interval is not meaningful)"
    return base


def _comparison(problem: FitProblem, x) -> dict:
    """How much of the misfit the calibration explains: every measured metric (fitted or not) of the fitted model
    at the base config's values of the free parameters (``<model> (base)``) and at the fitted values, and of each
    ``compare`` model at the base values: {case: {dataset: stats}}, plus ``explained`` = 1 - rms(fitted) / rms(case)
    per case, dataset and quantity."""
    if not problem.compare:
        return {}
    x_base = np.array(
        [f.initial if f.name.startswith("time_offset") else float(get(problem.base, f.name)) for f in problem.free]
    )
    datasets = [
        dataclasses.replace(
            d,
            metrics=tuple(m for m in MEASURABLE if m in d.data.measured),
            sigma={m: np.ones(d.data.n) for m in d.data.measured},
        )
        if d.kind == "summary"
        else d
        for d in problem.datasets
    ]
    wide = dataclasses.replace(problem, datasets=datasets)
    cases = {f"{problem.model} (base)": _residual_stats(wide, x_base)}
    for m in problem.compare:
        if m != problem.model:
            cases[f"{m} (base)"] = _residual_stats(dataclasses.replace(wide, model=m), x_base)
    fitted = _residual_stats(wide, x)
    explained = {}
    for case, st in cases.items():
        for label, entry in st.items():
            for k, v in entry.items():
                if isinstance(v, dict) and "rms" in v and v["rms"] > 0:
                    frac = 1.0 - fitted[label][k]["rms"] / v["rms"]
                    explained.setdefault(case, {}).setdefault(label, {})[k] = frac
                elif k == "position_rms" and v > 0:
                    explained.setdefault(case, {}).setdefault(label, {})[k] = 1.0 - fitted[label][k] / v
    cases[f"{problem.model} (fitted)"] = fitted
    cases["explained"] = explained
    return cases


def _residual_stats(problem: FitProblem, x, r=None, preds=None) -> dict:
    """Per dataset: raw residual statistics in SI (tracked: position [m] and heading [rad]; summary: per metric);
    with the weighted residuals ``r``, also their rms in sigmas. ``preds``: the model at the data, if known."""
    out = {}
    preds = problem.predict(x) if preds is None else preds
    k = 0
    for d, pred in zip(problem.datasets, preds):
        nr = d.n_residuals
        entry = {"n": nr}
        if r is not None:
            rw = r[k : k + nr]
            entry["rms_sigma"] = float(np.sqrt(np.mean(rw**2))) if nr else None
        k += nr
        if d.kind == "trajectory":
            run = d.data
            heading, xy = pred
            e = np.asarray(xy) - run.xy
            dist = np.hypot(e[:, 0], e[:, 1])
            entry.update(
                {
                    "position_rms": float(np.sqrt(np.mean(dist**2))),
                    "position_max": float(dist.max()),
                    "x_mean": float(e[:, 0].mean()),
                    "y_mean": float(e[:, 1].mean()),
                }
            )
            if run.heading is not None:
                eh = np.asarray(heading) - run.heading
                entry.update({"heading_rms": float(np.sqrt(np.mean(eh**2))), "heading_max": float(np.abs(eh).max())})
        else:
            for name in d.metrics:
                meas = d.data.measured[name]
                ok = np.isfinite(meas)
                e = np.asarray(pred[name])[ok] - meas[ok]
                entry[name] = {
                    "rms": float(np.sqrt(np.mean(e**2))),
                    "max_abs": float(np.abs(e).max()),
                    "mean": float(e.mean()),
                    "rms_rel": float(np.sqrt(np.mean((e / meas[ok]) ** 2))),
                }
        out[d.label] = entry
    return out


# ---------------------------------------------------------------------------------------------- spec parsing
_SPEC_KEYS = ("base", "model", "set", "data", "free", "optimizer", "covariance", "compare")
_DATA_KEYS = ("file", "kind", "label", "set", "noise", "use_heading", "time_offset", "window", "metrics")


def _quantity(raw, dim, field):
    if dim == "dimensionless" and isinstance(raw, str) and raw.strip().endswith("%"):
        return parse_quantity(raw, "dimensionless", field)
    return parse_quantity(raw, dim, field)


def _param_quantity(path: str, raw, field: str) -> float:
    from ._config import parse_value

    try:
        v = parse_value(path, raw)
    except ConfigError as e:
        raise ConfigError(field, raw, e.rule) from None
    if isinstance(v, str) or field_info(path)["static"]:
        raise ConfigError(field, raw, f"{path} is a static setting and cannot be fitted")
    return float(v)


def _parse_free(path: str, spec, base: Params, field: str) -> FreeParam:
    from ._config import config_paths, unknown_path_error

    if path not in config_paths() or path == "object.material":
        raise unknown_path_error(path, spec)
    if field_info(path)["static"]:
        raise ConfigError(field, spec, f"{path} is a static setting and cannot be fitted")
    lower = upper = None
    if isinstance(spec, Mapping):
        unknown = set(spec) - {"initial", "bounds", "lower", "upper"}
        if unknown:
            k = sorted(unknown)[0]
            raise ConfigError(f"{field}.{k}", spec[k], "is not a free-parameter key (initial, bounds, lower, upper)")
        init_raw = spec.get("initial")
        b = spec.get("bounds")
        if b is not None:
            if not isinstance(b, Sequence) or isinstance(b, str) or len(b) != 2:
                raise ConfigError(f"{field}.bounds", b, "must be [lower, upper]")
            lower, upper = b
        lower = spec.get("lower", lower)
        upper = spec.get("upper", upper)
    else:
        init_raw = spec
    initial = float(get(base, path)) if init_raw is None else _param_quantity(path, init_raw, f"{field}.initial")
    lo = None if lower is None else _param_quantity(path, lower, f"{field}.bounds")
    hi = None if upper is None else _param_quantity(path, upper, f"{field}.bounds")
    return make_free(path, initial, lo, hi)


def _as_mapping(v, field) -> dict:
    if v is None:
        return {}
    if not isinstance(v, Mapping):
        raise ConfigError(field, v, "must be a mapping")
    return dict(v)


def _resolve_file(raw, spec_dir: Path | None, field: str) -> Path:
    if not isinstance(raw, str | Path):
        raise ConfigError(field, raw, "must be a file path")
    p = Path(raw)
    if not p.is_absolute():
        cands = ([spec_dir / p] if spec_dir is not None else []) + [Path.cwd() / p]
        for c in cands:
            if c.exists():
                return c
        p = cands[0]
    if not p.is_file():
        raise ConfigError(field, str(raw), "file does not exist")
    return p


def _parse_dataset(i: int, entry, base: Params, spec_dir, free: list[FreeParam], field: str) -> Dataset:
    from ._config import parse_overrides, parse_value

    if isinstance(entry, str | Path):
        entry = {"file": str(entry)}
    if not isinstance(entry, Mapping):
        raise ConfigError(field, entry, "must be a file name or a mapping with 'file'")
    for k in entry:
        if k not in _DATA_KEYS:
            raise ConfigError(f"{field}.{k}", entry[k], f"is not a data key{_closest(k, _DATA_KEYS)}")
    if "file" not in entry:
        raise ConfigError(field, dict(entry), "needs a 'file'")
    path = _resolve_file(entry["file"], spec_dir, f"{field}.file")
    kind = entry.get("kind")
    if kind not in (None, "trajectory", "summary"):
        raise ConfigError(f"{field}.kind", kind, "must be trajectory or summary")
    data = read_data(path, kind)
    kind = "trajectory" if isinstance(data, TrackedRun) else "summary"
    label = str(entry.get("label") or path.stem)
    overrides = {}
    for k, v in parse_overrides(_as_mapping(entry.get("set"), f"{field}.set")).items():
        overrides[k] = parse_value(k, v)
        if any(f.name == k for f in free):
            raise ConfigError(f"{field}.set.{k}", v, "is also a free parameter")
    noise = _as_mapping(entry.get("noise"), f"{field}.noise")
    if kind == "trajectory":
        for k in noise:
            if k not in ("xy", "heading"):
                raise ConfigError(f"{field}.noise.{k}", noise[k], "tracked-run noise keys are xy and heading")
        sxy = _quantity(noise.get("xy", "1 mm"), "length", f"{field}.noise.xy")
        sh = _quantity(noise.get("heading", "1 deg"), "angle", f"{field}.noise.heading")
        if not (sxy > 0 and sh > 0):
            raise ConfigError(f"{field}.noise", noise, "noise levels must be positive")
        win = entry.get("window")
        if win is not None:
            if not isinstance(win, Sequence) or isinstance(win, str) or len(win) != 2:
                raise ConfigError(f"{field}.window", win, "must be [start, end] times, e.g. ['0 s', '3 s']")
            a, b = (None if w is None else _quantity(w, "time", f"{field}.window") for w in win)
            data = data.window(a, b)
            if data.n < 5:
                raise ConfigError(f"{field}.window", win, f"leaves {data.n} frames (need at least 5)")
        to = entry.get("time_offset", True)
        offset_name, offset_value = None, 0.0
        if to is not False:
            to = {} if to is True or to is None else to
            if not isinstance(to, Mapping):
                to = {"initial": to}
            if to.get("fixed"):
                offset_value = _quantity(to.get("initial", "0 s"), "time", f"{field}.time_offset.initial")
            else:
                init = _quantity(to.get("initial", "0 s"), "time", f"{field}.time_offset.initial")
                b = to.get("bounds", ["-0.2 s", "0.2 s"])
                lo, hi = (_quantity(v, "time", f"{field}.time_offset.bounds") for v in b)
                offset_name = f"time_offset[{label}]"
                free.append(make_free(offset_name, init, lo, hi, "time"))
        return Dataset(
            kind="trajectory",
            label=label,
            data=data,
            overrides=overrides,
            sigma_xy=sxy,
            sigma_heading=sh,
            use_heading=bool(entry.get("use_heading", True)),
            offset=offset_name,
            offset_value=offset_value,
        )
    tab: SummaryTable = data
    metrics = entry.get("metrics")
    if metrics is None:
        metrics = [m for m in MEASURABLE if m in tab.measured]
    if isinstance(metrics, str):
        metrics = [metrics]
    for m in metrics:
        if m not in tab.measured:
            raise ConfigError(f"{field}.metrics", m, f"is not a measured column of {path.name}")
    for k in tab.settings:
        if any(f.name == k for f in free):
            raise ConfigError(f"{path.name} column {k}", "", "is also a free parameter")
    sigma = {}
    for m in metrics:
        meas = tab.measured[m]
        s = tab.sigma[m].copy()
        raw = noise.get(m, "1%")
        if isinstance(raw, str) and raw.strip().endswith("%"):
            default = abs(meas) * _quantity(raw, "dimensionless", f"{field}.noise.{m}")
        else:
            dim = MEASURABLE[m][0]
            val = _quantity(raw, dim if dim != "acceleration" else "dimensionless", f"{field}.noise.{m}")
            default = np.full_like(meas, val)
        s = np.where(np.isfinite(s), s, default)
        if np.any(np.isfinite(meas) & ~(s > 0)):
            raise ConfigError(f"{field}.noise.{m}", raw, "noise levels must be positive")
        sigma[m] = s
    for k in noise:
        if k not in metrics:
            raise ConfigError(f"{field}.noise.{k}", noise[k], f"is not a fitted metric ({', '.join(metrics)})")
    # Overrides of a summary apply to all rows (columns win where a row gives a value).
    return Dataset(kind="summary", label=label, data=tab, overrides=overrides, sigma=sigma, metrics=tuple(metrics))


def _duration_for(problem_free: list[FreeParam], d: Dataset, base: Params) -> float:
    t_max = float(d.data.t[-1])
    lo = 0.0
    if d.offset is not None:
        f = next(f for f in problem_free if f.name == d.offset)
        lo = f.lower if f.lower is not None else f.initial - 1.0
    else:
        lo = d.offset_value
    return max(t_max - lo + 0.05, 0.2)


def build_problem(
    base: Params,
    data: Sequence[Mapping | str],
    free: Mapping[str, Any],
    model: str = "rolling",
    optimizer: Mapping | Optimizer | None = None,
    covariance: str = "estimated",
    spec_dir: Path | None = None,
    compare: Sequence[str] = (),
) -> FitProblem:
    """A :class:`FitProblem` from spec-like pieces (see ``docs/fit_design.md``): ``data`` a list of file names or
    mappings (file, kind, label, set, noise, use_heading, time_offset, window, metrics); ``free`` {path: initial
    | {initial, bounds}}."""
    from ._models import MODELS

    if model not in MODELS:
        raise ConfigError("model", model, "must be one of " + ", ".join(MODELS))
    compare = (compare,) if isinstance(compare, str) else tuple(compare or ())
    for c in compare:
        if c not in ("paper", "rolling", "twin"):
            raise ConfigError("compare", c, "must list models among paper, rolling, twin")
    if covariance not in ("estimated", "known"):
        raise ConfigError("covariance", covariance, "must be estimated or known")
    if not free:
        raise ConfigError("free", free, "name at least one free parameter")
    if not data:
        raise ConfigError("data", data, "give at least one data file")
    frees = [_parse_free(k, v, base, f"free.{k}") for k, v in free.items()]
    datasets = [_parse_dataset(i, e, base, spec_dir, frees, f"data[{i}]") for i, e in enumerate(data)]
    labels = [d.label for d in datasets]
    if len(set(labels)) != len(labels):
        raise ConfigError("data", labels, "labels must be unique (set 'label' for each data file)")
    # Tracked runs: simulate long enough to cover every frame at the earliest release, on a 10 ms frame grid.
    fixed = []
    for d in datasets:
        if d.kind == "trajectory":
            dur = _duration_for(frees, d, base)
            ov = dict(d.overrides)
            ov.setdefault("simulation.duration", dur)
            ov.setdefault("simulation.n_frames", _frames_for(ov["simulation.duration"]))
            d = dataclasses.replace(d, overrides=ov)
        fixed.append(d)
    opt = optimizer if isinstance(optimizer, Optimizer) else Optimizer.from_mapping(optimizer)
    if model == "twin":
        base = replace(base, {"twin.backend": "mjx"})
    return FitProblem(
        base=base, model=model, free=frees, datasets=fixed, optimizer=opt, covariance=covariance, compare=compare
    )


def read_spec(path, keys, kind: str, csv_rule: str, overrides=None):
    """Read a fit or design spec: (the YAML mapping, its path, the base config with the spec's ``set:`` and the
    command line's ``--set`` applied). Unknown keys, data files given as specs and bad YAML are one-line errors."""
    from ._config import load_config, parse_overrides, read_yaml

    path = Path(path)
    if path.suffix.lower() == ".csv" and path.is_file():
        raise ConfigError("spec", str(path), csv_rule)
    doc = read_yaml(path, "spec")
    for k in doc:
        if k not in keys:
            raise ConfigError(str(k), doc[k], f"is not a {kind} key{_closest(k, keys)}")
    base_path = _resolve_file(doc["base"], path.parent, "base") if doc.get("base") else None
    sets = {**parse_overrides(_as_mapping(doc.get("set"), "set")), **parse_overrides(overrides)}
    return doc, path, load_config(base_path, sets)


def load_fit_spec(path: str | Path, overrides=None) -> FitProblem:
    """Read a fit spec YAML (``configs/fit_*.yaml``) into a :class:`FitProblem`; ``overrides`` are ``--set`` items
    applied to the base config."""
    doc, path, base = read_spec(
        path, _SPEC_KEYS, "fit-spec", "is a data file: give it with --data (plus --base and --free)", overrides
    )
    data = doc.get("data")
    if isinstance(data, str | Mapping):
        data = [data]
    return build_problem(
        base,
        data or [],
        _as_mapping(doc.get("free"), "free"),
        model=str(doc.get("model", "rolling")),
        optimizer=_as_mapping(doc.get("optimizer"), "optimizer"),
        covariance=str(doc.get("covariance", "estimated")),
        spec_dir=path.parent,
        compare=doc.get("compare") or (),
    )


def fit_spec(path: str | Path, overrides=None) -> FitResult:
    """Load a fit spec and run it."""
    return fit(load_fit_spec(path, overrides))


# ------------------------------------------------------------------------------------------- report & plots
def _fmt(name: str, dim: str, v: float, digits: int = 6) -> str:
    if v is None or not math.isfinite(v):
        return "n/a"
    if dim == "time" and abs(v) < 1:
        return f"{v * 1e3:.{digits}g} ms"
    return format_quantity(v, dim, digits)


def write_outputs(result: FitResult, out: str | Path) -> list[Path]:
    """result.json, report.md, fit_<label>.png (data vs fitted), residuals_<label>.png and convergence.png."""
    from ._cli import atomic_write

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    files = []
    atomic_write(out / "result.json", json.dumps(result.to_json(), indent=2, allow_nan=False) + "\n")
    files.append(out / "result.json")
    files += _plots(result, out)
    atomic_write(out / "report.md", report_markdown(result, [f.name for f in files if f.suffix == ".png"]))
    files.append(out / "report.md")
    return files


def report_markdown(result: FitResult, images: Sequence[str] = ()) -> str:
    """A short human report (markdown)."""
    lines = [
        f"# Fit report ({result.model} model)",
        "",
        f"**{result.message}** after {result.iterations} L-BFGS "
        f"iterations; cost 0.5 RSS = {result.cost:.6g} with {result.m} residuals and {result.n} free parameters "
        f"(s^2 = RSS/(m-n) = {result.s2:.4g}; covariance: {result.covariance_mode}).",
        "",
    ]
    lines += ["| parameter | initial | fitted | std. error | 95% interval |", "|---|---|---|---|---|"]
    for k, dim in zip(result.names, result.dims):
        lo, hi = result.ci95[k]
        lines.append(
            f"| `{k}` | {_fmt(k, dim, result.initial[k])} | {_fmt(k, dim, result.values[k], 7)} | "
            f"{_fmt(k, dim, result.stderr[k], 3)} | [{_fmt(k, dim, lo)}, {_fmt(k, dim, hi)}] |"
        )
    lines += [
        "",
        "Correlation matrix:",
        "",
        "| | " + " | ".join(f"`{n}`" for n in result.names) + " |",
        "|---" * (result.n + 1) + "|",
    ]
    for k, row in zip(result.names, result.correlation):
        lines.append(f"| `{k}` | " + " | ".join(f"{v:+.3f}" for v in row) + " |")
    lines += ["", "Residuals:", ""]
    for label, st in result.residual_stats.items():
        parts = [f"{st['n']} residuals, rms {st['rms_sigma']:.3g} sigma"]
        if "position_rms" in st:
            parts.append(f"position rms {st['position_rms'] * 1e3:.3g} mm (max {st['position_max'] * 1e3:.3g} mm)")
            if "heading_rms" in st:
                parts.append(f"heading rms {math.degrees(st['heading_rms']):.3g} deg")
        for mname in MEASURABLE:
            if mname in st:
                parts.append(f"{mname}: rms {_si_display(mname, st[mname]['rms'])} ({100 * st[mname]['rms_rel']:.3g}%)")
        lines.append(f"- **{label}**: " + "; ".join(parts))
    if result.comparison:
        lines += [
            "",
            "Comparison: rms misfit of every measured metric (fitted or not) for each model at the base config's "
            "values and for the fitted model; 'explained' = the share of that misfit the fitted model removes "
            "(negative: it is worse).",
            "",
        ]
        lines += ["| dataset | quantity | " + " | ".join(k for k in result.comparison if k != "explained") + " |"]
        cases = [k for k in result.comparison if k != "explained"]
        lines += ["|---|---|" + "---|" * len(cases)]
        fitted_case = cases[-1]
        for label, entry in result.comparison[fitted_case].items():
            for q, v in entry.items():
                if not (isinstance(v, dict) and "rms" in v) and q != "position_rms":
                    continue
                cells = []
                for c in cases:
                    st = result.comparison[c][label][q]
                    val = st["rms"] if isinstance(st, dict) else st
                    rel = f" ({100 * st['rms_rel']:.2f}%)" if isinstance(st, dict) else ""
                    ex = result.comparison["explained"].get(c, {}).get(label, {}).get(q)
                    exs = f", explained {100 * ex:.0f}%" if ex is not None else ""
                    cells.append(f"{_si_display(q, val)}{rel}{exs}")
                lines.append(f"| {label} | {q} | " + " | ".join(cells) + " |")
    if images:
        lines += [""] + [f"![{im}]({im})" for im in images]
    return "\n".join(lines) + "\n"


def _si_display(q: str, v: float) -> str:
    dim = MEASURABLE.get(q, ("length" if q.startswith("position") else "dimensionless",))[0]
    if dim == "length":
        return f"{v * 1e3:.4g} mm"
    if dim == "time":
        return f"{v:.4g} s"
    return f"{v:.4g}"


def _plots(result: FitResult, out: Path) -> list[Path]:
    from ._plots import _mpl, _save

    plt = _mpl()
    problem, x = result.problem, result.x
    preds = result.predictions if result.predictions is not None else problem.predict(x)
    files = []
    for i, (d, pred) in enumerate(zip(problem.datasets, preds)):
        safe = "".join(c if c.isalnum() or c in "-_" else "_" for c in d.label)
        if d.kind == "trajectory":
            run = d.data
            tt = np.linspace(run.t[0], run.t[-1], 400)
            _, xy_fit = problem.track_prediction(x, i, tt)
            _, xy_at = pred
            xy_fit, xy_at = np.asarray(xy_fit) * 1e3, np.asarray(xy_at) * 1e3
            fig, ax = plt.subplots(figsize=(6, 5))
            ax.plot(run.xy[:, 0] * 1e3, run.xy[:, 1] * 1e3, ".", ms=3, label="data")
            ax.plot(xy_fit[:, 0], xy_fit[:, 1], "-", label=f"fitted ({result.model})")
            ax.set_xlabel("x [mm]")
            ax.set_ylabel("y [mm] (down the slope)")
            ax.invert_yaxis()
            ax.set_aspect("equal", adjustable="datalim")
            ax.legend()
            ax.set_title(f"{d.label}: small wheel centre")
            _save(fig, out / f"fit_{safe}.png")
            plt.close(fig)
            fig, ax = plt.subplots(figsize=(7, 3.5))
            e = xy_at - run.xy * 1e3
            ax.plot(run.t, e[:, 0], ".", ms=3, label="x")
            ax.plot(run.t, e[:, 1], ".", ms=3, label="y")
            ax.axhline(0, color="k", lw=0.5)
            ax.set_xlabel("t [s]")
            ax.set_ylabel("model - data [mm]")
            ax.legend()
            ax.set_title(f"{d.label}: residuals")
            _save(fig, out / f"residuals_{safe}.png")
            plt.close(fig)
            files += [out / f"fit_{safe}.png", out / f"residuals_{safe}.png"]
        else:
            tab = d.data
            xs_name = next(iter(sorted(tab.settings)), None)
            xs = tab.settings[xs_name] if xs_name else np.arange(tab.n)
            xlab = xs_name or "run"
            if xs_name and field_info(xs_name).get("dim") == "angle":
                xs, xlab = np.degrees(xs), f"{xs_name} [deg]"
            elif xs_name and field_info(xs_name).get("dim") == "length":
                xs, xlab = xs * 1e3, f"{xs_name} [mm]"
            fig, axes = plt.subplots(1, len(d.metrics), figsize=(4.5 * len(d.metrics), 3.8), squeeze=False)
            for ax, name in zip(axes[0], d.metrics):
                sc = 1e3 if MEASURABLE[name][0] == "length" else 1.0
                unit = {"length": "mm", "time": "s"}.get(MEASURABLE[name][0], "")
                ax.errorbar(xs, tab.measured[name] * sc, yerr=d.sigma[name] * sc, fmt="o", label="data")
                ax.plot(xs, np.asarray(pred[name]) * sc, "s-", label=f"fitted ({result.model})")
                ax.set_xlabel(xlab)
                ax.set_ylabel(f"{name} [{unit}]" if unit else name)
                ax.legend()
            fig.suptitle(d.label)
            _save(fig, out / f"fit_{safe}.png")
            plt.close(fig)
            files.append(out / f"fit_{safe}.png")
    fig, ax = plt.subplots(figsize=(5, 3.5))
    h = np.array([[r["cost"], r["grad_inf"]] for r in result.history])
    if len(h):
        ax.semilogy(np.arange(len(h)), np.maximum(h[:, 0], 1e-300), label="cost / m")
        ax.semilogy(np.arange(len(h)), np.maximum(h[:, 1], 1e-300), label="|grad|_inf")
    ax.set_xlabel("L-BFGS iteration")
    ax.legend()
    ax.set_title("convergence")
    _save(fig, out / "convergence.png")
    plt.close(fig)
    files.append(out / "convergence.png")
    return files


def print_human(result: FitResult):
    print(f"model        {result.model}")
    print(f"status       {result.message}")
    print(f"iterations   {result.iterations}; cost {result.cost:.6g}; m {result.m}, n {result.n}; s^2 {result.s2:.4g}")
    for k, dim in zip(result.names, result.dims):
        lo, hi = result.ci95[k]
        print(
            f"{k:32s} {_fmt(k, dim, result.values[k], 7):>14s} +/- {_fmt(k, dim, result.stderr[k], 3):>10s}"
            f"   95% [{_fmt(k, dim, lo)}, {_fmt(k, dim, hi)}]"
        )
    for label, st in result.residual_stats.items():
        s = f"residuals    {label}: rms {st['rms_sigma']:.3g} sigma"
        if "position_rms" in st:
            s += f", position rms {st['position_rms'] * 1e3:.3g} mm"
        print(s)


# ------------------------------------------------------------------------------------------------------- CLI
def register_cli(sub):
    p = sub.add_parser("fit", help="fit model parameters to tracked trajectories or summary tables")
    p.add_argument("spec", nargs="?", help="fit spec YAML (configs/fit_*.yaml); or use --data/--base/--free")
    p.add_argument("--data", action="append", default=[], metavar="FILE.csv", help="tracked run or summary CSV")
    p.add_argument("--base", metavar="CONFIG", help="base config with the fixed parameters")
    p.add_argument("--model", default=None, help="rolling | twin | paper (default rolling)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="PATH=VALUE")
    p.add_argument("--free", action="append", default=[], metavar="PATH[=INITIAL]", help="a free parameter")
    p.add_argument("--bounds", action="append", default=[], metavar="PATH=LO,HI", help="bounds of a free parameter")
    p.add_argument("--noise", metavar="VALUE", help="tracked runs: position noise (e.g. '0.5 mm'); summaries: '1%%'")
    p.add_argument("--no-time-offset", action="store_true", help="do not fit the release time of tracked runs")
    p.add_argument("--max-iter", type=int, default=None, help="L-BFGS iteration limit")
    p.add_argument("--json", action="store_true", help="print one JSON object (SI units)")
    p.add_argument("--out", metavar="DIR", help="write result.json, report.md and plots here")
    p.set_defaults(func=cmd_fit)


def free_from_flags(free_items, bounds_items) -> dict[str, Any]:
    """``--free PATH[=INITIAL]`` and ``--bounds PATH=LO,HI`` flags -> the ``free:`` block of a fit or design spec."""
    from ._cli import UsageError

    free: dict[str, Any] = {}
    for item in free_items:
        path, sep, init = item.partition("=")
        free[path.strip()] = {"initial": init.strip()} if sep else {}
    for item in bounds_items:
        path, sep, rng = item.partition("=")
        parts = [s.strip() for s in rng.split(",")]
        if not sep or len(parts) != 2:
            raise UsageError(f"--bounds: {item!r}: must be PATH=LO,HI, e.g. platform.slope='1 deg,4 deg'")
        if path.strip() not in free:
            raise UsageError(f"--bounds: {path.strip()!r}: is not a --free parameter")
        free[path.strip()]["bounds"] = parts
    return free


def _problem_from_flags(args) -> FitProblem:
    from ._cli import UsageError
    from ._config import load_config

    if not args.data:
        raise UsageError("fit: give a SPEC.yaml or --data FILE.csv (with --base and --free)")
    if not args.free:
        raise UsageError("fit: name at least one --free PATH[=INITIAL]")
    base = load_config(args.base, args.overrides)
    free = free_from_flags(args.free, args.bounds)
    data = []
    from ._measurements import sniff_kind

    for f in args.data:
        entry: dict[str, Any] = {"file": f}
        if not Path(f).is_file():
            raise ConfigError("--data", f, "file does not exist")
        kind = sniff_kind(f)
        if args.noise:
            if kind == "trajectory":
                entry["noise"] = {"xy": args.noise}
            else:
                tab = read_data(f, "summary")
                entry["noise"] = {m: args.noise for m in tab.measured}
        if args.no_time_offset and kind == "trajectory":
            entry["time_offset"] = False
        data.append(entry)
    opt = {"max_iter": args.max_iter} if args.max_iter else None
    return build_problem(base, data, free, model=args.model or "rolling", optimizer=opt)


def cmd_fit(args) -> int:
    from ._cli import UsageError, setup_jax

    setup_jax()
    if args.spec:
        if args.data or args.free or args.base:
            raise UsageError("fit: give either SPEC.yaml or --data/--base/--free, not both")
        problem = load_fit_spec(args.spec, args.overrides)
        if args.model:
            problem = dataclasses.replace(problem, model=args.model)
        if args.max_iter:
            problem.optimizer = dataclasses.replace(problem.optimizer, max_iter=args.max_iter)
    else:
        problem = _problem_from_flags(args)
    if args.out and Path(args.out).exists() and not Path(args.out).is_dir():
        raise UsageError(f"--out: {args.out!r}: exists and is not a folder")
    result = fit(problem)
    if args.out:
        write_outputs(result, args.out)
    if args.json:
        print(json.dumps(result.to_json(), indent=2, allow_nan=False))
    else:
        print_human(result)
        if args.out:
            print(f"wrote {args.out}/report.md, result.json and plots")
    if not result.converged:
        import sys

        print(f"pdm-sim fit: warning: {result.message}", file=sys.stderr)
        return 1
    return 0

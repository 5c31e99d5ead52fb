"""Calibration: fit parameters of a model to tracked trajectories and summary tables (``pdm-sim fit``).

A fit is a weighted least-squares problem over the free parameters x (SI): residuals r(x) in units of each
datum's standard deviation, cost = 0.5 * sum r^2. Bounds are handled by a smooth transform to an unconstrained
vector z (sigmoid between two bounds, a scaled softplus above a lower bound, an affine map when unbounded), and
the cost is minimised in z by optax -- optionally a few Adam steps, then L-BFGS with a zoom line search -- in one
jitted ``lax.while_loop`` (:func:`pdm.inverse.optimize.minimize`). The model is one jitted function per problem structure returning
cost, gradient, residuals, their Jacobian and the predictions (:func:`_compiled`); data, base values and bounds
are its arguments, so fits that differ only in those compile nothing. The Jacobian is always forward mode
(``jax.jacfwd``): the problems have few parameters and long time integrations, and the MJX twin only supports
forward mode through its constraint solver.

Uncertainty: the Gauss-Newton covariance at the optimum, cov = s^2 (J^T J)^-1 with J = dr/dx in SI and
s^2 = RSS / (m - n) (``covariance: estimated``, the default) or s^2 = 1 (``covariance: known``: trust the stated
noise levels). Standard errors, Student-t 95% intervals and the correlation matrix follow from it
-- but the reported intervals add what that covariance leaves out (time-correlated residuals, model error) and
respect the bounds: see :mod:`pdm.inverse.stats` (an AR(1)-misfit sandwich + model-form term by default). A fit
``converged`` when L-BFGS met its gradient tolerance (or stalled at the optimum, which the Gauss-Newton check
confirms) and a Gauss-Newton step from the solution would lower the cost by less than ``optimizer.gn_rtol``
relative; otherwise the result says so.

Time offsets: a tracked run's release time is known to about a frame, so each tracked run gets a free offset tau
(model time = data time - tau), reported as the parameter ``time_offset[<label>]``.

The residual model, the compiled objective, the problem and the fit belong together here; the result and its
residual statistics are :mod:`pdm.inverse.fit_result` (:class:`FitResult` re-exported here), the intervals
:mod:`pdm.inverse.stats`, the spec :mod:`pdm.inverse.spec`, the report :mod:`pdm.report.fit`.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Mapping
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from ..core import registry as _registry
from ..core.data import SummaryTable, TrackedRun
from ..core.errors import ConfigError
from ..core.jsonsafe import fingerprint
from ..core.params import Params, field_info, get, replace
from ..models.batch import state_at, trajectory_state
from ..models.registry import model as model_object
from ..models.twin import mjx as twin_mjx
from ..models.twin.mjcf import frame_timestep
from . import native as _native
from . import stats as _stats
from .fit_result import FitResult, comparison, residual_stats
from .free import BIG_RESIDUAL, FreeParam, Transform, dx_dz, to_x
from .optimize import MinimizeResult, Optimizer, minimize, minimize_host

__all__ = ["Dataset", "FitProblem", "FitResult", "SummaryArrays", "TrackArrays", "fit", "frames_for"]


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


def frames_for(duration: float, dt_frame: float = 0.01) -> int:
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


class TrackArrays(NamedTuple):
    """The numeric data of one tracked run of k frames, an argument of the compiled objective (a pytree): ``t`` (k,)
    data times [s]; ``xy`` (k, 2) small-centre positions [m]; ``heading`` (k,) [rad] (zeros when not tracked);
    ``sw`` (k,) square roots of the frames' weights; ``sigma_xy`` [m] and ``sigma_h`` [rad] the noise levels;
    ``offset`` the fixed time offset [s] (used when it is not free); ``ov`` (p,) the run's continuous overrides
    [SI] in the order of ``_DataStatic.ov_paths``; ``mx`` the twin's compiled MJX template (None for the others)."""

    t: Any
    xy: Any
    heading: Any
    sw: Any
    sigma_xy: Any
    sigma_h: Any
    offset: Any
    ov: Any
    mx: Any = None


class SummaryArrays(NamedTuple):
    """The numeric data of one summary table of n runs: ``settings`` (n, s) the runs' settings [SI] in the order of
    ``_DataStatic.settings_paths`` (NaN: the base value); ``measured`` and ``sigma`` {metric: (n,)} [SI];
    ``ov`` (p,) continuous overrides [SI]; ``mx`` the twin's MJX template (None for the others)."""

    settings: Any
    measured: dict
    sigma: dict
    ov: Any
    mx: Any = None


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


def _track_pred(static: _Static, ds: _DataStatic, x, base: Params, a: TrackArrays, times):
    """Model heading [rad] (k,) and small-centre xy [m] (k, 2) at data times ``times`` [s] (model time = t - tau)."""
    p = _run_params(static, ds, x, base, a.ov)
    tau = a.offset if ds.offset_index is None else x[ds.offset_index]
    if _registry.get(static.model).has(_registry.Capability.BATCHED):
        return _twin_state(a.mx, p, times - tau, ds.spf)
    heading, xyz = state_at(p, times - tau, static.model)
    return heading, xyz[..., :2]


def _twin_run(mx, p: Params, spf: int):
    """(Trajectory, TwinSlip, Metrics) of one twin run on MJX, traceable in ``p`` (forward-mode AD); ``mx`` the
    compiled template of :func:`pdm.models.twin.mjx.template` (built from concrete settings outside the trace)."""
    return twin_mjx.run_row(mx, p, spf, int(p.simulation.n_frames))


def _twin_state(mx, p: Params, times, spf: int):
    """Twin heading [rad] and small-centre xy [m] at ``times`` [s]: Hermite in the heading (with its rate), linear
    in position, between the twin's frames (as :func:`pdm.state_at` does for the twin)."""
    heading, xyz = trajectory_state(_twin_run(mx, p, spf)[0], times)
    return heading, xyz[..., :2]


def _summary_pred(static: _Static, ds: _DataStatic, x, base: Params, a: SummaryArrays):
    """Model metrics {name: (n_runs,)} of a summary table's runs (blank setting cells keep the run's base value)."""
    p = _run_params(static, ds, x, base, a.ov)
    paths, vals = ds.settings_paths, a.settings
    if _registry.get(static.model).has(_registry.Capability.BATCHED):

        def metrics_of(q):
            return _twin_run(a.mx, q, ds.spf)[2]
    else:
        metrics_of = model_object(static.model).metrics  # at call time: models registered later too

    def one(row):
        q = replace(p, {k: jnp.where(jnp.isnan(row[i]), get(p, k), row[i]) for i, k in enumerate(paths)})
        m = metrics_of(q)
        return {n: getattr(m, n) for n in ds.metrics}

    return jax.vmap(one)(vals)


def _residuals_and_predictions(static: _Static, x, base: Params, arrays):
    """Weighted residuals r (m,) [sigmas] (non-finite model values become BIG_RESIDUAL, so line searches back off) and the
    model's predictions per dataset (tracked: (heading, xy) at the data times; summary: {metric: (n_runs,)})."""
    parts, preds = [], []
    for ds, a in zip(static.sets, arrays):
        if ds.kind == "trajectory":
            heading, xy = _track_pred(static, ds, x, base, a, a.t)
            parts.append(((xy - a.xy) / a.sigma_xy * a.sw[:, None]).ravel())
            if ds.use_heading:
                parts.append((heading - a.heading) / a.sigma_h * a.sw)
            preds.append((heading, xy))
        else:
            pred = _summary_pred(static, ds, x, base, a)
            for name, idx in zip(ds.metrics, ds.finite_idx):
                idx = np.asarray(idx, dtype=int)
                parts.append((pred[name][idx] - a.measured[name][idx]) / a.sigma[name][idx])
            preds.append(pred)
    r = jnp.concatenate(parts)
    return jnp.where(jnp.isfinite(r), r, BIG_RESIDUAL), preds


def _residuals(static: _Static, x, base: Params, arrays):
    """Weighted residuals r (m,) [sigmas] at free values x (n,) SI."""
    return _residuals_and_predictions(static, x, base, arrays)[0]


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
        x = to_x(z, tr)

        def res(y):
            r, preds = _residuals_and_predictions(static, y, *data)
            return r, (r, preds)

        J, (r, preds) = jax.jacfwd(res, has_aux=True)(x)
        m = r.shape[0]
        f = 0.5 * jnp.sum(r**2) / m  # ~0.5 at a good fit with correct sigmas
        g = (J.T @ r / m) * dx_dz(z, tr)
        return f, g, r, J, x, preds

    def predict(x, data):
        base, arrays = data
        out = []
        for ds, a in zip(static.sets, arrays):
            if ds.kind == "trajectory":
                out.append(_track_pred(static, ds, x, base, a, a.t))
            else:
                out.append(_summary_pred(static, ds, x, base, a))
        return out

    def dense(x, data, i, times):
        base, arrays = data
        return _track_pred(static, static.sets[i], x, base, arrays[i], times)

    def value_and_grad(z, tr, data):
        return full(z, tr, data)[:2]

    return jax.jit(full), jax.jit(predict), jax.jit(dense, static_argnums=2), value_and_grad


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
    intervals: dict = dataclasses.field(default_factory=dict)  # the spec's intervals: block (pdm.inverse.stats)
    derivatives: str = "auto"  # twin: auto/central = native MuJoCo + central differences; forward = MJX jacfwd

    @property
    def names(self) -> list[str]:
        return [f.name for f in self.free]

    def fingerprint(self) -> str:
        """SHA-256 of everything that decides the result (the base values, model, free parameters, every data
        array and setting): two problems with the same fingerprint give the same fit."""
        return fingerprint(self)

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
            if _registry.get(self.model).has(_registry.Capability.BATCHED):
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

    def arrays(self) -> tuple[TrackArrays | SummaryArrays, ...]:
        """The numeric data of every dataset (a pytree passed to the compiled functions)."""
        out = []
        for d, ds in zip(self.datasets, self.static().sets):
            ov = jnp.asarray([float(d.overrides[k]) for k in ds.ov_paths], dtype=float)
            mx = None
            if _registry.get(self.model).has(_registry.Capability.BATCHED):
                mx = twin_mjx.template(self._concrete(d))
            if d.kind == "trajectory":
                run: TrackedRun = d.data
                out.append(
                    TrackArrays(
                        t=jnp.asarray(run.t),
                        xy=jnp.asarray(run.xy),
                        heading=jnp.asarray(run.heading if run.heading is not None else np.zeros(run.n)),
                        sw=jnp.sqrt(jnp.asarray(run.weight)),
                        sigma_xy=jnp.asarray(d.sigma_xy),
                        sigma_h=jnp.asarray(d.sigma_heading),
                        offset=jnp.asarray(d.offset_value),
                        ov=ov,
                        mx=mx,
                    )
                )
            else:
                tab: SummaryTable = d.data
                paths = ds.settings_paths
                settings = np.stack([tab.settings[k] for k in paths], -1) if paths else np.zeros((tab.n, 0))
                out.append(
                    SummaryArrays(
                        settings=jnp.asarray(settings),
                        measured={m: jnp.asarray(tab.measured[m]) for m in d.metrics},
                        sigma={m: jnp.asarray(d.sigma[m]) for m in d.metrics},
                        ov=ov,
                        mx=mx,
                    )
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


class _Solution(NamedTuple):
    """The optimiser's result and the model at it: ``res`` (:class:`~pdm.inverse.optimize.MinimizeResult`), weighted
    residuals ``r`` (m,) [sigmas], their Jacobian ``J`` (m, n) [1/SI] (non-finite entries zeroed), the free values
    ``x`` (n,) [SI] and the model's predictions at the data (per dataset)."""

    res: MinimizeResult
    r: np.ndarray
    J: np.ndarray
    x: np.ndarray
    preds: list


class _GaussNewton(NamedTuple):
    """The Gauss-Newton covariance ``cov`` (n, n) [SI] = s^2 (J^T J)^-1 from the column-scaled normal equations:
    ``Js`` (m, n) = J / ``colscale`` (n,) (the parameters' units differ by orders of magnitude), ``JtJ`` = Js^T Js;
    ``rss`` [squared sigmas]; ``tq`` the Student-t 97.5% quantile at m - n degrees of freedom."""

    cov: np.ndarray
    Js: np.ndarray
    JtJ: np.ndarray
    rss: float
    tq: float


class _Optimality(NamedTuple):
    """The convergence checks at the solution: ``at_bound`` the parameters on a bound; ``gn_ok`` a Gauss-Newton
    step in the free directions would lower the cost by at most ``optimizer.gn_rtol`` relative (``pred`` that
    decrease, squared sigmas); ``rank_ok`` J^T J has full rank; ``finite`` the cost, x and r are finite."""

    at_bound: list
    gn_ok: bool
    rank_ok: bool
    pred: float
    finite: bool


def fit(problem: FitProblem) -> FitResult:
    """Run a fit: optimise (:func:`_optimise`), then the Gauss-Newton covariance (:func:`_gauss_newton`), the
    convergence checks (:func:`_optimality`, :func:`_verdict`), the intervals (:func:`pdm.inverse.stats.uncertainty`)
    and the residual statistics."""
    n, m = len(problem.free), problem.m
    if n == 0:
        raise ConfigError("free", [], "name at least one free parameter")
    if m <= n:
        raise ConfigError("data", m, f"too few data: {m} residuals for {n} free parameters (need more than {n})")
    sol = _optimise(problem)
    res, r, J, x = sol.res, sol.r, sol.J, sol.x
    gn = _gauss_newton(J, r, m - n, problem.covariance)
    ok = _optimality(problem, sol, gn)
    converged = ok.finite and ok.gn_ok and ok.rank_ok and res.reason in ("gtol", "ftol", "linesearch")
    msg = _verdict(res, ok.finite, ok.gn_ok, ok.rank_ok, ok.pred, gn.rss, ok.at_bound)
    if (
        res["reason"] == "nonfinite"
        and _registry.get(problem.model).has(_registry.Capability.BATCHED)
        and problem.base.twin.cone == "elliptic"
    ):
        msg += " -- MJX's derivatives through the elliptic friction cone are not finite: use twin.cone=pyramidal"
    # Intervals robust to model error (pdm.inverse.stats): AR(1) sandwich / HAC / block bootstrap, the model-form term, bounded.
    unc = _stats.uncertainty(problem, x, r, J, gn.cov, gn.tq, _refit_plain if ok.finite else None, problem.intervals)
    cov, se = unc.covariance, unc.stderr
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov / np.outer(se, se)
    names = problem.names
    return FitResult(
        model=problem.model,
        names=names,
        dims=[f.dim for f in problem.free],
        initial={f.name: f.initial for f in problem.free},
        values={k: float(v) for k, v in zip(names, x)},
        stderr={k: float(v) for k, v in zip(names, se)},
        ci95={k: (float(a), float(b)) for k, (a, b) in zip(names, unc.ci95)},
        correlation=corr,
        covariance=cov,
        cost=0.5 * gn.rss,
        rss=gn.rss,
        m=m,
        n=n,
        s2=gn.rss / (m - n),
        converged=bool(converged),
        message=msg,
        iterations=res.iterations,
        history=[
            {"iteration": i, "cost": float(h[0]), "grad_inf": float(h[1])} for i, h in enumerate(res.history.tolist())
        ],
        residual_stats=residual_stats(problem, x, r, sol.preds),
        at_bound=ok.at_bound,
        covariance_mode=problem.covariance,
        comparison=comparison(problem, x),
        uncertainty=unc,
        problem=problem,
        predictions=sol.preds,
        x=x,
        jacobian=J,
        residuals=r,
    )


def _optimise(problem: FitProblem) -> _Solution:
    """Minimise the cost from the initial values and evaluate residuals, Jacobian and predictions at the optimum."""
    tr = problem.transform()
    tra, opt = tr.arrays(), problem.optimizer
    # The twin on tracked runs: native MuJoCo + central differences (pdm.inverse.native) unless forward mode is
    # asked for; that objective is not traceable, so optax runs in a Python loop.
    if _native.supported(problem) and problem.derivatives != "forward":
        full, data = _native.native_full(problem), None
        res = minimize_host(lambda z: full(z, tra, None)[:2], tr.to_z(tr.x0), opt)
    else:
        full, _, _, value_and_grad = _compiled(problem.static())
        data = problem.data()
        res = minimize(value_and_grad, tr.to_z(tr.x0), opt, (tra, data))
    _, _, r, J, x, preds = full(jnp.asarray(res.z), tra, data)
    J, r, x = np.asarray(J), np.asarray(r), np.asarray(x)
    if not np.all(np.isfinite(J)):
        bad = tuple(problem.names[j] for j in range(J.shape[1]) if not np.all(np.isfinite(J[:, j])))
        J = np.where(np.isfinite(J), J, 0.0)
        res = res._replace(reason="nonfinite", nonfinite_jacobian=bad)
    return _Solution(res, r, J, x, preds)


def _gauss_newton(J, r, dof: int, covariance: str) -> _GaussNewton:
    """The Gauss-Newton covariance s^2 (J^T J)^-1 (s^2 = RSS / dof when ``covariance`` is 'estimated', else 1)."""
    from scipy import stats

    rss = float(r @ r)
    s2 = rss / dof if covariance == "estimated" else 1.0
    # Column-scaled normal equations (the parameters' units differ by orders of magnitude).
    colscale = np.linalg.norm(J, axis=0)
    colscale = np.where(colscale > 0, colscale, 1.0)
    Js = J / colscale
    JtJ = Js.T @ Js
    inv = np.linalg.pinv(JtJ, rcond=1e-13, hermitian=True)
    cov = s2 * inv / np.outer(colscale, colscale)
    return _GaussNewton(cov, Js, JtJ, rss, float(stats.t.ppf(0.975, dof)))


def _optimality(problem: FitProblem, sol: _Solution, gn: _GaussNewton) -> _Optimality:
    """Bounds held (KKT), the Gauss-Newton optimality check, identifiability and finiteness at the solution."""
    J, r, x, n = sol.J, sol.r, sol.x, len(problem.free)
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
    Js, JtJ, rss = gn.Js, gn.JtJ, gn.rss
    g = Js[:, keep].T @ r
    sub = Js[:, keep].T @ Js[:, keep]
    pred = 0.5 * float(g @ np.linalg.pinv(sub, rcond=1e-13, hermitian=True) @ g) if keep.any() else 0.0
    gn_ok = pred <= problem.optimizer.gn_rtol * max(0.5 * rss, 1e-300) or pred <= 1e-24
    rank_ok = bool(np.linalg.matrix_rank(JtJ, tol=1e-12 * max(np.abs(JtJ).max(), 1e-300)) == n)
    finite = bool(np.isfinite(rss) and np.all(np.isfinite(x)) and not np.any(np.abs(r) >= BIG_RESIDUAL))
    return _Optimality(at_bound, bool(gn_ok), rank_ok, pred, finite)


def _refit_plain(problem: FitProblem) -> FitResult:
    """The fit used by the model-form term: the same problem, Gauss-Newton intervals, no model-form term."""
    return fit(dataclasses.replace(problem, intervals={"method": "gauss-newton", "model_form": "none", "n_boot": 2}))


def _verdict(res: MinimizeResult, finite, gn_ok, rank_ok, pred, rss, at_bound) -> str:
    """The fit's one-line status (``FitResult.message``) from the optimiser's stop reason and the checks."""
    if not finite:
        return "did not converge: the model gave non-finite values (check the initial values and bounds)"
    if not rank_ok and res.reason != "nonfinite":
        return "did not converge: the parameters are not identifiable from these data (J^T J is singular)"
    base = {
        "gtol": "converged (gradient tolerance)",
        "ftol": "converged (cost no longer changes)",
        "linesearch": "stopped: the line search found no lower cost",
        "max_iter": f"did not converge: stopped after the maximum of {res.iterations} iterations",
        "nonfinite": "did not converge: non-finite cost or derivatives"
        + (f" (d residuals / d {', '.join(res.nonfinite_jacobian)})" if res.nonfinite_jacobian else ""),
    }[res.reason]
    if res.reason in ("gtol", "ftol", "linesearch"):
        base = (
            "converged" + base.split("converged", 1)[-1]
            if gn_ok
            else f"did not converge: a Gauss-Newton step would still lower the cost by {pred:.3g} (of {0.5 * rss:.3g})"
        )
        if gn_ok and res.reason == "linesearch":
            base = "converged (line search at the optimum; Gauss-Newton check passed)"
    if at_bound:
        base += f"; at a bound: {', '.join(at_bound)} (its interval is not meaningful)"
    return base

"""Inverse design: choose object and platform parameters so that the motion meets targets (``pdm-sim design``).

Targets (any combination): ``R`` (path radius, eq. (7)), ``R_max``, ``t_quarter`` (t_{pi/2}), ``a0``, a ``point``
(x, y) the small wheel's centre must pass at time T, and a ``heading`` the axle must have at time T. Each target
has a relative tolerance (default 0.1%; for a point, of its distance from the start).

Constraints: box bounds on every free parameter (by transform to an unconstrained space, as in :mod:`pdm.inverse.free`);
the friction actually available, ``mu_required_max <= mu_static / safety``; an optional mass range; and the
parameter rules of the object (r_big >= r_small + 0.5 mm, L0 >= b + 1 mm). The inequality constraints are handled
by an augmented Lagrangian: an outer loop updates multipliers and the penalty, the inner problem is solved by optax
(L-BFGS with a zoom line search, :func:`pdm.inverse.optimize.minimize`), compiled once and reused for every outer iteration
(multipliers, penalty, targets and limits are arguments, not constants).

The objective is sum_k (e_k / tol_k)^2 over the target errors, plus 1e-8 |z - z0|^2 so that an under-determined
design (more free parameters than targets) stays near the starting design. A design is **feasible** when every
target is met within its tolerance and every constraint holds; otherwise the result is the closest design (the
constrained least-squares optimum) and says which target is missed or which bound or constraint is active.
The design is evaluated in the rolling model (or the paper's) and checked in the twin (MuJoCo), when available.

Targets, the augmented Lagrangian, the result and the twin check share the target layout (time slots, rows); the
spec mapping is :mod:`pdm.inverse.design_spec` (its names re-exported here), the figure :mod:`pdm.report.figures`,
the CLI :mod:`pdm.cli.design`.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Sequence
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from ..core import registry as _registry
from ..core.config import resolved_inputs
from ..core.errors import ConfigError
from ..core.geometry import tilted_geometry
from ..core.lazy import lazy_exports
from ..core.params import Params, batch, replace
from ..core.units import display_unit
from ..models.batch import evaluate, simulate, state_at
from ..models.registry import model as model_object
from .free import FreeParam, Transform, dx_dz, to_x
from .optimize import Optimizer, minimize

__all__ = [
    "Design",
    "DesignProblem",
    "Limits",
    "Target",
    "TargetRows",
    "design",
    "twin_check",
]

# The spec side (pdm.inverse.design_spec imports this module), re-exported on first use: no import cycle.
__getattr__, __dir__ = lazy_exports(
    __name__, dict.fromkeys(("SPEC_KEYS", "build_design", "parse_target"), "pdm.inverse.design_spec")
)

# Quantities a target can name, in the order of the quantity vector q (time targets come after).
_METRIC_TARGETS = {"R": "length", "R_max": "length", "t_quarter": "time", "a0": "acceleration"}


_N_TIMES = 4  # time slots for point / heading targets (static: one compiled problem serves any design)


_N_ROWS = 8  # target rows (a point target takes two)


_N_CONS = 5  # mu, mass max, mass min, r_big - r_small, L0 - b


_CONS_NAMES = ("mu_required_max", "mass_max", "mass_min", "r_big - r_small", "axle_length - wheel_width")
#: Constraint name -> dimension of its value and limit (core.units; what a report shows them in).
CONSTRAINT_DIMENSIONS = dict(zip(_CONS_NAMES, ("dimensionless", "mass", "mass", "length", "length")))


_REG = 1e-8


class TargetRows(NamedTuple):
    """The targets as fixed-size rows of the compiled cost, each (N_ROWS,): ``idx`` the entry of the quantity vector q
    (:func:`_quantities`) a row compares; ``value`` the wanted value [SI]; ``scale`` its absolute tolerance [SI]
    (the error is divided by it); ``mask`` 1 for a used row, 0 for padding."""

    idx: Any
    value: Any
    scale: Any
    mask: Any


class Limits(NamedTuple):
    """The constraints' data: ``mu_limit`` mu_static / safety; ``mass_hi`` / ``mass_lo`` [kg] (1 when absent);
    ``mask`` (N_CONS,) 1 for an active constraint (mu, mass max, mass min, r_big - r_small, L0 - b); ``t_sim`` [s]
    the trajectory span the time targets need."""

    mu_limit: Any
    mass_hi: Any
    mass_lo: Any
    mask: Any
    t_sim: Any


@dataclasses.dataclass(frozen=True)
class Target:
    """One target. ``name`` R | R_max | t_quarter | a0 | point | heading; ``value`` SI (for a point, (x, y) [m]);
    ``time`` [s] for point and heading; ``tol`` relative tolerance."""

    name: str
    value: Any
    time: float | None = None
    tol: float = 1e-3

    def describe(self) -> str:
        """The target's label in the design's records (``targets[].target``), in the display units of
        :data:`pdm.core.units.DISPLAY`: ``point@2 s = (-100.00 mm, 500.00 mm)``, ``R = 1000 mm``."""
        if self.name == "point":
            mm, k = display_unit("length")
            return f"point@{self.time:g} s = ({self.value[0] * k:.2f} {mm}, {self.value[1] * k:.2f} {mm})"
        if self.name == "heading":
            deg, k = display_unit("angle")
            return f"heading@{self.time:g} s = {self.value * k:.3f} {deg}"
        unit, k = display_unit(_METRIC_TARGETS[self.name])
        return f"{self.name} = {self.value * k:.5g} {unit}"


@dataclasses.dataclass
class DesignProblem:
    """``base`` Params, ``model`` (rolling | paper), ``free`` parameters (with bounds), ``targets``, constraint
    settings (``mu_available``, ``safety``, ``mass_range`` (lo, hi) kg or None each), optimiser and ``twin_check``."""

    base: Params
    free: list[FreeParam]
    targets: list[Target]
    model: str = "rolling"
    mu_available: float | None = None
    safety: float = 1.0
    mass_range: tuple = (None, None)
    optimizer: Optimizer = dataclasses.field(default_factory=lambda: Optimizer(max_iter=300))
    outer_iterations: int = 12
    twin_check: bool = True

    @property
    def names(self) -> list[str]:
        return [f.name for f in self.free]

    def arrays(self) -> tuple[Params, TargetRows, Any, Limits]:
        """The design's data for the compiled cost: (base params, target rows, time slots (N_TIMES,) [s], limits)."""
        times = [t.time for t in self.targets if t.name in ("point", "heading")]
        if len(times) > _N_TIMES:
            raise ConfigError("targets", len(times), f"at most {_N_TIMES} point/heading targets")
        slots = np.zeros(_N_TIMES)
        slots[: len(times)] = times
        idx, val, scale, mask = (np.zeros(_N_ROWS, int), np.zeros(_N_ROWS), np.ones(_N_ROWS), np.zeros(_N_ROWS))
        r, k = 0, 0
        qnames = list(_METRIC_TARGETS)
        for t in self.targets:
            rows = []
            if t.name in _METRIC_TARGETS:
                rows = [(qnames.index(t.name), t.value, t.tol * abs(t.value))]
            elif t.name == "heading":
                rows = [(len(qnames) + 3 * k, t.value, t.tol * abs(t.value))]
                k += 1
            else:
                dist = math.hypot(*t.value)
                rows = [(len(qnames) + 3 * k + 1 + j, t.value[j], t.tol * dist) for j in (0, 1)]
                k += 1
            for i, v, s in rows:
                if r >= _N_ROWS:
                    raise ConfigError("targets", len(self.targets), f"too many targets (at most {_N_ROWS} rows)")
                if not s > 0:
                    raise ConfigError("targets", t.describe(), "a target must be non-zero (its tolerance is relative)")
                idx[r], val[r], scale[r], mask[r] = i, v, s, 1.0
                r += 1
        mu = self.mu_available if self.mu_available is not None else float(self.base.contact.mu_static)
        lo, hi = self.mass_range
        cons = Limits(
            mu_limit=jnp.asarray(mu / self.safety),
            mass_hi=jnp.asarray(hi if hi is not None else 1.0),
            mass_lo=jnp.asarray(lo if lo is not None else 1.0),
            mask=jnp.asarray([1.0, hi is not None, lo is not None, 1.0, 1.0], dtype=float),
            t_sim=jnp.asarray(max([*times, 0.0]) * 1.05 + 0.2),  # trajectory span for the time targets
        )
        rows = TargetRows(jnp.asarray(idx), jnp.asarray(val), jnp.asarray(scale), jnp.asarray(mask))
        return (self.base, rows, jnp.asarray(slots), cons)


def _quantities(model: str, names: tuple, x, base: Params, slots, t_sim):
    """q = [R, R_max, t_quarter, a0, (heading, x, y) at each time slot] [SI], the metrics, the total mass [kg] and
    the parameter set. The time targets come from a trajectory over ``t_sim`` [s] (601 frames, RK4)."""
    p = replace(base, {n: x[i] for i, n in enumerate(names)})
    m = model_object(model).metrics(p)  # looked up at call time: models registered later too
    heading, xyz = state_at(replace(p, {"simulation.duration": t_sim}), slots, model)
    q = jnp.concatenate(
        [jnp.stack([m.R, m.R_max, m.t_quarter, m.a0]), jnp.stack([heading, xyz[:, 0], xyz[:, 1]], -1).ravel()]
    )
    return q, m, tilted_geometry(p.object).M, p


def _terms(model: str, names: tuple, x, data):
    """Normalised target errors e (N_ROWS,) (|e| <= 1 means met) and constraints g (N_CONS,) (<= 0 means
    satisfied), concatenated; plus (q, metrics, mass) for the report."""
    base, rows, slots, cons = data
    q, m, mass, p = _quantities(model, names, x, base, slots, cons.t_sim)
    e = rows.mask * (q[rows.idx] - rows.value) / rows.scale
    o = p.object
    g = jnp.stack(
        [
            m.mu_required_max / cons.mu_limit - 1.0,
            mass / cons.mass_hi - 1.0,
            1.0 - mass / cons.mass_lo,
            (o.r_small + 0.0005) / o.r_big - 1.0,
            (o.wheel_width + 0.001) / o.axle_length - 1.0,
        ]
    )
    g = jnp.where(cons.mask > 0, g, -1.0)
    out = jnp.concatenate([e, g])
    return jnp.where(jnp.isfinite(out), out, 1e3), (q, m, mass)


@functools.lru_cache(maxsize=8)
def _compiled(model: str, names: tuple):
    """``full(z, tr, data, z0, lam, rho, fscale) -> (L, dL/dz, v, (q, metrics, mass))``: the augmented Lagrangian
    L = sum(e^2) / fscale + sum(max(0, lam + rho g)^2 - lam^2) / (2 rho) + reg |z - z0|^2, its gradient (the terms'
    forward-mode Jacobian, chained), the terms v = (e, g) and the report's quantities; compiled once per
    (model, free set) for any targets, limits, multipliers and penalty."""

    return al_objective(functools.partial(_terms, model, names), _N_ROWS)


def al_objective(terms, n_rows: int):
    """(jit(full), value_and_grad) of an augmented Lagrangian over the terms ``terms(x, data) -> (v, aux)``, v the
    ``n_rows`` scaled residuals e then the constraints g <= 0: ``full(z, tr, data, z0, lam, rho, fscale) -> (L,
    dL/dz, v, aux)`` with L = sum(e^2) / fscale + sum(max(0, lam + rho g)^2 - lam^2) / (2 rho) + reg |z - z0|^2,
    its gradient from the terms' forward-mode Jacobian chained through the bounds' transform. Shared by
    :func:`design` and :func:`pdm.inverse.plan.plan`."""

    def full(z, tr, data, z0, lam, rho, fscale):
        x = to_x(z, tr)

        def with_v(y):
            v, aux = terms(y, data)
            return v, (v, aux)

        J, (v, aux) = jax.jacfwd(with_v, has_aux=True)(x)

        def phi(v):
            e, g = v[:n_rows], v[n_rows:]
            al = (jnp.sum(jnp.maximum(0.0, lam + rho * g) ** 2) - jnp.sum(lam**2)) / (2 * rho)
            return jnp.sum(e**2) / fscale + al

        val, dv = jax.value_and_grad(phi)(v)
        val = val + _REG * jnp.sum((z - z0) ** 2)
        grad = (J.T @ dv) * dx_dz(z, tr) + 2 * _REG * (z - z0)
        return val, grad, v, aux

    def value_and_grad(z, tr, data, z0, lam, rho, fscale):
        return full(z, tr, data, z0, lam, rho, fscale)[:2]

    return jax.jit(full), value_and_grad


@dataclasses.dataclass
class Design:
    """A finished design (SI). ``values`` the free parameters; ``params`` the full parameter set; ``targets`` rows
    {target, wanted, achieved, error (relative), met}; ``constraints`` rows {name, value, limit, ok, active};
    ``metrics`` the model's metrics; ``twin_check`` the same targets in the twin (or why it was skipped)."""

    model: str
    feasible: bool
    message: str
    values: dict[str, float]
    params: Params
    targets: list[dict]
    constraints: list[dict]
    metrics: dict
    at_bound: list[str]
    history: list[dict]
    twin_check: dict = dataclasses.field(default_factory=dict)
    problem: DesignProblem | None = dataclasses.field(default=None, repr=False)

    def to_json(self) -> dict:

        def clean(v):
            if isinstance(v, dict):
                return {k: clean(x) for k, x in v.items()}
            if isinstance(v, list | tuple):
                return [clean(x) for x in v]
            if isinstance(v, bool | str) or v is None:
                return v
            if isinstance(v, int | float | np.floating | np.integer):
                v = float(v)
                return v if math.isfinite(v) else None
            return v

        return clean(
            {
                "model": self.model,
                "feasible": self.feasible,
                "message": self.message,
                "params": resolved_inputs(self.params),
                "free": self.values,
                "metrics": self.metrics,
                "targets": self.targets,
                "constraints": self.constraints,
                "at_bound": self.at_bound,
                "twin_check": self.twin_check,
                "history": self.history,
            }
        )


def _target_report(t: Target, q: np.ndarray, k_time: dict) -> dict:
    """Achieved value and relative error of one target from a quantity vector q."""
    qn = list(_METRIC_TARGETS)
    if t.name in _METRIC_TARGETS:
        got = float(q[qn.index(t.name)])
        err = abs(got - t.value) / abs(t.value)
        return {"target": t.describe(), "name": t.name, "wanted": t.value, "achieved": got, "error": err}
    k = k_time[id(t)]
    base = len(qn) + 3 * k
    if t.name == "heading":
        got = float(q[base])
        return {
            "target": t.describe(),
            "name": "heading",
            "time": t.time,
            "wanted": t.value,
            "achieved": got,
            "error": abs(got - t.value) / abs(t.value),
        }
    got = [float(q[base + 1]), float(q[base + 2])]
    err = math.hypot(got[0] - t.value[0], got[1] - t.value[1]) / math.hypot(*t.value)
    return {
        "target": t.describe(),
        "name": "point",
        "time": t.time,
        "wanted": list(t.value),
        "achieved": got,
        "error": err,
    }


def _time_slots(targets) -> dict:
    k, out = 0, {}
    for t in targets:
        if t.name in ("point", "heading"):
            out[id(t)] = k
            k += 1
    return out


def augmented_lagrangian(full, value_and_grad, z0, tra, data, n_rows: int, n_cons: int, optimizer, outer_iterations):
    """The outer loop of every constrained problem here (designs, plans): from ``z0``, solve the inner problems
    min L(z; lam, rho) by optax L-BFGS (:func:`pdm.inverse.optimize.minimize`), update the multipliers
    lam <- max(0, lam + rho g) and raise rho tenfold while the violation does not shrink by 4x.

    ``full(z, tra, data, z0, lam, rho, fscale)`` returns (L, dL/dz, v, aux) with v = (e (n_rows,), g (n_cons,));
    ``value_and_grad`` the first two. The misfit is normalised by its starting value (``fscale``), so that
    multipliers and penalty live on a scale of 1. Returns (z, history, (lam, rho, fscale))."""
    lam, rho = jnp.zeros(n_cons), jnp.asarray(10.0)
    v0 = np.asarray(full(z0, tra, data, z0, lam, rho, jnp.asarray(1.0))[2])
    fscale = jnp.asarray(max(1.0, float(v0[:n_rows] @ v0[:n_rows])))
    z = z0
    history = []
    viol_prev = np.inf
    for it in range(outer_iterations):
        res = minimize(value_and_grad, z, optimizer, (tra, data, z0, lam, rho, fscale))
        z = jnp.asarray(res.z)
        v = np.asarray(full(z, tra, data, z0, lam, rho, fscale)[2])
        e, g = v[:n_rows], v[n_rows:]
        viol = float(np.max(np.maximum(g, 0.0)))
        history.append(
            {
                "outer": it,
                "inner_iterations": res.iterations,
                "inner_reason": res.reason,
                "misfit": float(e @ e),
                "max_violation": viol,
                "rho": float(rho),
            }
        )
        lam_new = jnp.maximum(0.0, lam + rho * jnp.asarray(g))
        done = viol <= 1e-8 and (
            not np.any(np.asarray(lam_new) > 0)
            or (it > 0 and abs(history[-2]["misfit"] - history[-1]["misfit"]) <= 1e-10 * max(1.0, float(e @ e)))
        )
        lam = lam_new
        if done:
            break
        if viol > 0.25 * viol_prev:
            rho = jnp.minimum(rho * 10.0, 1e10)
        viol_prev = viol
    return z, history, (lam, rho, fscale)


def design(problem: DesignProblem) -> Design:
    """Solve a design problem (augmented Lagrangian over optax L-BFGS), evaluate it and check it in the twin."""
    if not problem.free:
        raise ConfigError("free", [], "name at least one free parameter")
    if not problem.targets:
        raise ConfigError("targets", [], "give at least one target")
    info = _registry.get(problem.model) if problem.model in _registry.names() else None
    if info is None or not info.has(_registry.Capability.ROW_KERNEL) or info.has(_registry.Capability.CONTACT):
        raise ConfigError("model", problem.model, "designs are optimised in the rolling or paper model")
    names = tuple(problem.names)
    full, value_and_grad = _compiled(problem.model, names)
    tr = Transform(problem.free)
    tra = tr.arrays()
    data = problem.arrays()
    z0 = jnp.asarray(tr.to_z(tr.x0))
    z, history, (lam, rho, fscale) = augmented_lagrangian(
        full, value_and_grad, z0, tra, data, _N_ROWS, _N_CONS, problem.optimizer, problem.outer_iterations
    )
    _, _, v, (q, m, mass) = jax.tree_util.tree_map(np.asarray, full(z, tra, data, z0, lam, rho, fscale))
    x = np.asarray(to_x(z, tra))
    return _finish(problem, x, history, q, m, mass, v[_N_ROWS:])


def _finish(problem: DesignProblem, x, history, q, m, mass, g) -> Design:
    """The :class:`Design` at free values x (n,) [SI]: target and constraint rows, bounds, verdict, metrics, and
    the twin check; ``q`` the quantity vector, ``m`` the metrics, ``mass`` [kg] and ``g`` (N_CONS,) the constraints
    at x."""
    names = tuple(problem.names)
    p = replace(problem.base, {n: float(v) for n, v in zip(names, x)})
    slots_k = _time_slots(problem.targets)
    targets = []
    for t in problem.targets:
        row = _target_report(t, q, slots_k)
        row["tolerance"] = t.tol
        row["met"] = bool(row["error"] <= t.tol * (1 + 1e-6))
        targets.append(row)
    cons_rows = _constraint_rows(problem, p, m, mass, g)
    at_bound = _at_bound(problem.free, x)
    feasible = all(t["met"] for t in targets) and all(c["ok"] for c in cons_rows)
    metrics = {
        k: float(getattr(m, k))
        for k in ("R", "R_max", "d_max", "d_rel", "t_quarter", "a0", "mu_required_max", "slip_margin")
    }
    metrics["slips"] = bool(m.slips)
    metrics["mass"] = float(mass)
    out = Design(
        model=problem.model,
        feasible=bool(feasible),
        message=_verdict(feasible, targets, cons_rows, at_bound),
        values={n: float(v) for n, v in zip(names, x)},
        params=replace(problem.base, {n: float(v) for n, v in zip(names, x)}),
        targets=targets,
        constraints=cons_rows,
        metrics=metrics,
        at_bound=at_bound,
        history=history,
        problem=problem,
    )
    out.twin_check = twin_check(out) if problem.twin_check else {"available": False, "reason": "not requested"}
    return out


def _constraint_rows(problem: DesignProblem, p: Params, m, mass, g) -> list[dict]:
    """One row {name, value, limit, kind, ok, active} [SI] per active constraint."""
    cons = problem.arrays()[3]
    limits = [float(cons.mu_limit), problem.mass_range[1], problem.mass_range[0], None, None]
    values = [
        float(m.mu_required_max),
        float(mass),
        float(mass),
        float(p.object.r_big - p.object.r_small),
        float(p.object.axle_length - p.object.wheel_width),
    ]
    rows = []
    for j, name in enumerate(_CONS_NAMES):
        if float(cons.mask[j]) == 0:
            continue
        lim = limits[j] if j < 3 else (0.0005 if j == 3 else 0.001)
        rows.append(
            {
                "name": name,
                "value": values[j],
                "limit": lim,
                "kind": "min" if j >= 2 else "max",
                "ok": bool(g[j] <= 1e-6),
                "active": bool(g[j] > -1e-4),
            }
        )
    return rows


def _at_bound(free: Sequence[FreeParam], x) -> list[str]:
    """The free parameters within 1e-5 of their range (or of the bound's size) of a bound."""
    at_bound = []
    for i, f in enumerate(free):
        for b in (f.lower, f.upper):
            if b is not None and abs(x[i] - b) <= 1e-5 * max(
                abs(f.upper - f.lower) if f.upper is not None and f.lower is not None else abs(b), 1e-12
            ):
                at_bound.append(f.name)
    return at_bound


def _verdict(feasible: bool, targets: list[dict], cons_rows: list[dict], at_bound: list[str]) -> str:
    """The design's one-line status: feasible, or which targets are missed and why."""
    if feasible:
        return "feasible: every target met within its tolerance and every constraint satisfied"
    missed = [f"{t['target']} (got {100 * t['error']:.3g}% off)" for t in targets if not t["met"]]
    why = []
    if at_bound:
        why.append("at a bound: " + ", ".join(at_bound))
    act = [c["name"] for c in cons_rows if c["active"]]
    if act:
        why.append("active constraint: " + ", ".join(act))
    bad = [c["name"] for c in cons_rows if not c["ok"]]
    msg = "infeasible: closest design shown; " + ("missed " + "; ".join(missed) if missed else "")
    if bad:
        msg += ("; " if missed else "") + "violated: " + ", ".join(bad)
    if why:
        msg += " (" + "; ".join(why) + ")"
    return msg


def twin_check(d: Design, tol: float = 0.02) -> dict:
    """The design's targets and metrics in the twin (MuJoCo). ``ok`` when every target is within ``tol``
    (relative; 2% by default) there. Returns {"available": False, "reason": ...} when the twin cannot run."""
    times = [t.time for t in d.problem.targets if t.name in ("point", "heading")]
    p = replace(d.params, {"twin.backend": "mujoco"})  # native MuJoCo: the fast backend
    b, axes = batch(p, {"platform.slope": [float(p.platform.slope)]})
    mt = evaluate(b, axes, model="twin")
    mt = {
        k: float(np.asarray(getattr(mt, k))[0])
        for k in ("R", "R_max", "d_max", "t_quarter", "a0", "mu_required_max", "slip_margin")
    } | {"slips": bool(np.asarray(mt.slips)[0])}
    q = np.full(len(_METRIC_TARGETS) + 3 * _N_TIMES, np.nan)
    for i, n in enumerate(_METRIC_TARGETS):
        q[i] = mt[n]
    t_q = mt["t_quarter"] if math.isfinite(mt["t_quarter"]) else float(p.simulation.duration)
    span = max([*times, t_q]) * 1.02 + 0.05
    tr = simulate(replace(p, {"simulation.duration": span, "simulation.n_frames": int(span / 0.005) + 1}), "twin")
    tt, th, xy = np.asarray(tr.t), np.asarray(tr.theta), np.asarray(tr.small_center)[:, :2]
    for k, T in enumerate(times):
        base = len(_METRIC_TARGETS) + 3 * k
        q[base] = np.interp(T, tt, th)
        q[base + 1] = np.interp(T, tt, xy[:, 0])
        q[base + 2] = np.interp(T, tt, xy[:, 1])
    # The measured path: a least-squares circle through the small wheel's centre up to a quarter turn, next to the
    # rolling model's exact circle (radius u_s about the apex A; eq. (7)'s R is the paper's approximation).
    sel = th <= 0.5 * np.pi
    if sel.sum() >= 3:
        A = np.column_stack([2 * xy[sel, 0], 2 * xy[sel, 1], np.ones(sel.sum())])
        (cx, cy, c), *_ = np.linalg.lstsq(A, (xy[sel] ** 2).sum(1), rcond=None)
        mt["path_radius_fit"] = float(np.sqrt(c + cx**2 + cy**2))
    mt["path_radius_rolling"] = float(tilted_geometry(p.object).u_s)
    slots_k = _time_slots(d.problem.targets)
    rows = []
    for t in d.problem.targets:
        row = _target_report(t, q, slots_k)
        row["met"] = bool(np.isfinite(row["error"]) and row["error"] <= tol)
        rows.append(row)
    return {"available": True, "tolerance": tol, "ok": all(r["met"] for r in rows), "targets": rows, "metrics": mt}

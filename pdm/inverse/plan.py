"""Plan a move (``pdm-sim plan``): the object, slope, release heading and stop that take the part from a start
configuration to a goal configuration -- at rest, or against a stop -- with gravity alone (the paper's task, Sec. 1-2).

The end of the run is :func:`pdm.core.ending.end_state` (rigid rolling: the rest configuration, or the first
contact with an edge or a post); the plan minimises the goal's errors, (dx / tol_pos)^2 + (dy / tol_pos)^2 +
(dheading / tol_heading)^2, under the constraints ``design`` has (friction safety mu_required <= mu_static /
safety, the mass range, r_big >= r_small + 0.5 mm, L0 >= b + 1 mm) and the task's own: the arrival time window,
the largest speed at the stop, the platform's footprint (every wheel, over the first swing, inside it), the stop
clear of the object at the release, and arriving at all (at rest, or at the stop). The solver is the design's
(:func:`pdm.inverse.design.augmented_lagrangian` over optax L-BFGS, bounds by the free-parameter transform), the
objective compiled once per (free set, number of half swings followed) and reused for every start.

**Multi-start.** A task usually has several solutions: the object can rest after an odd or an even number of half
swings (the rest heading falls on either side of pi/2, and the number of swings changes in jumps, so the end
configuration is only piecewise smooth in the parameters), and a given end heading is reached by a shorter or a
longer object at a steeper or flatter slope. So the plan starts from the task's initial values and from
``starts - 1`` Sobol points inside the bounds (scipy.stats.qmc, seeded), for each material of the task's list,
and keeps the best feasible result (the least misfit); it reports how many starts were feasible and how many
distinct solutions they found (free values more than 1 % of their ranges apart).

**Infeasible tasks** are reported as such with the closest plan (the least misfit plus violation) and what limits
it: the parameters at a bound and the active or violated constraints.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from ..core.ending import N_SWINGS, STOP_EDGE, STOP_NONE, STOP_POST, V_REST, Stop, end_state, part_cylinders, stop_gap
from ..core.errors import ConfigError
from ..core.geometry import tilted_geometry
from ..core.params import Params, get, replace
from ..core.units import display_unit
from .design import _at_bound, al_objective, augmented_lagrangian
from .free import FreeParam, Transform, to_x
from .optimize import Optimizer

__all__ = [
    "DRAWN",
    "STOP_PATHS",
    "Goal",
    "Plan",
    "PlanProblem",
    "PlanStop",
    "dimension_tolerances",
    "plan",
    "twin_check",
]

#: Free variables of the stop (not :class:`~pdm.core.params.Params` leaves): its place [m] and direction [rad].
STOP_PATHS = {"stop.x": "length", "stop.y": "length", "stop.angle": "angle"}
_N_ROWS = 3  # x, y, heading
_CONS_NAMES = (
    "mu_required_max",
    "mass_max",
    "mass_min",
    "r_big - r_small",
    "axle_length - wheel_width",
    "time_min",
    "time_max",
    "speed_at_stop",
    "footprint",
    "stop_clear_at_release",
    "arrives",
)
_N_CONS = len(_CONS_NAMES)
_N_FOOT = 33  # headings of the first swing on which the footprint is checked
_STOP_SWINGS = 2  # half swings followed for a stop task: the stop is met on the first swing or the return swing


@dataclasses.dataclass(frozen=True)
class Goal:
    """The goal configuration, platform frame [SI]: the small wheel centre at (``x``, ``y``) within ``tol_pos``
    [m], the axle's heading ``heading`` within ``tol_heading`` [rad]."""

    x: float
    y: float
    heading: float
    tol_pos: float
    tol_heading: float


@dataclasses.dataclass(frozen=True)
class PlanStop:
    """The stop, platform frame [SI]: ``kind`` "edge" or "post"; a point ``x``, ``y`` of its line / axis; ``angle``
    the edge line's direction; ``radius`` the post's."""

    kind: str
    x: float
    y: float
    angle: float = 0.0
    radius: float = 0.0

    def core(self, start) -> Stop:
        """The :class:`pdm.core.ending.Stop` in the trajectory frame (origin at the start)."""
        k = {"edge": STOP_EDGE, "post": STOP_POST}[self.kind]
        return Stop(k, self.x - start[0], self.y - start[1], self.angle, self.radius)


@dataclasses.dataclass
class PlanProblem:
    """A planning task (SI, platform frame). ``start`` (x, y) of the small wheel centre at the release; ``goal``;
    ``arrive`` "rest" | "stop"; ``stop`` (required for "stop"); ``free`` parameters (Params paths and
    :data:`STOP_PATHS`); ``materials`` name -> {Params path: value} to choose from (None: the base's);
    ``time_window`` (lo, hi) [s] (None each); ``max_speed`` [m/s] at the stop; ``v_rest`` [m/s];
    ``footprint`` (x_lo, x_hi, y_lo, y_hi) [m] or None; friction, mass and optimiser settings as a design's;
    ``starts`` per material and ``seed`` of the multi-start."""

    base: Params
    start: tuple
    goal: Goal
    arrive: str
    free: list[FreeParam]
    stop: PlanStop | None = None
    materials: dict | None = None
    time_window: tuple = (None, None)
    max_speed: float | None = None
    v_rest: float = V_REST
    footprint: tuple | None = None
    mu_available: float | None = None
    safety: float = 1.0
    mass_range: tuple = (None, None)
    optimizer: Optimizer = dataclasses.field(default_factory=lambda: Optimizer(max_iter=100))
    outer_iterations: int = 8
    starts: int = 4
    seed: int = 0
    twin_check: bool = True

    @property
    def names(self) -> list[str]:
        return [f.name for f in self.free]

    @property
    def n_swings(self) -> int:
        return _STOP_SWINGS if self.arrive == "stop" else N_SWINGS


class PlanData(NamedTuple):
    """What the compiled objective takes besides z (arrays; one compiled program serves any task of a structure)."""

    base: Params
    goal: Any  # (3,) x, y [m] in the trajectory frame, heading [rad]
    tol: Any  # (3,) tolerances of x, y, heading
    stop: Stop
    limits: Any  # (N_CONS,) limits of the constraints (see _terms)
    mask: Any  # (N_CONS,) 1 for an active constraint
    footprint: Any  # (4,) x_lo, x_hi, y_lo, y_hi [m], trajectory frame
    v_rest: Any


def _split(names: tuple, x, data: PlanData, kind: int) -> tuple[Params, Stop]:
    """The parameter set and the stop (of the static ``kind``) at free values x."""
    upd = {n: x[i] for i, n in enumerate(names) if n not in STOP_PATHS}
    p = replace(data.base, upd) if upd else data.base
    st = data.stop
    sx = {n.split(".")[1]: x[i] for i, n in enumerate(names) if n in STOP_PATHS}
    return p, st._replace(kind=kind, **sx)


def _footprint_excess(p: Params, first_turn, data: PlanData):
    """The largest distance [m] by which a wheel leaves the footprint over the first swing (< 0: inside)."""
    th0 = p.release.heading
    ths = th0 + (first_turn - th0) * jnp.linspace(0.0, 1.0, _N_FOOT)

    def out(th):
        small, big, _ = part_cylinders(p, th)
        worst = []
        for c in (small, big):
            ext_x = c.half * jnp.abs(c.a[0]) + c.r * jnp.sqrt(jnp.maximum(1 - c.a[0] ** 2, 0.0))
            ext_y = c.half * jnp.abs(c.a[1]) + c.r * jnp.sqrt(jnp.maximum(1 - c.a[1] ** 2, 0.0))
            f = data.footprint
            worst += [f[0] - (c.c[0] - ext_x), c.c[0] + ext_x - f[1], f[2] - (c.c[1] - ext_y), c.c[1] + ext_y - f[3]]
        return jnp.max(jnp.stack(worst))

    return jnp.max(jax.vmap(out)(ths))


def _terms(names: tuple, n_swings: int, kind: int, x, data: PlanData):
    """Normalised goal errors e (3,) (|e| <= 1 per row: met) and constraints g (N_CONS,) (<= 0: satisfied), plus
    (the end state, mass) for the report."""
    arrive_stop = kind != STOP_NONE
    p, st = _split(names, x, data, kind)
    e_s = end_state(p, st, v_rest=data.v_rest, n_swings=n_swings)
    dh = jnp.mod(e_s.heading - data.goal[2] + jnp.pi, 2 * jnp.pi) - jnp.pi
    e = jnp.stack([e_s.x - data.goal[0], e_s.y - data.goal[1], dh]) / data.tol
    geo = tilted_geometry(p.object)
    mass = geo.M
    lim = data.limits
    first_turn = jnp.where(jnp.isfinite(e_s.turns[0]), e_s.turns[0], e_s.heading)
    first_end = jnp.where(e_s.hit & (e_s.swings <= 1), e_s.heading, first_turn)
    arrived = e_s.hit if arrive_stop else e_s.at_rest
    o = p.object
    g = jnp.stack(
        [
            e_s.mu_required / lim[0] - 1.0,
            mass / lim[1] - 1.0,
            1.0 - mass / lim[2],
            (o.r_small + 0.0005) / o.r_big - 1.0,
            (o.wheel_width + 0.001) / o.axle_length - 1.0,
            1.0 - e_s.time / lim[5],
            e_s.time / lim[6] - 1.0,
            e_s.speed / lim[7] - 1.0,
            _footprint_excess(p, first_end, data) / 0.01,
            -stop_gap(p, st, p.release.heading) / 0.01,
            jnp.where(arrived, -1.0, 1.0),
        ]
    )
    g = jnp.where(data.mask > 0, g, -1.0)
    out = jnp.concatenate([e, g])
    return jnp.where(jnp.isfinite(out), out, 1e3), (e_s, mass)


@functools.lru_cache(maxsize=8)
def _compiled(names: tuple, n_swings: int, kind: int):
    """(full, value_and_grad) of the plan's augmented Lagrangian, as :func:`pdm.inverse.design._compiled` builds
    the design's: forward-mode Jacobian of the terms, chained through the bounds' transform."""

    return al_objective(functools.partial(_terms, names, n_swings, kind), _N_ROWS)


def _kind(problem: PlanProblem) -> int:
    """The stop's kind as a static int (a rest task ignores a stop it is not meant to reach: none is traced)."""
    if problem.stop is None or problem.arrive != "stop":
        return STOP_NONE
    return STOP_EDGE if problem.stop.kind == "edge" else STOP_POST


def _data(problem: PlanProblem, base: Params) -> PlanData:
    sx, sy = problem.start
    g = problem.goal
    stop = problem.stop.core(problem.start) if problem.stop is not None else Stop(STOP_NONE, 0.0, 0.0, 0.0, 0.0)
    stop = Stop(*(jnp.asarray(v, dtype=float) if i else jnp.asarray(v) for i, v in enumerate(stop)))
    mu = problem.mu_available if problem.mu_available is not None else float(base.contact.mu_static)
    lo, hi = problem.mass_range
    t_lo, t_hi = problem.time_window
    fp = problem.footprint
    limits = [mu / problem.safety, hi or 1.0, lo or 1.0, 1.0, 1.0, t_lo or 1.0, t_hi or 1.0]
    limits += [problem.max_speed or 1.0, 1.0, 1.0, 1.0]
    mask = [1, hi is not None, lo is not None, 1, 1, t_lo is not None, t_hi is not None]
    mask += [
        problem.max_speed is not None and problem.arrive == "stop",
        fp is not None,
        problem.stop is not None and problem.arrive == "stop",
        1,
    ]
    foot = [0.0] * 4 if fp is None else [fp[0] - sx, fp[1] - sx, fp[2] - sy, fp[3] - sy]
    return PlanData(
        base=base,
        goal=jnp.asarray([g.x - sx, g.y - sy, g.heading]),
        tol=jnp.asarray([g.tol_pos, g.tol_pos, g.tol_heading]),
        stop=stop,
        limits=jnp.asarray(limits, dtype=float),
        mask=jnp.asarray(mask, dtype=float),
        footprint=jnp.asarray(foot),
        v_rest=jnp.asarray(problem.v_rest),
    )


@dataclasses.dataclass
class Plan:
    """A finished plan (SI, platform frame). ``values`` the free parameters; ``params`` the full parameter set;
    ``stop`` the stop as placed; ``end`` the rigid model's end {x, y, heading, time, speed, at_rest, hit, t_stop,
    swings}; ``errors`` {position, heading} from the goal; ``constraints`` rows {name, value, limit, ok, active};
    ``starts`` one row per start {material, feasible, misfit, violation, values}; ``twin_check`` the plan in the
    native MuJoCo twin (or why not)."""

    feasible: bool
    message: str
    material: str | None
    values: dict[str, float]
    params: Params
    stop: PlanStop | None
    end: dict
    errors: dict
    constraints: list[dict]
    at_bound: list[str]
    starts: list[dict]
    solutions: int
    mass: float
    twin_check: dict = dataclasses.field(default_factory=dict)
    problem: PlanProblem | None = dataclasses.field(default=None, repr=False)

    def to_json(self) -> dict:
        from ..core.config import resolved_inputs
        from ..core.jsonsafe import json_safe

        return json_safe(
            {
                "feasible": self.feasible,
                "message": self.message,
                "material": self.material,
                "free": self.values,
                "params": resolved_inputs(self.params),
                "stop": None if self.stop is None else dataclasses.asdict(self.stop),
                "end": self.end,
                "errors": self.errors,
                "constraints": self.constraints,
                "at_bound": self.at_bound,
                "mass": self.mass,
                "solutions": self.solutions,
                "starts": self.starts,
                "twin_check": {k: v for k, v in self.twin_check.items() if k != "path"},
            }
        )


def _initial_points(problem: PlanProblem) -> list[np.ndarray]:
    """The task's initial values, then Sobol points in [5 %, 95 %] of every bounded range (seeded)."""
    x0 = np.array([f.initial for f in problem.free])
    pts = [x0]
    n = problem.starts - 1
    if n > 0:
        from scipy.stats import qmc

        u = qmc.Sobol(len(problem.free), scramble=True, seed=problem.seed).random(max(2, 1 << math.ceil(math.log2(n))))
        for row in u[:n]:
            x = x0.copy()
            for i, f in enumerate(problem.free):
                if f.lower is not None and f.upper is not None:
                    x[i] = f.lower + (0.05 + 0.9 * row[i]) * (f.upper - f.lower)
            pts.append(x)
    return pts


#: A stop plan whose twin check meets the stop faster than ``max_speed`` is planned once more with the limit scaled
#: by the rigid-to-twin speed ratio the check measured, less this margin (the soft contact meets the stop a little
#: later and faster than the rigid first contact: +0.75 % for configs/plan_stop_120.yaml).
SPEED_MARGIN = 2e-3


def plan(problem: PlanProblem) -> Plan:
    """Solve a planning task (multi-start augmented Lagrangian over optax L-BFGS) and check it in the twin.

    With ``max_speed`` at a stop, the twin is in the loop once: where its speed at contact exceeds the limit, the
    task is planned again with the limit scaled by the speed ratio of the two models at the first plan (less
    :data:`SPEED_MARGIN`) and checked again; ``twin_check["speed_correction"]`` says what was done."""
    pl = _plan(problem)
    tc = pl.twin_check
    if (
        problem.arrive == "stop"
        and problem.max_speed is not None
        and tc.get("available")
        and tc.get("speed_within_limit") is False
        and pl.end.get("speed", 0.0) > 0
    ):
        ratio = float(pl.end["speed"]) / float(tc["end"]["speed"])
        limit = problem.max_speed * ratio * (1 - SPEED_MARGIN)
        again = _plan(dataclasses.replace(problem, max_speed=limit))
        again.problem = problem  # the task as the user stated it (its limit, not the scaled one)
        again.twin_check["speed_within_limit"] = bool(again.twin_check["end"]["speed"] <= problem.max_speed)
        again.twin_check["speed_correction"] = {
            "first_twin_speed": float(tc["end"]["speed"]),
            "first_rigid_speed": float(pl.end["speed"]),
            "planned_limit": limit,
        }
        return again
    return pl


def _plan(problem: PlanProblem) -> Plan:
    if not problem.free:
        raise ConfigError("free", [], "name at least one free parameter")
    names = tuple(problem.names)
    full, value_and_grad = _compiled(names, problem.n_swings, _kind(problem))
    tr = Transform(problem.free)
    tra = tr.arrays()
    materials = problem.materials or {None: {}}
    runs = []
    for mat, props in materials.items():
        base = replace(problem.base, props) if props else problem.base
        data = _data(problem, base)
        for k, x0 in enumerate(_initial_points(problem)):
            z0 = jnp.asarray(tr.to_z(x0))
            z, history, (lam, rho, fscale) = augmented_lagrangian(
                full, value_and_grad, z0, tra, data, _N_ROWS, _N_CONS, problem.optimizer, problem.outer_iterations
            )
            v = np.asarray(full(z, tra, data, z0, lam, rho, fscale)[2])
            x = np.asarray(to_x(z, tra))
            e, g = v[:_N_ROWS], v[_N_ROWS:]
            ok = _met(e) and bool(np.all(g <= 1e-6))
            runs.append(
                {
                    "material": mat,
                    "start": k,
                    "feasible": ok,
                    "misfit": float(e @ e),
                    "violation": float(np.max(np.maximum(g, 0.0))),
                    "x": x,
                    "data": data,
                    "iterations": sum(h["inner_iterations"] for h in history),
                }
            )
    best = min(runs, key=lambda r: (not r["feasible"], r["misfit"] + (0 if r["feasible"] else 1e3 * r["violation"])))
    solutions = _distinct([r for r in runs if r["feasible"]], problem.free)
    return _finish(problem, best, runs, solutions)


def _met(e) -> bool:
    """The goal is met: the position within its tolerance (a circle), the heading within its."""
    return bool(math.hypot(e[0], e[1]) <= 1 + 1e-6 and abs(e[2]) <= 1 + 1e-6)


def _distinct(runs: list[dict], free: list[FreeParam]) -> int:
    """How many different solutions the feasible runs found (free values > 1 % of their range apart)."""
    scale = np.array([(f.upper - f.lower) if f.lower is not None and f.upper is not None else 1.0 for f in free])
    reps: list[tuple] = []
    for r in runs:
        key = (r["material"], r["x"] / scale)
        if not any(k[0] == key[0] and np.max(np.abs(k[1] - key[1])) < 0.01 for k in reps):
            reps.append(key)
    return len(reps)


def _finish(problem: PlanProblem, best: dict, runs: list[dict], solutions: int) -> Plan:
    names = tuple(problem.names)
    x, data = best["x"], best["data"]
    v, (e_s, mass) = jax.tree_util.tree_map(
        np.asarray, _terms(names, problem.n_swings, _kind(problem), jnp.asarray(x), data)
    )
    p, st = _split(names, [float(a) for a in x], data, _kind(problem))
    sx, sy = problem.start
    end = {
        "x": float(e_s.x) + sx,
        "y": float(e_s.y) + sy,
        "heading": float(e_s.heading),
        "time": float(e_s.time),
        "speed": float(e_s.speed),
        "t_stop": float(e_s.t_stop),
        "at_rest": bool(e_s.at_rest),
        "hit": bool(e_s.hit),
        "swings": int(e_s.swings),
        "mu_required": float(e_s.mu_required),
    }
    g_ = problem.goal
    errors = {
        "position": math.hypot(end["x"] - g_.x, end["y"] - g_.y),
        "heading": abs((end["heading"] - g_.heading + math.pi) % (2 * math.pi) - math.pi),
    }
    g = v[_N_ROWS:]
    rows = _constraint_rows(problem, data, e_s, mass, p, g)
    at_bound = _at_bound(problem.free, x)
    feasible = bool(best["feasible"])
    stop = None
    if problem.stop is not None:
        stop = dataclasses.replace(
            problem.stop,
            x=float(st.x) + sx,
            y=float(st.y) + sy,
            angle=float(st.angle),
        )
    n_ok = sum(r["feasible"] for r in runs)
    out = Plan(
        feasible=feasible,
        message=_verdict(feasible, errors, problem.goal, rows, at_bound, n_ok, len(runs), solutions),
        material=best["material"],
        values={n: float(a) for n, a in zip(names, x)},
        params=p,
        stop=stop,
        end=end,
        errors=errors,
        constraints=rows,
        at_bound=at_bound,
        starts=[
            {
                "material": r["material"],
                "start": r["start"],
                "feasible": r["feasible"],
                "misfit": r["misfit"],
                "violation": r["violation"],
                "iterations": r["iterations"],
                "free": {n: float(a) for n, a in zip(names, r["x"])},
            }
            for r in runs
        ],
        solutions=solutions,
        mass=float(mass),
        problem=problem,
    )
    out.twin_check = twin_check(out) if problem.twin_check else {"available": False, "reason": "not requested"}
    return out


def _constraint_rows(problem: PlanProblem, data: PlanData, e_s, mass, p: Params, g) -> list[dict]:
    lim = np.asarray(data.limits)
    mask = np.asarray(data.mask)
    values = [
        float(e_s.mu_required),
        float(mass),
        float(mass),
        float(p.object.r_big - p.object.r_small),
        float(p.object.axle_length - p.object.wheel_width),
        float(e_s.time),
        float(e_s.time),
        float(e_s.speed),
        None,
        None,
        bool(e_s.hit) if problem.arrive == "stop" else bool(e_s.at_rest),
    ]
    limits = [float(lim[0]), *(float(a) for a in lim[1:3]), 0.0005, 0.001, *(float(a) for a in lim[5:8])]
    limits += [None, None, True]
    rows = []
    for j, name in enumerate(_CONS_NAMES):
        if mask[j] == 0:
            continue
        rows.append(
            {
                "name": name,
                "value": values[j],
                "limit": limits[j],
                "ok": bool(g[j] <= 1e-6),
                "active": bool(g[j] > -1e-4),
            }
        )
    return rows


def _verdict(feasible, errors, goal: Goal, rows, at_bound, n_ok, n_runs, solutions) -> str:
    mm, k_mm = display_unit("length")
    deg, k_deg = display_unit("angle")
    where = f"{n_ok} of {n_runs} starts feasible, {solutions} distinct solution{'s' * (solutions != 1)}"
    if feasible:
        return (
            f"feasible: goal met ({errors['position'] * k_mm:.3g} {mm}, {errors['heading'] * k_deg:.3g} {deg} off) and "
            f"every constraint satisfied; {where}"
        )
    why = []
    miss = []
    if errors["position"] > goal.tol_pos * (1 + 1e-6):
        miss.append(f"position {errors['position'] * k_mm:.4g} {mm} off (tolerance {goal.tol_pos * k_mm:.3g} {mm})")
    if errors["heading"] > goal.tol_heading * (1 + 1e-6):
        miss.append(
            f"heading {errors['heading'] * k_deg:.4g} {deg} off (tolerance {goal.tol_heading * k_deg:.3g} {deg})"
        )
    bad = [r["name"] for r in rows if not r["ok"]]
    act = [r["name"] for r in rows if r["active"] and r["ok"]]
    if at_bound:
        why.append("at a bound: " + ", ".join(at_bound))
    if act:
        why.append("active constraint: " + ", ".join(act))
    msg = "infeasible: closest plan shown; " + ("missed " + "; ".join(miss) if miss else "goal met")
    if bad:
        msg += "; violated: " + ", ".join(bad)
    if why:
        msg += " (" + "; ".join(why) + ")"
    return msg + f"; {where}"


def twin_check(pl: Plan, duration: float | None = None) -> dict:
    """The plan in the native MuJoCo twin (:func:`pdm.models.twin.scene.simulate_end`, the stop as geometry): its
    end configuration against the goal and against the rigid model's end."""
    try:
        from ..models.twin.scene import simulate_end
    except ImportError as err:  # pragma: no cover - MuJoCo is a dependency
        return {"available": False, "reason": f"the twin needs MuJoCo ({err})"}
    pr = pl.problem
    p = replace(pl.params, {"twin.backend": "mujoco"})
    stop = pl.stop.core(pr.start) if pl.stop is not None else None
    t_end = pl.end["t_stop"] if math.isfinite(pl.end["t_stop"]) and pl.end["t_stop"] <= 300 else 60.0
    dur = duration if duration is not None else min(max(1.3 * t_end + 2.0, 5.0), 300.0)
    te = simulate_end(p, stop, duration=dur, v_rest=pr.v_rest)
    sx, sy = pr.start
    x, y = te.x + sx, te.y + sy
    goal = pr.goal
    pos = math.hypot(x - goal.x, y - goal.y)
    head = abs((te.heading - goal.heading + math.pi) % (2 * math.pi) - math.pi)
    arrived = te.hit if pr.arrive == "stop" else te.at_rest
    return {
        "available": True,
        "end": {
            "x": x,
            "y": y,
            "heading": te.heading,
            "time": te.time,
            "speed": te.speed,
            "hit": te.hit,
            "at_rest": te.at_rest,
        },
        "errors_vs_goal": {"position": pos, "heading": head},
        "errors_vs_rigid": {
            "position": math.hypot(x - pl.end["x"], y - pl.end["y"]),
            "heading": abs(te.heading - pl.end["heading"]),
        },
        "arrived": bool(arrived),
        # the speed at the stop against the task's limit (the rigid plan's speed constraint may be active)
        "speed_within_limit": None if pr.max_speed is None else bool(te.speed <= pr.max_speed),
        "ok": bool(arrived and pos <= goal.tol_pos and head <= goal.tol_heading),
        "path": {
            "t": te.t.tolist(),
            "x": (te.path[:, 0] + sx).tolist(),
            "y": (te.path[:, 1] + sy).tolist(),
            "heading": te.headings.tolist(),
        },
    }


#: The dimensions a drawing states (object) and the platform's slope: the tolerances :func:`dimension_tolerances`
#: allocates.
DRAWN = ("object.r_small", "object.r_big", "object.wheel_width", "object.axle_length", "platform.slope")


def dimension_tolerances(pl: Plan) -> dict[str, float]:
    """Symmetric tolerances [SI] of the drawn dimensions (:data:`DRAWN`) within which every part made still meets
    the goal, to first order and in the worst case: with J = d(x, y, heading)_end / d(dimensions) at the plan
    (forward-mode AD through :func:`pdm.core.ending.end_state`) and the goal's remaining margins m = (tol_pos -
    position error, tol_pos - ..., tol_heading - heading error), each dimension gets an equal share,
    delta_i = min_j m_j / (n |J_ji|), so that sum_i |J_ji| delta_i <= m_j for every coordinate j (the position's
    x and y each within tol_pos / sqrt(2), so that the point stays inside the tolerance circle)."""
    pr = pl.problem
    names = tuple(pr.names)
    x = jnp.asarray([pl.values[n] for n in names])
    kind = _kind(pr)
    data = _data(pr, pl.params)

    def end_xyh(dims):
        base = replace(pl.params, dict(zip(DRAWN, dims)))
        p, st = _split(names, x, data._replace(base=base), kind)
        p = replace(p, dict(zip(DRAWN, dims)))
        e = end_state(p, st, v_rest=data.v_rest, n_swings=pr.n_swings)
        return jnp.stack([e.x, e.y, e.heading])

    d0 = jnp.asarray([float(get(pl.params, n)) for n in DRAWN])
    J = np.asarray(jax.jit(jax.jacfwd(end_xyh))(d0))
    g = pr.goal
    pos_margin = max(g.tol_pos - pl.errors["position"], 0.0) / math.sqrt(2)
    margins = np.array([pos_margin, pos_margin, max(g.tol_heading - pl.errors["heading"], 0.0)])
    n = len(DRAWN)
    with np.errstate(divide="ignore"):
        per = margins[:, None] / (n * np.abs(J))
    return {name: float(np.min(per[:, i])) for i, name in enumerate(DRAWN)}

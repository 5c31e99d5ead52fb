"""Planning tasks as mappings -> :class:`~pdm.inverse.plan.PlanProblem` (pure; :mod:`pdm.io.specs` reads the file).

Every value takes a unit string ("500 mm", "90 deg", "50 mm/s"); every bad entry is one :class:`ConfigError`
naming the field, the value and the rule, raised before any work starts (docs/plan.md lists the keys)."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

from ..core.config import MATERIAL_FIELDS
from ..core.ending import STOP_EDGE, STOP_POST, V_REST, Stop, stop_gap
from ..core.errors import ConfigError
from ..core.names import did_you_mean
from ..core.params import Params, get, replace
from ..core.units import parse_quantity
from .design_spec import _design_free, parse_constraints
from .free import make_free
from .optimize import Optimizer
from .plan import STOP_PATHS, Goal, PlanProblem, PlanStop

__all__ = ["PLAN_KEYS", "build_plan"]

PLAN_KEYS = (
    "base",
    "set",
    "start",
    "goal",
    "tolerance",
    "arrive",
    "stop",
    "time",
    "max_speed",
    "rest_speed",
    "platform",
    "free",
    "materials",
    "constraints",
    "starts",
    "seed",
    "optimizer",
    "outer_iterations",
    "twin_check",
)
MAX_STARTS = 64


def _mapping(raw, field: str, keys: Sequence[str], required: Sequence[str] = ()) -> Mapping:
    if not isinstance(raw, Mapping):
        raise ConfigError(field, raw, f"must be a mapping with {', '.join(keys)}")
    for k in raw:
        if k not in keys:
            raise ConfigError(
                f"{field}.{k}", raw[k], f"is not a key of {field} ({', '.join(keys)}){did_you_mean(str(k), keys)}"
            )
    for k in required:
        if raw.get(k) is None:
            raise ConfigError(f"{field}.{k}", None, f"{field} needs '{k}'")
    return raw


def _q(raw, dim: str, field: str) -> float:
    if isinstance(raw, bool) or raw is None:
        raise ConfigError(field, raw, f"must be a quantity with its unit (e.g. {_EXAMPLE[dim]})")
    if isinstance(raw, int | float) and dim not in ("dimensionless",) and raw != 0:
        raise ConfigError(field, raw, f"needs a unit (e.g. {_EXAMPLE[dim]})")
    v = parse_quantity(raw, dim, field)
    if not math.isfinite(v):
        raise ConfigError(field, raw, "must be finite")
    return v


_EXAMPLE = {
    "length": "'500 mm'",
    "angle": "'90 deg'",
    "time": "'10 s'",
    "velocity": "'50 mm/s'",
    "dimensionless": "0.5",
}


def _pair(raw, dim: str, field: str, allow_null: bool = False) -> tuple:
    if not isinstance(raw, Sequence) or isinstance(raw, str) or len(raw) != 2:
        raise ConfigError(field, raw, f"must be [min, max] (e.g. [{_EXAMPLE[dim]}, {_EXAMPLE[dim]}])")
    out = tuple(None if (allow_null and v is None) else _q(v, dim, field) for v in raw)
    if out[0] is not None and out[1] is not None and not out[0] < out[1]:
        raise ConfigError(field, list(raw), "is empty: min must be below max")
    return out


def build_plan(doc: Mapping, base: Params, materials_table: Mapping[str, Mapping] | None) -> PlanProblem:
    """A :class:`PlanProblem` from a task mapping (``base:`` and ``set:`` already applied to ``base``)."""
    for k in doc:
        if k not in PLAN_KEYS:
            raise ConfigError(str(k), doc[k], f"is not a task key{did_you_mean(str(k), PLAN_KEYS)}")
    for k in ("goal", "arrive", "free"):
        if doc.get(k) is None:
            raise ConfigError(k, None, f"a task needs '{k}' (docs/plan.md)")
    # start and goal
    st = _mapping(doc.get("start") or {}, "start", ("x", "y", "heading"))
    start = (_q(st.get("x", "0 mm"), "length", "start.x"), _q(st.get("y", "0 mm"), "length", "start.y"))
    gl = _mapping(doc["goal"], "goal", ("x", "y", "heading"), ("x", "y", "heading"))
    gx, gy = _q(gl["x"], "length", "goal.x"), _q(gl["y"], "length", "goal.y")
    gh = _q(gl["heading"], "angle", "goal.heading")
    tol = _mapping(doc.get("tolerance") or {}, "tolerance", ("position", "heading"))
    t_pos = _q(tol.get("position", "3 mm"), "length", "tolerance.position")
    t_head = _q(tol.get("heading", "1 deg"), "angle", "tolerance.heading")
    for name, v, raw in (("position", t_pos, tol.get("position")), ("heading", t_head, tol.get("heading"))):
        if not v > 0:
            raise ConfigError(f"tolerance.{name}", raw, "must be positive")
    arrive = doc["arrive"]
    if arrive not in ("rest", "stop"):
        raise ConfigError("arrive", arrive, "must be rest or stop")
    # the platform's footprint
    footprint = None
    if doc.get("platform") is not None:
        pf = _mapping(doc["platform"], "platform", ("x", "y"), ("x", "y"))
        fx, fy = _pair(pf["x"], "length", "platform.x"), _pair(pf["y"], "length", "platform.y")
        footprint = (*fx, *fy)
        for name, (px, py) in (("goal", (gx, gy)), ("start", start)):
            if not (fx[0] <= px <= fx[1] and fy[0] <= py <= fy[1]):
                raise ConfigError(
                    name,
                    f"({px * 1e3:g} mm, {py * 1e3:g} mm)",
                    f"is outside the platform (x {fx[0] * 1e3:g}..{fx[1] * 1e3:g} mm, y {fy[0] * 1e3:g}..{fy[1] * 1e3:g} mm)",
                )
    # the stop
    stop = None
    if doc.get("stop") is not None and arrive != "stop":
        raise ConfigError("stop", doc["stop"], "is where a stop task ends: only with arrive: stop")
    if doc.get("stop") is not None:
        sp = _mapping(doc["stop"], "stop", ("type", "at", "angle", "radius"), ("type", "at"))
        kind = sp["type"]
        if kind not in ("edge", "post"):
            raise ConfigError("stop.type", kind, "must be edge or post")
        at = sp["at"]
        if not isinstance(at, Sequence) or isinstance(at, str) or len(at) != 2:
            raise ConfigError("stop.at", at, "must be [x, y] (e.g. ['-500 mm', '520 mm'])")
        sx, sy = (_q(v, "length", "stop.at") for v in at)
        angle = _q(sp.get("angle", "0 deg"), "angle", "stop.angle")
        radius = 0.0
        if kind == "post":
            radius = _q(sp.get("radius", "10 mm"), "length", "stop.radius")
            if not 0 < radius <= 0.5:
                raise ConfigError("stop.radius", sp.get("radius"), "must be in (0, 500] mm")
        elif "radius" in sp:
            raise ConfigError("stop.radius", sp["radius"], "only a post has a radius")
        stop = PlanStop(kind, sx, sy, angle, radius)
    elif arrive == "stop":
        raise ConfigError("stop", None, "arrive: stop needs a stop (type: edge | post, at: [x, y])")
    # time window and speeds
    window = (None, None)
    if doc.get("time") is not None:
        window = _pair(doc["time"], "time", "time", allow_null=True)
        if window[0] is not None and not window[0] > 0:
            raise ConfigError("time", doc["time"], "min must be positive (or null)")
        if window[1] is not None and not window[1] > 0:
            raise ConfigError("time", doc["time"], "is empty: max must be positive")
    max_speed = None
    if doc.get("max_speed") is not None:
        if arrive != "stop":
            raise ConfigError("max_speed", doc["max_speed"], "is the speed at a stop: only with arrive: stop")
        max_speed = _q(doc["max_speed"], "velocity", "max_speed")
        if not max_speed > 0:
            raise ConfigError("max_speed", doc["max_speed"], "must be positive")
    v_rest = V_REST
    if doc.get("rest_speed") is not None:
        v_rest = _q(doc["rest_speed"], "velocity", "rest_speed")
        if not v_rest > 0:
            raise ConfigError("rest_speed", doc["rest_speed"], "must be positive")
    # materials
    materials = None
    if doc.get("materials") is not None:
        ml = doc["materials"]
        if not isinstance(ml, Sequence) or isinstance(ml, str) or not ml:
            raise ConfigError("materials", ml, "must be a list of materials of materials.yaml, e.g. [steel, brass]")
        table = dict(materials_table or {})
        materials = {}
        for i, name in enumerate(ml):
            if not isinstance(name, str) or name not in table:
                raise ConfigError(
                    f"materials[{i}]",
                    name,
                    f"is not a material of materials.yaml ({', '.join(table)}){did_you_mean(str(name), table)}",
                )
            props = {}
            for key, path in MATERIAL_FIELDS:
                if table[name].get(key) is not None:
                    props[path] = table[name][key]
            materials[name] = props
    # free variables
    fr_doc = doc["free"]
    if not isinstance(fr_doc, Mapping) or not fr_doc:
        raise ConfigError("free", fr_doc, "name at least one free parameter (a mapping path -> {initial, bounds})")
    if "heading" in st and "release.heading" in fr_doc:
        raise ConfigError("start.heading", st["heading"], "is fixed here but release.heading is free: give one of them")
    if "heading" in st:
        base = replace(base, {"release.heading": _q(st["heading"], "angle", "start.heading")})
    free = []
    for k, v in fr_doc.items():
        if k in STOP_PATHS:
            if stop is None:
                raise ConfigError(f"free.{k}", v, "the task has no stop")
            free.append(_stop_free(k, v, stop, f"free.{k}"))
        else:
            free.append(_design_free(k, v, base, f"free.{k}"))
    # constraints
    cons = _mapping(doc.get("constraints") or {}, "constraints", ("mu_static", "safety", "mass"))
    mu, safety, mass = parse_constraints(cons, _q)
    starts = doc.get("starts", 4)
    if isinstance(starts, bool) or not isinstance(starts, int) or not 1 <= starts <= MAX_STARTS:
        raise ConfigError("starts", starts, f"must be a whole number from 1 to {MAX_STARTS}")
    seed = doc.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ConfigError("seed", seed, "must be a whole number >= 0")
    outer = doc.get("outer_iterations", 8)
    if isinstance(outer, bool) or not isinstance(outer, int) or not 1 <= outer <= 100:
        raise ConfigError("outer_iterations", outer, "must be a whole number from 1 to 100")
    twin = doc.get("twin_check", True)
    if not isinstance(twin, bool):
        raise ConfigError("twin_check", twin, "must be true or false")
    problem = PlanProblem(
        base=base,
        start=start,
        goal=Goal(gx, gy, gh, t_pos, t_head),
        arrive=arrive,
        free=free,
        stop=stop,
        materials=materials,
        time_window=window,
        max_speed=max_speed,
        v_rest=v_rest,
        footprint=footprint,
        mu_available=mu,
        safety=safety,
        mass_range=mass,
        optimizer=Optimizer.from_mapping({"max_iter": 100, **dict(doc.get("optimizer") or {})}),
        outer_iterations=outer,
        starts=starts,
        seed=seed,
        twin_check=twin,
    )
    _check_stop_clear(problem)
    return problem


def _stop_free(path: str, spec: Any, stop: PlanStop, field: str):
    spec = spec if isinstance(spec, Mapping) else ({} if spec is None else {"initial": spec})
    _mapping(spec, field, ("initial", "bounds"))
    dim = STOP_PATHS[path]
    key = path.split(".")[1]
    x0 = getattr(stop, key) if spec.get("initial") is None else _q(spec["initial"], dim, f"{field}.initial")
    if spec.get("bounds") is None:
        raise ConfigError(f"{field}.bounds", None, "a free stop needs bounds [lower, upper]")
    lo, hi = _pair(spec["bounds"], dim, f"{field}.bounds")
    return make_free(path, x0, lo, hi, dim=dim)


def _check_stop_clear(problem: PlanProblem):
    """A stop that the object touches at the release (at the task's initial values) is refused."""
    if problem.stop is None:
        return
    p = problem.base
    stop = problem.stop
    upd = {}
    for f in problem.free:
        if f.name in STOP_PATHS:
            upd[f.name.split(".")[1]] = f.initial
        else:
            p = replace(p, {f.name: f.initial})
    core: Stop = stop.core(problem.start)._replace(
        **{k: v - (problem.start[0] if k == "x" else problem.start[1] if k == "y" else 0.0) for k, v in upd.items()}
    )
    core = core._replace(kind=STOP_EDGE if stop.kind == "edge" else STOP_POST)
    gap = float(stop_gap(p, core, get(p, "release.heading")))
    if not gap > 0:
        raise ConfigError(
            "stop",
            f"{stop.kind} at ({stop.x * 1e3:g} mm, {stop.y * 1e3:g} mm)",
            f"intersects the object at the start (gap {gap * 1e3:.1f} mm): place it clear of the release",
        )

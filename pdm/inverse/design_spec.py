"""Design specs as mappings -> :class:`~pdm.inverse.design.DesignProblem` (pure; :mod:`pdm.io.specs` reads the
files): targets (the mapping or the ``NAME=VALUE`` flag form), free parameters with their default bounds (inside
the validity rules, :func:`pdm.core.params.bounds_of`), constraints and the optimiser settings."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

from ..core.config import config_paths, unknown_path_error
from ..core.errors import ConfigError
from ..core.names import did_you_mean
from ..core.params import Params, bounds_of, field_info, get
from ..core.units import parse_quantity
from .design import _METRIC_TARGETS, DesignProblem, Target
from .free import FreeParam, make_free
from .optimize import Optimizer
from .spec import param_quantity

__all__ = ["SPEC_KEYS", "build_design", "parse_target"]


SPEC_KEYS = (
    "base",
    "model",
    "set",
    "free",
    "targets",
    "constraints",
    "tolerance",
    "optimizer",
    "twin_check",
    "outer_iterations",
    "robust",  # the robust stage under tolerances (pdm.inverse.robust; read by pdm.io.tolerance.load_robust)
)


def _rel(raw, field) -> float:
    if isinstance(raw, int | float) and not isinstance(raw, bool):
        v = float(raw)
    else:
        v = parse_quantity(raw, "dimensionless", field)
    if not 0 < v < 1:
        raise ConfigError(field, raw, "must be a relative tolerance in (0, 1), e.g. '0.1%'")
    return v


def _accel(raw, field) -> float:
    if not isinstance(raw, str):
        raise ConfigError(field, raw, "must be an acceleration like '0.1 m/s^2'")
    return parse_quantity(raw, "acceleration", field)


def parse_constraints(cons: Mapping, parse=parse_quantity) -> tuple[float | None, float, tuple]:
    """(mu_static or None, safety factor >= 1, (mass min or None, mass max or None) [kg]) of a ``constraints:``
    block (its keys already checked), each a one-line :class:`ConfigError`; shared by design and plan specs
    (``parse(raw, dim, field)`` reads a quantity: a plan's reader insists on units)."""
    mu = None
    if cons.get("mu_static") is not None:
        mu = parse(cons["mu_static"], "dimensionless", "constraints.mu_static")
        if not mu > 0:
            raise ConfigError("constraints.mu_static", cons["mu_static"], "must be positive")
    safety = float(parse(cons.get("safety", 1.0), "dimensionless", "constraints.safety"))
    if not safety >= 1:
        raise ConfigError("constraints.safety", cons.get("safety"), "must be >= 1 (mu_required <= mu_static / safety)")
    mass = (None, None)
    if cons.get("mass") is not None:
        mr = cons["mass"]
        if not isinstance(mr, Sequence) or isinstance(mr, str) or len(mr) != 2:
            raise ConfigError("constraints.mass", mr, "must be [min, max] (null for no limit), e.g. [null, '2 kg']")
        mass = tuple(None if v is None else parse_quantity(v, "mass", "constraints.mass") for v in mr)
        if mass[0] is not None and mass[1] is not None and not mass[0] < mass[1]:
            raise ConfigError("constraints.mass", mr, "is empty: min must be below max")
    return mu, safety, mass


def parse_target(spec, tol: float, field: str) -> Target:
    """A target from a mapping {name, value | x, y, time, tolerance} or the flag form 'NAME=VALUE',
    'heading@T=VALUE', 'point@T=X,Y'."""
    if isinstance(spec, str):
        name, sep, value = spec.partition("=")
        if not sep:
            raise ConfigError(field, spec, "must be NAME=VALUE, e.g. R='1000 mm', heading@2s='60 deg'")
        name, at, time = name.strip().partition("@")
        spec = {"name": name, "value": value.strip()}
        if at:
            spec["time"] = time.strip() if any(c.isalpha() for c in time) else f"{time.strip()} s"
        if name == "point":
            parts = [s.strip() for s in value.split(",")]
            if len(parts) != 2:
                raise ConfigError(field, value, "a point target is X,Y, e.g. point@2s='100 mm,500 mm'")
            spec = {"name": "point", "x": parts[0], "y": parts[1], "time": spec.get("time")}
    if not isinstance(spec, Mapping) or "name" not in spec:
        raise ConfigError(field, spec, "must be a mapping with 'name' (R, R_max, t_quarter, a0, point, heading)")
    spec = dict(spec)
    name = str(spec.pop("name"))
    t_tol = _rel(spec.pop("tolerance"), f"{field}.tolerance") if "tolerance" in spec else tol
    valid = [*_METRIC_TARGETS, "point", "heading"]
    if name not in valid:
        raise ConfigError(f"{field}.name", name, f"is not a target ({', '.join(valid)}){did_you_mean(name, valid)}")
    allowed = {"point": {"x", "y", "time"}, "heading": {"value", "time"}}.get(name, {"value"})
    for k in spec:
        if k not in allowed:
            raise ConfigError(
                f"{field}.{k}", spec[k], f"is not a key of a {name} target ({', '.join(sorted(allowed))})"
            )
    for k in allowed:
        if spec.get(k) is None:
            raise ConfigError(f"{field}.{k}", None, f"a {name} target needs '{k}'")
    time = parse_quantity(spec["time"], "time", f"{field}.time") if "time" in allowed else None
    if time is not None and not time > 0:
        raise ConfigError(f"{field}.time", spec["time"], "must be positive")
    # A time no run can reach (the window's rule: simulation.duration <= 600 s) is refused, not "met" by a
    # design whose simulation stops first.
    longest = bounds_of("simulation.duration")[1]
    if time is not None and time > longest:
        raise ConfigError(f"{field}.time", spec["time"], f"must be at most {longest:g} s (the longest simulated run)")
    if name == "point":
        value = (parse_quantity(spec["x"], "length", f"{field}.x"), parse_quantity(spec["y"], "length", f"{field}.y"))
    elif name == "heading":
        value = parse_quantity(spec["value"], "angle", f"{field}.value")
    elif _METRIC_TARGETS[name] == "acceleration":
        value = _accel(spec["value"], f"{field}.value")
    else:
        value = parse_quantity(spec["value"], _METRIC_TARGETS[name], f"{field}.value")
        if not value > 0:
            raise ConfigError(f"{field}.value", spec["value"], "must be positive")
        if _METRIC_TARGETS[name] == "time" and value > longest:
            raise ConfigError(
                f"{field}.value", spec["value"], f"must be at most {longest:g} s (the longest simulated run)"
            )
    return Target(name, value, time, t_tol)


def _design_free(path: str, spec, base: Params, field: str) -> FreeParam:
    """A free design parameter; default bounds: :func:`_default_design_bounds`."""
    if path not in config_paths() or path == "object.material":
        raise unknown_path_error(path, spec)
    if field_info(path)["static"]:
        raise ConfigError(field, spec, f"{path} is a static setting and cannot be designed")
    spec = spec if isinstance(spec, Mapping) else ({} if spec is None else {"initial": spec})
    for k in spec:
        if k not in ("initial", "bounds"):
            raise ConfigError(f"{field}.{k}", spec[k], "is not a free-parameter key (initial, bounds)")
    x0 = float(get(base, path)) if spec.get("initial") is None else param_quantity(path, spec["initial"], field)
    if spec.get("bounds") is not None:
        b = spec["bounds"]
        if not isinstance(b, Sequence) or isinstance(b, str) or len(b) != 2:
            raise ConfigError(f"{field}.bounds", b, "must be [lower, upper]")
        lo, hi = (param_quantity(path, v, f"{field}.bounds") for v in b)
    else:
        lo, hi = _default_design_bounds(path, x0)
    return make_free(path, x0, lo, hi)


def _default_design_bounds(path: str, x0: float) -> tuple[float, float]:
    """[0.5, 2] x the base value for sizes and masses, [0.1 deg, the rules' 45 deg] for the slope, [0, 2 x base] for
    friction-like coefficients; always inside the parameter's validity rules (:func:`pdm.core.params.bounds_of`)."""
    rlo, rhi = bounds_of(path)
    if path == "platform.slope":
        lo, hi = math.radians(0.1), rhi
    elif field_info(path)["dim"] == "dimensionless":
        lo, hi = 0.0, max(2 * x0, 1e-3)
    else:
        lo, hi = 0.5 * x0, 2.0 * x0
    return (lo if rlo is None else max(lo, rlo)), (hi if rhi is None else min(hi, rhi))


def build_design(
    base: Params,
    targets: Sequence,
    free: Mapping[str, Any],
    model: str = "rolling",
    constraints: Mapping | None = None,
    tolerance="0.1%",
    optimizer: Mapping | None = None,
    twin_check: bool = True,
    outer_iterations: int = 12,
) -> DesignProblem:
    """A :class:`DesignProblem` from spec-like pieces (see ``docs/fit_design.md``)."""
    tol = _rel(tolerance, "tolerance")
    if not targets:
        raise ConfigError("targets", targets, "give at least one target")
    if not free:
        raise ConfigError("free", free, "name at least one free parameter")
    tg = [parse_target(t, tol, f"targets[{i}]") for i, t in enumerate(targets)]
    fr = [_design_free(k, v, base, f"free.{k}") for k, v in free.items()]
    cons = dict(constraints or {})
    for k in cons:
        if k not in ("mu_static", "safety", "mass"):
            raise ConfigError(
                f"constraints.{k}",
                cons[k],
                f"is not a constraint (mu_static, safety, mass){did_you_mean(k, ('mu_static', 'safety', 'mass'))}",
            )
    mu, safety, mass = parse_constraints(cons)
    opt = Optimizer.from_mapping({"max_iter": 300, **dict(optimizer or {})})
    return DesignProblem(
        base=base,
        free=fr,
        targets=tg,
        model=model,
        mu_available=mu,
        safety=safety,
        mass_range=mass,
        optimizer=opt,
        twin_check=bool(twin_check),
        outer_iterations=int(outer_iterations),
    )

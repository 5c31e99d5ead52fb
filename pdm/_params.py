"""The one parameter set shared by every model: an immutable pytree of SI values.

Every continuous quantity is a pytree leaf (a JAX/NumPy scalar, or an array along a batch axis); settings that
change array shapes or compiled code (solver choices, frame counts, backends) are static fields. A sweep is a
batched ``Params`` plus the matching ``in_axes`` (see :func:`batch`); dotted paths such as ``"platform.slope"``
address leaves everywhere (configs, ``--set``, sweeps, fits) and are applied through :func:`replace`.
"""

from __future__ import annotations

import contextlib
import contextvars
import dataclasses
import math
from collections.abc import Mapping
from typing import Any

import jax
import numpy as np

from ._units import ConfigError

__all__ = [
    "ContactParams",
    "ObjectParams",
    "Params",
    "PlatformParams",
    "SimulationParams",
    "TwinParams",
    "batch",
    "get",
    "leaf_paths",
    "replace",
]


def _static(default, kind=None):
    """A static (compile-time) setting; ``kind`` is its config type: int or str."""
    return dataclasses.field(default=default, metadata={"static": True, "kind": kind or type(default).__name__})


def _leaf(default, dim: str):
    """A continuous parameter; ``dim`` names its dimension for unit strings (see :data:`pdm._units.DIMENSIONS`)."""
    return dataclasses.field(default=default, metadata={"dim": dim})


def _pytree(cls):
    """Frozen dataclass registered as a pytree. Unflattening bypasses ``__init__`` (as equinox does), so the
    validation in ``__post_init__`` runs when a user builds parameters, not when JAX rebuilds a tree of
    tracers, cotangents or ``in_axes``."""
    cls = dataclasses.dataclass(frozen=True)(cls)
    fields = dataclasses.fields(cls)
    data = tuple(f.name for f in fields if not f.metadata.get("static", False))
    meta = tuple(f.name for f in fields if f.metadata.get("static", False))
    keys = tuple(jax.tree_util.GetAttrKey(n) for n in data)

    def flatten_with_keys(obj):
        return tuple(zip(keys, (getattr(obj, n) for n in data))), tuple(getattr(obj, n) for n in meta)

    def unflatten(aux, children):
        obj = object.__new__(cls)
        for n, v in zip(data, children):
            object.__setattr__(obj, n, v)
        for n, v in zip(meta, aux):
            object.__setattr__(obj, n, v)
        return obj

    jax.tree_util.register_pytree_with_keys(
        cls,
        flatten_with_keys,
        unflatten,
        flatten_func=lambda o: (tuple(getattr(o, n) for n in data), tuple(getattr(o, n) for n in meta)),
    )
    return cls


_VALIDATE = contextvars.ContextVar("pdm_validate", default=True)


@contextlib.contextmanager
def _no_validation():
    """For pytrees of the same structure that are not parameters (``in_axes``, gradients, ...)."""
    token = _VALIDATE.set(False)
    try:
        yield
    finally:
        _VALIDATE.reset(token)


def _concrete_scalar(x) -> float | None:
    """The value of ``x`` when it is a concrete scalar (validation is skipped for tracers and batches)."""
    if not _VALIDATE.get():
        return None
    if isinstance(x, jax.core.Tracer) or x is None or isinstance(x, bool):
        return None
    try:
        a = np.asarray(x)
    except Exception:
        return None
    if a.ndim != 0 or a.dtype.kind not in "fiu":
        return None
    return float(a)


def _check(path: str, value, ok: bool, rule: str):
    if not ok and _VALIDATE.get():
        raise ConfigError(path, value, rule)


@_pytree
class ObjectParams:
    """The two-wheel object (Fig. 4). All lengths in m, density in kg/m^3, mass in kg.

    ``axle_length`` is L0, the projection on the surface of the distance between the wheel centres (Sec. 2).
    ``axle_mass`` defaults to 0, the paper's neglect; when non-zero the axle is a solid rod of ``axle_radius``
    between the inner face centres of the wheels.
    """

    r_small: Any = _leaf(0.030, "length")
    r_big: Any = _leaf(0.0375, "length")
    wheel_width: Any = _leaf(0.028, "length")
    axle_length: Any = _leaf(0.213, "length")
    axle_radius: Any = _leaf(0.0015, "length")
    density: Any = _leaf(7975.0, "density")
    axle_mass: Any = _leaf(0.0, "mass")

    def __post_init__(self):
        vals = {f.name: _concrete_scalar(getattr(self, f.name)) for f in dataclasses.fields(self)}
        for name in ("r_small", "r_big", "wheel_width", "axle_length", "axle_radius", "density"):
            v = vals[name]
            if v is not None:
                _check(f"object.{name}", v, v > 0 and math.isfinite(v), "must be positive")
        if vals["axle_mass"] is not None:
            _check("object.axle_mass", vals["axle_mass"], vals["axle_mass"] >= 0, "must be >= 0")
        rs, rb, L0 = vals["r_small"], vals["r_big"], vals["axle_length"]
        if rs is not None and rb is not None:
            _check("object.r_big", rb, rb > rs, f"must be larger than object.r_small ({rs!r} m)")
            if L0 is not None:
                _check("object.axle_length", L0, L0 > rb - rs, "must exceed r_big - r_small (axle tilt < 90 deg)")
        ra = vals["axle_radius"]
        if ra is not None and rs is not None:
            _check("object.axle_radius", ra, ra < rs, "must be smaller than object.r_small")


@_pytree
class PlatformParams:
    """The inclined plane. ``slope`` is beta0 in rad, 0 < beta0 < pi/2."""

    slope: Any = _leaf(math.radians(2.7), "angle")

    def __post_init__(self):
        v = _concrete_scalar(self.slope)
        if v is not None:
            _check("platform.slope", v, 0 < v < math.pi / 2, "must be in (0, 90) deg")


@_pytree
class ContactParams:
    """Coulomb friction (dimensionless) and the rolling-resistance coefficient (rolling model and twin).

    ``rolling_resistance`` c_rr is the forward offset of each wheel's normal force divided by the wheel's radius
    (the classic coefficient F_rr = c_rr N); 0 is the paper's neglect.
    """

    mu_static: Any = _leaf(0.6, "dimensionless")
    mu_dynamic: Any = _leaf(0.4, "dimensionless")
    rolling_resistance: Any = _leaf(0.0, "dimensionless")

    def __post_init__(self):
        for name in ("mu_static", "mu_dynamic", "rolling_resistance"):
            v = _concrete_scalar(getattr(self, name))
            if v is not None:
                _check(f"contact.{name}", v, v >= 0 and math.isfinite(v), "must be >= 0")


@_pytree
class SimulationParams:
    """Time span and sampling. ``duration`` in s (the paper simulated 6 s).

    ``n_frames`` (static) is the number of trajectory samples over [0, duration]; ``substeps`` (static) the
    integrator steps between samples for the time-stepped trajectory of the analytical models.
    """

    duration: Any = _leaf(6.0, "time")
    n_frames: int = _static(601)
    substeps: int = _static(4)

    def __post_init__(self):
        v = _concrete_scalar(self.duration)
        if v is not None:
            _check("simulation.duration", v, v > 0, "must be positive")
        _check("simulation.n_frames", self.n_frames, int(self.n_frames) >= 3, "must be an integer >= 3")
        _check("simulation.substeps", self.substeps, int(self.substeps) >= 1, "must be an integer >= 1")


@_pytree
class TwinParams:
    """Settings of the MuJoCo contact twin (``pdm._twin``; docs/twin.md). Continuous ones are leaves (batchable).

    ``timestep`` s (the largest step; the one used divides the frame interval); ``solref_timeconst`` s and
    ``solref_dampratio`` (MuJoCo's solref); ``solimp_*`` MuJoCo's solimp (dmin, dmax, width m); ``impratio``;
    ``slip_ratio``: a contact slid when its slip speed exceeds this fraction of its wheel centre's speed.
    Static: ``backend`` (mujoco | mjx), ``cone``, ``condim``, ``integrator``, ``iterations``, ``ls_iterations``,
    ``noslip_iterations`` (native only), ``chunk_size`` (MJX rows per compiled call), ``threads`` (native, 0: one
    per core), ``max_contacts`` (MJX keeps the deepest N contacts, 0: all). Defaults chosen by measurement
    (benchmarks/twin.md): on the basic test they keep t_quarter within 0.05% and R_max within 0.6 mm of a
    converged reference, and both backends integrate them identically.
    """

    timestep: Any = _leaf(0.0005, "time")
    solref_timeconst: Any = _leaf(0.004, "time")
    solref_dampratio: Any = _leaf(1.0, "dimensionless")
    solimp_dmin: Any = _leaf(0.95, "dimensionless")
    solimp_dmax: Any = _leaf(0.99, "dimensionless")
    solimp_width: Any = _leaf(0.001, "length")
    impratio: Any = _leaf(1.0, "dimensionless")
    slip_ratio: Any = _leaf(0.01, "dimensionless")
    backend: str = _static("mujoco")
    cone: str = _static("elliptic")
    condim: int = _static(3)
    integrator: str = _static("euler")
    iterations: int = _static(3)
    ls_iterations: int = _static(4)
    noslip_iterations: int = _static(0)
    chunk_size: int = _static(128)
    threads: int = _static(0)
    max_contacts: int = _static(2)

    def __post_init__(self):
        v = _concrete_scalar(self.timestep)
        if v is not None:
            _check("twin.timestep", v, v > 0, "must be positive")
        _check("twin.backend", self.backend, self.backend in ("mjx", "mujoco"), "must be one of mjx, mujoco")
        _check("twin.cone", self.cone, self.cone in ("pyramidal", "elliptic"), "must be pyramidal or elliptic")
        _check("twin.condim", self.condim, self.condim in (3, 4, 6), "must be 3, 4 or 6")
        _check(
            "twin.integrator",
            self.integrator,
            self.integrator in ("euler", "implicitfast", "rk4"),
            "must be one of euler, implicitfast, rk4",
        )
        for name in ("iterations", "ls_iterations", "chunk_size"):
            val = getattr(self, name)
            _check(f"twin.{name}", val, int(val) >= 1, "must be an integer >= 1")
        _check("twin.noslip_iterations", self.noslip_iterations, int(self.noslip_iterations) >= 0, "must be >= 0")
        _check("twin.threads", self.threads, int(self.threads) >= 0, "must be >= 0 (0: one per core)")
        _check("twin.max_contacts", self.max_contacts, int(self.max_contacts) >= 0, "must be >= 0 (0: all)")


@_pytree
class Params:
    """One parameter set (or a batch of them): object, platform, contact, simulation, twin."""

    object: ObjectParams = dataclasses.field(default_factory=ObjectParams)
    platform: PlatformParams = dataclasses.field(default_factory=PlatformParams)
    contact: ContactParams = dataclasses.field(default_factory=ContactParams)
    simulation: SimulationParams = dataclasses.field(default_factory=SimulationParams)
    twin: TwinParams = dataclasses.field(default_factory=TwinParams)


_SECTIONS = {
    "object": ObjectParams,
    "platform": PlatformParams,
    "contact": ContactParams,
    "simulation": SimulationParams,
    "twin": TwinParams,
}


def _split(path: str) -> tuple[str, str]:
    sec, _, name = path.partition(".")
    return sec, name


def leaf_paths(static: bool = False) -> list[str]:
    """All dotted paths of continuous leaves (or, with ``static=True``, of static settings too)."""
    out = []
    p = Params()
    for sec in ("object", "platform", "contact", "simulation", "twin"):
        sub = getattr(p, sec)
        for f in dataclasses.fields(sub):
            if static or not f.metadata.get("static", False):
                out.append(f"{sec}.{f.name}")
    return out


def get(params: Params, path: str):
    """The leaf at a dotted path (``get(p, "platform.slope")``)."""
    sec, name = _split(path)
    return getattr(getattr(params, sec), name)


def replace(params: Params, updates: Mapping[str, Any] | None = None, **kw) -> Params:
    """Return a copy of ``params`` with dotted-path updates applied: ``replace(p, {"platform.slope": 0.05})``.

    Keyword form uses ``__`` for the dot: ``replace(p, platform__slope=0.05)``. Unknown paths raise
    :class:`ConfigError` naming the closest valid one.
    """
    upd = dict(updates or {})
    upd.update({k.replace("__", "."): v for k, v in kw.items()})
    by_sec: dict[str, dict[str, Any]] = {}
    valid = set(leaf_paths(static=True))
    for path, v in upd.items():
        if path not in valid:
            from difflib import get_close_matches

            near = get_close_matches(path, sorted(valid), n=1)
            hint = f" (did you mean {near[0]!r}?)" if near else ""
            raise ConfigError(path, v, f"is not a parameter{hint}")
        sec, name = _split(path)
        by_sec.setdefault(sec, {})[name] = v
    new = {sec: dataclasses.replace(getattr(params, sec), **fields) for sec, fields in by_sec.items()}
    return dataclasses.replace(params, **new)


def batch(base: Params, values: Mapping[str, Any]) -> tuple[Params, Params]:
    """A batched parameter set and its ``in_axes``: the leaves named in ``values`` vary along axis 0.

    All arrays in ``values`` must have the same length N. Returns ``(params, in_axes)`` for
    ``jax.vmap(f, in_axes=(in_axes,))(params)``; unvaried leaves stay scalars (``in_axes`` None).
    """
    arrays = {k: np.asarray(v, dtype=float) for k, v in values.items()}
    sizes = {a.shape for a in arrays.values()}
    if len(sizes) > 1 or any(len(s) != 1 for s in sizes):
        raise ValueError(f"batch values must be 1-D arrays of one common length, got shapes {sizes}")
    params = replace(base, arrays)
    with _no_validation():
        axes = jax.tree_util.tree_map(lambda _: None, base)
        axes = replace(axes, {k: 0 for k in arrays})
    return params, axes


def field_info(path: str) -> dict:
    """Metadata of a dotted path: {"static": bool, "dim": dimension name (leaves) or "kind": int|str (static)}."""
    sec, name = _split(path)
    cls = _SECTIONS.get(sec)
    if cls is not None:
        for f in dataclasses.fields(cls):
            if f.name == name:
                return {"static": f.metadata.get("static", False), **f.metadata}
    raise KeyError(path)

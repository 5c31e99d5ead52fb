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
from collections.abc import Callable, Mapping
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from .errors import ConfigError
from .flags import Flag
from .names import did_you_mean
from .units import parse_quantity

__all__ = [
    "RULES",
    "VEHICLE_UNREAD",
    "ContactParams",
    "Interval",
    "ObjectParams",
    "Params",
    "PenaltyParams",
    "PlatformParams",
    "ReleaseParams",
    "SimulationParams",
    "TwinParams",
    "batch",
    "bounds_of",
    "field_info",
    "get",
    "interval_of",
    "leaf_paths",
    "no_validation",
    "refuse_unread_by_vehicle",
    "replace",
    "violations",
]


def _static(default, kind=None):
    """A static (compile-time) setting; ``kind`` is its config type: int or str."""
    return dataclasses.field(default=default, metadata={"static": True, "kind": kind or type(default).__name__})


def _leaf(default, dim: str, meaning: str | None = None):
    """A continuous parameter; ``dim`` names its dimension for unit strings (:data:`pdm.core.units.DIMENSIONS`);
    ``meaning`` says what the stored quantity is where its unit alone would mislead (shown beside the unit)."""
    return dataclasses.field(default=default, metadata={"dim": dim, **({"meaning": meaning} if meaning else {})})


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
def no_validation():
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


# ------------------------------------------------------------------------------------------------ validity rules
@dataclasses.dataclass(frozen=True)
class Rule:
    """One physical validity rule, the only statement of it: checked on concrete values when a user builds
    parameters (:class:`ConfigError` naming ``paths[0]``, its value and ``text``) and, as flag ``bit``, on every row
    of a batch by :func:`violations` (jittable: the row becomes 'invalid' data, never an exception).

    ``test(*values)`` returns True where the rule holds; it must be False for NaN (write it as a positive
    comparison). ``text`` may refer to the other values as ``{1}``, ``{2}``."""

    bit: Flag
    paths: tuple[str, ...]
    test: Callable
    text: str


@dataclasses.dataclass(frozen=True)
class Interval:
    """A one-parameter rule as an interval [SI]: ``lo``/``hi`` None where unbounded, ``lo_closed``/``hi_closed``
    whether the end itself is allowed. Callable as a :attr:`Rule.test` (False for NaN: positive comparisons), and
    readable by :func:`bounds_of` -- so the rule and the bounds a fit or a design may step to are one statement."""

    lo: float | None = None
    hi: float | None = None
    lo_closed: bool = True
    hi_closed: bool = True

    def __call__(self, v):
        ok = True
        if self.lo is not None:
            ok = (v >= self.lo) if self.lo_closed else (v > self.lo)
        if self.hi is not None:
            up = (v <= self.hi) if self.hi_closed else (v < self.hi)
            ok = up if ok is True else ok & up
        return ok

    def __and__(self, other: Interval) -> Interval:
        """The intersection of two intervals (the tighter end on each side; open wins at a tie)."""

        def tighter(a, a_closed, b, b_closed, pick):
            if a is None:
                return b, b_closed
            if b is None or a == b:
                return a, a_closed and (b_closed if b is not None else True)
            return (a, a_closed) if pick(a, b) == a else (b, b_closed)

        lo, lo_c = tighter(self.lo, self.lo_closed, other.lo, other.lo_closed, max)
        hi, hi_c = tighter(self.hi, self.hi_closed, other.hi, other.hi_closed, min)
        return Interval(lo, hi, lo_c, hi_c)


def _between(lo, hi):
    return Interval(lo, hi)


_positive = Interval(lo=0.0, lo_closed=False)
_nonnegative = Interval(lo=0.0)


def _at_most(hi):
    return Interval(hi=hi)


def _open(lo, hi):
    return Interval(lo, hi, lo_closed=False, hi_closed=False)


def _size_rules(name, lo_text, hi, hi_text):
    path = f"object.{name}"
    return [
        Rule(Flag.SIZE_RANGE, (path,), _positive, "must be positive"),
        Rule(Flag.SIZE_RANGE, (path,), _between(1e-3, hi), f"must be between {lo_text} and {hi_text}"),
    ]


_SET = Flag.SETTINGS_RANGE
RULES: tuple[Rule, ...] = tuple(
    [
        *_size_rules("r_small", "1 mm", 1.0, "1 m"),
        *_size_rules("r_big", "1 mm", 1.0, "1 m"),
        *_size_rules("wheel_width", "1 mm", 1.0, "1 m"),
        *_size_rules("axle_length", "1 mm", 10.0, "10 m"),
        Rule(Flag.SIZE_RANGE, ("object.axle_radius",), _positive, "must be positive"),
        Rule(Flag.SIZE_RANGE, ("object.density",), _positive, "must be positive"),
        Rule(Flag.SIZE_RANGE, ("object.density",), _between(1.0, 25_000.0), "must be between 1 and 25,000 kg/m^3"),
        Rule(Flag.SIZE_RANGE, ("object.axle_mass",), _nonnegative, "must be >= 0"),
        Rule(Flag.SIZE_RANGE, ("object.axle_mass",), _at_most(100.0), "must be at most 100 kg"),
        Rule(
            Flag.RADII_ORDER,
            ("object.r_big", "object.r_small"),
            lambda rb, rs: rb > rs,
            "must be larger than object.r_small ({1!r} m)",
        ),
        Rule(
            Flag.AXLE_LENGTH,
            ("object.axle_length", "object.r_big", "object.r_small"),
            lambda L0, rb, rs: L0 > rb - rs,
            "must exceed r_big - r_small (axle tilt < 90 deg)",
        ),
        Rule(
            Flag.AXLE_LENGTH,
            ("object.wheel_width", "object.axle_length"),
            lambda b, L0: b < L0,
            "must be smaller than object.axle_length ({1!r} m)",
        ),
        Rule(
            Flag.SIZE_RANGE,
            ("object.axle_radius", "object.r_small"),
            lambda ra, rs: ra < rs,
            "must be smaller than object.r_small",
        ),
        Rule(Flag.SLOPE_RANGE, ("platform.slope",), _open(0.0, 0.5 * math.pi), "must be in (0, 90) deg"),
        Rule(
            Flag.SLOPE_RANGE,
            ("platform.slope",),
            _at_most(0.25 * math.pi),
            "must be at most 45 deg (the paper's slopes are 0.9-4.5 deg)",
        ),
        # +-90 deg is the axle along the slope's gradient: an equilibrium (the object would not move, or fall over
        # the unstable one); beyond it the small wheel would lead downhill, the same motion mirrored
        Rule(
            _SET,
            ("release.heading",),
            _open(-0.5 * math.pi, 0.5 * math.pi),
            "must be in (-90, 90) deg (the axle's angle to the contour line at the release)",
        ),
        *[
            r
            for name in ("mu_static", "mu_dynamic")
            for r in (
                Rule(Flag.FRICTION_RANGE, (f"contact.{name}",), _nonnegative, "must be >= 0"),
                Rule(Flag.FRICTION_RANGE, (f"contact.{name}",), _at_most(2.0), "must be at most 2"),
            )
        ],
        Rule(Flag.FRICTION_RANGE, ("contact.rolling_resistance",), _nonnegative, "must be >= 0"),
        Rule(Flag.FRICTION_RANGE, ("contact.rolling_resistance",), _at_most(0.5), "must be at most 0.5"),
        Rule(
            Flag.FRICTION_RANGE,
            ("contact.mu_dynamic", "contact.mu_static"),
            lambda md, ms: md <= ms,
            "must not exceed contact.mu_static ({1!r}): kinetic friction is at most the static one",
        ),
        Rule(_SET, ("simulation.duration",), _positive, "must be positive"),
        Rule(_SET, ("simulation.duration",), _at_most(600.0), "must be at most 600 s"),
        Rule(_SET, ("twin.timestep",), _positive, "must be positive"),
        Rule(_SET, ("twin.timestep",), _between(1e-6, 0.01), "must be between 1 us and 10 ms"),
        Rule(_SET, ("twin.solref_timeconst",), _positive, "must be positive"),
        Rule(_SET, ("twin.solref_timeconst",), _at_most(1.0), "must be at most 1 s"),
        Rule(_SET, ("twin.solref_dampratio",), _between(1e-3, 100.0), "must be between 0.001 and 100"),
        Rule(_SET, ("twin.solimp_dmin",), _open(0.0, 1.0), "must be in (0, 1)"),
        Rule(_SET, ("twin.solimp_dmax",), _open(0.0, 1.0), "must be in (0, 1)"),
        Rule(
            _SET, ("twin.solimp_dmax", "twin.solimp_dmin"), lambda a, b: a >= b, "must be >= twin.solimp_dmin ({1!r})"
        ),
        Rule(_SET, ("twin.solimp_width",), Interval(0.0, 1.0, lo_closed=False), "must be in (0, 1] m"),
        Rule(_SET, ("twin.impratio",), _between(1e-3, 1e3), "must be between 0.001 and 1000"),
        Rule(_SET, ("twin.slip_ratio",), Interval(0.0, 10.0, lo_closed=False), "must be in (0, 10]"),
        Rule(_SET, ("penalty.stiffness",), _between(1.0, 1e12), "must be between 1 N and 1e12 N (force at 1 mm)"),
        Rule(_SET, ("penalty.exponent",), _between(1.0, 5.0), "must be between 1 and 5"),
        Rule(_SET, ("penalty.damping",), _between(0.0, 1e9), "must be between 0 and 1e9 N s/m"),
        Rule(_SET, ("penalty.penetration",), Interval(0.0, 0.01, lo_closed=False), "must be in (0, 10 mm]"),
        Rule(_SET, ("penalty.stiction_velocity",), Interval(0.0, 10.0, lo_closed=False), "must be in (0, 10 m/s]"),
        Rule(_SET, ("penalty.friction_velocity",), Interval(0.0, 100.0, lo_closed=False), "must be in (0, 100 m/s]"),
        Rule(
            _SET,
            ("penalty.friction_velocity", "penalty.stiction_velocity"),
            lambda vd, vs: vd > vs,
            "must exceed penalty.stiction_velocity ({1!r} m/s)",
        ),
    ]
)


def interval_of(path: str) -> Interval:
    """The allowed interval of one continuous parameter [SI], the intersection of its one-parameter
    :data:`RULES` (rules relating two parameters, such as r_big > r_small, are not part of it). A parameter
    without rules is unbounded: ``Interval(None, None)``."""
    out = Interval()
    for rule in RULES:
        if rule.paths == (path,) and isinstance(rule.test, Interval):
            out = out & rule.test
    return out


def bounds_of(path: str) -> tuple[float | None, float | None]:
    """(lo, hi) [SI] of a continuous parameter as :data:`RULES` state them (None: unbounded on that side); e.g.
    ``bounds_of("platform.slope") == (0.0, pi / 4)``. Whether an end is itself allowed: :func:`interval_of`.
    The one source of the bounds a fit or a design may step to."""
    iv = interval_of(path)
    return iv.lo, iv.hi


#: Static (compile-time) settings: path -> (lowest, highest) allowed integer (sizes are bounded before allocation).
STATIC_RANGES = {
    "simulation.n_frames": (3, 100_000),
    "simulation.substeps": (1, 1_000),
    "twin.iterations": (1, 1_000),
    "twin.ls_iterations": (1, 1_000),
    "twin.noslip_iterations": (0, 1_000),
    "twin.chunk_size": (1, 1 << 20),
    "twin.threads": (0, 1_024),
    "twin.max_contacts": (0, 64),
    "penalty.substeps": (1, 10_000),
}
STATIC_CHOICES = {
    "twin.backend": ("mjx", "mujoco"),
    "twin.cone": ("pyramidal", "elliptic"),
    "twin.condim": (3, 4, 6),
    "twin.integrator": ("euler", "implicitfast", "rk4"),
    "twin.derivatives": ("mjx", "central"),
}


def _check_section(obj, section: str):
    """Apply the rules of one section to a concretely built section (skipped for tracers and batches)."""
    if not _VALIDATE.get():
        return
    vals = {
        f"{section}.{f.name}": _concrete_scalar(getattr(obj, f.name))
        for f in dataclasses.fields(obj)
        if not f.metadata.get("static")
    }
    for rule in RULES:
        if not all(p in vals for p in rule.paths):
            continue
        args = [vals[p] for p in rule.paths]
        if any(a is None for a in args):
            continue
        if not math.isfinite(args[0]):
            raise ConfigError(rule.paths[0], args[0], "must be finite")
        if not bool(rule.test(*args)):
            raise ConfigError(rule.paths[0], args[0], rule.text.format(*args))
    for f in dataclasses.fields(obj):
        path = f"{section}.{f.name}"
        v = getattr(obj, f.name)
        if path in STATIC_RANGES:
            lo, hi = STATIC_RANGES[path]
            ok = isinstance(v, int) and not isinstance(v, bool) and lo <= v <= hi
            _check(path, v, ok, f"must be an integer from {lo} to {hi}")
        elif path in STATIC_CHOICES:
            choices = STATIC_CHOICES[path]
            _check(path, v, v in choices, "must be one of " + ", ".join(str(c) for c in choices))


def _section(name: str):
    """A section of :class:`Params`: a :func:`_pytree` whose construction checks the section's :data:`RULES`."""

    def wrap(cls):
        cls.__post_init__ = lambda self: _check_section(self, name)
        return _pytree(cls)

    return wrap


@_section("object")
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


@_section("platform")
class PlatformParams:
    """The inclined plane. ``slope`` is beta0 in rad, 0 < beta0 <= pi/4 (the paper's slopes are 0.9-4.5 deg)."""

    slope: Any = _leaf(math.radians(2.7), "angle")


@_section("release")
class ReleaseParams:
    """How the object is set down. ``heading`` [rad]: the axle's angle to the platform's contour line at the
    release, measured as the paper's theta (towards the slope's gradient); 0 is the paper's release (Fig. 5, "without
    loss of generality"). The object then swings about theta = pi/2 between ``heading`` and about pi - ``heading``:
    it changes both the swing's amplitude and its timing. The trajectory frame stays the platform's (x along the
    contour line, y down the slope, origin at the small wheel centre's release)."""

    heading: Any = _leaf(0.0, "angle")


@_section("contact")
class ContactParams:
    """Coulomb friction (dimensionless) and the rolling-resistance coefficient (rolling model and twin).

    ``rolling_resistance`` c_rr is the forward offset of each wheel's normal force divided by the wheel's radius
    (the classic coefficient F_rr = c_rr N); 0 is the paper's neglect.
    """

    mu_static: Any = _leaf(0.6, "dimensionless")
    mu_dynamic: Any = _leaf(0.4, "dimensionless")
    rolling_resistance: Any = _leaf(0.0, "dimensionless")


@_section("simulation")
class SimulationParams:
    """Time span and sampling. ``duration`` in s (the paper simulated 6 s).

    ``n_frames`` (static) is the number of trajectory samples over [0, duration]; ``substeps`` (static) the
    integrator steps between samples for the time-stepped trajectory of the analytical models.
    """

    duration: Any = _leaf(6.0, "time")
    n_frames: int = _static(601)
    substeps: int = _static(4)


@_section("twin")
class TwinParams:
    """Settings of the MuJoCo contact twin (:mod:`pdm.models.twin`; docs/twin.md). Continuous ones are leaves.

    ``timestep`` s (the largest step; the one used divides the frame interval); ``solref_timeconst`` s and
    ``solref_dampratio`` (MuJoCo's solref); ``solimp_*`` MuJoCo's solimp (dmin, dmax, width m); ``impratio``;
    ``slip_ratio``: a contact slid when its slip speed exceeds this fraction of its wheel centre's speed.
    Static: ``backend`` (mujoco | mjx), ``cone``, ``condim``, ``integrator``, ``iterations``, ``ls_iterations``,
    ``noslip_iterations`` (native only), ``chunk_size`` (MJX rows per compiled call), ``threads`` (native, 0: one
    per core), ``max_contacts`` (MJX keeps the deepest N contacts, 0: all), ``derivatives`` (how the batch engine
    differentiates the twin: ``mjx`` forward mode, or ``central`` differences of native MuJoCo runs at a 1 %
    relative step -- faster on a CPU, checked against MJX in the tests). Defaults chosen by measurement
    (benchmarks/records/twin.md): on the basic test they keep t_quarter within 0.05% and R_max within 0.6 mm of a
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
    derivatives: str = _static("mjx")


@_section("penalty")
class PenaltyParams:
    """Settings of the ADAMS-style penalty-contact model (``--model penalty``, :mod:`pdm.models.penalty`).

    Normal force of each rim contact (ADAMS IMPACT): F = k (delta / 1 mm)^e + step(delta, 0, 0, d, c) delta_dot.
    ``stiffness`` k is ADAMS's stiffness in N/mm^e, stored as the force at 1 mm penetration (N), so that its unit
    does not depend on ``exponent`` e; ``damping`` c (N s/m) is reached at ``penetration`` d (m). Friction
    (ADAMS "Contact Friction Force Calculation"): mu(0) = 0, +-``contact.mu_static`` at the slip speed
    ``stiction_velocity`` v_s, ``contact.mu_dynamic`` from ``friction_velocity`` v_d (m/s) on.
    Defaults: ADAMS's contact defaults for the normal force (1e5 N/mm^2.2, 10 N s/mm, 0.1 mm: Adams Solver,
    "Building models: contacts"), and the friction transition fitted to the paper's Table 1 (v_s = 57.1 mm/s,
    v_d = 10 v_s; ``benchmarks/penalty_study.py``, benchmarks/records/penalty.md): with them ``pdm-sim compare`` shows the
    reproduction -- Table 1 as the calibration, Tables 2-3 as predictions.
    Static: ``substeps``, RK4 steps per trajectory frame (step = duration / ((n_frames - 1) substeps); 20: 0.5 ms
    at the default 10 ms frames, see benchmarks/records/penalty.md for the convergence study and the stability limit).
    """

    stiffness: Any = _leaf(1.0e5, "force", "the force at 1 mm penetration")
    exponent: Any = _leaf(2.2, "dimensionless")
    damping: Any = _leaf(1.0e4, "damping")
    penetration: Any = _leaf(1.0e-4, "length")
    stiction_velocity: Any = _leaf(0.0571, "velocity")
    friction_velocity: Any = _leaf(0.571, "velocity")
    substeps: int = _static(20)


@_pytree
class Params:
    """One parameter set (or a batch of them): object, platform, contact, simulation, twin, penalty, and
    optionally a ``vehicle`` (:class:`pdm.core.vehicle.Vehicle`, issue 28; None: the paper's two-wheel object of
    ``object``). A vehicle replaces the object: its parts are the vehicle's, and :func:`replace` refuses the paths
    a vehicle run does not read (:data:`VEHICLE_UNREAD`). None adds no leaf: a parameter set without a vehicle
    flattens, batches and compiles exactly as before the field existed."""

    object: ObjectParams = dataclasses.field(default_factory=ObjectParams)
    platform: PlatformParams = dataclasses.field(default_factory=PlatformParams)
    contact: ContactParams = dataclasses.field(default_factory=ContactParams)
    simulation: SimulationParams = dataclasses.field(default_factory=SimulationParams)
    release: ReleaseParams = dataclasses.field(default_factory=ReleaseParams)
    twin: TwinParams = dataclasses.field(default_factory=TwinParams)
    penalty: PenaltyParams = dataclasses.field(default_factory=PenaltyParams)
    vehicle: Any = None


#: Parameters that a vehicle run does not read (prefixes of dotted paths): the object (the vehicle's parts replace
#: it), the release heading and the rolling resistance (the vehicle's rolling has neither yet, docs/vehicle.md).
#: :func:`replace` refuses to set them on a parameter set with a vehicle, so that no sweep, fit or ``--set``
#: varies a number that changes nothing.
VEHICLE_UNREAD = ("object.", "release.", "contact.rolling_resistance")


def refuse_unread_by_vehicle(values: Mapping[str, Any]) -> None:
    """A one-line :class:`ConfigError` for the first dotted path of ``values`` that a vehicle run does not read
    (:data:`VEHICLE_UNREAD`): the one rule behind :func:`replace` on a vehicle and the ``vehicle:`` config reader."""
    for path, v in values.items():
        if path.replace("__", ".").startswith(VEHICLE_UNREAD):
            raise ConfigError(
                path.replace("__", "."), v, "is not read with a vehicle: set the vehicle's own parts (vehicle:)"
            )


def violations(p: Params):
    """Bit mask of broken :data:`RULES` (0 = valid) for one parameter set; jittable (vmap it for a batch).
    The bits are :class:`pdm.core.flags.Flag` (texts: :data:`pdm.core.metrics.FLAGS`)."""

    bad = jnp.zeros((), dtype=jnp.int32)  # Flag.NONE
    for rule in RULES:
        ok = rule.test(*(jnp.asarray(get(p, q)) for q in rule.paths))
        bad = bad | jnp.where(ok, 0, rule.bit)
    return bad


_SECTIONS = {
    "object": ObjectParams,
    "platform": PlatformParams,
    "contact": ContactParams,
    "simulation": SimulationParams,
    "release": ReleaseParams,
    "twin": TwinParams,
    "penalty": PenaltyParams,
}


def _split(path: str) -> tuple[str, str]:
    sec, _, name = path.partition(".")
    return sec, name


def leaf_paths(static: bool = False) -> list[str]:
    """All dotted paths of continuous leaves (or, with ``static=True``, of static settings too)."""
    out = []
    p = Params()
    for sec in _SECTIONS:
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
    :class:`ConfigError` naming the closest valid one. Numbers are SI; a string for a numeric leaf is read as a
    quantity with its unit (``{"simulation.duration": "0.8 s"}``, :func:`pdm.core.units.parse_quantity`), never
    passed on as text.
    """
    upd = dict(updates or {})
    upd.update({k.replace("__", "."): v for k, v in kw.items()})
    by_sec: dict[str, dict[str, Any]] = {}
    valid = set(leaf_paths(static=True))
    for path, v in upd.items():
        if path not in valid:
            raise ConfigError(path, v, f"is not a parameter{did_you_mean(path, valid)}")
        if isinstance(v, str):
            info = field_info(path)
            if not info.get("static") and "dim" in info:
                v = parse_quantity(v, info["dim"], path)
            elif info.get("kind") == "int":
                if not v.strip().lstrip("+-").isdigit():
                    raise ConfigError(path, v, "must be a whole number")
                v = int(v)
        sec, name = _split(path)
        by_sec.setdefault(sec, {})[name] = v
    if getattr(params, "vehicle", None) is not None and _VALIDATE.get():
        refuse_unread_by_vehicle(upd)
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
    with no_validation():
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

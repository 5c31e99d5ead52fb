"""A general wheeled body that rolls about one apex (issue 28): its typed description, its validity rules and its
composite mass, centre of gravity and inertia.

Frame and conventions (SI: m, kg, kg m^2, rad). The surface frame at the release: origin at the apex A on the
surface, z along the surface normal, x, y on the surface, y pointing down the slope (as in
:func:`pdm.models.rolling.points_on_surface`, whose x axis is the paper object's axle projection). The body is

* a **chassis** that turns about the normal through A (angle theta) and carries the rigid :class:`Payload` s;
* **axles**: axle k runs from A, at the angle ``angle`` (phi_k) about the normal from the x axis and tilted by
  ``tilt`` (alpha_k) above the surface: unit vector a_k = (cos alpha cos phi, cos alpha sin phi, sin alpha). Each
  axle turns in bearings on the chassis together with its :class:`Wheel` s and coaxial parts (:class:`Collar`: the
  paper's axle rod, a payload clamped on the axle);
* **wheels**: solid, sharp-edged cylinders of ``radius`` r and ``width`` b, centred at the distance ``position`` s
  from A along their axle's line. The rim that touches is the face nearer A (its lowest point is the lower one for
  alpha > 0: the paper's small wheel touches at its outer, the big one at its inner edge).

Apex compatibility. The touching rim of wheel i is the base of a cone about the axle whose generators make the
angle alpha_k with the axle; its apex lies on the axle at t_i = s_i - b_i / 2 - r_i cot(alpha_k) from A. When every
t_i = 0 every wheel touches the surface at the lowest point of its rim and all the contact lines pass through A:
the body turns about the normal through A with ONE degree of freedom (docs/vehicle.md). |t_i| is the apex
mismatch; a body whose mismatch exceeds ``apex_tolerance`` is refused by :func:`require_compatible` with the
numbers (the rolling motion of :mod:`pdm.core.vehicle_dynamics` needs it; the contact models that could run such a
body are not built yet).

The paper's object is the one-axle, two-wheel case: :func:`from_object`.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, NamedTuple

import jax.numpy as jnp
import numpy as np

from .errors import ConfigError
from .geometry import path_radius, tilt_angle
from .params import ObjectParams, _concrete_scalar, _pytree

__all__ = [
    "APEX_TOLERANCE",
    "Axle",
    "Collar",
    "Composite",
    "Payload",
    "Vehicle",
    "Wheel",
    "apex_mismatch",
    "composite",
    "from_object",
    "require_compatible",
    "wheel_on_cone",
]

#: Default apex tolerance [m]: 1 um, three orders below the 0.05-1 mm fabrication errors of issue 28, so that a
#: body built from rounded numbers passes and a manufactured mismatch does not.
APEX_TOLERANCE = 1e-6


def _static(default):
    return dataclasses.field(default=default, metadata={"static": True})


@_pytree
class Axle:
    """One axle line through A: ``angle`` phi about the normal from the x axis [rad], ``tilt`` alpha above the
    surface [rad], 0 < alpha < pi/2."""

    angle: Any = 0.0
    tilt: Any = 0.0

    def direction(self):
        """a_k, the axle's unit vector in the surface frame at the release, shape (3,)."""
        ca = jnp.cos(self.tilt)
        return jnp.stack([ca * jnp.cos(self.angle), ca * jnp.sin(self.angle), jnp.sin(self.tilt)])


@_pytree
class Wheel:
    """A solid sharp-edged cylinder: ``radius`` r, ``width`` b [m], centre at ``position`` s [m] from A along axle
    ``axle`` (an index into :attr:`Vehicle.axles`), of ``density`` [kg/m^3] (mass rho pi r^2 b, Sec. 2)."""

    radius: Any = 0.03
    width: Any = 0.028
    position: Any = 0.0
    density: Any = 7975.0
    axle: int = _static(0)

    @property
    def mass(self):
        return self.density * jnp.pi * self.radius**2 * self.width


@_pytree
class Collar:
    """A solid cylinder coaxial with axle ``axle`` that turns with it (the paper's axle rod, a payload clamped on the
    axle): ``mass`` [kg], centre at ``position`` [m] from A along the axle, ``radius`` and ``length`` [m]."""

    mass: Any = 0.0
    position: Any = 0.0
    radius: Any = 0.0015
    length: Any = 0.0
    axle: int = _static(0)

    @property
    def axial_inertia(self):
        return 0.5 * self.mass * self.radius**2

    @property
    def transverse_inertia(self):
        """About its own centre, kg m^2."""
        return self.mass * (3 * self.radius**2 + self.length**2) / 12


@_pytree
class Payload:
    """A rigid part fixed to the chassis: ``mass`` [kg] with its CoG ``cog`` (3,) [m, surface frame at the release]
    and ``inertia`` (3, 3) about the CoG [kg m^2]; or a box of ``size`` (3,) [m, edges along x, y, z] centred at
    ``center`` (3,) of ``density`` [kg/m^3]. Build it with :meth:`box` or :meth:`point`."""

    mass: Any = 0.0
    cog: Any = (0.0, 0.0, 0.0)
    inertia: Any = ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    center: Any = None
    size: Any = None

    @classmethod
    def box(cls, size, center, density=None, mass=None, cog=None, inertia=None) -> Payload:
        """A box: uniform (``density`` or ``mass``, CoG at its centre, inertia m (b^2 + c^2) / 12 ...) or, with
        ``cog`` and ``inertia`` given, a non-uniform load whose CoG must lie in the box."""
        size = np.asarray(size, float)
        center = np.asarray(center, float)
        if size.shape != (3,) or not (size > 0).all():
            raise ConfigError("payload.size", size.tolist(), "must be 3 positive lengths")
        if (density is None) == (mass is None):
            raise ConfigError("payload.mass", mass, "give exactly one of mass and density for a box")
        if density is not None:
            if not density > 0:
                raise ConfigError("payload.density", density, "must be positive")
            mass = density * float(np.prod(size))
        off_centre = cog is not None and not np.allclose(np.asarray(cog, float), center, rtol=0, atol=1e-12)
        if off_centre and inertia is None:
            raise ConfigError("payload.inertia", None, "must be given for a box whose CoG is off its centre")
        if inertia is None:
            a, b, c = size
            inertia = np.diag([b**2 + c**2, a**2 + c**2, a**2 + b**2]) * mass / 12
        return cls(mass, center if cog is None else np.asarray(cog, float), np.asarray(inertia, float), center, size)

    @classmethod
    def point(cls, mass, cog, inertia=None) -> Payload:
        """A part known by its mass, CoG and inertia about the CoG (zero: a point mass)."""
        return cls(mass, np.asarray(cog, float), np.zeros((3, 3)) if inertia is None else np.asarray(inertia, float))


@_pytree
class Vehicle:
    """A wheeled body (see the module docstring). ``apex_tolerance`` [m]: the largest apex mismatch
    :func:`require_compatible` accepts. Construction checks every rule on concrete values (one-line
    :class:`ConfigError`); rebuilt pytrees of tracers are not checked."""

    wheels: tuple = ()
    axles: tuple = ()
    collars: tuple = ()
    payloads: tuple = ()
    apex_tolerance: Any = APEX_TOLERANCE
    #: the reference wheel's eq. (7) radius [m]; None: its touching rim centre's distance from A on the surface,
    #: (s - b/2) cos(alpha). :func:`from_object` passes the paper's r_s L0 / (r_b - r_s), equal to 1e-12 relative
    #: (checked) but computed as today, so that the paper's object keeps its R to the last bit.
    path_radius: Any = None
    #: the wheel the path metrics follow (None: the smallest radius, the first of equals -- set at construction)
    reference_wheel: int | None = _static(None)

    def __post_init__(self):
        for name in ("wheels", "axles", "collars", "payloads"):
            object.__setattr__(self, name, tuple(getattr(self, name)))
        if self.reference_wheel is None and self.wheels and _concrete(self):
            radii = [float(np.asarray(w.radius)) for w in self.wheels]
            object.__setattr__(self, "reference_wheel", int(np.argmin(radii)))
        _validate(self)

    @property
    def reference(self) -> int:
        """Index of the wheel whose centre the path metrics follow: the smallest radius (the first of equals) --
        the paper's small wheel -- unless ``reference_wheel`` names one (needed under tracing)."""
        if self.reference_wheel is None:
            raise ValueError("a vehicle built from tracers needs reference_wheel")
        return self.reference_wheel


# ------------------------------------------------------------------------------------------------ validity rules
def _concrete(v: Vehicle) -> bool:
    """True when every scalar of ``v`` is a concrete number (not a tracer, not a batch) and its payloads' arrays are
    concrete: only then are the rules checked (as for :class:`pdm.core.params.Params`)."""
    import jax

    scalars = [getattr(w, f) for w in v.wheels for f in ("radius", "width", "position", "density")]
    scalars += [getattr(a, f) for a in v.axles for f in ("angle", "tilt")]
    scalars += [getattr(c, f) for c in v.collars for f in ("mass", "position", "radius", "length")]
    scalars += [p.mass for p in v.payloads] + [v.apex_tolerance]
    if v.path_radius is not None:
        scalars.append(v.path_radius)
    arrays = jax.tree_util.tree_leaves(v.payloads)
    return all(_concrete_scalar(x) is not None for x in scalars) and not any(
        isinstance(x, jax.core.Tracer) for x in arrays
    )


def _inside_cylinder(points, axis, centre, radius, half_length, margin=1e-9):
    """True for each point strictly inside the solid cylinder (by more than ``margin`` m)."""
    d = points - centre
    along = d @ axis
    radial = np.linalg.norm(d - np.outer(along, axis), axis=1)
    return (np.abs(along) < half_length - margin) & (radial < radius - margin)


def _wheel_geometry(v: Vehicle, i: int):
    w = v.wheels[i]
    a = np.asarray(v.axles[w.axle].direction(), float)
    return a, float(w.position) * a, float(w.radius), 0.5 * float(w.width)


def _cylinder_samples(axis, centre, radius, half, n_ax=7, n_r=4, n_phi=16):
    """Points filling a solid cylinder (axis, faces and rims included) for the overlap tests."""
    helper = np.array([0.0, 0.0, 1.0]) if abs(axis[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    e1 = np.cross(axis, helper)
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(axis, e1)
    t = np.linspace(-half, half, n_ax)
    rr = np.linspace(0.0, radius, n_r)
    ph = np.linspace(0.0, 2 * np.pi, n_phi, endpoint=False)
    T, Rr, P = np.meshgrid(t, rr, ph, indexing="ij")
    pts = centre + T.reshape(-1, 1) * axis + (Rr * np.cos(P)).reshape(-1, 1) * e1 + (Rr * np.sin(P)).reshape(-1, 1) * e2
    return pts


def _validate(v: Vehicle):
    if not _concrete(v):
        return
    if not v.wheels:
        raise ConfigError("vehicle.wheels", [], "must list at least one wheel")
    if not v.axles:
        raise ConfigError("vehicle.axles", [], "must list at least one axle")
    n_ax = len(v.axles)
    for k, ax in enumerate(v.axles):
        tilt = float(ax.tilt)
        if not (0.0 < tilt < 0.5 * math.pi):
            raise ConfigError(f"vehicle.axles[{k}].tilt", tilt, "must be in (0, 90) deg")
        if not math.isfinite(float(ax.angle)):
            raise ConfigError(f"vehicle.axles[{k}].angle", float(ax.angle), "must be finite")
    for k in range(n_ax):
        for j in range(k):
            gap = (float(v.axles[k].angle) - float(v.axles[j].angle) + math.pi) % (2 * math.pi) - math.pi
            if abs(gap) < 1e-6:
                raise ConfigError(
                    f"vehicle.axles[{k}].angle", float(v.axles[k].angle), f"equals vehicle.axles[{j}]'s: one axle line"
                )
    used = set()
    for i, w in enumerate(v.wheels):
        if not (isinstance(w.axle, int) and 0 <= w.axle < n_ax):
            raise ConfigError(f"vehicle.wheels[{i}].axle", w.axle, f"must name an axle (0 to {n_ax - 1})")
        used.add(w.axle)
        for name in ("radius", "width", "density"):
            x = float(getattr(w, name))
            if not x > 0:
                raise ConfigError(f"vehicle.wheels[{i}].{name}", x, "must be positive")
        if not float(w.position) - 0.5 * float(w.width) > 0:
            raise ConfigError(
                f"vehicle.wheels[{i}].position", float(w.position), "must put the whole wheel beyond the apex (s > b/2)"
            )
    for k in range(n_ax):
        if k not in used:
            raise ConfigError(f"vehicle.axles[{k}]", k, "carries no wheel")
    for j, c in enumerate(v.collars):
        if not (isinstance(c.axle, int) and 0 <= c.axle < n_ax):
            raise ConfigError(f"vehicle.collars[{j}].axle", c.axle, f"must name an axle (0 to {n_ax - 1})")
        if not float(c.mass) >= 0:
            raise ConfigError(f"vehicle.collars[{j}].mass", float(c.mass), "must be >= 0")
        for name in ("radius", "length"):
            if not float(getattr(c, name)) >= 0:
                raise ConfigError(f"vehicle.collars[{j}].{name}", float(getattr(c, name)), "must be >= 0")
    # Two wheels overlapping: on one axle their axial spans [s - b/2, s + b/2] (exact); on two axles a sample of
    # each wheel's solid inside the other (7 x 4 x 16 points: an overlap thinner than ~b/6 may pass).
    for i in range(len(v.wheels)):
        for j in range(i):
            wi, wj = v.wheels[i], v.wheels[j]
            if wi.axle == wj.axle:
                gap = abs(float(wi.position) - float(wj.position)) - 0.5 * (float(wi.width) + float(wj.width))
                overlap = gap < -1e-9
            else:
                gi, gj = _wheel_geometry(v, i), _wheel_geometry(v, j)
                overlap = bool(_inside_cylinder(_cylinder_samples(*gi), *gj).any()) or bool(
                    _inside_cylinder(_cylinder_samples(*gj), *gi).any()
                )
            if overlap:
                raise ConfigError(f"vehicle.wheels[{i}]", float(wi.position), f"overlaps vehicle.wheels[{j}]")
    # A collar inside a wheel: a coaxial part may abut a wheel's face (the paper's axle rod does) but its axial
    # span may not enter the wheel's.
    for j, c in enumerate(v.collars):
        for i, w in enumerate(v.wheels):
            if w.axle != c.axle or float(c.mass) == 0:
                continue
            gap = abs(float(c.position) - float(w.position)) - 0.5 * (float(c.length) + float(w.width))
            if gap < -1e-9:
                raise ConfigError(f"vehicle.collars[{j}].position", float(c.position), f"is inside vehicle.wheels[{i}]")
    for j, p in enumerate(v.payloads):
        m = float(p.mass)
        if not m >= 0:
            raise ConfigError(f"vehicle.payloads[{j}].mass", m, "must be >= 0")
        cog = np.asarray(p.cog, float)
        inertia = np.asarray(p.inertia, float)
        if cog.shape != (3,) or not np.isfinite(cog).all():
            raise ConfigError(f"vehicle.payloads[{j}].cog", cog.tolist(), "must be 3 finite numbers")
        if inertia.shape != (3, 3) or not np.allclose(inertia, inertia.T, rtol=1e-12, atol=1e-15):
            raise ConfigError(f"vehicle.payloads[{j}].inertia", inertia.tolist(), "must be a symmetric 3x3 matrix")
        eig = np.linalg.eigvalsh(inertia)
        scale = max(float(eig.max()), 1e-300)
        if eig.min() < -1e-12 * scale or eig[0] + eig[1] < eig[2] * (1 - 1e-9):
            raise ConfigError(
                f"vehicle.payloads[{j}].inertia", np.round(eig, 12).tolist(), "must be a rigid body's (triangle rule)"
            )
        if p.size is not None:
            size = np.asarray(p.size, float)
            center = np.asarray(p.center, float)
            if size.shape != (3,) or not (size > 0).all():
                raise ConfigError(f"vehicle.payloads[{j}].size", size.tolist(), "must be 3 positive lengths")
            if (np.abs(cog - center) > 0.5 * size + 1e-12).any():
                raise ConfigError(f"vehicle.payloads[{j}].cog", cog.tolist(), f"is outside its box {size.tolist()} m")
            corners = np.stack(np.meshgrid(*[np.linspace(-0.5, 0.5, 5)] * 3, indexing="ij"), -1).reshape(-1, 3)
            points = center + corners * size
        else:
            points = cog[None]
        if (points[:, 2] < -1e-9).any():
            raise ConfigError(f"vehicle.payloads[{j}].cog", cog.tolist(), "reaches below the surface")
        for i in range(len(v.wheels)):
            if _inside_cylinder(points, *_wheel_geometry(v, i)).any():
                raise ConfigError(f"vehicle.payloads[{j}]", cog.tolist(), f"is inside vehicle.wheels[{i}]")
    if v.reference_wheel is not None and not 0 <= v.reference_wheel < len(v.wheels):
        raise ConfigError("vehicle.reference_wheel", v.reference_wheel, f"must name a wheel (0 to {len(v.wheels) - 1})")
    if v.path_radius is not None and v.reference_wheel is not None:
        w = v.wheels[v.reference_wheel]
        own = (float(w.position) - 0.5 * float(w.width)) * math.cos(float(v.axles[w.axle].tilt))
        if not abs(float(v.path_radius) - own) <= 1e-9 * own:
            raise ConfigError(
                "vehicle.path_radius", float(v.path_radius), f"must equal the reference wheel's {own!r} m (eq. 7)"
            )
    tol = float(v.apex_tolerance)
    if not tol > 0:
        raise ConfigError("vehicle.apex_tolerance", tol, "must be positive")


def apex_mismatch(v: Vehicle):
    """t_i [m] for every wheel, shape (n_wheels,): the signed distance along its axle from A to the apex of the cone
    of its touching rim (0 for a compatible wheel; > 0: the rim sits low, it would sink into the surface)."""
    out = []
    for w in v.wheels:
        ax = v.axles[w.axle]
        out.append(w.position - 0.5 * w.width - w.radius * jnp.cos(ax.tilt) / jnp.sin(ax.tilt))
    return jnp.stack(out)


def require_compatible(v: Vehicle) -> Vehicle:
    """``v`` when every wheel's apex is within ``apex_tolerance`` of A; otherwise a one-line :class:`ConfigError`
    naming the worst wheel, its mismatch and the tolerance (in mm)."""
    t = np.asarray(apex_mismatch(v), float)
    i = int(np.argmax(np.abs(t)))
    tol = float(v.apex_tolerance)
    if not abs(t[i]) <= tol:
        raise ConfigError(
            f"vehicle.wheels[{i}].position",
            float(v.wheels[i].position),
            f"puts its cone apex {t[i] * 1e3:.4g} mm from A along its axle, beyond the apex tolerance "
            f"{tol * 1e3:.4g} mm (the rolling motion needs every wheel's apex at A)",
        )
    return v


def wheel_on_cone(radius, width, tilt, axle: int = 0, density=7975.0) -> Wheel:
    """The wheel of ``radius`` and ``width`` placed on an axle of ``tilt`` so that its rim touches the surface
    exactly: s = r cot(alpha) + b/2 (apex mismatch 0)."""
    return Wheel(radius, width, radius * jnp.cos(tilt) / jnp.sin(tilt) + 0.5 * width, density, axle)


def from_object(obj: ObjectParams) -> Vehicle:
    """The paper's object as a vehicle: one axle along x tilted by alpha (:func:`pdm.core.geometry.tilt_angle`),
    the small wheel touching at its outer edge, the big wheel L0 further along the surface, and the axle rod (if
    ``axle_mass`` > 0) as a collar between the wheels' inner faces -- the numbers of
    :func:`pdm.core.geometry.tilted_geometry`, computed by the same expressions."""
    alpha = tilt_angle(obj)
    ca, sa = jnp.cos(alpha), jnp.sin(alpha)
    b = obj.wheel_width
    L = obj.axle_length / ca
    s_s = obj.r_small * ca / sa + 0.5 * b
    s_b = s_s + L
    wheels = (Wheel(obj.r_small, b, s_s, obj.density, 0), Wheel(obj.r_big, b, s_b, obj.density, 0))
    collars = (Collar(obj.axle_mass, s_s + 0.5 * L, obj.axle_radius, L - b, 0),)
    axles = (Axle(jnp.zeros_like(alpha), alpha),)
    return Vehicle(wheels, axles, collars, (), path_radius=path_radius(obj), reference_wheel=0)


# ------------------------------------------------------------------------------------------------ composite
class Composite(NamedTuple):
    """Mass properties of a vehicle, SI. Per axle k (arrays of shape (n_axles,)): the spinning assembly's mass, its
    CoG's distance along the axle from A, its axial inertia and its transverse inertia about A. The chassis (the
    payloads): mass, first moment about A (3,) and inertia about A (3, 3). The whole: mass, CoG (3,), inertia about
    A (3, 3) at the release (the assemblies' tensors as they stand then; they spin, their axial symmetry keeps the
    tensor unchanged)."""

    M_axle: Any
    s_G_axle: Any
    I_a_axle: Any
    I_t_axle: Any
    M_chassis: Any
    moment_chassis: Any
    I_chassis: Any
    M: Any
    cog: Any
    inertia_A: Any


def composite(v: Vehicle) -> Composite:
    """Composite mass, CoG and inertia. Sums run part by part in the order of :func:`pdm.core.geometry.
    tilted_geometry` (small wheel, big wheel, axle rod), so that the paper's object reproduces its numbers."""
    M_k, sG_k, Ia_k, It_k = [], [], [], []
    for k in range(len(v.axles)):
        parts = [
            (w.mass, w.position, 0.5 * w.mass * w.radius**2, w.mass * (3 * w.radius**2 + w.width**2) / 12)
            for w in v.wheels
            if w.axle == k
        ]
        parts += [(c.mass, c.position, c.axial_inertia, c.transverse_inertia) for c in v.collars if c.axle == k]
        M = parts[0][0]
        for m, *_ in parts[1:]:
            M = M + m
        first = parts[0][0] * parts[0][1]
        for m, s, *_ in parts[1:]:
            first = first + m * s
        # 0.5 m r^2 summed = 0.5 (sum m r^2) exactly (a power of two), as tilted_geometry writes I_a
        I_a = parts[0][2]
        for _, _, ia, _ in parts[1:]:
            I_a = I_a + ia
        I_t = parts[0][3] + parts[0][0] * parts[0][1] ** 2
        for m, s, _, it in parts[1:]:
            I_t = I_t + it + m * s**2
        M_k.append(M)
        sG_k.append(first / M)
        Ia_k.append(I_a)
        It_k.append(I_t)
    # the total mass as a running sum of the scalars (no reduction, no added zeros): for the paper's object it is
    # tilted_geometry's m_s + m_b + m_ax, the same expression for XLA to compile
    M = M_k[0]
    for m in M_k[1:]:
        M = M + m
    for p in v.payloads:
        M = M + jnp.asarray(p.mass, float)
    M_k, sG_k, Ia_k, It_k = (jnp.stack(x) for x in (M_k, sG_k, Ia_k, It_k))
    dirs = jnp.stack([ax.direction() for ax in v.axles])  # (n_axles, 3)
    eye = jnp.eye(3)
    zero3 = jnp.zeros(3)
    M_c = jnp.zeros(())
    first_c = zero3
    I_c = jnp.zeros((3, 3))
    for p in v.payloads:
        m = jnp.asarray(p.mass, float)
        r = jnp.asarray(p.cog, float)
        M_c = M_c + m
        first_c = first_c + m * r
        I_c = I_c + jnp.asarray(p.inertia, float) + m * (jnp.dot(r, r) * eye - jnp.outer(r, r))
    cog = (jnp.sum((M_k * sG_k)[:, None] * dirs, axis=0) + first_c) / M
    aa = jnp.einsum("ki,kj->kij", dirs, dirs)
    I_axles = jnp.sum(Ia_k[:, None, None] * aa + It_k[:, None, None] * (eye - aa), axis=0)
    return Composite(M_k, sG_k, Ia_k, It_k, M_c, first_c, I_c, M, cog, I_axles + I_c)

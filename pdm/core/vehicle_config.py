"""The ``vehicle:`` section of a config -> :class:`pdm.core.vehicle.Vehicle` (pure: no file access;
:mod:`pdm.io.config` reads the file and the materials table).

The section (docs/vehicle.md, "The config section"), every length, angle, mass and density a unit string::

    vehicle:
      axles:                      # 1 to MAX_AXLES lines from the apex A on the surface
        - angle: 0 deg            # about the normal, from the contour line (x) towards the slope (y)
          object: {r_small: 30 mm, r_big: 37.5 mm, wheel_width: 28 mm, axle_length: 213 mm, material: steel}
        - angle: 20 deg
          tilt: 2 deg             # an axle of its own wheels: its tilt above the surface
      wheels:                     # wheels on axles without an object (0 to MAX_WHEELS)
        - {axle: 1, radius: 30 mm, width: 20 mm, density: 2700 kg/m^3}   # position: on the cone unless given
      collars:                    # coaxial parts that spin with an axle (a part clamped on it)
        - {axle: 0, mass: 0.2 kg, position: 960 mm, radius: 10 mm, length: 50 mm}
      payloads:                   # rigid parts on the chassis: a point (mass, cog, inertia) or a box
        - {size: [100 mm, 100 mm, 40 mm], center: [960 mm, 0 mm, 120 mm], mass: 1 kg}
      apex_tolerance: 1 um        # optional: the largest apex mismatch the rolling model accepts

An axle with ``object:`` is the paper's object on that line (its two wheels and its axle rod, tilted as
:func:`pdm.core.vehicle.from_object` tilts them): the mapping is read exactly as a config's ``object:`` section
(the same keys, units, materials and rules). Its wheels are numbered after the listed ``wheels:``, its rod after
the listed ``collars:``. The reference wheel of the path metrics is the smallest (the first of equals); when it
is an object's small wheel, R is that object's eq. (7), computed as for the object alone.

Every error is one :class:`~pdm.core.errors.ConfigError` line naming the field (``vehicle.wheels[1].radius``), the
value as written and the rule; the vehicle's own rules (overlaps, payloads inside wheels, apex compatibility, ...)
are :mod:`pdm.core.vehicle`'s, reported with the value as written where the field is one of the section's.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Mapping
from typing import Any

import jax
import numpy as np

from .errors import ConfigError
from .geometry import path_radius
from .names import did_you_mean
from .params import ObjectParams
from .units import parse_quantity
from .vehicle import (
    APEX_TOLERANCE,
    Axle,
    Collar,
    Payload,
    Vehicle,
    Wheel,
    from_object,
    require_compatible,
    wheel_on_cone,
)

__all__ = ["MAX_AXLES", "MAX_PARTS", "MAX_WHEELS", "read_vehicle"]

#: Sizes bounded before anything is built: the overlap tests are O(wheels^2), the tipping hull O(wheels^3) in
#: the compiled kernel, and every part is an unrolled term of it.
MAX_AXLES = 8
MAX_WHEELS = 16
MAX_PARTS = 16  # collars, and payloads, each

_KEYS = {
    "": ("axles", "wheels", "collars", "payloads", "apex_tolerance", "reference_wheel"),
    "axles": ("angle", "tilt", "object"),
    "wheels": ("axle", "radius", "width", "position", "density", "material"),
    "collars": ("axle", "mass", "position", "radius", "length"),
    "payloads": ("mass", "cog", "inertia", "size", "center", "density", "material"),
}


def _mapping(where: str, body, keys) -> Mapping:
    if not isinstance(body, Mapping):
        raise ConfigError(where, body, "must be a mapping of " + ", ".join(keys))
    for k in body:
        if k not in keys:
            raise ConfigError(f"{where}.{k}", body[k], f"is not a key here{did_you_mean(str(k), keys)}")
    return body


def _list(where: str, raw, most: int, least: int = 0) -> list:
    if raw is None:
        raw = []
    if not isinstance(raw, list):
        raise ConfigError(where, raw, "must be a list")
    if not least <= len(raw) <= most:
        raise ConfigError(where, f"{len(raw)} entries", f"must list {least} to {most}")
    return raw


def _q(where: str, raw, dim: str) -> float:
    return parse_quantity(raw, dim, where)


def _vector(where: str, raw, dim: str, shape=(3,)):
    """A list of unit strings (3,) or a list of 3 such lists (3, 3) -> a float array in SI."""
    if len(shape) == 1:
        if not isinstance(raw, list) or len(raw) != shape[0]:
            raise ConfigError(where, raw, f"must be a list of {shape[0]} quantities like '30 mm'")
        return np.array([_q(f"{where}[{i}]", x, dim) for i, x in enumerate(raw)])
    if not isinstance(raw, list) or len(raw) != shape[0]:
        raise ConfigError(where, raw, f"must be a {shape[0]}x{shape[1]} list of lists of quantities")
    return np.stack([_vector(f"{where}[{i}]", row, dim, shape[1:]) for i, row in enumerate(raw)])


def _axle_index(where: str, raw, n_axles: int) -> int:
    if raw is None:
        raise ConfigError(where, raw, f"is missing: every part must name its axle (0 to {n_axles - 1})")
    if isinstance(raw, bool) or not isinstance(raw, int) or not 0 <= raw < n_axles:
        raise ConfigError(where, raw, f"must name an axle (0 to {n_axles - 1})")
    return raw


def _density(where: str, body: Mapping, materials: Mapping[str, Mapping]) -> float | None:
    """``density`` or the density of ``material`` (materials.yaml); None when neither is given."""
    if "density" in body and "material" in body:
        raise ConfigError(f"{where}.material", body["material"], "give density or material, not both")
    if "density" in body:
        return _q(f"{where}.density", body["density"], "density")
    if "material" in body:
        name = body["material"]
        props = materials.get(name) if isinstance(name, str) else None
        if props is None or "density" not in props:
            known = ", ".join(sorted(n for n, p in materials.items() if "density" in p)) or "none found"
            raise ConfigError(f"{where}.material", name, f"is not a material with a density (known: {known})")
        return _q(f"{where}.material", props["density"], "density")
    return None


def _rotated(v: Vehicle, angle: float, axle: int) -> tuple[list[Wheel], list[Collar], Axle]:
    """The parts of a one-axle vehicle moved onto axle ``axle`` at ``angle``."""
    wheels = [Wheel(w.radius, w.width, w.position, w.density, axle) for w in v.wheels]
    collars = [Collar(c.mass, c.position, c.radius, c.length, axle) for c in v.collars]
    return wheels, collars, Axle(angle, v.axles[0].tilt)


def read_vehicle(
    body, read_object: Callable[[str, Any], ObjectParams], materials: Mapping[str, Mapping], compatible: bool = True
) -> Vehicle:
    """The ``vehicle:`` mapping -> a validated :class:`~pdm.core.vehicle.Vehicle` (SI, NumPy float64 leaves).
    ``read_object(where, mapping)`` reads an axle's ``object:`` exactly as a config's ``object:`` section is read
    (the caller's reader, with the materials table); ``materials`` supplies the densities that ``material:`` names.

    A config is read before a command sets JAX up (:func:`pdm.core.jaxsetup.setup_jax`), and the body's derived
    numbers (an object's tilt and wheel positions, a wheel on its cone) are JAX expressions: they are computed in
    float64 here whatever JAX's default, and stored as NumPy values. ``compatible``: refuse a body whose apex
    mismatch exceeds its tolerance (:func:`pdm.core.vehicle.require_compatible`), as the rolling model needs."""
    with jax.enable_x64(True):
        v = _read(body, read_object, materials, compatible)
        return jax.tree_util.tree_map(lambda x: np.asarray(x, np.float64), v)


def _read(body, read_object, materials, compatible: bool) -> Vehicle:
    body = _mapping("vehicle", body, _KEYS[""])
    axles_raw = _list("vehicle.axles", body.get("axles"), MAX_AXLES, 1)
    wheels_raw = _list("vehicle.wheels", body.get("wheels"), MAX_WHEELS)
    collars_raw = _list("vehicle.collars", body.get("collars"), MAX_PARTS)
    payloads_raw = _list("vehicle.payloads", body.get("payloads"), MAX_PARTS)
    n_ax = len(axles_raw)
    axles: list[Axle | None] = [None] * n_ax
    obj_wheels: list[Wheel] = []
    obj_collars: list[Collar] = []
    obj_R: dict[int, float] = {}  # index in obj_wheels of an object's small wheel -> its eq. (7) radius
    for k, raw in enumerate(axles_raw):
        where = f"vehicle.axles[{k}]"
        a = _mapping(where, raw, _KEYS["axles"])
        angle = _q(f"{where}.angle", a.get("angle", "0 deg"), "angle")
        if "object" in a:
            if "tilt" in a:
                raise ConfigError(f"{where}.tilt", a["tilt"], "is set by the object (its radii and axle length)")
            obj = read_object(f"{where}.object", a["object"])
            one = from_object(obj)
            wheels, collars, axles[k] = _rotated(one, angle, k)
            obj_R[len(obj_wheels)] = float(path_radius(obj))
            obj_wheels += wheels
            obj_collars += [c for c in collars if float(c.mass) > 0]  # a massless rod is no part
        else:
            if "tilt" not in a:
                raise ConfigError(f"{where}.tilt", None, "is missing: give the axle's tilt (e.g. '2 deg') or object:")
            axles[k] = Axle(angle, _q(f"{where}.tilt", a["tilt"], "angle"))
    wheels: list[Wheel] = []
    for i, raw in enumerate(wheels_raw):
        where = f"vehicle.wheels[{i}]"
        w = _mapping(where, raw, _KEYS["wheels"])
        k = _axle_index(f"{where}.axle", w.get("axle"), n_ax)
        if "object" in axles_raw[k]:
            raise ConfigError(f"{where}.axle", k, "is an object's axle: its wheels are the object's")
        for key in ("radius", "width"):
            if key not in w:
                raise ConfigError(f"{where}.{key}", None, "is missing")
        r, b = _q(f"{where}.radius", w["radius"], "length"), _q(f"{where}.width", w["width"], "length")
        rho = _density(where, w, materials)
        if rho is None:
            raise ConfigError(f"{where}.density", None, "is missing: give density or material")
        if "position" in w:
            wheels.append(Wheel(r, b, _q(f"{where}.position", w["position"], "length"), rho, k))
        else:
            tilt = float(axles[k].tilt)
            if not 0 < tilt < 0.5 * np.pi:
                raise ConfigError(f"vehicle.axles[{k}].tilt", axles_raw[k]["tilt"], "must be in (0, 90) deg")
            on = wheel_on_cone(r, b, tilt, k, rho)
            wheels.append(Wheel(r, b, float(on.position), rho, k))
    collars: list[Collar] = []
    for j, raw in enumerate(collars_raw):
        where = f"vehicle.collars[{j}]"
        c = _mapping(where, raw, _KEYS["collars"])
        k = _axle_index(f"{where}.axle", c.get("axle"), n_ax)
        for key in ("mass", "position"):
            if key not in c:
                raise ConfigError(f"{where}.{key}", None, "is missing")
        collars.append(
            Collar(
                _q(f"{where}.mass", c["mass"], "mass"),
                _q(f"{where}.position", c["position"], "length"),
                _q(f"{where}.radius", c.get("radius", "0 mm"), "length"),
                _q(f"{where}.length", c.get("length", "0 mm"), "length"),
                k,
            )
        )
    payloads = [_payload(f"vehicle.payloads[{j}]", raw, materials) for j, raw in enumerate(payloads_raw)]
    all_wheels = wheels + obj_wheels
    radii = [float(w.radius) for w in all_wheels]
    ref = body.get("reference_wheel")
    if ref is not None and (isinstance(ref, bool) or not isinstance(ref, int) or not 0 <= ref < len(all_wheels)):
        raise ConfigError("vehicle.reference_wheel", ref, f"must name a wheel (0 to {len(all_wheels) - 1})")
    if ref is None and all_wheels:
        ref = int(np.argmin(radii))
    R = obj_R.get(ref - len(wheels)) if ref is not None and ref >= len(wheels) else None
    tol = _q("vehicle.apex_tolerance", body["apex_tolerance"], "length") if "apex_tolerance" in body else APEX_TOLERANCE
    try:
        v = Vehicle(
            tuple(all_wheels),
            tuple(axles),
            tuple(collars + obj_collars),
            tuple(payloads),
            apex_tolerance=tol,
            path_radius=R,
            reference_wheel=ref,
        )
        return require_compatible(v) if compatible else v
    except ConfigError as e:  # the value as the user wrote it, where the field is one of the section's
        raise ConfigError(e.field, _as_written(body, e.field, e.value), e.rule) from None


_STEP = re.compile(r"\.?([a-z_]+)(?:\[(\d+)\])?")


def _as_written(body: Mapping, field: str, default):
    """The raw value at a field such as ``vehicle.payloads[0].cog`` of the section, else ``default``."""
    node: Any = {"vehicle": body}
    for name, index in _STEP.findall(field):
        if not isinstance(node, Mapping) or name not in node:
            return default
        node = node[name]
        if index:
            if not isinstance(node, list) or int(index) >= len(node):
                return default
            node = node[int(index)]
    return node


def _payload(where: str, raw, materials) -> Payload:
    p = _mapping(where, raw, _KEYS["payloads"])
    inertia = _vector(f"{where}.inertia", p["inertia"], "inertia", (3, 3)) if "inertia" in p else None
    cog = _vector(f"{where}.cog", p["cog"], "length") if "cog" in p else None
    mass = _q(f"{where}.mass", p["mass"], "mass") if "mass" in p else None
    if "size" in p or "center" in p:
        for key in ("size", "center"):
            if key not in p:
                raise ConfigError(f"{where}.{key}", None, "is missing: a box payload needs size and center")
        size = _vector(f"{where}.size", p["size"], "length")
        center = _vector(f"{where}.center", p["center"], "length")
        density = _density(where, p, materials)
        if (density is None) == (mass is None):
            raise ConfigError(f"{where}.mass", p.get("mass"), "give exactly one of mass and density (or material)")
        try:
            return Payload.box(size, center, density=density, mass=mass, cog=cog, inertia=inertia)
        except ConfigError as e:  # Payload.box names its own fields; say which payload
            raise ConfigError(e.field.replace("payload", where, 1), p.get(e.field.rsplit(".", 1)[-1]), e.rule) from None
    for key in ("density", "material"):
        if key in p:
            raise ConfigError(f"{where}.{key}", p[key], "is for a box payload (size, center)")
    if mass is None or cog is None:
        key = "mass" if mass is None else "cog"
        raise ConfigError(f"{where}.{key}", None, "is missing: a payload is a box (size, center) or mass and cog")
    return Payload.point(mass, cog, inertia)

"""Config mappings -> :class:`~pdm.Params` (pure: no file access; :mod:`pdm.io.config` reads the files).

A config has the sections of :class:`~pdm.Params` (``object``, ``platform``, ``contact``, ``simulation``,
``twin``); keys are the dotted paths of :func:`pdm.leaf_paths` plus ``object.material`` (a name from
``materials.yaml``: it supplies density and friction unless the config gives them). Values carry unit strings
("30 mm", "2.7 deg"); everything returned is SI. Every error is a :class:`~pdm.ConfigError`: one line naming the
field, the value and the rule.

The schema lives in the parameter dataclasses themselves (each field's dimension); this module only walks it.
A pydantic model would duplicate that schema and produce multi-line errors, so the checks here are explicit.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np

from .errors import ConfigError
from .names import did_you_mean
from .params import Params, field_info, leaf_paths, refuse_unread_by_vehicle, replace
from .units import parse_number, parse_quantity
from .vehicle_config import read_vehicle

__all__ = [
    "MATERIAL_FIELDS",
    "MATERIAL_PATH",
    "VEHICLE_SECTION",
    "config_paths",
    "flatten",
    "parse_value",
    "resolve",
    "resolved_inputs",
    "split_vehicle",
    "unknown_path_error",
    "with_vehicle",
]

MATERIAL_PATH = "object.material"
#: What a material supplies (materials.yaml key -> dotted path).
MATERIAL_FIELDS = (
    ("density", "object.density"),
    ("mu_static", "contact.mu_static"),
    ("mu_dynamic", "contact.mu_dynamic"),
)


#: The section of a wheeled body (docs/vehicle.md): read whole by :func:`with_vehicle`, not as dotted paths.
VEHICLE_SECTION = "vehicle"


def split_vehicle(doc: Mapping) -> tuple[dict, Any]:
    """(the config without its ``vehicle:`` section, that section or None). A vehicle replaces the object: a
    config with both is refused (one line)."""
    doc = dict(doc)
    body = doc.pop(VEHICLE_SECTION, None)
    if body is not None and "object" in doc:
        raise ConfigError(
            "object", doc["object"], "is not read with a vehicle: put the object on an axle (vehicle.axles[k].object)"
        )
    return doc, body


def with_vehicle(params: Params, flat: Mapping[str, Any], body, materials: Mapping[str, Mapping] | None) -> Params:
    """``params`` (resolved from ``flat``) carrying the vehicle of the ``vehicle:`` mapping ``body``: an axle's
    ``object:`` is read as a config's ``object:`` section (:func:`resolve`: the same keys, units, materials and
    rules). A value in ``flat`` that a vehicle does not read (:data:`pdm.core.params.VEHICLE_UNREAD`) is refused.
    The rolling model is today's only one that runs a vehicle, and it needs every wheel's apex at A, so an
    incompatible body is refused here, before any work (when a contact model runs vehicles, this moves to the
    model's check)."""
    refuse_unread_by_vehicle(flat)
    table = dict(materials or {})

    def read_object(where, mapping):
        if not isinstance(mapping, Mapping):
            raise ConfigError(where, mapping, "must be a mapping of object parameters (r_small, r_big, ...)")
        try:
            return resolve({f"object.{k}": v for k, v in mapping.items()}, table).object
        except ConfigError as e:
            raise ConfigError(where + e.field.removeprefix("object"), e.value, e.rule) from None

    return dataclasses.replace(params, vehicle=read_vehicle(body, read_object, table, compatible=True))


def config_paths() -> list[str]:
    """Every key a config, ``--set``, a sweep or a fit may name."""
    return [*leaf_paths(static=True), MATERIAL_PATH]


def unknown_path_error(path: str, value, valid: Iterable[str] | None = None) -> ConfigError:
    valid = list(valid) if valid is not None else config_paths()
    return ConfigError(path, value, f"is not a known parameter{did_you_mean(path, valid)}")


def flatten(doc: Mapping) -> dict[str, Any]:
    """``{section: {key: value}}`` -> ``{"section.key": value}`` (sections checked)."""
    flat: dict[str, Any] = {}
    sections = {p.split(".")[0] for p in config_paths()}
    for sec, body in doc.items():
        if sec not in sections:
            raise ConfigError(str(sec), body, f"is not a config section{did_you_mean(sec, sections)}")
        if not isinstance(body, Mapping):
            raise ConfigError(str(sec), body, "must be a mapping of parameters")
        for key, value in body.items():
            flat[f"{sec}.{key}"] = value
    return flat


def parse_value(path: str, raw):
    """One config value -> its internal value (SI float for leaves, int/str for static settings)."""
    try:
        info = field_info(path)
    except KeyError:
        raise unknown_path_error(path, raw) from None
    if info["static"]:
        kind = info["kind"]
        if kind == "int":
            if isinstance(raw, str):
                raw = parse_number(raw, path)  # '1_000', '1,000': refused with the grammar's hint
            if isinstance(raw, bool) or not isinstance(raw, int | float) or raw != raw or abs(raw) > 2**62:
                raise ConfigError(path, raw, "must be an integer")
            if int(raw) != raw:
                raise ConfigError(path, raw, "must be an integer")
            return int(raw)
        if not isinstance(raw, str):
            raise ConfigError(path, raw, "must be a string")
        return raw
    return parse_quantity(raw, info["dim"], path)


def resolve(flat: Mapping[str, Any], materials: Mapping[str, Mapping] | None = None) -> Params:
    """Raw dotted-path values (unit strings) -> validated :class:`Params`; ``materials`` the table of
    ``materials.yaml`` (name -> properties) that ``object.material`` names."""
    flat = dict(flat)
    valid = set(config_paths())
    for path, v in flat.items():
        if path not in valid:
            raise unknown_path_error(path, v, valid)
    material = flat.pop(MATERIAL_PATH, None)
    if material is not None:
        mats = dict(materials or {})
        if not isinstance(material, str) or material not in mats:
            known = ", ".join(sorted(mats)) or "none found"
            raise ConfigError(MATERIAL_PATH, material, f"is not in materials.yaml (known: {known})")
        props = mats[material]
        for key, path in MATERIAL_FIELDS:
            if key in props:
                flat.setdefault(path, props[key])
    values = {path: parse_value(path, raw) for path, raw in flat.items()}
    try:
        return replace(Params(), values)
    except ConfigError as e:  # report the value as the user wrote it, not its SI form
        raise ConfigError(e.field, flat.get(e.field, e.value), e.rule) from None


def resolved_inputs(p: Params, static: bool = False) -> dict[str, Any]:
    """Every parameter by dotted path, SI floats (scalars) -- the ``params`` block of ``--json``."""
    out = {}
    for path in leaf_paths(static=static):
        sec, name = path.split(".")
        v = getattr(getattr(p, sec), name)
        if isinstance(v, str | int) and not isinstance(v, bool) and field_info(path)["static"]:
            out[path] = v
        else:
            a = np.asarray(v)
            out[path] = float(a) if a.ndim == 0 else a.tolist()
    return out

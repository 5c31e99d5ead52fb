"""YAML configs -> :class:`~pdm.Params`, with unit strings, materials and ``--set`` overrides.

A config has the sections of :class:`~pdm.Params` (``object``, ``platform``, ``contact``, ``simulation``,
``twin``); keys are the dotted paths of :func:`pdm.leaf_paths` plus ``object.material`` (a name from
``materials.yaml``: it supplies density and friction unless the config gives them). Values carry unit strings
("30 mm", "2.7 deg"); everything returned is SI. Every error is a :class:`~pdm.ConfigError`: one line naming the
field, the value and the rule.

The schema lives in the parameter dataclasses themselves (each field's dimension); this module only walks it.
A pydantic model would duplicate that schema and produce multi-line errors, so the checks here are explicit.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from ._params import Params, field_info, leaf_paths, replace
from ._units import ConfigError, parse_quantity

__all__ = ["config_paths", "load_config", "load_materials", "parse_overrides", "resolved_inputs"]

_EXTRA_PATHS = ("object.material",)
_PACKAGED_MATERIALS = Path(__file__).parent / "_data" / "materials.yaml"


def config_paths() -> list[str]:
    """Every key a config, ``--set``, a sweep or a fit may name."""
    return [*leaf_paths(static=True), *_EXTRA_PATHS]


def _closest(path: str, valid: Iterable[str], n: int = 1) -> str:
    near = difflib.get_close_matches(path, sorted(valid), n=n, cutoff=0.5)
    return f" (did you mean {', '.join(repr(x) for x in near)}?)" if near else ""


def unknown_path_error(path: str, value, valid: Iterable[str] | None = None) -> ConfigError:
    valid = list(valid) if valid is not None else config_paths()
    return ConfigError(path, value, f"is not a known parameter{_closest(path, valid)}")


def _flatten(doc: Mapping, source: str) -> dict[str, Any]:
    flat: dict[str, Any] = {}
    sections = {p.split(".")[0] for p in config_paths()}
    for sec, body in doc.items():
        if sec not in sections:
            raise ConfigError(str(sec), body, f"is not a config section{_closest(str(sec), sections)}")
        if not isinstance(body, Mapping):
            raise ConfigError(str(sec), body, "must be a mapping of parameters")
        for key, value in body.items():
            flat[f"{sec}.{key}"] = value
    return flat


def load_materials(config_dir: Path | None = None) -> dict[str, dict]:
    """materials.yaml next to the config (or in a parent folder), else the copy shipped with the package."""
    candidates = []
    if config_dir is not None:
        d = Path(config_dir).resolve()
        candidates = [d / "materials.yaml", *(p / "configs" / "materials.yaml" for p in (d, *d.parents))]
    for c in [*candidates, _PACKAGED_MATERIALS]:
        if c.is_file():
            data = yaml.safe_load(c.read_text()) or {}
            if not isinstance(data, Mapping):
                raise ConfigError(str(c), "...", "materials file must be a mapping name -> properties")
            return dict(data)
    return {}


def parse_value(path: str, raw):
    """One config value -> its internal value (SI float for leaves, int/str for static settings)."""
    try:
        info = field_info(path)
    except KeyError:
        raise unknown_path_error(path, raw) from None
    if info["static"]:
        kind = info["kind"]
        if kind == "int":
            if isinstance(raw, bool) or not isinstance(raw, int | float) or int(raw) != raw:
                raise ConfigError(path, raw, "must be an integer")
            return int(raw)
        if not isinstance(raw, str):
            raise ConfigError(path, raw, "must be a string")
        return raw
    return parse_quantity(raw, info["dim"], path)


def parse_overrides(items: Iterable[str] | Mapping[str, Any] | None) -> dict[str, Any]:
    """``["platform.slope=1.8 deg", ...]`` -> ``{"platform.slope": "1.8 deg"}``; values are read as YAML scalars
    (so numbers stay numbers) and kept raw: units are parsed with the config."""
    if items is None:
        return {}
    if isinstance(items, Mapping):
        return dict(items)
    out = {}
    for item in items:
        path, sep, value = item.partition("=")
        if not sep or not path.strip():
            raise ConfigError("--set", item, "must be PATH=VALUE, e.g. platform.slope='1.8 deg'")
        try:
            v = yaml.safe_load(value)
        except yaml.YAMLError:
            v = value
        out[path.strip()] = value.strip() if v is None else v
    return out


def resolve(flat: Mapping[str, Any], config_dir: Path | None = None) -> Params:
    """Raw dotted-path values (unit strings) -> validated :class:`Params`."""
    flat = dict(flat)
    valid = set(config_paths())
    for path, v in flat.items():
        if path not in valid:
            raise unknown_path_error(path, v, valid)
    material = flat.pop("object.material", None)
    if material is not None:
        mats = load_materials(config_dir)
        if not isinstance(material, str) or material not in mats:
            known = ", ".join(sorted(mats)) or "none found"
            raise ConfigError("object.material", material, f"is not in materials.yaml (known: {known})")
        props = mats[material]
        for key, path in (
            ("density", "object.density"),
            ("mu_static", "contact.mu_static"),
            ("mu_dynamic", "contact.mu_dynamic"),
        ):
            if key in props:
                flat.setdefault(path, props[key])
    values = {path: parse_value(path, raw) for path, raw in flat.items()}
    try:
        return replace(Params(), values)
    except ConfigError as e:  # report the value as the user wrote it, not its SI form
        raise ConfigError(e.field, flat.get(e.field, e.value), e.rule) from None


def read_yaml(path: str | Path, field: str, what: str = "a YAML mapping"):
    """A YAML file's mapping (``{}`` when empty); missing file, bad YAML (with its line) or a non-mapping is a
    one-line :class:`ConfigError` on ``field``. Shared by configs, sweep specs, fit and design specs."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(field, str(path), "file does not exist")
    try:
        doc = yaml.safe_load(path.read_text())
    except yaml.YAMLError as e:
        line = getattr(getattr(e, "problem_mark", None), "line", None)
        where = f" (line {line + 1})" if line is not None else ""
        raise ConfigError(field, str(path), f"is not valid YAML{where}") from None
    doc = {} if doc is None else doc
    if not isinstance(doc, Mapping):
        raise ConfigError(field, str(path), f"must be {what}")
    return doc


def load_config(path: str | Path | None = None, overrides=None) -> Params:
    """Read a YAML config (or start from the defaults when ``path`` is None) and apply ``overrides``
    (``["platform.slope=1.8 deg"]`` or ``{"platform.slope": "1.8 deg"}``)."""
    flat: dict[str, Any] = {}
    config_dir = None
    if path is not None:
        path = Path(path)
        doc = read_yaml(path, "config", "a YAML mapping of sections")
        flat = _flatten(doc, str(path))
        config_dir = path.parent
    over = parse_overrides(overrides)
    if "object.material" in over:
        # a material named on the command line replaces what the file said about density and friction,
        # unless the command line sets those too
        for path in ("object.density", "contact.mu_static", "contact.mu_dynamic"):
            if path not in over:
                flat.pop(path, None)
    flat.update(over)
    return resolve(flat, config_dir)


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

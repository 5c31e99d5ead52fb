"""YAML config files -> :class:`~pdm.Params`: the file side of :mod:`pdm.core.config`.

``load_config(path, overrides)`` reads a config (strict YAML, :mod:`pdm.io.files`), the ``materials.yaml`` that
``object.material`` names (next to the config or in a ``configs/`` folder above it, else the copy shipped with
the package) and ``--set`` overrides, and resolves them into validated SI parameters.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from importlib import resources
from pathlib import Path
from typing import Any

from ..core.config import MATERIAL_FIELDS, MATERIAL_PATH, flatten, parse_value, resolve, split_vehicle, with_vehicle
from ..core.errors import ConfigError
from ..core.names import did_you_mean
from ..core.params import Params
from ..core.units import parse_number, parse_quantity
from .files import load_yaml, read_yaml

__all__ = ["load_config", "load_materials", "materials_file", "parse_overrides"]

MAX_OVERRIDE_CHARS = 1000


def packaged(*parts: str) -> Path:
    """A file shipped inside the package (``pdm/data/...``)."""
    return Path(str(resources.files("pdm").joinpath("data", *parts)))


def materials_file(config_dir: Path | None = None) -> Path | None:
    """materials.yaml next to the config (or in a ``configs/`` folder above it), else the packaged copy."""
    candidates = []
    if config_dir is not None:
        d = Path(config_dir).resolve()
        candidates = [d / "materials.yaml", *(p / "configs" / "materials.yaml" for p in (d, *d.parents))]
    for c in [*candidates, packaged("materials.yaml")]:
        if c.is_file():
            return c
    return None


#: What a material of materials.yaml may state: the properties it supplies (:data:`MATERIAL_FIELDS`) and the
#: paper's Table 2 mass for the basic geometry (read by ``pdm-sim compare``).
MATERIAL_KEYS = {**{key: path for key, path in MATERIAL_FIELDS}, "table2_mass": None}


def load_materials(config_dir: Path | None = None) -> dict[str, dict]:
    """The materials table (name -> {density, mu_static, mu_dynamic, table2_mass}) for configs in
    ``config_dir``. Checked whole when read, every error naming the file: names are text, each property is a
    known key (a typo such as ``densty`` is refused, not ignored) with a value of its dimension."""
    path = materials_file(config_dir)
    if path is None:
        return {}
    data = read_yaml(path, f"materials.yaml ({path})", "a mapping name -> properties")
    for name, props in data.items():
        where = f"{path}: {name}"
        if not isinstance(name, str):
            raise ConfigError(str(path), name, f"a material name must be text (quote it: '{name}')")
        if not isinstance(props, Mapping):
            raise ConfigError(where, props, "must be a mapping of properties (density, mu_static, mu_dynamic)")
        for key, raw in props.items():
            if key not in MATERIAL_KEYS:
                raise ConfigError(
                    f"{where}.{key}", raw, f"is not a material property{did_you_mean(str(key), MATERIAL_KEYS)}"
                )
            try:
                if MATERIAL_KEYS[key] is not None:
                    parse_value(MATERIAL_KEYS[key], raw)
                else:
                    parse_quantity(raw, "mass", key)
            except ConfigError as e:
                raise ConfigError(f"{where}.{key}", raw, e.rule) from None
    return data


def parse_overrides(items: Iterable[str] | Mapping[str, Any] | None) -> dict[str, Any]:
    """``["platform.slope=1.8 deg", ...]`` -> ``{"platform.slope": "1.8 deg"}``; values are read as YAML scalars
    (so numbers stay numbers) and kept raw: units are parsed with the config."""
    if items is None:
        return {}
    if isinstance(items, Mapping):
        return dict(items)
    out = {}
    for item in items:
        path, sep, value = str(item).partition("=")
        if not sep or not path.strip():
            raise ConfigError("--set", item, "must be PATH=VALUE, e.g. platform.slope='1.8 deg'")
        if len(value) > MAX_OVERRIDE_CHARS:
            raise ConfigError(f"--set {path.strip()}", value, f"is longer than {MAX_OVERRIDE_CHARS} characters")
        try:
            v = load_yaml(value, f"--set {path.strip()}")
        except ConfigError:
            v = value
        if isinstance(v, Mapping | list):
            raise ConfigError(f"--set {path.strip()}", value, "must be a single value")
        if isinstance(v, int | float) and not isinstance(v, bool):
            # YAML 1.1 reads '1_000' and '1:30' (base 60) and '0x10' as ints and '.inf' as a float: a number
            # typed on the command line stays a number only when it is a plain decimal (core.units' grammar);
            # anything else stays text, so the quantity reader refuses it with its hint
            try:
                parse_number(value, f"--set {path.strip()}")
            except ConfigError:
                v = value.strip()
        out[path.strip()] = value.strip() if v is None else v
    return out


def load_config(path: str | Path | None = None, overrides=None) -> Params:
    """Read a YAML config (or start from the defaults when ``path`` is None) and apply ``overrides``
    (``["platform.slope=1.8 deg"]`` or ``{"platform.slope": "1.8 deg"}``)."""
    flat: dict[str, Any] = {}
    config_dir = None
    vehicle_doc = None
    if path is not None:
        path = Path(path)
        doc = read_yaml(path, "config", "a YAML mapping of sections")
        if not doc:
            raise ConfigError("config", str(path), "is empty: give at least one section (e.g. object:)")
        # the renderer's camera (pdm-sim run --video) is not a parameter: pdm.io.rig.config_camera reads it --
        # and checks it here too, so that a bad camera: section is refused by every command, rendering or not
        if isinstance(doc, dict) and "camera" in doc:
            from ..vision.rig import Rig
            from .rig import config_camera

            config_camera(path, Rig("DICT_4X4_50", (), (), 0.2))
        doc, vehicle_doc = split_vehicle(doc) if isinstance(doc, dict) else (doc, None)
        flat = flatten({k: v for k, v in doc.items() if k != "camera"})
        config_dir = path.parent
    over = parse_overrides(overrides)
    if MATERIAL_PATH in over:
        # a material named on the command line replaces what the file said about density and friction,
        # unless the command line sets those too
        for p in (q for _, q in MATERIAL_FIELDS):
            if p not in over:
                flat.pop(p, None)
    flat.update(over)
    materials = load_materials(config_dir) if MATERIAL_PATH in flat else None
    if vehicle_doc is None:
        return resolve(flat, materials)
    # a vehicle's materials table is read whether or not object.material is set: its parts may name materials
    table = load_materials(config_dir)
    return with_vehicle(resolve(flat, table), flat, vehicle_doc, table)

"""What every spec reader shares: the memory budget sizes are bounded against, files named in a spec, its ``base:``.

Both :mod:`pdm.io.specs` (sweep, fit and design specs) and :mod:`pdm.io.tolerance` (tolerance specs) read these;
they live here so that neither imports the other (the acyclic-siblings contract in ``pyproject.toml``).
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from pathlib import Path

from ..core.errors import ConfigError
from .files import read_yaml

__all__ = ["memory_budget", "read_base", "resolve_file"]


def memory_budget() -> int:
    """Bytes a sweep may plan to use: ``$PDM_MAX_MEMORY_GB`` if set, else half of this machine's memory."""
    env = os.environ.get("PDM_MAX_MEMORY_GB")
    if env:
        try:
            gib = float(env)
        except ValueError:
            raise ConfigError("PDM_MAX_MEMORY_GB", env, "must be a positive number of GiB") from None
        if not (math.isfinite(gib) and gib > 0):
            raise ConfigError("PDM_MAX_MEMORY_GB", env, "must be a positive number of GiB")
        return int(gib * 2**30)
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") // 2
    except (ValueError, OSError, AttributeError):  # pragma: no cover - not POSIX
        return 8 * 2**30


def resolve_file(raw, spec_dir: Path | None, field: str) -> Path:
    """A file named in a spec: relative to the spec's folder (or the current folder); must exist."""
    if not isinstance(raw, str | Path) or not str(raw).strip():
        raise ConfigError(field, raw, "must be a file path")
    p = Path(raw)
    if not p.is_absolute():
        cands = ([spec_dir / p] if spec_dir is not None else []) + [Path.cwd() / p]
        for c in cands:
            if c.exists():
                return c
        p = cands[0]
    if not p.is_file():
        raise ConfigError(field, str(raw), "file does not exist")
    return p


def read_base(doc: Mapping, root: Path) -> tuple[Path | None, Mapping | None]:
    """A spec's ``base:`` config (a path relative to the spec's folder ``root``): (resolved path, its YAML
    mapping), or (None, None) without one. One line for a non-string, a missing file or a bad YAML."""
    if doc.get("base") is None:
        return None, None
    if not isinstance(doc["base"], str):
        raise ConfigError("base", doc["base"], "must be a config path (relative to the spec)")
    base_path = (root / doc["base"]).resolve()
    if not base_path.is_file():
        raise ConfigError("base", doc["base"], f"file does not exist ({base_path})")
    return base_path, read_yaml(base_path, "base", "a YAML mapping of sections")

"""Name -> model object: the registry's metadata (:mod:`pdm.core.registry`, names without kernels) resolved
to the :class:`~pdm.models.protocol.Model` its module defines as ``MODEL`` (imported on first use)."""

from __future__ import annotations

import importlib

from ..core import registry as _meta
from .protocol import Model

__all__ = ["model", "models"]


def model(name: str) -> Model:
    """The model object registered as ``name`` (a :class:`~pdm.core.errors.ConfigError` naming the choices for an
    unknown one)."""
    info = _meta.get(name)
    obj = importlib.import_module(info.module).MODEL
    if obj.info != info:
        raise RuntimeError(f"{info.module}.MODEL is registered as {obj.info.name!r}, not {name!r}")
    return obj


def models() -> dict[str, Model]:
    """Every registered model by name, in registration order."""
    return {n: model(n) for n in _meta.names()}

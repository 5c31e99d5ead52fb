"""Re-exports that load on first use (PEP 562 module ``__getattr__``).

``import pdm`` and ``import pdm.core.errors`` must not load JAX, MuJoCo, pandas or matplotlib (seconds on a
2-core machine): ``pdm-sim --help`` and an argument error answer in well under a second that way, and a command
pays only for what it uses. A package lists its re-exports as ``name -> "relative.module"`` and assigns::

    __getattr__, __dir__ = lazy_exports(__name__, {"load_config": ".io.config", ...})

The first access imports the module and caches the value in the package (later accesses are plain lookups).
"""

from __future__ import annotations

import importlib
import sys
from collections.abc import Callable, Mapping

__all__ = ["lazy_exports"]


def lazy_exports(package: str, table: Mapping[str, str]) -> tuple[Callable, Callable]:
    """(``__getattr__``, ``__dir__``) for ``package``: ``table`` maps an exported name to the module (relative to
    ``package``) that defines it; ``"name": ".mod:other"`` exports ``other`` of ``.mod`` as ``name``."""

    def __getattr__(name: str):
        try:
            target = table[name]
        except KeyError:
            raise AttributeError(f"module {package!r} has no attribute {name!r}") from None
        module, _, attr = target.partition(":")
        value = getattr(importlib.import_module(module, package), attr or name)
        setattr(sys.modules[package], name, value)
        return value

    def __dir__():
        return sorted(set(vars(sys.modules[package])) | set(table))

    return __getattr__, __dir__

"""Pieces shared by the subcommands: output-path checks, JAX set-up, ``--free``/``--bounds`` flags."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from ..core.errors import UsageError
from ..core.jaxsetup import setup_jax

__all__ = ["check_output_path", "free_from_flags", "start_jax"]


def start_jax():
    """The process-wide JAX settings of every command (float64, the persistent compilation cache)."""
    return setup_jax()


def check_output_path(path: str | None, suffixes: tuple[str, ...], flag: str, overwrite: bool = False):
    """A single output file: its suffix, an existing folder to write into, and never a file pdm-sim did not
    write (unless ``overwrite``)."""
    if path is None:
        return
    from ..io.outputs import check_file_target

    if not path.lower().endswith(suffixes):
        raise UsageError(f"{flag}: {path!r}: must end with {' or '.join(suffixes)}")
    parent = Path(path).resolve().parent
    if not parent.is_dir():
        raise UsageError(f"{flag}: {path!r}: folder {str(parent)!r} does not exist")
    # before the work, not after it: a read-only folder is known now (the effective ids, as the write will use)
    eff = os.access in os.supports_effective_ids
    if not os.access(parent, os.W_OK | os.X_OK, effective_ids=eff):
        raise UsageError(f"{flag}: {path!r}: cannot write into folder {str(parent)!r} (permission denied)")
    check_file_target(Path(path), overwrite, flag)


def free_from_flags(free_items, bounds_items) -> dict[str, Any]:
    """``--free PATH[=INITIAL]`` and ``--bounds PATH=LO,HI`` flags -> the ``free:`` block of a fit or design spec."""
    free: dict[str, Any] = {}
    for item in free_items:
        path, sep, init = item.partition("=")
        free[path.strip()] = {"initial": init.strip()} if sep else {}
    for item in bounds_items:
        path, sep, rng = item.partition("=")
        parts = [s.strip() for s in rng.split(",")]
        if not sep or len(parts) != 2:
            comma = " (a decimal comma? write 2.7 deg, not 2,7 deg)" if len(parts) > 2 else ""
            raise UsageError(f"--bounds: {item!r}: must be PATH=LO,HI, e.g. platform.slope='1 deg,4 deg'{comma}")
        if path.strip() not in free:
            raise UsageError(f"--bounds: {path.strip()!r}: is not a --free parameter")
        free[path.strip()]["bounds"] = parts
    return free

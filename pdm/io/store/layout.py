"""The layout of a results folder: its file names, the SI unit of every output column, where a chunk lives, and
the small helpers every part of the store shares (messages, time stamps, checksums, free space)."""

from __future__ import annotations

import functools
import hashlib
import sys
import time
from pathlib import Path

from ...core.metrics import OUTPUT_DIMENSIONS
from ...core.units import DIMENSIONS
from ...core.version import __version__
from ..tolerance import TOLERANCE_FILES

__all__ = [
    "COPIES",
    "KEEP_IN_MEMORY_ROWS",
    "LOCK",
    "MANIFEST",
    "OUTPUT_UNITS",
    "OWN_FILES",
    "SENSITIVITY_FILES",
    "SUMMARIES",
    "chunk_path",
    "free_space",
    "now",
    "say",
    "sha256",
    "versions",
]

MANIFEST = "manifest.json"
LOCK = ".pdm-sim.lock"
KEEP_IN_MEMORY_ROWS = 4_000_000  # above this the summary is read back from summary.parquet instead of kept
#: SI unit of every output column (from the one table of output dimensions), as the manifest and grid.nc state it.
OUTPUT_UNITS = {
    **{o: DIMENSIONS[d][1] or "1" for o, d in OUTPUT_DIMENSIONS.items()},
    "slips": "bool",
    "window_limited": "bool",
    "flags": "bitmask (pdm.core.metrics.FLAGS)",
}
#: Files of a results folder the tool writes (besides chunks/): the only ones it ever replaces there.
OWN_FILES = (
    MANIFEST,
    "summary.parquet",
    "summary.csv",
    "grid.nc",
    "base_sensitivity.csv",
    "sobol.csv",
    "morris.csv",
    "paths.parquet",
    "spec.yaml",
    "reference.csv",
    "spec.pdm-sim.yaml",
    "reference.pdm-sim.csv",
    *TOLERANCE_FILES,
)
COPIES = ("spec.yaml", "reference.csv")  # copies of the user's files: never written over a file of theirs


def say(msg: str):
    print(f"pdm-sim: {msg}", file=sys.stderr, flush=True)


@functools.cache
def versions() -> dict[str, str]:
    """Versions of the packages that determine the results (module attributes: importlib.metadata is slow)."""
    import importlib
    import platform

    out = {"python": platform.python_version(), "pdm-sim": __version__}
    for mod in ("jax", "jaxlib", "numpy", "scipy", "pandas", "pyarrow", "mujoco", "dask", "distributed"):
        try:
            out[mod] = str(importlib.import_module(mod).__version__)
        except Exception:  # not installed: not used
            pass
    return out


def now() -> str:
    return time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())


def sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def free_space(out: str | Path) -> int | None:
    """Free bytes on the file system of ``out`` (or of its nearest existing parent); None when unknown."""
    import shutil

    p = Path(out).absolute()
    while not p.exists() and p != p.parent:
        p = p.parent
    try:
        return shutil.disk_usage(p).free
    except OSError:
        return None


def chunk_path(out: Path, index: int) -> Path:
    return out / "chunks" / f"chunk-{index:06d}.parquet"


SUMMARIES = ("summary.parquet", "summary.csv")


SENSITIVITY_FILES = ("base_sensitivity.csv", "sobol.csv", "morris.csv", "paths.parquet")

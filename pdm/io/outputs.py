"""Files and folders the tool writes for the user: never replace what it did not write.

A single output file (``--plot``, ``--trajectory``, ``--snapshots``, ``report --out``, ``compare --out``) may be
written when it does not exist, or when it is the tool's own -- recognised by a mark every writer leaves in it: a
``Software: pdm-sim`` PNG text chunk, a ``written by pdm-sim`` comment (Markdown), a ``generator`` meta tag (HTML),
a ``"producer": "pdm-sim"`` key (JSON), and for every file the extended attribute ``user.pdm-sim`` where the
filesystem has them (the only mark a CSV can carry without changing its format). Anything else needs
``overwrite``.
A folder (``fit --out``) is the tool's own when it holds the marker file :data:`FOLDER_MARK`.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

from ..core.errors import UsageError
from .files import MARK_XATTR

__all__ = ["FOLDER_MARK", "XATTR", "check_file_target", "claim_folder", "owned_file", "trajectory_csv"]

FOLDER_MARK = ".pdm-sim-folder.json"
_MARKS = (b"pdm-sim",)


XATTR = MARK_XATTR  # set on every file by pdm.io.files.atomic_write


def owned_file(path: Path) -> bool:
    """True when ``path`` carries pdm-sim's mark in its first 64 KiB or last 4 KiB (see the module docstring)."""
    try:
        if os.getxattr(path, XATTR) == b"1":
            return True
    except (OSError, AttributeError):
        pass
    try:
        with open(path, "rb") as fh:
            head = fh.read(65536)
            size = fh.seek(0, 2)
            fh.seek(max(0, size - 4096))
            tail = fh.read()
    except OSError:
        return False
    return any(m in head or m in tail for m in _MARKS)


def check_file_target(path: str | Path, overwrite: bool = False, flag: str = "--out"):
    """Refuse (one-line :class:`UsageError`) to write ``path`` when it is a folder, or an existing file that
    pdm-sim did not write (unless ``overwrite``)."""
    path = Path(path)
    if path.is_dir():
        raise UsageError(f"{flag}: {str(path)!r}: is a folder, not a file")
    if path.exists() and not overwrite and not owned_file(path):
        raise UsageError(
            f"{flag}: {str(path)!r}: exists and was not written by pdm-sim; choose another name or pass --overwrite"
        )


def claim_folder(path: str | Path, kind: str, overwrite: bool = False) -> Path:
    """Make ``path`` a folder of the tool's own (created, or empty, or already marked; a non-empty unmarked one
    only with ``overwrite``) and mark it. Returns the path."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise UsageError(f"--out: {str(path)!r}: exists and is not a folder")
    mark = path / FOLDER_MARK
    if path.is_dir() and not mark.exists():
        foreign = sorted(p.name for p in path.iterdir())
        if foreign and not overwrite:
            shown = ", ".join(foreign[:5]) + (f" and {len(foreign) - 5} more" if len(foreign) > 5 else "")
            raise UsageError(
                f"--out: {str(path)!r}: is not empty and not a pdm-sim folder (it holds {shown}); "
                "choose another --out, or pass --overwrite"
            )
    path.mkdir(parents=True, exist_ok=True)
    if not mark.exists():
        mark.write_text(json.dumps({"producer": "pdm-sim", "kind": kind}) + "\n")
    return path


def trajectory_csv(traj) -> str:
    """``t [s], x [mm], y [mm], heading [deg]`` of the small wheel's centre on the surface (origin at its start, x
    along the initial axle towards the big wheel, y down the slope): the tracked-run format of
    :mod:`pdm.io.measurements`, so a run can be fitted as if it were measured."""
    import numpy as np

    t = np.asarray(traj.t)
    xy = np.asarray(traj.small_center)[:, :2] * 1e3
    heading = np.degrees(np.asarray(traj.theta))
    lines = ["t [s],x [mm],y [mm],heading [deg]"]
    lines += [f"{a:.6f},{b:.6f},{c:.6f},{d:.6f}" for a, b, c, d in zip(t, xy[:, 0], xy[:, 1], heading)]
    return "\n".join(lines) + "\n"

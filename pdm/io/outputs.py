"""Files and folders the tool writes for the user: never replace what it did not write.

A single output file (``--plot``, ``--trajectory``, ``--snapshots``, ``report --out``, ``compare --out``) may be
written when it does not exist, or when it is the tool's own: signed by :func:`pdm.io.files.atomic_write` with the
SHA-256 of its content in the extended attribute ``user.pdm-sim`` (or, where the filesystem has none, in a
``.NAME.pdm-sim-sig`` file beside it). Only the tool writes that mark and any edit of the content voids it;
words in the content (a "pdm-sim" in a CSV comment, a PNG text chunk or a sentence) count for nothing. Anything
else needs ``overwrite``; a folder, a device, a pipe or a dangling symbolic link is never written.
A folder (``fit --out``, ``design --out``) is the tool's own when it holds the marker file :data:`FOLDER_MARK`.
"""

from __future__ import annotations

import json
import stat
from pathlib import Path

from ..core.errors import UsageError
from ..core.units import display_unit
from .files import MARK_XATTR, WriteError, atomic_write, is_signed

__all__ = ["FOLDER_MARK", "XATTR", "check_file_target", "claim_folder", "owned_file", "stamp_folder", "trajectory_csv"]

FOLDER_MARK = ".pdm-sim-folder.json"
XATTR = MARK_XATTR  # set on every file by pdm.io.files.atomic_write


def owned_file(path: Path) -> bool:
    """True when ``path`` is a file pdm-sim wrote and nobody changed since (see the module docstring)."""
    return is_signed(path)


def check_file_target(path: str | Path, overwrite: bool = False, flag: str = "--out"):
    """Refuse (one-line :class:`UsageError`) to write ``path`` when it is a folder, a device or pipe, a dangling
    symbolic link, or an existing file that pdm-sim did not write (unless ``overwrite``)."""
    path = Path(path)
    try:
        st = path.stat()
    except FileNotFoundError:
        if path.is_symlink():
            raise UsageError(
                f"{flag}: {str(path)!r}: is a symbolic link to a file that does not exist; refusing to write "
                "through it: remove the link or choose another name"
            ) from None
        return
    except OSError as e:
        raise UsageError(f"{flag}: {str(path)!r}: cannot be checked ({e.strerror})") from None
    if stat.S_ISDIR(st.st_mode):
        raise UsageError(f"{flag}: {str(path)!r}: is a folder, not a file")
    if not stat.S_ISREG(st.st_mode):
        raise UsageError(f"{flag}: {str(path)!r}: is a device or pipe, not a regular file: choose a file name")
    if not overwrite and not owned_file(path):
        raise UsageError(
            f"{flag}: {str(path)!r}: exists and was not written by pdm-sim; choose another name or pass --overwrite"
        )


def check_distinct_targets(targets) -> None:
    """Refuse two output flags naming the same file (``--plot x.png --snapshots x.png``: the second would
    silently replace the first). ``targets``: (flag, path or None) pairs."""
    seen: dict[str, str] = {}
    for flag, path in targets:
        if not path:
            continue
        key = str(Path(path).resolve())
        if key in seen:
            raise UsageError(f"{flag}: {str(path)!r}: is also the {seen[key]} file; give each output its own name")
        seen[key] = flag


def _read_mark(mark: Path) -> dict:
    try:
        doc = json.loads(mark.read_text())
    except (OSError, ValueError, UnicodeDecodeError):
        return {}
    return doc if isinstance(doc, dict) else {}


def claim_folder(path: str | Path, kind: str, overwrite: bool = False, fingerprint: str | None = None) -> Path:
    """Make ``path`` a folder of the tool's own (created, or empty, or already marked; a non-empty unmarked one
    only with ``overwrite``) and mark it. Returns the path. ``fingerprint`` (a hash of the run's inputs) keeps a
    second, different run out of a folder that holds another one's results: refused unless ``overwrite``
    (the same inputs again rewrite the same files). A folder that cannot be made or marked (read-only, full,
    permission denied) is a one-line :class:`WriteError`."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise UsageError(f"--out: {str(path)!r}: exists and is not a folder")
    mark = path / FOLDER_MARK
    if path.is_dir() and not mark.exists():
        try:
            foreign = sorted(p.name for p in path.iterdir())
        except OSError as e:
            raise WriteError(path, e, "cannot list the folder") from None
        if foreign and not overwrite:
            shown = ", ".join(foreign[:5]) + (f" and {len(foreign) - 5} more" if len(foreign) > 5 else "")
            raise UsageError(
                f"--out: {str(path)!r}: is not empty and not a pdm-sim folder (it holds {shown}); "
                "choose another --out, or pass --overwrite"
            )
    if mark.exists() and not overwrite:
        old = _read_mark(mark)
        if old.get("kind", kind) != kind or (
            fingerprint and old.get("fingerprint") and old["fingerprint"] != fingerprint
        ):
            what = f"a {old.get('kind', kind)}'s results of other inputs"
            raise UsageError(
                f"--out: {str(path)!r}: holds {what} (data, settings or model differ); "
                "choose another --out, or pass --overwrite to replace pdm-sim's files there"
            )
    created = not path.exists()
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise WriteError(path, e, "cannot create the folder") from None
    if not mark.exists():
        try:
            stamp_folder(path, kind, fingerprint, fsync=False)
        except WriteError:
            if created:
                path.rmdir()  # made by us a moment ago and still empty: nothing half-made is left
            raise
    return path


def stamp_folder(path: str | Path, kind: str, fingerprint: str | None = None, fsync: bool = True) -> None:
    """(Re)write the folder's mark with the inputs' ``fingerprint``: call it once the results are written, so a
    folder whose run failed still names the inputs of the results it holds."""
    doc = {"producer": "pdm-sim", "kind": kind, **({"fingerprint": fingerprint} if fingerprint else {})}
    atomic_write(Path(path) / FOLDER_MARK, json.dumps(doc) + "\n", fsync=fsync)


def trajectory_csv(traj) -> str:
    """``t [s], x [mm], y [mm], heading [deg]`` of the small wheel's centre on the surface (origin at its start, x
    along the initial axle towards the big wheel, y down the slope): the tracked-run format of
    :mod:`pdm.io.measurements`, so a run can be fitted as if it were measured. Lengths and the heading in the
    display units of :data:`pdm.core.units.DISPLAY` (the header names them)."""
    import numpy as np

    t = np.asarray(traj.t)
    (mm, to_mm), (deg, to_deg) = display_unit("length"), display_unit("angle")
    xy = np.asarray(traj.small_center)[:, :2] * to_mm
    heading = np.asarray(traj.theta) * to_deg
    lines = [f"t [s],x [{mm}],y [{mm}],heading [{deg}]"]
    lines += [f"{a:.6f},{b:.6f},{c:.6f},{d:.6f}" for a, b, c, d in zip(t, xy[:, 0], xy[:, 1], heading)]
    return "\n".join(lines) + "\n"

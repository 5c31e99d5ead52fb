"""The example configs, sweep specs and paper tables shipped with pdm (``pdm-sim examples``).

In a wheel they are package data (``pdm/examples/configs``, ``pdm/examples/sweeps``, mapped from the repository's
top-level ``configs/`` and ``sweeps/`` in ``pyproject.toml``); in a source checkout or an editable install they
are those folders themselves. Specs refer to configs as ``../configs/...``, so a copy keeps both folders side by
side.
"""

from __future__ import annotations

import contextlib
from pathlib import Path

from ..core.errors import UsageError
from .files import WriteError, atomic_write

__all__ = ["FOLDERS", "copy_examples", "examples_root", "list_examples"]

FOLDERS = ("configs", "sweeps", "rigs", "videos")


def examples_root() -> Path:
    """The folder holding ``configs/`` and ``sweeps/`` (package data of a wheel, else the source checkout)."""
    packaged = Path(__file__).resolve().parents[1] / "examples"  # pdm/examples in an installed wheel
    if all((packaged / f).is_dir() for f in FOLDERS):
        return packaged
    repo = Path(__file__).resolve().parents[2]
    if all((repo / f).is_dir() for f in FOLDERS):
        return repo
    raise UsageError("the shipped examples are missing from this installation")


def list_examples() -> list[str]:
    """Relative paths (``configs/paper_basic.yaml``, ``sweeps/table1_slope.yaml``, ...) of every shipped file."""
    root = examples_root()
    out = []
    for f in FOLDERS:
        for p in sorted((root / f).rglob("*")):
            if p.is_file() and p.suffix in (".yaml", ".yml", ".csv", ".mp4") and "__pycache__" not in p.parts:
                out.append(str(p.relative_to(root)))
    return out


def copy_examples(dest: str | Path, overwrite: bool = False) -> list[Path]:
    """Copy the shipped examples into ``dest`` (created if needed), keeping ``configs/`` and ``sweeps/`` side by
    side. A file that exists with other content is refused (one line) unless ``overwrite``; identical files are
    left as they are, so a second copy is a no-op. Everything is checked before the first byte is written (an
    empty name, a file where a folder must be, a folder where a file must be); each file is written atomically,
    and when the disk says no (full, read-only, permission denied) what this call wrote is removed again and the
    one-line :class:`~pdm.io.files.WriteError` names the file."""
    if not str(dest).strip():
        raise UsageError(f"examples: {str(dest)!r}: give a folder name to copy the examples into")
    dest, root = Path(dest), examples_root()
    if dest.exists() and not dest.is_dir():
        raise UsageError(f"examples: {str(dest)!r}: exists and is not a folder")
    plan = []
    for rel in list_examples():
        src, dst = root / rel, dest / rel
        for parent in list(Path(rel).parents)[:-1]:  # configs/, configs/data/, ...: must be folders
            if (dest / parent).exists() and not (dest / parent).is_dir():
                raise UsageError(f"examples: {str(dest / parent)!r}: exists and is not a folder; move it away")
        if dst.exists() or dst.is_symlink():
            if dst.is_dir() or not dst.is_file():
                raise UsageError(f"examples: {str(dst)!r}: exists and is not a file; move it away")
            if dst.read_bytes() == src.read_bytes():
                continue
            if not overwrite:
                raise UsageError(f"examples: {str(dst)!r}: exists with other content; pass --overwrite to replace it")
        plan.append((src, dst))
    written: list[Path] = []
    made: list[Path] = []
    try:
        for src, dst in plan:
            missing = [d for d in (dst.parent, *dst.parent.parents) if not d.exists()]
            try:
                dst.parent.mkdir(parents=True, exist_ok=True)
            except OSError as e:
                raise WriteError(dst.parent, e, "cannot create the folder") from None
            made += reversed(missing)
            existed = dst.exists()
            atomic_write(dst, src.read_bytes(), fsync=False, mark=False)  # the user's files from now on
            if not existed:
                written.append(dst)
    except WriteError:
        for f in written:
            with contextlib.suppress(OSError):
                f.unlink()
        for d in reversed(made):
            with contextlib.suppress(OSError):
                d.rmdir()
        raise
    return [dst for _, dst in plan]


def shipped_table_specs() -> list[Path]:
    """The paper-table specs shipped in ``sweeps/`` (Tables 1-3)."""
    d = examples_root() / "sweeps"
    return [
        d / n for n in ("table1_slope.yaml", "table2_material.yaml", "table3_small_radius.yaml") if (d / n).is_file()
    ]

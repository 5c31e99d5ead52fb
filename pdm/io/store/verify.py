"""Verification of what a results folder holds, before any of it is trusted: the chunk layout a manifest records
(:func:`layout_problem`), a finished folder's files against the checksums its run recorded
(:func:`finished_problem`) and one chunk file against what this run would write (:func:`chunk_problem`). Each
returns what is wrong in words for a message, or None."""

from __future__ import annotations

import io
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from ...core.config import MATERIAL_PATH
from ...sweep.spec import SweepSpec
from ..files import sha256_file
from .layout import SENSITIVITY_FILES, SUMMARIES, sha256

__all__ = ["chunk_problem", "finished_problem", "layout_problem"]


def layout_problem(old: Mapping, fresh: Mapping | None = None) -> str | None:
    """How the chunk layout recorded in ``old`` differs from what the spec makes (``fresh``; without it: is
    inconsistent in itself), or None."""
    n, size, n_chunks = old["n_rows"], old["chunk_size"], old["n_chunks"]
    if size > n or n_chunks != -(-n // size):
        return f"manifest.json's n_rows {n}, chunk_size {size} and n_chunks {n_chunks} disagree (edited?)"
    for k in ("n_rows", "chunk_size", "n_chunks") if fresh is not None else ():
        if old[k] != fresh[k]:
            return f"manifest.json says {k} {old[k]} but this spec makes {fresh[k]} (edited?)"
    return None


def finished_problem(out: Path, man: Mapping) -> tuple[str | None, bool]:
    """Re-verify a finished folder: every file the manifest lists must be there and match its recorded SHA-256
    (``checksums``, where recorded) and the summary must read, with ``n_rows`` rows. Returns (what is wrong or
    None, whether only a sensitivity product is: then its stage runs again, else the sweep is rebuilt)."""
    sums = man.get("checksums") or {}
    for name in SUMMARIES:
        if not (out / name).is_file():
            return f"the run is marked complete but {name} is missing", False
    for name, sha in sums.items():
        path = out / name
        if not path.is_file():
            return f"{name} is missing", name in SENSITIVITY_FILES
        try:
            ok = sha256_file(path) == sha
        except OSError as e:
            return f"{name} cannot be read ({e.strerror})", name in SENSITIVITY_FILES
        if not ok:
            return f"{name} does not match the checksum the run recorded (edited or damaged)", name in SENSITIVITY_FILES
    import pyarrow.parquet as pq

    try:
        rows = pq.read_metadata(out / "summary.parquet").num_rows
    except Exception as e:  # pyarrow raises several types for a damaged file
        return f"summary.parquet does not read ({type(e).__name__})", False
    if rows != man["n_rows"]:
        return f"summary.parquet holds {rows} rows but manifest.json says n_rows {man['n_rows']}", False
    return None, False


def chunk_problem(
    data: bytes,
    record: Mapping,
    spec: SweepSpec,
    cols: Mapping[str, np.ndarray],
    rows: tuple[int, int],
    expected: Sequence[str],
) -> str | None:
    """What is wrong with the bytes ``data`` of a chunk file as the chunk of samples ``rows`` = [start, stop) of
    this run, or None: the manifest's ``record`` of it must hold its SHA-256 (the manifest lags the files by at
    most a few seconds: a chunk it does not vouch for is recomputed, not trusted), then page checksums, the
    columns ``expected``, the spec hash, the sample range and every parameter value (``cols``, SI)."""
    import pyarrow.parquet as pq

    start, stop = rows
    if not record.get("sha256"):
        # Finished in the last seconds before the interruption (the manifest lags the chunk files):
        # nothing vouches for its values, so it is recomputed rather than trusted.
        return "the manifest holds no checksum for it (finished just before the interruption)"
    if record["sha256"] != sha256(data):
        return "its checksum does not match the manifest"
    t = pq.read_table(io.BytesIO(data), page_checksum_verification=True)
    if t.column_names != list(expected):
        return "its columns differ from this run's"
    if (t.schema.metadata or {}).get(b"pdm.spec_hash", b"").decode() != spec.spec_hash:
        return "it belongs to another spec"
    s = t.column("sample").to_numpy()
    if len(s) != stop - start or (len(s) and (s[0] != start or s[-1] != stop - 1)):
        return "its rows are not this chunk's"
    for c in spec.parameter_columns:
        got = t.column(c).to_numpy(zero_copy_only=False)
        want = np.asarray(cols[c][start:stop])
        if c == MATERIAL_PATH:
            ok = list(got) == list(want)
        else:
            ok = np.array_equal(np.asarray(got, float), np.asarray(want, float))
        if not ok:
            return f"its {c} values are not this run's"
    return None

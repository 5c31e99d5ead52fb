"""The results store: the only reader and writer of a results folder (chunks, manifest, summary, grid.nc and the
sensitivity products), and the keeper of its safety rules.

Layout of ``DIR``: ``manifest.json`` (written first: it marks the folder as the tool's own, and records the spec,
its hash, versions and a SHA-256 per finished chunk), ``chunks/chunk-NNNNNN.parquet`` (the truth: one atomic file
per finished chunk, with Parquet page checksums), ``summary.parquet`` / ``summary.csv`` (every row in sample order,
assembled from the chunks the same way after an uninterrupted run and after any number of ``kill -9`` +
``--resume``), ``grid.nc`` (grid sweeps), and the sensitivity products (``base_sensitivity.csv``,
``sobol.csv``/``morris.csv``, ``paths.parquet``), plus copies of what the report needs (``spec.yaml`` as run,
``reference.csv``) so that editing or deleting the spec later changes nothing.

Safety: the folder must be new, empty, or the tool's own (a manifest of this format); anything else is refused
unless ``overwrite`` -- and even then no file the tool did not make is deleted. A lock file
(``.pdm-sim.lock``, :mod:`filelock`) refuses a second writer at once. On resume every chunk is verified (its
manifest SHA-256 -- a chunk the manifest does not vouch for is recomputed --, page checksums, schema, sample range,
parameter values and spec hash) and a bad one is recomputed with a message, never used.

One module (~650 lines) on purpose: the results store is the only reader and writer of a results folder, so
its safety rules (ownership, lock, verification, atomic writes) live in one place.
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import io
import json
import os
import sys
import time
from collections import deque
from collections.abc import Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

from ..core.config import MATERIAL_PATH, resolved_inputs
from ..core.errors import ConfigError, UsageError
from ..core.flags import Status
from ..core.metrics import FLAGS, OUTPUT_DIMENSIONS, STATUS, describe_flags
from ..core.params import field_info
from ..core.units import DIMENSIONS
from ..core.version import __version__
from ..sweep.spec import FORMAT, MAX_ROWS, SweepSpec, jsonable
from .files import (
    WriteError,
    atomic_write,
    is_signed,
    mark_own,
    mark_temp,
    own_temp,
    sha256_file,
    sign_beside,
    temp_name,
)
from .tolerance import TOLERANCE_FILES

__all__ = ["OUTPUT_UNITS", "ResultsStore", "Sink", "free_space", "load_results", "read_folder"]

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


def _say(msg: str):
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


def _now() -> str:
    return time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())


def _sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def new_manifest(
    spec: SweepSpec,
    n: int,
    size: int,
    n_chunks: int,
    table_hash: str,
    custom_table: bool,
    extra: Mapping | None,
) -> dict:
    """The manifest of a new run (``status`` 'running', no chunks yet). It keeps everything needed to rebuild the
    spec without its files (the spec as run, the base config's mapping and the materials table)."""

    return jsonable(
        {
            "format": FORMAT,
            "producer": "pdm-sim",
            "name": spec.name,
            "model": spec.model,
            "method": spec.method,
            "seed": spec.seed,
            "spec_hash": spec.spec_hash,
            "table_hash": table_hash,
            "custom_table": custom_table,
            "spec_file": spec.source,
            "base_file": spec.base_path,
            "reference": spec.reference,
            "spec": spec.doc,
            "spec_dir": str(spec.source.parent) if spec.source else None,
            "base_doc": dict(spec.base_doc),
            "materials_table": dict(spec.materials_table),
            "base": resolved_inputs(spec.base, static=True),
            "materials": spec.materials,
            "sensitivity": spec.sensitivity,
            "extra": extra,
            "n_rows": n,
            "chunk_size": size,
            "n_chunks": n_chunks,
            "columns": {
                "parameters": list(spec.parameter_columns),
                "outputs": list(spec.outputs),
                "extra": list((extra or {}).get("columns", [])),
            },
            "units": {
                **{c: DIMENSIONS[field_info(c)["dim"]][1] or "1" for c in spec.numeric_columns},
                **{o: OUTPUT_UNITS[o] for o in spec.outputs},
            },
            "flags": {str(k): v for k, v in FLAGS.items()},
            "versions": versions(),
            "created": _now(),
            "status": "running",
            "chunks": {},
        }
    )


def spec_differences(old: Mapping, new: Mapping) -> list[str]:
    """What differs between the run recorded in ``old`` and the one in ``new`` (manifests), for messages."""
    diffs = []
    so, sn = old.get("spec", {}) or {}, new.get("spec", {}) or {}
    for k in sorted(set(so) | set(sn)):
        if k == "parameters":
            po, pn = so.get(k) or {}, sn.get(k) or {}
            diffs += [f"parameters.{p}" for p in sorted(set(po) | set(pn)) if po.get(p) != pn.get(p)]
        elif k not in ("description", "name") and so.get(k) != sn.get(k):
            diffs.append(k)
    bo, bn = old.get("base", {}) or {}, new.get("base", {}) or {}
    diffs += [f"base {p}" for p in sorted(set(bo) | set(bn)) if bo.get(p) != bn.get(p)]
    if old.get("table_hash") != new.get("table_hash") and not diffs:
        diffs.append("the sample table (same spec, different expansion: scipy/numpy version?)")
    if old.get("extra") != new.get("extra"):
        diffs.append("the extra columns (derivatives: sensitivity local / with_respect_to / outputs)")
    if not diffs and old.get("spec_hash") != new.get("spec_hash"):
        diffs.append("materials.yaml")
    return diffs


_STR, _INT, _BOOL, _DICT, _LIST, _NONE = str, int, bool, dict, list, type(None)
#: Every field of a manifest with the JSON types it may have: checked (all of them) before any is used, so an
#: edited manifest is one line, never an AttributeError deep inside. Fields not listed are ignored.
MANIFEST_FIELDS: dict[str, tuple[type, ...]] = {
    "format": (_STR,),
    "producer": (_STR,),
    "name": (_STR,),
    "model": (_STR,),
    "method": (_STR,),
    "seed": (_INT, _NONE),
    "spec_hash": (_STR,),
    "table_hash": (_STR, _NONE),
    "custom_table": (_BOOL, _NONE),
    "spec_file": (_STR, _NONE),
    "base_file": (_STR, _NONE),
    "reference": (_STR, _NONE),
    "spec": (_DICT,),
    "spec_dir": (_STR, _NONE),
    "base_doc": (_DICT, _NONE),
    "materials_table": (_DICT, _NONE),
    "base": (_DICT, _NONE),
    "materials": (_DICT, _NONE),
    "sensitivity": (_DICT, _NONE),
    "extra": (_DICT, _NONE),
    "n_rows": (_INT,),
    "chunk_size": (_INT,),
    "n_chunks": (_INT,),
    "columns": (_DICT, _NONE),
    "units": (_DICT, _NONE),
    "flags": (_DICT, _NONE),
    "versions": (_DICT, _NONE),
    "versions_resumed": (_DICT, _NONE),
    "created": (_STR, _NONE),
    "updated": (_STR, _NONE),
    "status": (_STR,),
    "chunks": (_DICT,),
    "files": (_DICT, _NONE),
    "checksums": (_DICT, _NONE),
    "counts": (_DICT, _NONE),
    "timing": (_DICT, _NONE),
    "sensitivity_results": (_DICT, _NONE),
}
REQUIRED_FIELDS = ("format", "spec_hash", "spec", "n_rows", "chunk_size", "n_chunks", "status", "chunks")
STATUSES = ("running", "complete")


def _json_type(value) -> str:
    return {bool: "a boolean", int: "an integer", float: "a number", str: "a string", list: "a list",
            dict: "a mapping", type(None): "null"}.get(type(value), type(value).__name__)  # fmt: skip


def check_manifest(man, folder: Path) -> dict:
    """``man`` (parsed JSON) if it is a manifest of this format with every field of the type the tool wrote
    (:data:`MANIFEST_FIELDS`), a known status, a consistent chunk layout (``n_chunks`` = ceil(``n_rows`` /
    ``chunk_size``), every chunk record a mapping of a chunk in range) and file names inside the folder; else a
    one-line :class:`UsageError` naming the field and the way out."""

    def bad(key, why):
        return UsageError(
            f"{folder}: manifest.json is malformed ({key}: {why}); it was edited or damaged: move the folder "
            "away, or choose another --out"
        )

    if not isinstance(man, dict) or man.get("format") != FORMAT:
        raise UsageError(f"{folder}: manifest.json is not a pdm-sim results manifest; choose another --out")
    for key in REQUIRED_FIELDS:
        if key not in man:
            raise bad(key, "missing")
    for key, types in MANIFEST_FIELDS.items():
        if key not in man:
            continue
        v = man[key]
        if not isinstance(v, types) or (isinstance(v, bool) and bool not in types):
            allowed = " or ".join(_json_type(t()) if t is not _NONE else "null" for t in types)
            raise bad(key, f"{_json_type(v)}, not {allowed}")
    n, size, n_chunks = man["n_rows"], man["chunk_size"], man["n_chunks"]
    if not 0 < n <= MAX_ROWS:
        raise bad("n_rows", f"{n} is not between 1 and {MAX_ROWS:,d}")
    if not 0 < size <= MAX_ROWS:
        raise bad("chunk_size", f"{size} is not between 1 and {MAX_ROWS:,d}")
    if not 0 < n_chunks <= MAX_ROWS:
        raise bad("n_chunks", f"{n_chunks} is not between 1 and {MAX_ROWS:,d}")
    if man["status"] not in STATUSES:
        raise bad("status", f"{man['status']!r} is not one of {', '.join(STATUSES)}")
    for k, rec in man["chunks"].items():
        if not (k.isdigit() and int(k) < n_chunks) or not isinstance(rec, dict):
            raise bad("chunks", f"entry {k!r} is not a chunk of this run")
        if not isinstance(rec.get("sha256", ""), str):
            raise bad("chunks", f"entry {k!r} has a sha256 that is not a string")
    for key in ("files", "checksums"):
        for name, value in (man.get(key) or {}).items():
            target = value if key == "files" else name
            if not isinstance(value, str) or not isinstance(target, str) or Path(target).name != target:
                raise bad(key, f"entry {name!r} is not a file name in the folder")
    for key in ("spec", "base", "base_doc", "materials_table", "materials", "sensitivity", "extra", "columns"):
        if isinstance(man.get(key), dict) and not all(isinstance(k, str) for k in man[key]):
            raise bad(key, "keys must be strings")
    if not isinstance(man["spec"].get("parameters"), dict | None):
        raise bad("spec", "parameters is not a mapping")
    return man


def _read_manifest(path: Path) -> dict | None:
    """The manifest of a folder, None when it has none; an unreadable or malformed one is a one-line error."""
    if not path.exists() and not path.is_symlink():
        return None
    try:
        if path.stat().st_size > 64 << 20:
            raise ValueError("too large")
        man = json.loads(path.read_text())
    except PermissionError:
        raise UsageError(f"{path}: cannot be read (permission denied)") from None
    except (OSError, ValueError, UnicodeDecodeError, RecursionError):
        raise UsageError(
            f"{path.parent}: manifest.json is unreadable; move the folder away or choose another --out"
        ) from None
    return check_manifest(man, path.parent)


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


def chunk_table(spec: SweepSpec, cols: Mapping[str, np.ndarray], start: int, stop: int, res: Mapping):
    """Rows [start, stop) as an Arrow table: sample, parameters (SI), outputs, extra columns, status, reason.
    ``res`` maps metric names (and 'extra', 'error') to arrays of the rows' results."""
    import pyarrow as pa

    data: dict[str, Any] = {"sample": pa.array(np.arange(start, stop, dtype=np.int64))}
    for c in spec.parameter_columns:
        v = cols[c][start:stop]
        data[c] = pa.array(
            v.tolist() if c == MATERIAL_PATH else np.asarray(v, dtype=float),
            pa.string() if c == MATERIAL_PATH else pa.float64(),
        )
    for o in spec.outputs:
        v = np.asarray(res[o])
        if o in ("slips", "window_limited"):
            data[o] = pa.array(v.astype(bool))
        elif o == "flags":
            data[o] = pa.array(v.astype(np.int64))
        else:
            data[o] = pa.array(v.astype(np.float64))
    for k, v in (res.get("extra") or {}).items():
        data[k] = pa.array(np.asarray(v, dtype=np.float64))
    codes = np.asarray(res["status"]).astype(np.int64)
    flags = np.asarray(res["flags"]).astype(np.int64)
    uniq, inv = np.unique(flags, return_inverse=True)
    reasons = [describe_flags(int(f)) for f in uniq]
    inv = inv.reshape(-1).astype(np.int32)
    errors = res.get("error")
    failed = None if errors is None else np.array([e is not None for e in errors], bool)
    if failed is not None and failed.any():
        codes = np.where(failed, Status.FAILED, codes)
        for i in np.flatnonzero(failed):  # one dictionary entry per distinct failure message
            if errors[i] not in reasons:
                reasons.append(errors[i])
            inv[i] = reasons.index(errors[i])
    data["status"] = pa.DictionaryArray.from_arrays(pa.array(codes.astype(np.int32)), pa.array(list(STATUS))).cast(
        pa.string()
    )
    data["reason"] = pa.DictionaryArray.from_arrays(pa.array(inv), pa.array(reasons, pa.string())).cast(pa.string())
    return pa.table(data).replace_schema_metadata({"pdm.spec_hash": spec.spec_hash})


def _parquet_bytes(table, compression="none") -> bytes:
    import pyarrow.parquet as pq

    buf = io.BytesIO()
    pq.write_table(
        table,
        buf,
        compression=compression,
        use_dictionary=[c for c in ("status", "reason", MATERIAL_PATH) if c in table.column_names],
        write_page_checksum=True,
    )
    return buf.getvalue()


SUMMARIES = ("summary.parquet", "summary.csv")


def _layout_problem(old: Mapping, fresh: Mapping | None = None) -> str | None:
    """How the chunk layout recorded in ``old`` differs from what the spec makes (``fresh``; without it: is
    inconsistent in itself), or None."""
    n, size, n_chunks = old["n_rows"], old["chunk_size"], old["n_chunks"]
    if size > n or n_chunks != -(-n // size):
        return f"manifest.json's n_rows {n}, chunk_size {size} and n_chunks {n_chunks} disagree (edited?)"
    for k in ("n_rows", "chunk_size", "n_chunks") if fresh is not None else ():
        if old[k] != fresh[k]:
            return f"manifest.json says {k} {old[k]} but this spec makes {fresh[k]} (edited?)"
    return None


SENSITIVITY_FILES = ("base_sensitivity.csv", "sobol.csv", "morris.csv", "paths.parquet")


def _finished_problem(out: Path, man: Mapping) -> tuple[str | None, bool]:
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


class ResultsStore:
    """An open results folder, locked for this process. Use :meth:`open`; close with :meth:`close` (or ``with``)."""

    def __init__(self, out: Path, manifest: dict, lock):
        self.out, self.manifest, self._lock = out, manifest, lock
        self._last_write = 0.0

    # ------------------------------------------------------------------------------------------------ opening
    @classmethod
    def open(cls, out: str | Path, fresh: dict, *, resume: bool = False, overwrite: bool = False):
        """Open ``out`` for the run described by the manifest ``fresh``. Returns ``(store, state)`` with state
        'new' (nothing done yet), 'resume' (an interrupted run of the same spec continues) or 'complete' (a
        finished run of the same spec: nothing to compute). Refuses (one-line :class:`UsageError`) a file, a
        folder that is not the tool's own and not empty (unless ``overwrite``), a folder another process is
        writing, a different spec, and an unfinished run without ``resume``."""
        from filelock import FileLock, Timeout

        out = Path(out)
        if out.exists() and not out.is_dir():
            raise UsageError(f"--out: {str(out)!r}: exists and is not a folder")
        created = not out.exists()
        if created:
            try:
                out.mkdir(parents=True)
            except OSError as e:
                raise UsageError(f"--out: {str(out)!r}: cannot create the folder ({e.strerror})") from None
        try:
            old = _read_manifest(out / MANIFEST)
            if old is None and not created:
                foreign = sorted(p.name for p in out.iterdir() if p.name != LOCK)
                if foreign and not overwrite:
                    shown = ", ".join(foreign[:5]) + (f" and {len(foreign) - 5} more" if len(foreign) > 5 else "")
                    raise UsageError(
                        f"--out: {str(out)!r}: is not empty and not a pdm-sim results folder (it holds {shown}); "
                        "choose another --out, or pass --overwrite to write into it (files of the same names are "
                        "replaced; a spec.yaml of yours is kept)"
                    )
            if (out / "chunks").exists() and not (out / "chunks").is_dir():
                raise UsageError(
                    f"{out / 'chunks'}: is not a folder (the chunk files live there): move it away, then --resume"
                )
            lock = FileLock(str(out / LOCK), timeout=0)
            try:
                lock.acquire()
            except Timeout:
                raise UsageError(f"{out}: another pdm-sim process is writing to this folder (lock {LOCK})") from None
            except OSError as e:
                raise WriteError(out / LOCK, e, "cannot create the lock file") from None
        except BaseException:
            if created:
                with contextlib.suppress(OSError):
                    out.rmdir()  # made a moment ago and still empty
            raise
        try:
            if old is not None:
                old = _read_manifest(out / MANIFEST)  # re-read under the lock
                same = old.get("spec_hash") == fresh["spec_hash"] and old.get("table_hash") == fresh["table_hash"]
                same = same and old.get("extra") == fresh.get("extra")
                if not same:
                    diffs = spec_differences(old, fresh)
                    raise UsageError(
                        f"{'--resume: ' if resume else ''}the spec differs from the one that started {out} "
                        f"(changed: {', '.join(diffs) or 'spec hash'}); refusing to mix results: restore the spec, "
                        "or choose another --out"
                    )
                problem = _layout_problem(old, fresh)
                if problem is None and old["status"] == "complete":
                    problem, only_sensitivity = _finished_problem(out, old)
                    if problem is None:
                        return cls(out, old, lock), "complete"
                    if only_sensitivity and resume:  # only a sensitivity product is bad: its stage runs again
                        _say(f"{out}: {problem}: computing the sensitivity products again")
                        old["sensitivity_results"] = {**(old.get("sensitivity_results") or {}), "complete": False}
                        return cls(out, old, lock), "complete"
                if problem is not None:
                    if not resume:
                        raise UsageError(
                            f"{out}: {problem}: pass --resume to verify every chunk and rebuild the results"
                        )
                    _say(f"{out}: {problem}: verifying every chunk and rebuilding the results")
                    for k in ("n_rows", "chunk_size", "n_chunks"):
                        old[k] = fresh[k]
                    old["chunks"] = {k: v for k, v in old["chunks"].items() if int(k) < old["n_chunks"]}
                    old["status"] = "running"
                    for k in ("counts", "sensitivity_results"):
                        old.pop(k, None)
                elif not resume:
                    raise UsageError(
                        f"{out}: holds an unfinished run of this spec ({len(old['chunks'])} of "
                        f"{old['n_chunks']} chunks done): pass --resume to continue it"
                    )
                old["versions_resumed"] = fresh["versions"]
                return cls(out, old, lock), "resume"
            store = cls(out, dict(fresh), lock)
            store.write_manifest(fsync=True)
            return store, "new"
        except BaseException:
            lock.release()
            if created:  # the folder was made by this call: leave nothing of it (the lock file is ours too)
                with contextlib.suppress(OSError):
                    (out / LOCK).unlink(missing_ok=True)
                    out.rmdir()
            raise

    @classmethod
    def reopen(cls, out: str | Path) -> ResultsStore:
        """Open a finished folder again (locked) to add to it, e.g. the sensitivity stage after the sweep."""
        man = _read_manifest(Path(out) / MANIFEST)
        if man is None:
            raise UsageError(f"{out}: is not a pdm-sim results folder (no manifest.json)")
        return cls.open(out, man, resume=True)[0]

    def close(self):
        if self._lock is not None:
            self._lock.release()
            self._lock = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    # ----------------------------------------------------------------------------------------------- manifest
    def write_manifest(self, fsync: bool = False):
        self.manifest["updated"] = _now()
        text = json.dumps(jsonable(self.manifest), indent=1, allow_nan=False) + "\n"
        atomic_write(self.out / MANIFEST, text, fsync=fsync)
        self._last_write = time.monotonic()

    def record_chunk(self, index: int, entry: dict, throttle_s: float = 2.0):
        """Record a finished chunk (rows, SHA-256, seconds) in the manifest, written at most every ``throttle_s``."""
        self.manifest.setdefault("chunks", {})[str(index)] = entry
        if time.monotonic() - self._last_write > throttle_s:
            self.write_manifest()

    def remove_leftovers(self):
        """Delete temporary files of this tool's own interrupted writes: only the names it uses, and only files it
        tagged when it created them (:func:`pdm.io.files.own_temp`), so a user's file of the same name stays."""
        names = {*OWN_FILES, "report.html"}
        for d in (self.out, self.out / "chunks"):
            if not d.is_dir():
                continue
            for f in d.glob(".*.tmp-*"):
                base = f.name[1:].rsplit(".tmp-", 1)[0]
                ours = base in names or (d.name == "chunks" and base.startswith("chunk-") and base.endswith(".parquet"))
                if ours and own_temp(f):
                    f.unlink(missing_ok=True)

    # ------------------------------------------------------------------------------------------------- chunks
    def verified_chunks(self, spec: SweepSpec, cols: Mapping[str, np.ndarray], extra_names: Sequence[str]) -> set[int]:
        """Chunks on disk that are exactly what this run would write: page checksums, the manifest's SHA-256 (when
        recorded: the manifest lags the files by at most a few seconds), schema, sample range, parameter values and
        spec hash. A chunk without a recorded checksum (finished in the last seconds before an interruption) is
        recomputed too. Each bad chunk is reported on stderr and left to be recomputed."""
        import pyarrow.parquet as pq

        m = self.manifest
        n, size = int(m["n_rows"]), int(m["chunk_size"])
        expected = ["sample", *spec.parameter_columns, *spec.outputs, *extra_names, "status", "reason"]
        good = set()
        for k in range(int(m["n_chunks"])):
            p = chunk_path(self.out, k)
            if not p.is_file():
                continue
            start, stop = k * size, min((k + 1) * size, n)
            why = None
            try:
                data = p.read_bytes()
                rec = m.get("chunks", {}).get(str(k), {})
                if not rec.get("sha256"):
                    # Finished in the last seconds before the interruption (the manifest lags the chunk files):
                    # nothing vouches for its values, so it is recomputed rather than trusted.
                    why = "the manifest holds no checksum for it (finished just before the interruption)"
                elif rec["sha256"] != _sha256(data):
                    why = "its checksum does not match the manifest"
                else:
                    t = pq.read_table(io.BytesIO(data), page_checksum_verification=True)
                    if t.column_names != expected:
                        why = "its columns differ from this run's"
                    elif (t.schema.metadata or {}).get(b"pdm.spec_hash", b"").decode() != spec.spec_hash:
                        why = "it belongs to another spec"
                    else:
                        s = t.column("sample").to_numpy()
                        if len(s) != stop - start or (len(s) and (s[0] != start or s[-1] != stop - 1)):
                            why = "its rows are not this chunk's"
                        else:
                            for c in spec.parameter_columns:
                                got = t.column(c).to_numpy(zero_copy_only=False)
                                want = np.asarray(cols[c][start:stop])
                                if c == MATERIAL_PATH:
                                    ok = list(got) == list(want)
                                else:
                                    ok = np.array_equal(np.asarray(got, float), np.asarray(want, float))
                                if not ok:
                                    why = f"its {c} values are not this run's"
                                    break
            except Exception as e:  # unreadable, bad page checksum, truncated
                why = f"it does not read ({type(e).__name__})"
            if why is None:
                good.add(k)
            else:
                _say(f"{p}: {why}: recomputing chunk {k}")
                m.get("chunks", {}).pop(str(k), None)
        return good

    def write_chunk(self, index: int, table) -> str:
        """Write one chunk atomically (no fsync: --resume verifies every chunk); returns its SHA-256."""
        data = _parquet_bytes(table)
        try:
            (self.out / "chunks").mkdir(exist_ok=True)
        except OSError as e:
            raise WriteError(self.out / "chunks", e, "cannot create the folder") from None
        atomic_write(chunk_path(self.out, index), data, fsync=False)
        return _sha256(data)

    def read_chunk(self, index: int):
        import pyarrow.parquet as pq

        return pq.read_table(chunk_path(self.out, index))

    # ----------------------------------------------------------------------------------------------- products
    def finish(self, spec: SweepSpec, summary, counts: Mapping[str, int], grid: bool):
        """After the sink closed: grid.nc for grid sweeps, the manifest marked complete."""
        n = int(self.manifest["n_rows"])
        if len(summary) != n or not np.array_equal(summary.column("sample").to_numpy(), np.arange(len(summary))):
            raise RuntimeError(f"{self.out}: chunk files do not cover samples 0..{n - 1} exactly once")
        files = {"summary_parquet": "summary.parquet", "summary_csv": "summary.csv"}
        sums = self.manifest.setdefault("checksums", {})
        for name in SUMMARIES:
            sums[name] = sha256_file(self.out / name)
        self.manifest.setdefault("files", {}).update(files)
        if grid:
            self.write_grid(spec, summary)
        self.manifest["counts"] = dict(counts)
        self.manifest["status"] = "complete"
        self.write_manifest(fsync=True)

    def write_grid(self, spec: SweepSpec, summary):
        """``grid.nc``: one dimension per swept parameter (coordinates SI; a material's density and friction as
        coordinates along its dimension), every output, derivative, sample, status and reason as variables."""
        import xarray as xr

        engine = _netcdf_engine()
        if engine is None:
            return None
        dims = list(spec.swept_paths)
        shape = spec.grid_shape()
        coords: dict[str, Any] = {}
        for p in spec.parameters:
            v = p.grid_values()
            coords[p.path] = (p.path, np.asarray(v, dtype=str) if p.categorical else np.asarray(v, dtype=float))
        if MATERIAL_PATH in dims:
            for path in spec.parameter_columns:
                if path not in dims:
                    vals = [spec.materials[m][path] for m in spec.parameters[dims.index(MATERIAL_PATH)].values]
                    coords[path] = (MATERIAL_PATH, np.asarray(vals, dtype=float))
        data = {}
        for name in [c for c in summary.column_names if c not in spec.parameter_columns]:
            col = summary.column(name).to_numpy(zero_copy_only=False)
            if name in ("status", "reason"):
                col = np.asarray(col, dtype=str)
            data[name] = (dims, col.reshape(shape))
        ds = xr.Dataset(data, coords=coords)
        for c in spec.numeric_columns:
            if c in ds:
                ds[c].attrs["units"] = DIMENSIONS[field_info(c)["dim"]][1] or "1"
        for o in spec.outputs:
            ds[o].attrs["units"] = OUTPUT_UNITS[o]
        ds.attrs.update(
            {"sweep": spec.name, "model": spec.model, "spec_hash": spec.spec_hash, "producer": "pdm-sim sweep"}
        )
        self._product("grid.nc", bytes(ds.to_netcdf(engine=engine)), key="grid_netcdf")
        return self.out / "grid.nc"

    def _product(self, name: str, data: bytes | str, key: str | None = None) -> str:
        """Write one product file atomically and record its name and SHA-256 in the manifest (verified on every
        rerun and by the report). A copy (``spec.yaml``, ``reference.csv``) whose name is taken by a file the
        tool did not write -- the user's own spec in the folder given to ``--overwrite`` -- goes under
        ``NAME.pdm-sim.EXT`` instead: nothing of the user's is replaced."""
        target = name
        if name in COPIES and (self.out / name).exists() and not self._own(name):
            stem, dot, ext = name.rpartition(".")
            target = f"{stem}.pdm-sim{dot}{ext}"
            _say(f"{self.out / name}: is not pdm-sim's: the copy is written as {target}, yours is left as it is")
        sha = atomic_write(self.out / target, data, fsync=False)
        self.manifest.setdefault("files", {})[key or name.rsplit(".", 1)[0]] = target
        self.manifest.setdefault("checksums", {})[target] = sha
        return target

    def _own(self, name: str) -> bool:
        """A file of this folder is the tool's own when signed (:func:`pdm.io.files.is_signed`) or when the
        manifest records that the tool wrote a file of that name here (a copy made with ``cp -r`` loses the
        signature; a damaged product is still the tool's, to be rewritten)."""
        return is_signed(self.out / name) or name in (self.manifest.get("checksums") or {})

    def write_csv(self, name: str, df):
        """A small product table (base_sensitivity.csv, sobol.csv, ...) atomically, recorded in the manifest."""
        self._product(name, df.to_csv(index=False))

    def write_parquet(self, name: str, df):
        import pyarrow as pa

        self._product(name, _parquet_bytes(pa.Table.from_pandas(df, preserve_index=False), "zstd"))

    def write_text(self, name: str, text: str):
        self._product(name, text)

    def summary(self):
        """The finished summary as a pandas DataFrame."""
        return load_results(self.out)


def _netcdf_engine() -> str | None:
    import importlib.util

    if importlib.util.find_spec("h5netcdf") and importlib.util.find_spec("h5py"):
        return "h5netcdf"
    if importlib.util.find_spec("netCDF4"):
        return "netcdf4"
    return None


class Sink:
    """Stores finished chunks on a background thread, in the order they finish (chunk files, atomically), and
    streams them in sample order into summary.parquet / summary.csv (temporary names until :meth:`close`).
    Chunks finished by an earlier, interrupted run are read from their files when their turn comes, so an
    interrupted-and-resumed run writes exactly the bytes of an uninterrupted one."""

    def __init__(self, store: ResultsStore, spec: SweepSpec, n_chunks: int, on_disk: set[int], keep: bool, on_stored):
        self.store, self.spec, self.n_chunks, self.on_disk, self.keep = store, spec, n_chunks, set(on_disk), keep
        self.on_stored = on_stored
        self.pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="pdm-sweep-store")
        self.futures: deque = deque()
        self.pending: dict[int, Any] = {}
        self.tables: list = []
        self.next = 0
        self.rows = 0
        self.counts = dict.fromkeys(STATUS, 0)
        out = store.out
        self.tmp_pq = temp_name(out / "summary.parquet")
        self.tmp_csv = temp_name(out / "summary.csv")
        self.pq_writer = self.csv_writer = None
        self.schema = None

    def put(self, index: int, table):
        """Queue a newly computed chunk (returns at once; errors surface in a later call)."""
        while self.futures and self.futures[0].done():
            self.futures.popleft().result()
        self.futures.append(self.pool.submit(self._store, index, table))

    def _store(self, index: int, table):
        sha = self.store.write_chunk(index, table)
        self.on_stored(index, sha)
        self.pending[index] = table
        self._drain()

    def _drain(self):
        while self.next < self.n_chunks:
            if self.next in self.pending:
                t = self.pending.pop(self.next)
            elif self.next in self.on_disk:
                t = self.store.read_chunk(self.next)
            else:
                return
            self._append(t)
            self.next += 1

    def _append(self, t):
        import pyarrow.csv as pacsv
        import pyarrow.parquet as pq

        if self.schema is None:
            self.schema = t.schema.with_metadata({"pdm.spec_hash": self.spec.spec_hash, "pdm.name": self.spec.name})
            self.pq_writer = pq.ParquetWriter(
                self.tmp_pq, self.schema, compression="zstd", use_dictionary=["status", "reason", MATERIAL_PATH]
            )
            self.csv_writer = pacsv.CSVWriter(self.tmp_csv, self.schema)
            mark_temp(self.tmp_pq)
            mark_temp(self.tmp_csv)
        t = t.replace_schema_metadata(self.schema.metadata)
        sample = t.column("sample").to_numpy()
        if len(sample) and sample[0] != self.rows:
            raise RuntimeError(
                f"{self.store.out}: chunk {self.next} starts at sample {sample[0]}, expected {self.rows}"
            )
        self.rows += len(sample)
        self.pq_writer.write_table(t)
        self.csv_writer.write_table(t)
        status = t.column("status").to_numpy(zero_copy_only=False)
        for st in STATUS:
            self.counts[st] += int(np.sum(status == st))
        if self.keep:
            self.tables.append(t)

    def close(self, complete: bool):
        """Wait for the store; with ``complete``, finish and rename the summary files and return the summary
        as an Arrow table. Without (an interruption), or when anything fails (a full disk), drop the partial
        summary: its temporary files never stay behind. A failed write is a one-line :class:`WriteError`."""
        done = False
        try:
            try:
                while self.futures:
                    self.futures.popleft().result()
                if complete:
                    self.pool.submit(self._drain).result()
            finally:
                self.pool.shutdown(wait=True)
                for w in (self.pq_writer, self.csv_writer):
                    if w is not None:
                        w.close()
            if not complete:
                return None
            if self.next != self.n_chunks:
                raise RuntimeError(f"{self.store.out}: chunk {self.next} missing after the run")
            out = self.store.out
            for tmp, name in ((self.tmp_pq, "summary.parquet"), (self.tmp_csv, "summary.csv")):
                sha = sha256_file(tmp)
                signed = mark_own(tmp, sha)
                os.replace(tmp, out / name)  # atomic against kill -9, like the chunk files
                if not signed:
                    sign_beside(out / name, sha)
            done = True
        except OSError as e:  # pyarrow's writers: ENOSPC, EROFS, EACCES
            raise WriteError(self.tmp_pq.with_name("summary.parquet"), e) from None
        finally:
            if not done:
                for tmp in (self.tmp_pq, self.tmp_csv):
                    with contextlib.suppress(OSError):
                        tmp.unlink(missing_ok=True)
        if self.keep:
            import pyarrow as pa

            return pa.concat_tables(self.tables) if self.tables else None
        import pyarrow.parquet as pq

        return pq.read_table(out / "summary.parquet")


def load_results(out: str | Path):
    """``DIR/summary.parquet`` of a finished sweep as a pandas DataFrame."""
    path = Path(out) / "summary.parquet"
    if not path.is_file():
        raise ConfigError("results", str(out), "has no summary.parquet (run or --resume the sweep first)")
    return _read_table(path, "parquet")


def _read_table(path: Path, kind: str):
    """A product table of a results folder as a DataFrame; a damaged or empty one is a one-line ConfigError."""
    import pandas as pd

    try:
        return pd.read_parquet(path) if kind == "parquet" else pd.read_csv(path)
    except Exception as e:  # pyarrow / pandas raise many types for a damaged file
        raise ConfigError(
            "results", str(path), f"does not read ({type(e).__name__}): damaged? rerun the sweep with --resume"
        ) from None


def read_folder(results: str | Path) -> dict:
    """Everything a report or a comparison reads from a finished results folder, without the spec's files:
    ``manifest``, ``summary`` (DataFrame) and, where present, ``base_sensitivity``, ``sobol``/``morris``,
    ``paths`` (DataFrames), ``reference_file`` (the copied reference table's path) and ``sensitivity_complete``.
    Every file is first checked against the SHA-256 the run recorded: an edited or damaged one is a one-line
    :class:`ConfigError` with the way out (``--resume`` rebuilds it)."""
    results = Path(results)
    if not results.is_dir():
        raise ConfigError("results", str(results), "is not a folder")
    man = _read_manifest(results / MANIFEST)
    if man is None:
        raise ConfigError("results", str(results), "is not a pdm-sim results folder (no manifest.json)")
    if man.get("status") != "complete" or not (results / "summary.parquet").is_file():
        raise ConfigError("results", str(results), "holds an unfinished run: finish it with --resume before a report")
    problem = _layout_problem(man) or _finished_problem(results, man)[0]
    if problem is not None:
        raise ConfigError("results", str(results), f"{problem}: rerun its sweep with --resume to rebuild it")
    files = man.get("files") or {}
    out = {"manifest": man, "summary": _read_table(results / "summary.parquet", "parquet")}
    for name in ("base_sensitivity", "sobol", "morris"):
        if (results / f"{name}.csv").is_file():
            out[name] = _read_table(results / f"{name}.csv", "csv")
    if (results / "paths.parquet").is_file():
        out["paths"] = _read_table(results / "paths.parquet", "parquet")
    ref = results / files.get("reference", "reference.csv")
    if ref.is_file():
        out["reference_file"] = ref
    info = man.get("sensitivity_results") or {}
    out["sensitivity_complete"] = bool(info.get("complete")) or not man.get("sensitivity")
    return out

"""The results store's open folder: :class:`ResultsStore` opens a results folder for one run (new, resumed or
found complete) under its safety rules -- the folder must be new, empty or the tool's own, a lock refuses a
second writer, a different spec is refused -- and is the one writer of its files (chunks, manifest, products)."""

from __future__ import annotations

import contextlib
import json
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import NamedTuple

import numpy as np

from ...core.errors import UsageError
from ...sweep.spec import SweepSpec, jsonable
from ..files import WriteError, atomic_write, is_signed, own_temp, sha256_file
from .arrow import parquet_bytes
from .grid import grid_netcdf
from .layout import COPIES, LOCK, MANIFEST, OWN_FILES, SUMMARIES, chunk_path, now, say, sha256
from .manifest import read_manifest, spec_differences
from .readers import load_results
from .verify import chunk_problem, finished_problem, layout_problem

__all__ = ["Opened", "ResultsStore"]


def _claim(out: Path, overwrite: bool) -> tuple[dict | None, bool]:
    """Make sure ``out`` can hold a results folder: created (parents too), or empty, or holding a manifest of
    this format, or anything with ``overwrite``. Returns (its manifest or None, whether this call created it)."""
    if out.exists() and not out.is_dir():
        raise UsageError(f"--out: {str(out)!r}: exists and is not a folder")
    created = not out.exists()
    if created:
        try:
            out.mkdir(parents=True)
        except OSError as e:
            raise UsageError(f"--out: {str(out)!r}: cannot create the folder ({e.strerror})") from None
    try:
        old = read_manifest(out / MANIFEST)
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
    except BaseException:
        _remove_if_created(out, created)
        raise
    return old, created


def _take_lock(out: Path, created: bool):
    """The folder's lock (:mod:`filelock`), taken at once or refused: another process is writing."""
    from filelock import FileLock, Timeout

    lock = FileLock(str(out / LOCK), timeout=0)
    try:
        lock.acquire()
    except Timeout:
        _remove_if_created(out, created)
        raise UsageError(f"{out}: another pdm-sim process is writing to this folder (lock {LOCK})") from None
    except OSError as e:
        _remove_if_created(out, created)
        raise WriteError(out / LOCK, e, "cannot create the lock file") from None
    except BaseException:
        _remove_if_created(out, created)
        raise
    return lock


def _remove_if_created(out: Path, created: bool):
    if created:
        with contextlib.suppress(OSError):
            out.rmdir()  # made a moment ago and still empty


def _check_same_run(out: Path, old: Mapping, fresh: Mapping, resume: bool):
    """Refuse to mix results: the folder's run must be of the same spec, sample table and extra columns."""
    same = old.get("spec_hash") == fresh["spec_hash"] and old.get("table_hash") == fresh["table_hash"]
    same = same and old.get("extra") == fresh.get("extra")
    if not same:
        diffs = spec_differences(old, fresh)
        raise UsageError(
            f"{'--resume: ' if resume else ''}the spec differs from the one that started {out} "
            f"(changed: {', '.join(diffs) or 'spec hash'}); refusing to mix results: restore the spec, "
            "or choose another --out"
        )


def _continued(out: Path, old: dict, fresh: Mapping, resume: bool) -> tuple[dict, str]:
    """(manifest, state) of a folder that already holds a run of this spec: 'complete' when it is finished and
    every file checks (or only a sensitivity product is bad, with ``resume``: its stage runs again), else
    'resume' -- only with ``resume`` -- with a damaged layout reset to this spec's."""
    problem = layout_problem(old, fresh)
    if problem is None and old["status"] == "complete":
        problem, only_sensitivity = finished_problem(out, old)
        if problem is None:
            return old, "complete"
        if only_sensitivity and resume:  # only a sensitivity product is bad: its stage runs again
            say(f"{out}: {problem}: computing the sensitivity products again")
            old["sensitivity_results"] = {**(old.get("sensitivity_results") or {}), "complete": False}
            return old, "complete"
    if problem is not None:
        if not resume:
            raise UsageError(f"{out}: {problem}: pass --resume to verify every chunk and rebuild the results")
        say(f"{out}: {problem}: verifying every chunk and rebuilding the results")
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
    return old, "resume"


class Opened(NamedTuple):
    """What :meth:`ResultsStore.open` opened: the store (locked) and the run's state: 'new' (nothing done yet),
    'resume' (an interrupted run of the same spec continues) or 'complete' (nothing to compute)."""

    store: ResultsStore
    state: str


class ResultsStore:
    """An open results folder, locked for this process. Use :meth:`open`; close with :meth:`close` (or ``with``)."""

    def __init__(self, out: Path, manifest: dict, lock):
        self.out, self.manifest, self._lock = out, manifest, lock
        self._last_write = 0.0

    # ------------------------------------------------------------------------------------------------ opening
    @classmethod
    def open(cls, out: str | Path, fresh: dict, *, resume: bool = False, overwrite: bool = False) -> Opened:
        """Open ``out`` for the run described by the manifest ``fresh``. Returns ``(store, state)``
        (:class:`Opened`). Refuses (one-line :class:`UsageError`) a file, a folder that is not the tool's own and
        not empty (unless ``overwrite``), a folder another process is writing, a different spec, and an
        unfinished run without ``resume``; a folder this call created is removed again when it refuses."""
        out = Path(out)
        old, created = _claim(out, overwrite)
        lock = _take_lock(out, created)
        try:
            if old is None:
                store = cls(out, dict(fresh), lock)
                store.write_manifest(fsync=True)
                return Opened(store, "new")
            old = read_manifest(out / MANIFEST)  # re-read under the lock
            _check_same_run(out, old, fresh, resume)
            manifest, state = _continued(out, old, fresh, resume)
            return Opened(cls(out, manifest, lock), state)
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
        man = read_manifest(Path(out) / MANIFEST)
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
        self.manifest["updated"] = now()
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
        """Chunks on disk that are exactly what this run would write (:func:`~pdm.io.store.verify.chunk_problem`:
        the manifest's SHA-256, page checksums, schema, sample range, parameter values and spec hash). A chunk
        without a recorded checksum (finished in the last seconds before an interruption) is recomputed too. Each
        bad chunk is reported on stderr, dropped from the manifest and left to be recomputed."""
        m = self.manifest
        n, size = int(m["n_rows"]), int(m["chunk_size"])
        expected = ["sample", *spec.parameter_columns, *spec.outputs, *extra_names, "status", "reason"]
        good = set()
        for k in range(int(m["n_chunks"])):
            p = chunk_path(self.out, k)
            if not p.is_file():
                continue
            rows = (k * size, min((k + 1) * size, n))
            try:
                why = chunk_problem(p.read_bytes(), m.get("chunks", {}).get(str(k), {}), spec, cols, rows, expected)
            except Exception as e:  # unreadable, bad page checksum, truncated
                why = f"it does not read ({type(e).__name__})"
            if why is None:
                good.add(k)
            else:
                say(f"{p}: {why}: recomputing chunk {k}")
                m.get("chunks", {}).pop(str(k), None)
        return good

    def write_chunk(self, index: int, table) -> str:
        """Write one chunk atomically (no fsync: --resume verifies every chunk); returns its SHA-256."""
        data = parquet_bytes(table)
        try:
            (self.out / "chunks").mkdir(exist_ok=True)
        except OSError as e:
            raise WriteError(self.out / "chunks", e, "cannot create the folder") from None
        atomic_write(chunk_path(self.out, index), data, fsync=False)
        return sha256(data)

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
        """``grid.nc`` (:func:`~pdm.io.store.grid.grid_netcdf`), recorded in the manifest; None (and no file)
        without a netCDF engine."""
        data = grid_netcdf(spec, summary)
        if data is None:
            return None
        self._product("grid.nc", data, key="grid_netcdf")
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
            say(f"{self.out / name}: is not pdm-sim's: the copy is written as {target}, yours is left as it is")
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

        self._product(name, parquet_bytes(pa.Table.from_pandas(df, preserve_index=False), "zstd"))

    def write_text(self, name: str, text: str):
        self._product(name, text)

    def summary(self):
        """The finished summary as a pandas DataFrame."""
        return load_results(self.out)

"""The summary of a sweep, streamed: :class:`Sink` stores finished chunks on a background thread and appends them,
in sample order, to ``summary.parquet`` / ``summary.csv``."""

from __future__ import annotations

import contextlib
import os
from collections import deque
from concurrent.futures import ThreadPoolExecutor
from typing import TYPE_CHECKING, Any

import numpy as np

from ...core.config import MATERIAL_PATH
from ...core.metrics import STATUS
from ...sweep.spec import SweepSpec
from ..files import WriteError, mark_own, mark_temp, sha256_file, sign_beside, temp_name

if TYPE_CHECKING:
    from .folder import ResultsStore

__all__ = ["Sink"]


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

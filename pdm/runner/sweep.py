"""A sweep, chunked and resumable, in-process or on Dask: ``run_sweep(spec, out)`` in three steps, each named for
what it does --

* :func:`plan_sweep`: the spec expanded into its sample table (:mod:`pdm.sweep.expand`, or the caller's custom
  table), cut into fixed-size chunks, the work and disk it needs bounded and the fresh manifest made: nothing is
  written yet;
* :func:`run_chunks`: the folder opened through the results store (:mod:`pdm.io.store`), every chunk it does not
  already hold verified evaluated by the batch engine (:mod:`pdm.runner.chunks`) and streamed into the store;
* :func:`finish_sweep`: the summary checked to cover every sample, ``grid.nc`` for grids, the manifest marked
  complete.

A finished folder of the same spec is reported complete and returned as it is. The JAX settings are the caller's
(:func:`pdm.setup_jax`: the command line makes them; a library user calls it once); Dask workers make their own
(:mod:`pdm.runner.cluster`).
"""

from __future__ import annotations

import dataclasses
import sys
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ..core.config import MATERIAL_PATH
from ..core.errors import ConfigError, UsageError
from ..core.limits import Work, check_chunks, check_disk
from ..io import specs as _specs
from ..io.store import KEEP_IN_MEMORY_ROWS, ResultsStore, Sink, chunk_table, free_space, new_manifest
from ..sweep.expand import columns, table_hash
from ..sweep.spec import SweepSpec
from .chunks import ChunkJob, evaluate_job, local_sensitivity_for, make_job
from .cluster import Connection, Scheduler, close, connect, parse_scheduler, run_dask
from .progress import Phases, Progress
from .work import estimate_work

__all__ = ["SweepPlan", "finish_sweep", "plan_sweep", "run_chunks", "run_sweep"]


def _announce(name: str, work: Work, n_chunks: int, disk: int):
    """One line on stderr before a sweep that takes a while: rows, chunks, the estimated time and disk."""
    if work.seconds > 10 or disk > 1 << 30:
        print(
            f"pdm-sim: {name}: {work.rows:,d} combinations in {n_chunks:,d} chunks: at least ~{work.seconds:,.0f} s "
            f"of model time on 2 cores, ~{disk / 2**30:.1f} GiB of results (estimates)",
            file=sys.stderr,
            flush=True,
        )


@dataclasses.dataclass(frozen=True)
class SweepPlan:
    """Everything a sweep will do, decided before anything is written (:func:`plan_sweep`).

    ``cols``: the sample table, parameter path -> (n,) array (SI; ``object.material`` as names); ``numeric`` the
    same without the material column, as floats (what the chunks carry); ``n`` rows in ``n_chunks`` chunks of
    ``size`` rows; ``extra`` / ``extra_names`` the extra columns (derivatives) computed beside each chunk;
    ``custom`` whether the table is the caller's; ``work`` the estimated model time, ``disk`` the estimated bytes
    of results; ``manifest`` the manifest of a new run of this plan (the store compares it with a folder's)."""

    spec: SweepSpec
    out: Path
    scheduler: Scheduler | None
    cols: dict[str, np.ndarray]
    numeric: dict[str, np.ndarray]
    n: int
    size: int
    n_chunks: int
    extra: Any
    extra_names: tuple[str, ...]
    custom: bool
    work: Work
    disk: int
    manifest: dict

    def rows_of(self, index: int) -> tuple[int, int]:
        """Sample range [start, stop) of chunk ``index``."""
        return index * self.size, min((index + 1) * self.size, self.n)

    def job(self, index: int) -> ChunkJob:
        return make_job(self.spec, self.numeric, index, self.size, self.n, self.extra, self.extra_names)


def _extra_identity(extra, extra_names: tuple[str, ...]) -> dict | None:
    """What ``--resume`` checks of the extra columns: the function's identity and the column names."""
    if extra is None:
        return None
    function = repr(extra) if dataclasses.is_dataclass(extra) else f"{extra.__module__}.{extra.__qualname__}"
    return {"function": function, "columns": list(extra_names)}


def _sample_table(spec: SweepSpec, table) -> tuple[dict[str, np.ndarray], int]:
    """(parameter path -> column, number of rows): the spec's expansion, or the caller's custom ``table``."""
    if table is None:
        if "tolerances" in (spec.doc or {}):
            raise UsageError(
                f"{spec.name}: is a tolerance spec: run it with pdm-sim tolerance (its table is not a sweep's)"
            )
        return columns(spec), spec.n_rows
    missing = [c for c in spec.numeric_columns if c not in table]
    if missing:
        raise ConfigError("table", missing[0], "is a parameter column of the spec missing from the table")
    cols = {c: np.asarray(table[c], dtype=object if c == MATERIAL_PATH else float) for c in spec.parameter_columns}
    return cols, len(table)


def plan_sweep(spec, out=None, scheduler=None, overrides=None, table=None, extra=None, extra_names=None) -> SweepPlan:
    """The :class:`SweepPlan` of :func:`run_sweep`'s arguments: every check that needs no folder (the spec, the
    scheduler, the extra columns, the table, the work and the disk) is made here, so a refused sweep writes
    nothing."""
    if not isinstance(spec, SweepSpec):
        spec = _specs.load_spec(spec, overrides)
    elif overrides:
        raise ValueError("overrides apply to a spec path; pass load_spec(path, overrides) instead")
    sched = parse_scheduler(scheduler)
    out = Path(out) if out is not None else Path("results") / spec.name
    if extra is None:
        extra = local_sensitivity_for(spec)
        extra_names = extra.names if extra is not None else ()
    elif extra_names is None:
        raise ValueError("extra and extra_names go together")
    extra_names = tuple(extra_names or ())
    taken = {"sample", "status", "reason", *spec.parameter_columns, *spec.outputs}
    if len(set(extra_names)) != len(extra_names) or taken & set(extra_names):
        raise ValueError(f"extra_names must be distinct and new columns, got {extra_names}")
    extra_id = _extra_identity(extra, extra_names)
    custom = table is not None
    cols, n = _sample_table(spec, table)
    numeric = {c: np.asarray(v, dtype=float) for c, v in cols.items() if c != MATERIAL_PATH}
    size = max(1, min(spec.chunk_size, n))
    n_chunks = check_chunks(n, size)
    work = estimate_work(spec.base, spec.model, n, numeric)
    disk = check_disk(n, len(spec.parameter_columns) + len(spec.outputs) + len(extra_names) + 3, free_space(out), out)
    fresh = new_manifest(spec, n, size, n_chunks, table_hash(cols), custom, extra_id)
    return SweepPlan(spec, out, sched, cols, numeric, n, size, n_chunks, extra, extra_names, custom, work, disk, fresh)


def run_sweep(
    spec,
    out: str | Path | None = None,
    resume: bool = False,
    scheduler: str | None = None,
    overrides=None,
    progress: bool | None = None,
    table=None,
    extra=None,
    extra_names=None,
    overwrite: bool = False,
):
    """Run a sweep: ``spec`` a YAML path or a :class:`~pdm.sweep.spec.SweepSpec`; ``out`` the results folder
    (default ``results/<name>``); ``resume`` continues an interrupted run of the same spec (a changed spec is
    refused; a finished one is reported complete and returned as it is); ``scheduler`` a Dask scheduler address,
    ``"local:N"`` or a ``distributed.Client`` (left open); ``overrides`` as ``--set``; ``table`` a custom sample
    table (DataFrame with the spec's parameter columns, e.g. a SALib design; rows kept in order); ``overwrite``
    writes into a non-empty folder that is not a results folder (replacing files of the same names only).

    Derivative columns: when the spec asks for ``sensitivity: {local: true}`` they are computed chunk by chunk
    (:class:`~pdm.runner.chunks.LocalSensitivity`). ``extra``, ``extra_names``: other columns computed the same
    way: ``extra(params, in_axes, model)`` gets a chunk's batch (padded) and returns name -> (size,) array; it
    must be picklable (Dask), and its identity and column names are part of what ``--resume`` checks.

    JAX runs with the caller's settings: call :func:`pdm.setup_jax` once first (float64, the compilation cache).

    Returns the summary as a pandas DataFrame (the content of ``DIR/summary.parquet``); the run's state
    ('new', 'resume', 'complete') is in its ``attrs["pdm_state"]``."""
    t_setup = time.perf_counter()
    plan = plan_sweep(spec, out, scheduler, overrides, table, extra, extra_names)
    # Reach the cluster before anything is written: a scheduler that cannot be reached leaves no folder behind.
    conn = connect(plan.scheduler) if plan.scheduler is not None else None
    try:
        store, state = ResultsStore.open(plan.out, plan.manifest, resume=resume, overwrite=overwrite)
    except BaseException:
        close(conn)
        raise
    with store:
        if state == "complete":
            close(conn)
            return _with_state(store.summary(), state)
        summary, counts = run_chunks(plan, store, state, conn, progress, t_setup)
        return _with_state(finish_sweep(plan, store, summary, counts), state)


def _with_state(df, state: str):
    df.attrs["pdm_state"] = state
    return df


def run_chunks(plan: SweepPlan, store: ResultsStore, state: str, conn: Connection | None, progress, t_setup: float):
    """Evaluate every chunk the folder does not already hold (verified, on resume) and stream each into the store
    (:class:`~pdm.io.store.Sink`), in-process or on Dask (``conn``, closed here). Returns the summary (an Arrow
    table) and the status counts; an interruption leaves the manifest recording the chunks done."""
    spec, n, size = plan.spec, plan.n, plan.size
    store.remove_leftovers()
    _write_copies(store, spec)
    done = store.verified_chunks(spec, plan.cols, plan.extra_names) if state == "resume" else set()
    todo = [k for k in range(plan.n_chunks) if k not in done]
    _announce(
        spec.name, plan.work._replace(seconds=plan.work.seconds * len(todo) / plan.n_chunks), len(todo), plan.disk
    )
    bar = Progress(n, spec.name, sum(stop - start for start, stop in map(plan.rows_of, done)), progress)
    t_start: dict[int, float] = {}

    def stored(index: int, sha: str):
        entry = {"status": "done", "rows": list(plan.rows_of(index)), "sha256": sha}
        entry["seconds"] = round(time.monotonic() - t_start.get(index, time.monotonic()), 4)
        store.record_chunk(index, entry)

    sink = Sink(store, spec, plan.n_chunks, done, keep=n <= KEEP_IN_MEMORY_ROWS, on_stored=stored)

    def on_done(job: ChunkJob, res):
        sink.put(job.index, chunk_table(spec, plan.cols, job.start, job.stop, res))
        bar.update(job.stop - job.start)

    def jobs():
        for k in todo:
            t_start[k] = time.monotonic()
            yield plan.job(k)

    t_chunks = time.perf_counter()
    complete = False
    try:
        if conn is None:
            first = f"{spec.name}: compiling the {spec.model} model for {size:,} rows (first chunk)"
            _run_in_process(jobs(), on_done, first, progress)
        else:
            run_dask(conn.client, jobs(), on_done)
        complete = True
    finally:
        close(conn)
        bar.close()
        t_end = time.perf_counter()
        summary = sink.close(complete)
        store.manifest["timing"] = {
            "setup_s": round(t_chunks - t_setup, 4),
            "chunks_s": round(t_end - t_chunks, 4),
            "store_tail_s": round(time.perf_counter() - t_end, 4),
        }
        if not complete:
            store.write_manifest()
    return summary, sink.counts


def _run_in_process(jobs, on_done, first_phase: str, progress):
    """The chunks one after another in this process: one in flight while the previous one is stored (the
    engine dispatches asynchronously); the first one traces and compiles the kernel (or loads it from the cache),
    a phase of its own."""
    with Phases(progress) as phase:
        for k, job in enumerate(jobs):
            if k == 0:
                phase(first_phase)
            res = evaluate_job(job)
            phase.end()
            on_done(job, res)


def finish_sweep(plan: SweepPlan, store: ResultsStore, summary, counts: Mapping[str, int]):
    """The finished folder: the summary checked to cover every sample, ``grid.nc`` for a grid of the spec's own
    table, the counts, the manifest marked complete. Returns the summary as a pandas DataFrame."""
    store.finish(plan.spec, summary, counts, grid=(plan.spec.method == "grid" and not plan.custom))
    return summary.to_pandas()


def _write_copies(store: ResultsStore, spec: SweepSpec):
    """The spec as run and the paper's reference table, copied into the results (the report reads these)."""
    import yaml

    store.write_text(
        "spec.yaml",
        "# the spec as run (with --set applied), written by pdm-sim\n" + yaml.safe_dump(spec.doc, sort_keys=False),
    )
    if spec.reference is not None and spec.reference.is_file():
        store.write_text("reference.csv", spec.reference.read_text())

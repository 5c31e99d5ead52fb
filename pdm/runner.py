"""Chunked, resumable execution of a sweep (in-process or on Dask), its sensitivity stage, and progress.

``run_sweep(spec, out)``: the spec is expanded into its sample table (:mod:`pdm.sweep.expand`), cut into
fixed-size chunks, each evaluated by the batch engine (:func:`pdm.models.batch.evaluate`, plus derivative columns
when the spec asks for local sensitivity: :func:`pdm.models.batch.jacobian`) and handed to the results store
(:mod:`pdm.io.store`), which writes it atomically and streams the summary. A chunk that raises is evaluated row by
row, so only the rows that fail become 'failed' rows: nothing in a sweep is an exception.

``run_sensitivity_stage(store, spec)``: after the sweep, the global indices (SALib), the base-point derivatives
and a few chosen paths, written by the store. Progress goes to stderr: a tqdm bar on a terminal, one line per
phase in a log.

Dask: ``scheduler`` a scheduler address, ``"local:N"`` (a LocalCluster of N spawned single-threaded workers:
never forked, JAX is imported here) or a ``distributed.Client``. Each worker makes the JAX settings once
(:func:`pdm.setup_jax`, with the driver's compilation cache).

One module (~600 lines): execution of a sweep (chunks, Dask, progress), of its sensitivity stage and of one run
share the job type and the store protocol; splitting them would spread one control flow over files.
"""

from __future__ import annotations

import dataclasses
import functools
import os
import sys
import time
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any, NamedTuple

import jax
import numpy as np

from .analysis import sensitivity as _sens
from .core import registry as _registry
from .core.config import MATERIAL_PATH, resolved_inputs
from .core.errors import ConfigError, UsageError
from .core.flags import Flag, Status
from .core.geometry import paper_geometry, tilted_geometry
from .core.jaxsetup import default_cache_dir, setup_jax
from .core.jsonsafe import json_number
from .core.limits import Work, check_chunks, check_disk, check_work, steps_per_row
from .core.metrics import DIFFERENTIABLE_OUTPUTS, METRIC_NAMES, describe_flags
from .core.params import Params, batch, replace
from .core.params import get as get_path
from .inverse.fit import fit
from .io import specs as _specs
from .io.store import KEEP_IN_MEMORY_ROWS, ResultsStore, Sink, chunk_table, free_space, new_manifest
from .models import batch as _batch
from .sweep.expand import columns, table_hash
from .sweep.spec import SweepSpec, check_sensitivity_design

__all__ = [
    "LocalSensitivity",
    "Phases",
    "Progress",
    "SensitivityRun",
    "fit_spec",
    "run_one",
    "run_sensitivity",
    "run_sensitivity_stage",
    "run_sweep",
    "sensitivity_run",
]


class Progress:
    """Progress of one phase on stderr: a tqdm bar on a terminal; in a log (not a TTY) one line when the phase
    starts and one when it ends, never carriage-return bars. ``enabled=False`` silences it."""

    def __init__(self, total: int, desc: str, initial: int = 0, enabled: bool | None = None, unit: str = "comb"):
        from tqdm.auto import tqdm

        self.desc, self.total, self.t0 = desc, total, time.perf_counter()
        self.enabled = enabled is not False
        self.tty = self.enabled and sys.stderr.isatty()
        self.bar = None
        if self.tty:
            self.bar = tqdm(
                total=total,
                initial=initial,
                desc=desc,
                unit=unit,
                unit_scale=total >= 10_000,
                file=sys.stderr,
                dynamic_ncols=True,
                smoothing=0.1,
            )
        elif self.enabled:
            print(f"{desc}: {total:,d} {unit} ...", file=sys.stderr, flush=True)

    def update(self, k: int):
        if self.bar is not None:
            self.bar.update(k)

    def close(self):
        if self.bar is not None:
            self.bar.close()
        elif self.enabled:
            print(f"{self.desc}: done in {time.perf_counter() - self.t0:.1f} s", file=sys.stderr, flush=True)


class Phases:
    """Phases of unknown length on stderr, for the commands without a row count to show (run, fit, design,
    compare, a sweep's first chunk while it compiles): ``phases("compiling the rolling model for 1 row")`` starts
    one (ending the previous one). A phase that ends within ``after`` seconds prints nothing; a longer one prints
    ``pdm-sim: <desc> ...`` when it passes that mark and ``pdm-sim: <desc>: done in 5.2 s`` when it ends -- so a
    user knows it is not hung, and a fast answer stays quiet. ``enabled=False`` silences it. Use as a context
    manager (the last phase ends on exit)."""

    def __init__(self, enabled: bool | None = None, after: float = 2.0):
        import threading

        self.enabled, self.after = enabled is not False, after
        self._lock = threading.Lock()
        self._timer = None
        self._desc, self._t0, self._shown = None, 0.0, False

    def _say(self, text: str):
        from tqdm.auto import tqdm

        tqdm.write(f"pdm-sim: {text}", file=sys.stderr)  # above a running bar, if there is one
        sys.stderr.flush()

    def _announce(self, desc: str):
        with self._lock:
            if self._desc == desc and not self._shown:
                self._shown = True
                self._say(f"{desc} ...")

    def end(self):
        with self._lock:
            if self._timer is not None:
                self._timer.cancel()
            if self._shown:
                self._say(f"{self._desc}: done in {time.perf_counter() - self._t0:.1f} s")
            self._desc, self._timer, self._shown = None, None, False

    def __call__(self, desc: str):
        import threading

        self.end()
        if not self.enabled:
            return
        with self._lock:
            self._desc, self._t0 = desc, time.perf_counter()
            self._timer = threading.Timer(self.after, self._announce, args=(desc,))
            self._timer.daemon = True
            self._timer.start()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.end()


@dataclasses.dataclass(frozen=True)
class LocalSensitivity:
    """Derivative columns of a sweep, computed chunk by chunk beside the model (picklable for Dask):
    ``grad.<output>.<param>`` and ``elasticity.<output>.<param>`` by the batch engine's forward mode."""

    outputs: tuple[str, ...]
    wrt: tuple[str, ...]

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(f"{k}.{o}.{w}" for k in ("grad", "elasticity") for o in self.outputs for w in self.wrt)

    def __call__(self, params, in_axes, model: str) -> dict[str, np.ndarray]:
        res = _batch.jacobian(params, in_axes, model, self.outputs, self.wrt)
        return _sens.derivative_columns(res)


def local_sensitivity_for(spec: SweepSpec) -> LocalSensitivity | None:
    """What the spec's ``sensitivity: {local: true}`` asks for (None when it does not)."""
    sens = dict(spec.sensitivity or {})
    if not sens.get("local"):
        return None
    outputs = tuple(sens.get("outputs") or [o for o in spec.outputs if o in DIFFERENTIABLE_OUTPUTS])
    wrt = tuple(sens.get("with_respect_to") or [c for c in spec.numeric_columns if c in spec.swept_paths])
    if not outputs or not wrt:
        return None
    return LocalSensitivity(outputs, wrt)


# ----------------------------------------------------------------------------------------------- chunk evaluation
@dataclasses.dataclass
class _ChunkJob:
    """One chunk: rows [start, stop) of the sample table, padded to ``size`` rows. Picklable (Dask)."""

    index: int
    start: int
    stop: int
    size: int
    model: str
    base: Params
    columns: dict[str, np.ndarray]
    extra: Any = None  # f(params, in_axes, model) -> {name: (size,) array}, see run_sweep(extra=...)
    extra_names: tuple[str, ...] = ()


def _make_job(spec: SweepSpec, numeric: Mapping[str, np.ndarray], index: int, size: int, n: int, extra, names):
    """Rows [start, stop) of the sample table, padded to ``size`` by repeating the last row: every chunk has one
    shape, so one compiled function serves them all."""
    start, stop = index * size, min((index + 1) * size, n)
    cols = {}
    for c, a in numeric.items():
        part = a[start:stop]
        if stop - start < size:
            part = np.concatenate([part, np.full(size - (stop - start), part[-1])])
        cols[c] = part
    if not cols:
        cols = {"platform.slope": np.full(size, float(spec.base.platform.slope))}
    return _ChunkJob(index, start, stop, size, spec.model, spec.base, cols, extra, tuple(names))


def _evaluate(job: _ChunkJob):
    n = job.stop - job.start
    b, ax = batch(job.base, job.columns)
    res = {k: np.asarray(v)[:n] for k, v in _batch.evaluate(b, ax, job.model)._asdict().items()}
    res["error"] = None
    if job.extra is not None:
        res["extra"] = _extra_columns(job, b, ax)
    return res


def _extra_columns(job: _ChunkJob, b, ax) -> dict[str, np.ndarray]:
    """The caller's extra columns for a chunk (NaN where the function fails: never a crash)."""
    n = job.stop - job.start
    try:
        d = job.extra(b, ax, job.model)
        return {k: np.asarray(d[k], dtype=float).reshape(-1)[:n] for k in job.extra_names}
    except Exception:
        return {k: np.full(n, np.nan) for k in job.extra_names}


def _rows_failed(job: _ChunkJob, messages) -> dict:
    n = job.stop - job.start
    res = {k: np.full(n, np.nan) for k in METRIC_NAMES}
    res["slips"] = np.zeros(n, bool)
    res["window_limited"] = np.zeros(n, bool)
    res["status"] = np.full(n, Status.FAILED, np.int32)
    res["flags"] = np.full(n, Flag.NON_FINITE, np.int32)
    res["error"] = np.broadcast_to(np.asarray(messages, dtype=object), (n,)).copy()
    res["extra"] = {k: np.full(n, np.nan) for k in job.extra_names}
    return res


def _evaluate_job(job: _ChunkJob) -> dict[str, np.ndarray]:
    """Evaluate one chunk; on an exception, the rows one at a time, so that only the rows that fail are marked
    failed (what a Dask worker runs, too)."""
    try:
        return _evaluate(job)
    except Exception:
        pass
    res = _rows_failed(job, None)
    for i in range(job.stop - job.start):
        one = dataclasses.replace(
            job,
            start=job.start + i,
            stop=job.start + i + 1,
            size=1,
            columns={c: a[i : i + 1] for c, a in job.columns.items()},
        )
        try:
            r = _evaluate(one)
        except Exception as e:
            res["error"][i] = f"evaluation failed: {_one_line(e)}"
            continue
        for k in METRIC_NAMES:
            res[k][i] = r[k][0]
        res["error"][i] = None
        for k, v in (r.get("extra") or {}).items():
            res["extra"][k][i] = v[0]
    if not job.extra_names:
        res.pop("extra")
    return res


_WORKER_READY = False


def _worker_evaluate(job: _ChunkJob) -> dict[str, np.ndarray]:
    """Dask task: the JAX settings once per worker process (float64, the shared compilation cache), then the chunk."""
    global _WORKER_READY
    if not _WORKER_READY:
        setup_jax()
        _WORKER_READY = True
    if _registry.get(job.model).has(_registry.Capability.BATCHED) and int(getattr(job.base.twin, "threads", 1)) == 0:
        # The native twin would start one thread per core in every worker: use the worker's own thread count.
        try:
            from distributed import get_worker

            n = int(get_worker().state.nthreads)
        except Exception:
            n = 1
        job = dataclasses.replace(job, base=replace(job.base, {"twin.threads": max(1, n)}))
    return _evaluate_job(job)


def _worker_env() -> dict[str, str]:
    """Environment of LocalCluster workers: the driver's JAX cache (shared), one thread each."""
    xla = os.environ.get("XLA_FLAGS", "")
    if "intra_op_parallelism_threads" not in xla:
        xla = f"{xla} --xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads=1".strip()
    env = {
        "PDM_JAX_CACHE": default_cache_dir(),
        "XLA_FLAGS": xla,
        "OMP_NUM_THREADS": "1",
        "MKL_NUM_THREADS": "1",
        "OPENBLAS_NUM_THREADS": "1",
    }
    for k in ("JAX_PLATFORMS", "PYTHONPATH"):
        if k in os.environ:
            env[k] = os.environ[k]
    return env


def _one_line(e: BaseException) -> str:
    msg = str(e).strip().splitlines()
    return f"{type(e).__name__}: {msg[0] if msg else ''}".strip().rstrip(":")[:300]


# ---------------------------------------------------------------------------------------------------------- runner
def _progress(total: int, initial: int, name: str, enabled):
    from tqdm.auto import tqdm

    return tqdm(
        total=total,
        initial=initial,
        desc=name,
        unit="comb",
        unit_scale=total >= 10_000,
        smoothing=0.1,
        file=sys.stderr,
        disable=(not enabled) if enabled is not None else None,
        dynamic_ncols=True,
    )


def _parse_scheduler(scheduler: str | None):
    if scheduler is None:
        return None
    if hasattr(scheduler, "submit") and hasattr(scheduler, "scheduler_info"):  # a distributed.Client of the caller's
        return ("client", scheduler)
    s = str(scheduler).strip()
    if s.startswith("local:"):
        n = s.split(":", 1)[1]
        if not n.isdigit() or int(n) < 1:
            raise UsageError(f"--scheduler: {scheduler!r}: local:N needs a worker count N >= 1 (e.g. local:2)")
        return ("local", int(n))
    if not s or " " in s:
        raise UsageError(f"--scheduler: {scheduler!r}: must be a scheduler address (tcp://host:8786) or local:N")
    return ("address", s if "://" in s else f"tcp://{s}")


def _connect(scheduler):
    """(client, cluster or None) for ``("local", N)`` or ``("address", ADDRESS)``."""
    import logging

    import dask
    from distributed import Client, LocalCluster

    kind, arg = scheduler
    if kind == "client":
        return arg, "caller's"
    if kind == "local":
        # Spawned (never forked: JAX is imported here), one thread per worker process, shared compile cache.
        with dask.config.set({"distributed.worker.multiprocessing-method": "spawn"}):
            cluster = LocalCluster(
                n_workers=arg,
                threads_per_worker=1,
                processes=True,
                dashboard_address=None,
                env=_worker_env(),
                silence_logs=logging.ERROR,
            )
        return Client(cluster), cluster
    try:
        return Client(arg, timeout="20s"), None
    except OSError as e:
        raise UsageError(f"--scheduler: {arg!r}: cannot reach the Dask scheduler ({_one_line(e)})") from None


def _run_dask(client, jobs: Iterable[_ChunkJob], on_done):
    from distributed import as_completed

    n_workers = max(1, len(client.scheduler_info().get("workers", {})))
    window = 2 * n_workers
    it = iter(jobs)
    pending: dict[str, _ChunkJob] = {}
    ac = as_completed()

    def submit(job):
        f = client.submit(
            _worker_evaluate, job, key=f"pdm-chunk-{job.index}-{os.urandom(4).hex()}", retries=1, pure=False
        )
        pending[f.key] = job
        ac.add(f)

    for job in it:
        submit(job)
        if len(pending) >= window:
            break
    for f in ac:
        job = pending.pop(f.key)
        try:
            res = f.result()
        except Exception as e:  # a worker died twice on this chunk: its rows become 'failed' rows
            res = _rows_failed(job, f"worker failed: {_one_line(e)}")
        f.release()
        on_done(job, res)
        nxt = next(it, None)
        if nxt is not None:
            submit(nxt)


def _close(conn):
    if conn is not None and conn[1] != "caller's":
        client, cluster = conn
        client.close()
        if cluster is not None:
            cluster.close()


def estimate_work(p: Params, model: str, rows: int, cols: Mapping[str, np.ndarray] | None = None) -> Work:
    """The work of ``rows`` rows of ``model`` at ``p`` (:mod:`pdm.core.limits`; swept durations and time steps
    at their extremes), refused beyond the limit with the setting that lifts it."""
    sim = p.simulation
    duration, dt = float(sim.duration), float(p.twin.timestep)
    if cols is not None and len(cols.get("simulation.duration", ())):
        duration = max(duration, float(np.max(cols["simulation.duration"])))
    if cols is not None and len(cols.get("twin.timestep", ())):
        dt = min(dt, float(np.min(cols["twin.timestep"])))
    per_row = steps_per_row(model, int(sim.n_frames), duration, int(p.penalty.substeps), dt)
    field, value = {
        _registry.Stepping.TIMESTEP: ("twin.timestep", f"{dt:g} s over {duration:g} s"),
        _registry.Stepping.SUBSTEPS: (
            "penalty.substeps",
            f"{int(p.penalty.substeps)} x {int(sim.n_frames) - 1} frames",
        ),
    }.get(_registry.get(model).stepping, ("simulation.n_frames", int(sim.n_frames)))
    return check_work(field, value, model, rows, per_row)


def _announce(name: str, work: Work, n_chunks: int, disk: int):
    """One line on stderr before a sweep that takes a while: rows, chunks, the estimated time and disk."""
    if work.seconds > 10 or disk > 1 << 30:
        print(
            f"pdm-sim: {name}: {work.rows:,d} combinations in {n_chunks:,d} chunks: at least ~{work.seconds:,.0f} s "
            f"of model time on 2 cores, ~{disk / 2**30:.1f} GiB of results (estimates)",
            file=sys.stderr,
            flush=True,
        )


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
    (:class:`LocalSensitivity`). ``extra``, ``extra_names``: other columns computed the same way:
    ``extra(params, in_axes, model)`` gets a chunk's batch (padded) and returns name -> (size,) array; it must be
    picklable (Dask), and its identity and column names are part of what ``--resume`` checks.

    Returns the summary as a pandas DataFrame (the content of ``DIR/summary.parquet``); the run's state
    ('new', 'resume', 'complete') is in its ``attrs["pdm_state"]``."""
    t_setup = time.perf_counter()
    if not isinstance(spec, SweepSpec):
        spec = _specs.load_spec(spec, overrides)
    elif overrides:
        raise ValueError("overrides apply to a spec path; pass load_spec(path, overrides) instead")
    sched = _parse_scheduler(scheduler)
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
    extra_id = (
        None
        if extra is None
        else {
            "function": repr(extra) if dataclasses.is_dataclass(extra) else f"{extra.__module__}.{extra.__qualname__}",
            "columns": list(extra_names),
        }
    )
    custom = table is not None
    if not custom and "tolerances" in (spec.doc or {}):
        raise UsageError(
            f"{spec.name}: is a tolerance spec: run it with pdm-sim tolerance (its table is not a sweep's)"
        )
    if custom:
        missing = [c for c in spec.numeric_columns if c not in table]
        if missing:
            raise ConfigError("table", missing[0], "is a parameter column of the spec missing from the table")
        cols = {c: np.asarray(table[c], dtype=object if c == MATERIAL_PATH else float) for c in spec.parameter_columns}
        n = len(table)
    else:
        cols = columns(spec)
        n = spec.n_rows
    numeric = {c: np.asarray(v, dtype=float) for c, v in cols.items() if c != MATERIAL_PATH}
    size = max(1, min(spec.chunk_size, n))
    n_chunks = check_chunks(n, size)
    work = estimate_work(spec.base, spec.model, n, numeric)
    disk = check_disk(n, len(spec.parameter_columns) + len(spec.outputs) + len(extra_names) + 3, free_space(out), out)
    fresh = new_manifest(spec, n, size, n_chunks, table_hash(cols), custom, extra_id)
    # Reach the cluster before anything is written: a scheduler that cannot be reached leaves no folder behind.
    conn = _connect(sched) if sched is not None else None
    try:
        store, state = ResultsStore.open(out, fresh, resume=resume, overwrite=overwrite)
    except BaseException:
        _close(conn)
        raise
    with store:
        if state == "complete":
            _close(conn)
            df = store.summary()
            df.attrs["pdm_state"] = state
            return df
        store.remove_leftovers()
        _write_copies(store, spec)
        setup_jax()
        done = store.verified_chunks(spec, cols, extra_names) if state == "resume" else set()
        todo = [k for k in range(n_chunks) if k not in done]
        _announce(spec.name, work._replace(seconds=work.seconds * len(todo) / n_chunks), len(todo), disk)
        done_rows = sum(min((k + 1) * size, n) - k * size for k in done)
        bar = Progress(n, spec.name, done_rows, progress)
        t_start: dict[int, float] = {}

        def stored(index: int, sha: str):
            start, stop = index * size, min((index + 1) * size, n)
            entry = {"status": "done", "rows": [start, stop], "sha256": sha}
            entry["seconds"] = round(time.monotonic() - t_start.get(index, time.monotonic()), 4)
            store.record_chunk(index, entry)

        sink = Sink(store, spec, n_chunks, done, keep=n <= KEEP_IN_MEMORY_ROWS, on_stored=stored)

        def on_done(job: _ChunkJob, res):
            sink.put(job.index, chunk_table(spec, cols, job.start, job.stop, res))
            bar.update(job.stop - job.start)

        def jobs():
            for k in todo:
                t_start[k] = time.monotonic()
                yield _make_job(spec, numeric, k, size, n, extra, extra_names)

        t_chunks = time.perf_counter()
        complete = False
        try:
            if sched is None:
                # One chunk in flight while the previous one is stored (the engine dispatches asynchronously).
                with Phases(progress) as phase:
                    for k, job in enumerate(jobs()):
                        if k == 0:  # the first chunk traces and compiles (or loads from the cache) the kernel
                            phase(f"{spec.name}: compiling the {spec.model} model for {size:,} rows (first chunk)")
                        res = _evaluate_job(job)
                        phase.end()
                        on_done(job, res)
            else:
                _run_dask(conn[0], jobs(), on_done)
            complete = True
        finally:
            _close(conn)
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
        store.finish(spec, summary, sink.counts, grid=(spec.method == "grid" and not custom))
        df = summary.to_pandas()
        df.attrs["pdm_state"] = state
        return df


def _write_copies(store: ResultsStore, spec: SweepSpec):
    """The spec as run and the paper's reference table, copied into the results (the report reads these)."""
    import yaml

    store.write_text(
        "spec.yaml",
        "# the spec as run (with --set applied), written by pdm-sim\n" + yaml.safe_dump(spec.doc, sort_keys=False),
    )
    if spec.reference is not None and spec.reference.is_file():
        store.write_text("reference.csv", spec.reference.read_text())


# ------------------------------------------------------------------------------------------ sensitivity stage
def run_sensitivity_stage(store: ResultsStore, spec: SweepSpec, df, progress: bool | None = None):
    """The sensitivity products of a finished sweep (see :mod:`pdm.analysis.sensitivity`), written by the store:
    ``base_sensitivity.csv`` (every output's derivative, elasticity and range-normalised effect w.r.t. every
    continuous parameter at the base point), ``sobol.csv``/``morris.csv`` when asked for, ``paths.parquet`` (the
    path of a few chosen combinations). Skipped when the manifest says they are complete."""
    info = store.manifest.get("sensitivity_results") or {}
    if info.get("complete"):
        return info
    sens = dict(spec.sensitivity or {"local": True})
    t0 = time.perf_counter()
    outputs = tuple(sens.get("outputs") or [o for o in spec.outputs if o in DIFFERENTIABLE_OUTPUTS])
    local = local_sensitivity_for(spec)
    info = {"local": local is not None, "global": None, "outputs": list(outputs)}
    if local is not None:
        info["with_respect_to"] = list(local.wrt)
    bar = Progress(1, "base-point sensitivity", enabled=progress, unit="point")
    store.write_csv("base_sensitivity.csv", _sens.base_point_sensitivity(spec))
    bar.update(1)
    bar.close()
    method = sens.get("global")
    if method:
        n_runs = _sens.global_design_size(spec, method)
        bar = Progress(n_runs, f"global sensitivity ({method})", enabled=progress, unit="run")
        method, rows = _sens.global_indices(spec, method=method, outputs=outputs, progress=bar.update)
        bar.close()
        store.write_csv(f"{method}.csv", rows)
        info["global"] = method
    samples = _sens.choose_paths(df)
    if samples:
        store.write_parquet("paths.parquet", _sens.path_table(spec, df, samples))
    info["seconds"] = round(time.perf_counter() - t0, 3)
    info["complete"] = True
    store.manifest["sensitivity_results"] = info
    store.write_manifest(fsync=True)
    return info


class SensitivityRun(NamedTuple):
    """What :func:`sensitivity_run` did: the results folder, and whether it was complete before (nothing was
    recomputed: the sweep and its sensitivity stage were both finished)."""

    out: Path
    already_complete: bool


def sensitivity_run(
    spec_path,
    out=None,
    overrides=None,
    resume: bool = False,
    scheduler=None,
    progress: bool | None = None,
    overwrite: bool = False,
) -> SensitivityRun:
    """Run (or resume, or find complete) the sweep of ``spec_path`` with its derivative columns, then its
    sensitivity stage."""
    spec = spec_path if isinstance(spec_path, SweepSpec) else _specs.load_spec(spec_path, overrides)
    if not spec.sensitivity:
        spec = dataclasses.replace(spec, sensitivity={"local": True})
        check_sensitivity_design(spec.sensitivity, spec.parameters, spec.outputs)
    out = Path(out) if out else Path("results") / spec.name
    df = run_sweep(spec, out=out, resume=resume, scheduler=scheduler, progress=progress, overwrite=overwrite)
    with ResultsStore.reopen(out) as store:
        stage_done = bool((store.manifest.get("sensitivity_results") or {}).get("complete"))
        run_sensitivity_stage(store, spec, df, progress)
    return SensitivityRun(out, df.attrs.get("pdm_state") == "complete" and stage_done)


def run_sensitivity(
    spec_path,
    out=None,
    overrides=None,
    resume: bool = False,
    scheduler=None,
    progress: bool | None = None,
    overwrite: bool = False,
) -> Path:
    """Run (or resume, or find complete) the sweep of ``spec_path`` with its derivative columns, then its
    sensitivity stage; returns the results folder (:func:`sensitivity_run` also says whether it was complete)."""
    return sensitivity_run(spec_path, out, overrides, resume, scheduler, progress, overwrite).out


# ------------------------------------------------------------------------------------------------- one run
@functools.partial(jax.jit, static_argnames=("paper",))
def _mass_inertia(obj, paper: bool):
    """(M, 3x3 inertia about the CoG) of the paper's or the tilted geometry: one compiled call (op by op, the
    geometry's ~25 scalar operations each compiled a kernel: ~2 s of a single run on 2 loaded cores)."""
    if paper:
        g = paper_geometry(obj)
        return g.M, g.inertia_matrix()
    g = tilted_geometry(obj)
    return g.M, g.inertia_about_cog()


def run_one(params: Params, model: str) -> dict:
    """Everything ``pdm-sim run --json`` prints, for one parameter set (SI units; non-finite values as None)."""

    _batch.check_model(model)
    work = estimate_work(params, model, 1)
    if work.seconds > 10:
        print(
            f"pdm-sim: {model} run: {work.steps:,.0f} steps: at least ~{work.seconds:,.0f} s on 2 cores (estimate)",
            file=sys.stderr,
            flush=True,
        )
    b, axes = batch(params, {"platform.slope": [float(params.platform.slope)]})
    m = _batch.evaluate(b, axes, model=model)
    m = type(m)(*(np.asarray(x)[0] for x in m))
    mass, inertia = _mass_inertia(params.object, _registry.get(model).has(_registry.Capability.PAPER_GEOMETRY))
    mass, inertia = float(mass), np.asarray(inertia)

    num = json_number
    out = {"model": model}
    for k in ("R", "R_max", "d_max", "d_rel", "t_quarter", "a0", "mu_required_max", "slip_margin"):
        out[k] = num(getattr(m, k))
    out["d_max_half_turn"] = num(m.d_max_half_turn)
    out["window_limited"] = bool(m.window_limited)
    for k in ("creep_small", "creep_big", "peak_slip_small", "peak_slip_big"):  # 0 for the rigid models
        out[k] = num(getattr(m, k))
    out["slips"] = bool(m.slips)
    out["status"] = Status(int(m.status)).text
    out["reason"] = describe_flags(int(m.flags))
    out["mass"] = num(mass)
    out["inertia"] = [[num(v) for v in row] for row in inertia.tolist()]
    out["params"] = resolved_inputs(params)
    return out


def fit_spec(path, overrides=None):
    """Load a fit spec (``configs/fit_*.yaml``) and run it: a :class:`~pdm.inverse.fit.FitResult`."""

    return fit(_specs.load_fit_spec(path, overrides))


# ------------------------------------------------------------------------------------------------- tolerances
def run_tolerance(
    tspec,
    out: str | Path | None = None,
    resume: bool = False,
    scheduler: str | None = None,
    progress: bool | None = None,
    overwrite: bool = False,
):
    """Run a tolerance study (:mod:`pdm.sweep.tolerance`): its table (Monte Carlo, Saltelli, halving blocks)
    through :func:`run_sweep` as a custom table -- chunked, resumable, a finished folder reported complete --,
    then the tolerance stage (:func:`pdm.analysis.tolerance.analyse`) written by the store. Tolerances that make
    more than ``max_invalid`` of the samples invalid are refused before anything is written. Returns
    ``(out, summary DataFrame, info)``."""
    import json

    import pandas as pd

    from .analysis import tolerance as _tol_analysis
    from .sweep import tolerance as _tol

    out = Path(out) if out is not None else Path("results") / tspec.sweep.name
    cols = _tol.design_table(tspec)
    _tol.check_invalid(tspec, cols)
    df = run_sweep(
        tspec.sweep,
        out=out,
        resume=resume,
        scheduler=scheduler,
        progress=progress,
        table=pd.DataFrame(cols),
        overwrite=overwrite,
    )
    with ResultsStore.reopen(out) as store:
        info = store.manifest.get("tolerance_results") or {}
        if not info.get("complete"):
            t0 = time.perf_counter()
            with Phases(progress) as phase:  # a phase of unknown length: one line past ~2 s, as elsewhere
                phase(f"{tspec.sweep.name}: tolerance stage (Jacobian, indices, path bands)")
                res = _tol_analysis.analyse(tspec, df, cols)
            store.write_csv("tolerance_stats.csv", res.stats)
            store.write_csv("tolerance_yield.csv", res.yields)
            store.write_csv("tolerance_shares.csv", res.shares)
            store.write_csv("tolerance_halving.csv", res.halving)
            store.write_parquet("tolerance_bands.parquet", res.bands)
            store.write_parquet("tolerance_paths.parquet", res.paths)
            info = {**res.info, "seconds": round(time.perf_counter() - t0, 3), "complete": True}
            store.write_text("tolerance.json", json.dumps(info, indent=1, default=float))
            store.manifest["tolerance_results"] = info
            store.write_manifest(fsync=True)
    return out, df, info


@dataclasses.dataclass(frozen=True)
class RobustReport:
    """The robust stage of a design: the nominal and the robust design (free path -> SI), each one's yield on the
    same independent Monte Carlo check (another seed than the gradient's; ``(k, n, yield, low, high)``) and the
    p95 of |metric - centre| of its two-sided requirement (SI; NaN without one), their path bands (DataFrames of
    :func:`pdm.analysis.tolerance.bands`, with the sampled paths) and the optimiser's result."""

    nominal: dict
    robust: dict
    yield_nominal: tuple
    yield_robust: tuple
    bands_nominal: Any
    bands_robust: Any
    paths_nominal: Any
    paths_robust: Any
    R_nominal: float
    R_robust: float
    optimiser: Any
    p95_nominal: float = float("nan")
    p95_robust: float = float("nan")

    def to_json(self) -> dict:
        keys = ("k", "n", "yield", "low", "high")
        num = json_number

        return {
            "objective": self.optimiser.objective,
            "nominal": self.nominal,
            "robust": self.robust,
            "yield_nominal": dict(zip(keys, self.yield_nominal)),
            "yield_robust": dict(zip(keys, self.yield_robust)),
            "p95_deviation_nominal": num(self.p95_nominal),
            "p95_deviation_robust": num(self.p95_robust),
            "objective_on_gradient_samples": {
                "start": self.optimiser.smoothed_start,
                "end": self.optimiser.smoothed_end,
            },
            "iterations": self.optimiser.iterations,
            "message": self.optimiser.message,
        }


def check_yield(tspec, seed: int | None = None):
    """``((k, n, yield, low, high), p95)``: the yield of ``tspec``'s requirements on ``tspec.n_samples`` fresh
    scrambled Sobol' samples (``seed``, default the spec's) through the batch engine (slipping and invalid rows
    fail), and the p95 of |metric - centre| of its two-sided requirement (those rows as infinitely far; NaN when
    there is no single two-sided requirement)."""
    from .analysis.tolerance import yield_of
    from .inverse.robust import quantile_metric
    from .sweep import tolerance as _tol

    dev = _tol.deviations(tspec, _tol.mc_scores(tspec, tspec.n_samples, tspec.sweep.seed if seed is None else seed))
    cols = {p: tspec.nominal[i] + dev[:, i] for i, p in enumerate(tspec.paths)}
    m = _batch.evaluate(*batch(tspec.sweep.base, cols), tspec.sweep.model)
    ok = np.asarray(m.status) == 0
    p95 = float("nan")
    try:
        req = quantile_metric(tspec)
        y = np.asarray(getattr(m, req.metric), dtype=float)
        d = np.where(ok & np.isfinite(y), np.abs(y - 0.5 * (req.low + req.high)), np.inf)
        p95 = float(np.percentile(d, 95))
    except ValueError:
        pass
    for r in tspec.requirements:
        ok = ok & r.holds(getattr(m, r.metric))
    return yield_of(ok), p95


def run_robust(plan, nominal_values: Mapping[str, float], progress: bool | None = None) -> RobustReport:
    """The robust stage (:mod:`pdm.inverse.robust`) from a nominal design's free values: gradient ascent of the
    smoothed CRN yield, then both designs checked on ``plan.tspec.n_samples`` independent samples (seed + 1000)
    and their path bands."""
    import pandas as pd

    from .analysis import tolerance as _tol_analysis
    from .inverse.robust import robust_yield
    from .sweep import tolerance as _tol

    tn = _tol.at_point(plan.tspec, nominal_values)
    start = {p: float(get_path(tn.sweep.base, p)) for p in plan.bounds}
    with Phases(progress) as phases:  # one line per stage past ~2 s, as the other phases
        phases(f"robust design ({plan.objective}, common random numbers, L-BFGS-B)")
        res = robust_yield(
            tn, plan.bounds, start, tn.sweep.model, plan.n_gradient, plan.seed + 1, objective=plan.objective
        )
        tr = _tol.at_point(tn, res.values)
        check_seed = plan.seed + 1000  # independent of the gradient's samples (seed + 1)
        phases(f"robust design: both designs checked on {tn.n_samples:,d} fresh samples, and their bands")
        out = {}
        for key, ts in (("nominal", tn), ("robust", tr)):
            y, p95 = check_yield(ts, check_seed)
            t, xy, xyn, R = _tol_analysis.trajectories(ts, _tol.design_table(ts), np.arange(ts.n_paths), ts.sweep.model)
            keep = np.arange(min(32, xy.shape[0]))
            paths = pd.DataFrame(
                {
                    "sample": np.repeat(np.r_[-1, keep], t.size),
                    "t": np.tile(t, keep.size + 1),
                    "x": np.concatenate([xyn[:, 0], *(xy[k, :, 0] for k in keep)]),
                    "y": np.concatenate([xyn[:, 1], *(xy[k, :, 1] for k in keep)]),
                }
            )
            out[key] = (y, _tol_analysis.bands(t, xy, xyn, R), paths, R, p95)
    return RobustReport(
        {**dict(nominal_values), **start},
        res.values,
        out["nominal"][0],
        out["robust"][0],
        out["nominal"][1],
        out["robust"][1],
        out["nominal"][2],
        out["robust"][2],
        out["nominal"][3],
        out["robust"][3],
        res,
        out["nominal"][4],
        out["robust"][4],
    )

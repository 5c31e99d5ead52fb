"""Chunks of a sweep on Dask: ``scheduler`` a scheduler address, ``"local:N"`` (a LocalCluster of N spawned
single-threaded workers: never forked, JAX is imported here) or a ``distributed.Client`` (left open). Each worker
makes the JAX settings once (:func:`pdm.setup_jax`, with the driver's compilation cache): a worker process is an
entry point of its own."""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Iterable
from typing import Any, NamedTuple

from ..core import registry as _registry
from ..core.errors import UsageError
from ..core.jaxsetup import default_cache_dir, setup_jax
from ..core.params import replace
from ..io.store import ChunkResult
from .chunks import ChunkJob, evaluate_job, one_line, rows_failed

__all__ = [
    "Connection",
    "Scheduler",
    "close",
    "connect",
    "parse_scheduler",
    "run_dask",
    "worker_env",
    "worker_evaluate",
]


class Scheduler(NamedTuple):
    """Where the chunks run, as ``--scheduler`` names it: ``kind`` 'client' (``target`` a ``distributed.Client`` of
    the caller's), 'local' (``target`` the worker count of a LocalCluster) or 'address' (``target`` a scheduler
    address, ``tcp://host:port``)."""

    kind: str
    target: Any


class Connection(NamedTuple):
    """An open Dask connection: the ``client``, and the ``cluster`` this process started (None for an address;
    :data:`CALLERS` for the caller's client: neither is closed here)."""

    client: Any
    cluster: Any


CALLERS = "caller's"

_WORKER_READY = False


def worker_evaluate(job: ChunkJob) -> ChunkResult:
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
    return evaluate_job(job)


def worker_env() -> dict[str, str]:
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


def parse_scheduler(scheduler) -> Scheduler | None:
    """``--scheduler`` checked (one-line :class:`UsageError`) before anything runs; None: in-process."""
    if scheduler is None:
        return None
    if hasattr(scheduler, "submit") and hasattr(scheduler, "scheduler_info"):  # a distributed.Client of the caller's
        return Scheduler("client", scheduler)
    s = str(scheduler).strip()
    if s.startswith("local:"):
        n = s.split(":", 1)[1]
        if not n.isdigit() or int(n) < 1:
            raise UsageError(f"--scheduler: {scheduler!r}: local:N needs a worker count N >= 1 (e.g. local:2)")
        return Scheduler("local", int(n))
    if not s or " " in s:
        raise UsageError(f"--scheduler: {scheduler!r}: must be a scheduler address (tcp://host:8786) or local:N")
    return Scheduler("address", s if "://" in s else f"tcp://{s}")


def connect(scheduler: Scheduler) -> Connection:
    """The client (and the LocalCluster it started, if any) of ``scheduler``."""
    import logging

    import dask
    from distributed import Client, LocalCluster

    kind, arg = scheduler
    if kind == "client":
        return Connection(arg, CALLERS)
    if kind == "local":
        # Spawned (never forked: JAX is imported here), one thread per worker process, shared compile cache.
        with dask.config.set({"distributed.worker.multiprocessing-method": "spawn"}):
            cluster = LocalCluster(
                n_workers=arg,
                threads_per_worker=1,
                processes=True,
                dashboard_address=None,
                env=worker_env(),
                silence_logs=logging.ERROR,
            )
        return Connection(Client(cluster), cluster)
    try:
        return Connection(Client(arg, timeout="20s"), None)
    except OSError as e:
        raise UsageError(f"--scheduler: {arg!r}: cannot reach the Dask scheduler ({one_line(e)})") from None


def run_dask(client, jobs: Iterable[ChunkJob], on_done):
    """Every job on the cluster, at most two per worker in flight; ``on_done(job, result)`` in the order they
    finish. A chunk whose worker died twice becomes 'failed' rows."""
    from distributed import as_completed

    n_workers = max(1, len(client.scheduler_info().get("workers", {})))
    window = 2 * n_workers
    it = iter(jobs)
    pending: dict[str, ChunkJob] = {}
    ac = as_completed()

    def submit(job):
        f = client.submit(
            worker_evaluate, job, key=f"pdm-chunk-{job.index}-{os.urandom(4).hex()}", retries=1, pure=False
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
            res = rows_failed(job, f"worker failed: {one_line(e)}")
        f.release()
        on_done(job, res)
        nxt = next(it, None)
        if nxt is not None:
            submit(nxt)


def close(conn: Connection | None):
    """Close what :func:`connect` opened (never the caller's client)."""
    if conn is not None and conn.cluster != CALLERS:
        client, cluster = conn
        client.close()
        if cluster is not None:
            cluster.close()

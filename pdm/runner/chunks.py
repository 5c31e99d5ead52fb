"""One chunk of a sweep: rows [start, stop) of the sample table as a picklable job (:class:`ChunkJob`), padded to
the chunk size so that one compiled kernel serves every chunk, evaluated by the batch engine
(:func:`pdm.models.batch.evaluate`) with any extra columns (:class:`LocalSensitivity`: the derivative columns of
``sensitivity: {local: true}``). A chunk that raises is evaluated row by row, so only the rows that fail become
'failed' rows: nothing in a sweep is an exception. What a Dask worker runs, too (:mod:`pdm.runner.cluster`)."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

import numpy as np

from ..analysis import sensitivity as _sens
from ..core.flags import Flag, Status
from ..core.metrics import DIFFERENTIABLE_OUTPUTS, METRIC_NAMES
from ..core.params import Params, batch
from ..io.store import ChunkResult
from ..models import batch as _batch
from ..sweep.spec import SweepSpec

__all__ = [
    "ChunkJob",
    "LocalSensitivity",
    "evaluate_job",
    "local_sensitivity_for",
    "make_job",
    "one_line",
    "rows_failed",
]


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


@dataclasses.dataclass
class ChunkJob:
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


def make_job(spec: SweepSpec, numeric: Mapping[str, np.ndarray], index: int, size: int, n: int, extra, names):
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
    return ChunkJob(index, start, stop, size, spec.model, spec.base, cols, extra, tuple(names))


def _evaluate(job: ChunkJob) -> ChunkResult:
    n = job.stop - job.start
    b, ax = batch(job.base, job.columns)
    metrics = {k: np.asarray(v)[:n] for k, v in _batch.evaluate(b, ax, job.model)._asdict().items()}
    return ChunkResult(metrics, None, _extra_columns(job, b, ax) if job.extra is not None else None)


def _extra_columns(job: ChunkJob, b, ax) -> dict[str, np.ndarray]:
    """The caller's extra columns for a chunk (NaN where the function fails: never a crash)."""
    n = job.stop - job.start
    try:
        d = job.extra(b, ax, job.model)
        return {k: np.asarray(d[k], dtype=float).reshape(-1)[:n] for k in job.extra_names}
    except Exception:
        return {k: np.full(n, np.nan) for k in job.extra_names}


def rows_failed(job: ChunkJob, messages) -> ChunkResult:
    """Every row of ``job`` failed (NaN metrics, status 'failed'), with ``messages`` (one for all, or one per row;
    None: to be filled in) as the rows' reason."""
    n = job.stop - job.start
    res = {k: np.full(n, np.nan) for k in METRIC_NAMES}
    res["slips"] = np.zeros(n, bool)
    res["window_limited"] = np.zeros(n, bool)
    res["status"] = np.full(n, Status.FAILED, np.int32)
    res["flags"] = np.full(n, Flag.NON_FINITE, np.int32)
    errors = np.broadcast_to(np.asarray(messages, dtype=object), (n,)).copy()
    return ChunkResult(res, errors, {k: np.full(n, np.nan) for k in job.extra_names})


def evaluate_job(job: ChunkJob) -> ChunkResult:
    """Evaluate one chunk; on an exception, the rows one at a time, so that only the rows that fail are marked
    failed (what a Dask worker runs, too)."""
    try:
        return _evaluate(job)
    except Exception:
        pass
    res = rows_failed(job, None)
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
            res.errors[i] = f"evaluation failed: {one_line(e)}"
            continue
        for k in METRIC_NAMES:
            res.metrics[k][i] = r.metrics[k][0]
        res.errors[i] = None
        for k, v in (r.extra or {}).items():
            res.extra[k][i] = v[0]
    return res if job.extra_names else res._replace(extra=None)


def one_line(e: BaseException) -> str:
    msg = str(e).strip().splitlines()
    return f"{type(e).__name__}: {msg[0] if msg else ''}".strip().rstrip(":")[:300]

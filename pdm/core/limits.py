"""How much work a command may start without being asked: the one place for every work estimate and its limit.

A command estimates its work before it starts -- model steps (rows x integration steps per row), files (chunks)
and bytes on disk -- and refuses, with one line naming the setting and the way to lift it, what would run for
hours or fill a disk. The estimates are deliberately rough (a factor 2 either way): they are there to catch a
typo (a time step of 1 us instead of 1 ms, ``n_trajectories: 10**9``), not to schedule.

* steps of one row (:func:`steps_per_row`): the rigid models evaluate their closed forms on ``n_frames`` samples;
  the penalty model integrates ``(n_frames - 1) x penalty.substeps`` RK4 steps; the twin
  ``(n_frames - 1) x ceil(frame interval / twin.timestep)`` MuJoCo steps;
* time (:func:`check_work`): steps / a throughput measured on a 2-core machine (:data:`STEPS_PER_SECOND`, the
  fast end, so that the estimate errs short) must stay under ``$PDM_MAX_MINUTES`` (default :data:`MAX_MINUTES`);
* files (:func:`check_chunks`): at most :data:`MAX_CHUNKS` chunk files in one results folder;
* disk (:func:`check_disk`): the results of a sweep must fit the free space of the folder's file system.

Numerics only: the environment is read here (like ``PDM_MAX_MEMORY_GB`` in :mod:`pdm.io.specs`) because the
limits are the user's setting, not a value of the model.
"""

from __future__ import annotations

import math
import os
from typing import NamedTuple

from . import registry as _registry
from .errors import ConfigError
from .registry import Stepping

__all__ = [
    "MAX_CHUNKS",
    "MAX_MINUTES",
    "STEPS_PER_SECOND",
    "Work",
    "check_chunks",
    "check_disk",
    "check_work",
    "max_minutes",
    "steps_per_row",
]

MAX_MINUTES = 10.0  # default limit on the estimated model time of one command
MAX_CHUNKS = 20_000  # chunk files in one results folder (each is a file, a manifest entry and a dispatch)
#: Model steps a second on a 2-core machine (one step: one sample of a rigid model, one RK4 step of the penalty
#: model, one MuJoCo step of the twin), the fast end of what was measured (README: the twin's 400-row map,
#: 4.8e6 steps, in ~2 min; the penalty model's 1,000 runs, 1.2e7 steps, in 15-30 s): the estimate errs short.
#: (A view of :attr:`pdm.core.registry.ModelInfo.steps_per_second` of the built-in models.)
STEPS_PER_SECOND = {n: _registry.get(n).steps_per_second for n in _registry.names()}
BYTES_PER_VALUE_ON_DISK = 8 * 2 + 12  # a value in a chunk file and summary.parquet (8 each), ~12 in summary.csv


class Work(NamedTuple):
    """An estimate of what a command will compute: ``rows`` x ``steps_per_row`` model steps, ``seconds`` at
    :data:`STEPS_PER_SECOND` of ``model``."""

    model: str
    rows: int
    steps_per_row: float
    seconds: float

    @property
    def steps(self) -> float:
        return self.rows * self.steps_per_row


def max_minutes() -> float:
    """``$PDM_MAX_MINUTES`` (a positive number of minutes), else :data:`MAX_MINUTES`."""
    env = os.environ.get("PDM_MAX_MINUTES")
    if env is None or not env.strip():
        return MAX_MINUTES
    try:
        v = float(env)
    except ValueError:
        raise ConfigError("PDM_MAX_MINUTES", env, "must be a positive number of minutes") from None
    if not (math.isfinite(v) and v > 0):
        raise ConfigError("PDM_MAX_MINUTES", env, "must be a positive number of minutes")
    return v


def steps_per_row(model: str, n_frames: int, duration: float, substeps: int, timestep: float) -> float:
    """Integration steps of one row (see the module docstring). ``n_frames`` samples over ``duration`` [s];
    ``substeps`` the penalty model's RK4 steps per frame; ``timestep`` [s] the twin's largest step."""
    frames = max(int(n_frames) - 1, 1)
    stepping = _registry.get(model).stepping
    if stepping == Stepping.SUBSTEPS:
        return float(frames) * int(substeps)
    if stepping == Stepping.TIMESTEP:
        interval = float(duration) / frames
        return float(frames) * max(1, math.ceil(interval / float(timestep) - 1e-9))
    return float(n_frames)


def _duration(seconds: float) -> str:
    if seconds < 120:
        return f"{seconds:.0f} s"
    if seconds < 7200:
        return f"{seconds / 60:.0f} min"
    if seconds < 2 * 86400:
        return f"{seconds / 3600:.1f} h"
    return f"{seconds / 86400:,.0f} days"


def check_work(field: str, value, model: str, rows: int, per_row: float) -> Work:
    """The :class:`Work` of ``rows`` rows of ``per_row`` steps of ``model``; beyond :func:`max_minutes` a one-line
    :class:`ConfigError` on ``field`` (the setting that makes it large, shown as the user wrote ``value``) with
    the estimate and the setting that lifts the limit."""
    rate = _registry.get(model).steps_per_second if model in _registry.names() else min(STEPS_PER_SECOND.values())
    work = Work(model, int(rows), float(per_row), rows * per_row / rate)
    limit = max_minutes()
    if work.seconds > limit * 60:
        rows_s = f"{rows:,d} rows x " if rows != 1 else ""
        raise ConfigError(
            field,
            value,
            f"makes {rows_s}{per_row:,.3g} {model}-model steps: at least ~{_duration(work.seconds)} on 2 cores, "
            f"beyond the {limit:g} min limit (set PDM_MAX_MINUTES={math.ceil(work.seconds / 60 * 2):d} to run it)",
        )
    return work


def check_chunks(n_rows: int, chunk_size: int) -> int:
    """The number of chunk files of a sweep; beyond :data:`MAX_CHUNKS` a one-line :class:`ConfigError`."""
    n_chunks = math.ceil(n_rows / max(1, chunk_size))
    if n_chunks > MAX_CHUNKS:
        raise ConfigError(
            "chunk_size",
            chunk_size,
            f"makes {n_chunks:,d} chunk files for {n_rows:,d} rows, more than {MAX_CHUNKS:,d}: use chunk_size >= "
            f"{math.ceil(n_rows / MAX_CHUNKS):,d}",
        )
    return n_chunks


def check_disk(n_rows: int, n_columns: int, free_bytes: int | None, where: str) -> int:
    """Bytes a sweep's results take on disk (chunks, summary.parquet, summary.csv); more than ``free_bytes``
    (the free space of ``where``; None: unknown) is a one-line :class:`ConfigError`."""
    need = int(n_rows) * int(n_columns) * BYTES_PER_VALUE_ON_DISK
    if free_bytes is not None and need > free_bytes:
        raise ConfigError(
            "spec",
            f"{n_rows:,d} combinations",
            f"would write ~{need / 2**30:.2f} GiB of results, more than the {free_bytes / 2**30:.2f} GiB free "
            f"at {where}: free some space, choose another --out, or split the sweep",
        )
    return need

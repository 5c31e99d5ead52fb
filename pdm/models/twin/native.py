"""Native MuJoCo backend of the contact twin (``twin.backend = "mujoco"``): :class:`mujoco.batch.Batch`, one thread
per core, each simulation's parameter-dependent fields written with ``Batch.expand``; fast on CPU, no
derivatives (those come from :mod:`pdm.models.twin.mjx` at the same settings)."""

from __future__ import annotations

import os

import numpy as np

from ...core.params import Params
from .analysis import TwinRecord
from .mjcf import compile_model, frame_timestep, mean_sensor_forces, sensor_forces

__all__ = ["native_record", "threads"]


def threads(p: Params) -> int:
    n = int(p.twin.threads)
    if n > 0:
        return n
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def native_record(p0: Params, fields: dict, qpos0, nthread: int | None = None) -> TwinRecord:
    """Run a batch on native MuJoCo and record every frame.

    ``p0`` supplies the static settings, the step and the frame count; ``fields`` maps model field names to
    per-simulation arrays (N, ...) (from :func:`pdm.models.twin.mjcf.model_fields`), ``qpos0`` is (N, 7). Returns a
    :class:`TwinRecord` of arrays (N, n_frames, ...); a simulation MuJoCo stops (an error or a warning such as
    a diverging acceleration) is NaN after the release, so its row is flagged "failed".
    """
    import mujoco
    import mujoco.batch

    dt, spf = frame_timestep(p0)
    n_frames = int(p0.simulation.n_frames)
    template = compile_model(p0, sensors=True, timestep=dt)
    qpos0 = np.asarray(qpos0, dtype=np.float64)
    n = qpos0.shape[0]
    b = mujoco.batch.Batch(template, nsim=n, nthread=threads(p0) if nthread is None else nthread)
    for name, values in fields.items():
        b.expand(name)[...] = np.asarray(values, dtype=np.float64).reshape(b.expand(name).shape)
    b.reset()
    qpos, qvel, sens = b.bind("qpos"), b.bind("qvel"), b.bind("sensordata")
    qpos[...] = qpos0
    qvel[...] = 0.0
    b.forward()  # contact forces at the release
    out = np.empty((n, n_frames, 19))

    def forces(sd):
        fs, fb = sensor_forces(sd, xp=np)
        return np.concatenate([fs, fb], axis=-1)

    out[:, 0, 0:7], out[:, 0, 7:13], out[:, 0, 13:19] = qpos, qvel, forces(sens)
    # Several frames per call (long calls keep the thread pool busy; ~64 MB of per-step records at most). Every
    # step is recorded: qpos/qvel are taken at the frame ends, the contact forces averaged over each frame's
    # steps (impulse / frame time): a lightly loaded wheel's soft contact can switch off for single steps
    # (micro-bouncing at zero penetration, docs/twin.md), so one step's force is not representative.
    per_frame = n * spf * (7 + 6 + sens.shape[1]) * 8
    block = int(max(1, min(n_frames - 1, (64 << 20) // max(per_frame, 1))))
    warn0 = b.warning[:, :, 0].sum(axis=1).copy()
    failed = np.zeros(n, dtype=bool)
    k = 1
    while k < n_frames:
        nf = min(block, n_frames - k)
        ids = np.flatnonzero(~failed)
        if ids.size == 0:
            break
        sel = None if ids.size == n else ids
        bufs = {
            "qpos": np.empty((ids.size, nf * spf, 7)),
            "qvel": np.empty((ids.size, nf * spf, 6)),
            "sensordata": np.empty((ids.size, nf * spf, sens.shape[1])),
        }
        try:
            b.rollout(nf * spf, record=tuple(bufs), ids=sel, out=bufs)
        except mujoco.batch.SimulationError as err:  # those simulations stopped; the others ran to the end
            failed[np.asarray(err.ids)] = True
        ends = np.arange(1, nf + 1) * spf - 1
        out[ids, k : k + nf, 0:7] = bufs["qpos"][:, ends]
        out[ids, k : k + nf, 7:13] = bufs["qvel"][:, ends]
        out[ids, k : k + nf, 13:19] = mean_sensor_forces(bufs["sensordata"], spf)
        # A simulation whose warning counters rise stops stepping (its records repeat): mark it failed.
        failed |= b.warning[:, :, 0].sum(axis=1) > warn0
        k += nf
    out[failed, 1:, :] = np.nan
    return TwinRecord(out[..., 0:7], out[..., 7:13], out[..., 13:16], out[..., 16:19])

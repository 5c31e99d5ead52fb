"""MJX backend of the contact twin: the model of :mod:`pdm.models.twin.mjcf` vmapped over a batch of parameter sets.

One compiled ``mjx.Model`` template per set of static settings (cone, condim, integrator, solver iterations,
step); each row writes its parameter-dependent fields (:func:`pdm.models.twin.mjcf.model_fields`) into it inside the vmapped
function, so a batch in which any continuous fields vary -- slope, friction, radii, width, axle length, density,
contact parameters -- is one XLA program. Batches are cut into fixed-size chunks (``twin.chunk_size``) padded to
that size, so every chunk reuses one compilation (the tests read JAX's own count of compiled shapes,
``pdm.models.batch._chunk_metrics._cache_size()``, and assert it does not grow).
With several JAX devices (GPUs, or ``XLA_FLAGS=--xla_force_host_platform_device_count=2`` on CPU) each chunk is
split across them.

Derivatives: everything from the parameters to the metrics is JAX, so ``jax.jvp``/``jax.jacfwd`` work through
the whole simulation (:func:`jacobian`). Reverse mode (``jax.grad``) through MJX's constraint solver only works
with ``twin.iterations == 1`` (its ``while_loop``); see ``docs/twin.md`` for which derivatives are reliable.
"""

from __future__ import annotations

import contextlib
import functools
import sys
import threading

import jax
import jax.numpy as jnp
from jax import lax

from ...core.params import Params
from ..rows import stand_in
from .analysis import TwinRecord, analyse
from .mjcf import build_mjcf, frame_timestep, initial_qpos, model_fields, sensor_forces

__all__ = ["chunk_rows", "finite_cone_derivatives", "record_one", "record_row", "run_row", "template"]


def mjx_module():
    """``mujoco.mjx``, imported on first use (it is slow to import) with its import-time messages ("Failed to
    import warp", printed when the optional GPU backends are absent) sent to stderr: stdout carries results only."""
    with contextlib.redirect_stdout(sys.stderr):
        from mujoco import mjx
    return mjx


@functools.lru_cache(maxsize=8)
def _template_cached(xml: str):
    import mujoco

    return mjx_module().put_model(mujoco.MjModel.from_xml_string(xml))


def template(p: Params):
    """The ``mjx.Model`` for ``p``'s static settings and step (its continuous fields are overwritten per row).
    Built from the valid stand-in of :func:`pdm.models.rows.stand_in`, so it depends on the static settings, the
    step and the uniform simulation/twin values only: one template (and one compilation) per batch setup."""

    dt, _ = frame_timestep(p)
    return _template_cached(build_mjcf(stand_in(p), sensors=True, timestep=dt))


def with_fields(mx, fields: dict):
    """``mx`` with the model fields of one parameter set (keys as in :func:`pdm.models.twin.mjcf.model_fields`)."""
    top = {k: v for k, v in fields.items() if not k.startswith("opt.") and hasattr(mx, k)}
    opt = mx.opt.replace(**{k[4:]: v for k, v in fields.items() if k.startswith("opt.")})
    return mx.replace(opt=opt, **top)


def record_row(mx, p: Params, spf: int, n_frames: int) -> TwinRecord:
    """Simulate one parameter set (traceable; vmap it): frames every ``spf`` steps, contact forces averaged over
    each frame's steps exactly as the native backend does."""
    mjx = mjx_module()
    m = with_fields(mx, model_fields(p))
    d = mjx.make_data(m)
    d = d.replace(qpos=initial_qpos(p).astype(d.qpos.dtype))
    d = mjx.forward(m, d)

    def forces(d):
        fs, fb = sensor_forces(d.sensordata)
        return jnp.concatenate([fs, fb])

    f0 = forces(d)

    def frame(d, _):
        def sub(carry, _):
            d, fsum = carry
            d = mjx.step(m, d)
            return (d, fsum + forces(d)), None

        (d, fsum), _ = lax.scan(sub, (d, jnp.zeros_like(f0)), None, length=spf)
        return d, (d.qpos, d.qvel, fsum / spf)

    q0, v0 = d.qpos, d.qvel
    _, (qp, qv, fr) = lax.scan(frame, d, None, length=n_frames - 1)
    qp = jnp.concatenate([q0[None], qp])
    qv = jnp.concatenate([v0[None], qv])
    fr = jnp.concatenate([f0[None], fr])
    return TwinRecord(qp, qv, fr[:, :3], fr[:, 3:])


def run_row(mx, p: Params, spf: int, n_frames: int):
    """(Trajectory, TwinSlip, Metrics) of one parameter set on MJX, traceable in ``p`` (forward-mode AD)."""
    return analyse(p, record_row(mx, p, spf, n_frames))


def chunk_rows(params: Params, n: int) -> int:
    """Rows per compiled call: ``twin.chunk_size`` (default 128: XLA's CPU code is fastest per env-step at a
    vmapped width of 64-128, 157k env-steps/s vs 97k at 1024, see benchmarks/records/twin.md; on a GPU use thousands).
    A smaller batch is padded only to the next power of two, so that small batches stay cheap while the number
    of distinct compiled shapes stays logarithmic."""
    return min(int(params.twin.chunk_size), 1 << max(0, (n - 1).bit_length()))


@functools.partial(jax.jit, static_argnames=("spf", "n_frames"))
def _record_jit(mx, p, spf, n_frames):
    return record_row(mx, p, spf, n_frames)


def record_one(p: Params) -> TwinRecord:
    """Per-frame record of one parameter set on MJX."""
    _, spf = frame_timestep(p)
    return _record_jit(template(p), p, spf, int(p.simulation.n_frames))


@jax.custom_jvp
def _sqrt0(x):
    return jnp.sqrt(x)


@_sqrt0.defjvp
def _sqrt0_jvp(primals, tangents):
    (x,), (dx,) = primals, tangents
    y = jnp.sqrt(x)
    pos = x > 0
    return y, jnp.where(pos, 0.5 * dx / jnp.where(pos, y, 1.0), 0.0)


class _JnpSqrt0:
    """``jax.numpy`` with a sqrt whose derivative at 0 is 0 instead of inf (values unchanged)."""

    def __getattr__(self, name):
        return _sqrt0 if name == "sqrt" else getattr(jnp, name)


#: Held while :func:`finite_cone_derivatives` has MJX's solver module patched (reentrant: nested uses are fine).
_PATCH_LOCK = threading.RLock()


@contextlib.contextmanager
def finite_cone_derivatives():
    """While tracing derivatives: MJX's elliptic-cone line search takes sqrt of each contact's squared tangential
    force, which is exactly 0 for a contact that is not touching (a slot MJX keeps, or a wheel that bounces off
    for one step); sqrt's infinite derivative there times a zero tangent is NaN, and it would poison every
    derivative from then on. Swapping in a sqrt with derivative 0 at 0 changes no value. The swap is local to
    MJX's solver module and undone after tracing; if MJX's layout changes it is skipped (NaNs are then
    reported by :func:`pdm.models.batch.jacobian`).

    Why a patch: MJX offers no option for this (its solver calls ``jp.sqrt`` on the squared force directly, and a
    custom_jvp on our side cannot reach a quantity computed inside the solver). The swap is confined: it holds
    :data:`_PATCH_LOCK` while in force, so two threads tracing derivatives never see each other's half-restored
    module, and it is restored on any exit (exceptions included); evaluation never enters it."""
    try:
        from mujoco.mjx._src import solver
    except ImportError:  # pragma: no cover - other MJX layout
        yield
        return
    with _PATCH_LOCK:
        if getattr(solver, "jp", None) is not jnp:
            yield
            return
        solver.jp = _JnpSqrt0()
        try:
            yield
        finally:
            solver.jp = jnp

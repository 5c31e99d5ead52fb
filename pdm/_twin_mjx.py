"""MJX backend of the contact twin: the model of :mod:`pdm._mjcf` vmapped over a batch of parameter sets.

One compiled ``mjx.Model`` template per set of static settings (cone, condim, integrator, solver iterations,
step); each row writes its parameter-dependent fields (:func:`pdm._mjcf.model_fields`) into it inside the vmapped
function, so a batch in which any continuous fields vary -- slope, friction, radii, width, axle length, density,
contact parameters -- is one XLA program. Batches are cut into fixed-size chunks (``twin.chunk_size``) padded to
that size, so every chunk reuses one compilation (:data:`TRACES` counts traces; the tests assert it does not grow).
With several JAX devices (GPUs, or ``XLA_FLAGS=--xla_force_host_platform_device_count=2`` on CPU) each chunk is
split across them.

Derivatives: everything from the parameters to the metrics is JAX, so ``jax.jvp``/``jax.jacfwd`` work through
the whole simulation (:func:`jacobian`). Reverse mode (``jax.grad``) through MJX's constraint solver only works
with ``twin.iterations == 1`` (its ``while_loop``); see ``docs/twin.md`` for which derivatives are reliable.
"""

from __future__ import annotations

import contextlib
import functools
import warnings

import jax
import jax.numpy as jnp
import numpy as np
from jax import lax

from . import _metrics
from ._mjcf import build_mjcf, frame_timestep, initial_qpos, model_fields, sensor_forces
from ._params import Params, get, replace
from ._twin import (
    TwinRecord,
    _batch_size,
    _chunks,
    _first_row,
    _take_rows,
    analyse,
    mask_metrics,
    masked,
    safe_params,
)

__all__ = ["TRACES", "evaluate", "jacobian", "record_batch", "record_one", "template"]

TRACES = {"evaluate": 0, "record": 0, "jacobian": 0}  # incremented only while JAX traces (compiles) a function


@functools.lru_cache(maxsize=8)
def _template_cached(xml: str):
    import mujoco
    from mujoco import mjx

    return mjx.put_model(mujoco.MjModel.from_xml_string(xml))


def template(p: Params):
    """The ``mjx.Model`` for ``p``'s static settings and step (its continuous fields are overwritten per row).
    Built from the valid stand-in of :func:`pdm._twin.safe_params`, so it depends on the static settings, the
    step and the uniform simulation/twin values only: one template (and one compilation) per batch setup."""
    dt, _ = frame_timestep(p)
    return _template_cached(build_mjcf(safe_params(p), sensors=True, timestep=dt))


def with_fields(mx, fields: dict):
    """``mx`` with the model fields of one parameter set (keys as in :func:`pdm._mjcf.model_fields`)."""
    top = {k: v for k, v in fields.items() if not k.startswith("opt.") and hasattr(mx, k)}
    opt = mx.opt.replace(**{k[4:]: v for k, v in fields.items() if k.startswith("opt.")})
    return mx.replace(opt=opt, **top)


def record_row(mx, p: Params, spf: int, n_frames: int) -> TwinRecord:
    """Simulate one parameter set (traceable; vmap it): frames every ``spf`` steps, contact forces averaged over
    each frame's steps exactly as the native backend does."""
    from mujoco import mjx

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


@functools.partial(jax.jit, static_argnames=("in_axes", "spf", "n_frames"))
def _chunk_metrics(mx, params, safe, in_axes, spf, n_frames):
    TRACES["evaluate"] += 1

    def one(p):
        q, bad = masked(p, safe)
        rec = record_row(mx, q, spf, n_frames)
        return mask_metrics(analyse(q, rec)[2], bad)

    return jax.vmap(one, in_axes=(in_axes,))(params)


def _shard(mx, rows, in_axes, size):
    """With several local devices (and a chunk they divide): split the chunk's batched leaves across them and
    replicate the model template. Returns (mx, rows) placed; unchanged on one device."""
    devs = jax.local_devices()
    if len(devs) < 2 or size % len(devs):
        return mx, rows
    from jax.sharding import Mesh, NamedSharding, PartitionSpec

    mesh = Mesh(np.array(devs), ("rows",))
    split, repl = NamedSharding(mesh, PartitionSpec("rows")), NamedSharding(mesh, PartitionSpec())
    leaves, tree = jax.tree_util.tree_flatten(rows)
    axes = jax.tree_util.tree_leaves(in_axes, is_leaf=lambda x: x is None or isinstance(x, int))
    rows = jax.tree_util.tree_unflatten(tree, [jax.device_put(x, split) if a == 0 else x for x, a in zip(leaves, axes)])
    return jax.device_put(mx, repl), rows


def chunk_rows(params: Params, n: int) -> int:
    """Rows per compiled call: ``twin.chunk_size`` (default 128: XLA's CPU code is fastest per env-step at a
    vmapped width of 64-128, 157k env-steps/s vs 97k at 1024, see benchmarks/twin.md; on a GPU use thousands).
    A smaller batch is padded only to the next power of two, so that small batches stay cheap while the number
    of distinct compiled shapes stays logarithmic."""
    return min(int(params.twin.chunk_size), 1 << max(0, (n - 1).bit_length()))


def evaluate(params: Params, in_axes, progress=None) -> _metrics.Metrics:
    """Metrics of a batch on MJX: chunks of :func:`chunk_rows` rows (the last one padded), one compilation.

    ``progress`` (optional) is called with the number of rows finished after each chunk has completed."""
    n = _batch_size(params, in_axes)
    size = chunk_rows(params, n)
    p0 = _first_row(params, in_axes)
    safe = safe_params(p0)
    mx = template(p0)
    _, spf = frame_timestep(p0)
    n_frames = int(p0.simulation.n_frames)
    parts = []
    for idx, real in _chunks(n, size):
        mx_c, rows = _shard(mx, _take_rows(params, in_axes, idx), in_axes, size)
        m = _chunk_metrics(mx_c, rows, safe, in_axes, spf, n_frames)
        m = jax.block_until_ready(m)
        parts.append(jax.tree_util.tree_map(lambda x, real=real: np.asarray(x)[:real], m))
        if progress is not None:
            progress(real)
    return _metrics.Metrics(*(np.concatenate([getattr(pt, f) for pt in parts]) for f in _metrics.Metrics._fields))


@functools.partial(jax.jit, static_argnames=("spf", "n_frames"))
def _record_jit(mx, p, spf, n_frames):
    TRACES["record"] += 1
    return record_row(mx, p, spf, n_frames)


def record_one(p: Params) -> TwinRecord:
    """Per-frame record of one parameter set on MJX."""
    _, spf = frame_timestep(p)
    return _record_jit(template(p), p, spf, int(p.simulation.n_frames))


@functools.partial(jax.jit, static_argnames=("in_axes", "spf", "n_frames"))
def _chunk_record(mx, params, safe, in_axes, spf, n_frames):
    TRACES["record"] += 1
    return jax.vmap(lambda p: record_row(mx, masked(p, safe)[0], spf, n_frames), in_axes=(in_axes,))(params)


def record_batch(params: Params, in_axes) -> TwinRecord:
    """Per-frame records of a batch on MJX, arrays (N, n_frames, ...), in chunks like :func:`evaluate`."""
    n = _batch_size(params, in_axes)
    size = chunk_rows(params, n)
    p0 = _first_row(params, in_axes)
    safe = safe_params(p0)
    mx = template(p0)
    _, spf = frame_timestep(p0)
    parts = []
    for idx, real in _chunks(n, size):
        mx_c, rows = _shard(mx, _take_rows(params, in_axes, idx), in_axes, size)
        rec = _chunk_record(mx_c, rows, safe, in_axes, spf, int(p0.simulation.n_frames))
        parts.append([np.asarray(x)[:real] for x in rec])
    return TwinRecord(*(np.concatenate([pt[i] for pt in parts]) for i in range(4)))


DEFAULT_OUTPUTS = ("t_quarter", "R_max", "d_max", "a0", "mu_required_max")


def jacobian(p: Params, paths, outputs=DEFAULT_OUTPUTS, mode: str = "forward") -> dict:
    """Derivatives of twin metrics w.r.t. continuous parameters (MJX, one parameter set).

    ``mode="forward"`` (``jax.jacfwd``, any settings) or ``"reverse"`` (``jax.jacrev``: cheaper for many
    parameters, but MJX's solver is a ``while_loop`` that reverse mode only passes with ``twin.iterations = 1``;
    on the basic test 1 iteration stays within the accuracy bounds: t_quarter +0.01%, R_max -0.7 mm).

    Returns ``{"value": {output: float}, "jacobian": {output: {path: d output / d path}}, "nonfinite": [(output,
    path), ...]}`` in SI units (per unit of each parameter). A non-finite derivative stays NaN/inf in the table,
    is listed under ``"nonfinite"`` and raises a :class:`RuntimeWarning` -- it is never silently dropped. Cost: one
    simulation carrying ``len(paths)`` tangents (``jax.jacfwd``).
    """
    paths = list(paths)
    outputs = list(outputs)
    if mode not in ("forward", "reverse"):
        raise ValueError(f"mode must be 'forward' or 'reverse', got {mode!r}")
    if mode == "reverse" and int(p.twin.iterations) != 1:
        raise ValueError("reverse mode needs twin.iterations = 1 (MJX's constraint solver is a while_loop)")
    _, spf = frame_timestep(p)
    n_frames = int(p.simulation.n_frames)
    mx = template(p)
    x0 = jnp.asarray([float(get(p, k)) for k in paths])
    with _finite_cone_derivatives():
        value, jac = _jacobian_jit(mx, p, x0, tuple(paths), tuple(outputs), spf, n_frames, mode)
    return report_jacobian(value, jac, paths, outputs)


def report_jacobian(value, jac, paths, outputs) -> dict:
    """The result table of :func:`jacobian` from arrays ``value`` (n_out,) and ``jac`` (n_out, n_paths); every
    non-finite entry is kept, listed and warned about."""
    value, jac = np.asarray(value), np.asarray(jac)
    table = {o: {k: float(jac[i, j]) for j, k in enumerate(paths)} for i, o in enumerate(outputs)}
    bad = [(o, k) for i, o in enumerate(outputs) for j, k in enumerate(paths) if not np.isfinite(jac[i, j])]
    if bad:
        warnings.warn(f"non-finite twin derivatives (d output / d parameter): {bad}", RuntimeWarning, stacklevel=3)
    return {"value": {o: float(value[i]) for i, o in enumerate(outputs)}, "jacobian": table, "nonfinite": bad}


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


@contextlib.contextmanager
def _finite_cone_derivatives():
    """While tracing derivatives: MJX's elliptic-cone line search takes sqrt of each contact's squared tangential
    force, which is exactly 0 for a contact that is not touching (a slot MJX keeps, or a wheel that bounces off
    for one step); sqrt's infinite derivative there times a zero tangent is NaN, and it would poison every
    derivative from then on. Swapping in a sqrt with derivative 0 at 0 changes no value. The swap is local to
    MJX's solver module and undone after tracing; if MJX's layout changes it is skipped (NaNs are then
    reported by :func:`jacobian`)."""
    try:
        from mujoco.mjx._src import solver
    except ImportError:  # pragma: no cover - other MJX layout
        yield
        return
    if getattr(solver, "jp", None) is not jnp:
        yield
        return
    solver.jp = _JnpSqrt0()
    try:
        yield
    finally:
        solver.jp = jnp


@functools.partial(jax.jit, static_argnames=("paths", "outputs", "spf", "n_frames", "mode"))
def _jacobian_jit(mx, p, x0, paths, outputs, spf, n_frames, mode):
    TRACES["jacobian"] += 1

    def f(x):
        q = replace(p, dict(zip(paths, (x[i] for i in range(len(paths))))))
        m = analyse(q, record_row(mx, q, spf, n_frames))[2]
        return jnp.stack([jnp.asarray(getattr(m, o), dtype=x.dtype) for o in outputs])

    return f(x0), (jax.jacfwd if mode == "forward" else jax.jacrev)(f)(x0)

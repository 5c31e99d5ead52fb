"""The fidelity levels behind one interface: ``metrics(params, model)`` and ``simulate(params, model)``.

``paper`` -- the published model (:mod:`pdm._paper`); ``rolling`` -- exact rigid rolling (:mod:`pdm._rolling`);
``twin`` -- the MuJoCo contact twin (:mod:`pdm._twin`), which runs as its own batched simulation.

Functions here take ONE parameter set; :func:`evaluate` is the batched, jitted entry point: it vmaps over a
batch with ``in_axes``, checks every row's validity as data (no exception under jit), evaluates invalid rows on a
safe stand-in parameter set (so neither values nor gradients of valid rows see NaNs) and masks their outputs.
"""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import numpy as np

from . import _metrics, _paper, _rolling
from ._params import Params

__all__ = ["ANALYTIC_MODELS", "MODELS", "evaluate", "metrics", "simulate", "violations"]

ANALYTIC_MODELS = {"paper": _paper, "rolling": _rolling}
MODELS = ("paper", "rolling", "twin")


def _check_model(model: str):
    if model not in MODELS:
        from ._units import ConfigError

        raise ConfigError("model", model, "must be one of " + ", ".join(MODELS))


def violations(p: Params):
    """Bit mask of broken parameter rules (0 = valid) for one parameter set, jittable. Bits: see
    :data:`pdm._metrics.FLAGS`."""
    o, s, c = p.object, p.platform.slope, p.contact
    sizes = jnp.stack([o.r_small, o.r_big, o.wheel_width, o.axle_length, o.axle_radius, o.density])
    bad_sizes = jnp.any(~(sizes > 0)) | ~(o.axle_mass >= 0) | ~(o.axle_radius < o.r_small)
    fr = jnp.stack([c.mu_static, c.mu_dynamic, c.rolling_resistance])
    return (
        jnp.where(~(o.r_big > o.r_small), 1, 0)
        | jnp.where(bad_sizes, 2, 0)
        | jnp.where(~((s > 0) & (s < 0.5 * jnp.pi)), 4, 0)
        | jnp.where(jnp.any(~(fr >= 0)), 8, 0)
        | jnp.where(~((o.axle_length > o.r_big - o.r_small) & (o.axle_length > o.wheel_width)), 16, 0)
    )


def metrics(p: Params, model: str = "rolling") -> _metrics.Metrics:
    """Metrics of one parameter set under an analytical model (the twin runs batched: :func:`evaluate`)."""
    _check_model(model)
    if model == "twin":
        raise ValueError("the twin is a batched simulation: use pdm.evaluate(..., model='twin')")
    return ANALYTIC_MODELS[model].metrics(p)


def simulate(p: Params, model: str = "rolling"):
    """Time-sampled trajectory of one parameter set (``simulation.n_frames`` samples over the duration)."""
    _check_model(model)
    if model == "twin":
        from . import _twin

        return _twin.simulate_one(p)
    return ANALYTIC_MODELS[model].trajectory(p)


def state_at(p: Params, times, model: str = "rolling"):
    """Heading [rad] and small-wheel-centre position [m] (trajectory frame, shape (..., 3)) at ``times`` [s].

    Cubic Hermite interpolation of the simulated trajectory (RK4, error far below 1e-9 rad at the default
    sampling) for the analytical models; linear for the twin's sampled frames.
    """
    tr = simulate(p, model)
    times = jnp.asarray(times, dtype=jnp.result_type(float))
    heading, xy = trajectory_state(tr, times)
    if model != "twin":
        # The small wheel centre is on a circle about the model's pivot: place it exactly at the heading.
        xy0 = tr.small_center[0]
        pivot_r = _pivot_radius(p, model)
        xy = jnp.stack(
            [
                xy0[0] - pivot_r + pivot_r * jnp.cos(heading),
                pivot_r * jnp.sin(heading),
                jnp.broadcast_to(xy0[2], heading.shape),
            ],
            axis=-1,
        )
    return heading, xy


def trajectory_state(tr, times):
    """Heading (cubic Hermite with its rate) and small-wheel-centre xyz (linear) of a sampled trajectory at
    ``times`` [s]."""
    from ._motion import hermite_interp

    heading = hermite_interp(tr.t, tr.theta, tr.theta_dot, times)
    xyz = jnp.stack([jnp.interp(times, tr.t, tr.small_center[:, i]) for i in range(3)], axis=-1)
    return heading, xyz


def _pivot_radius(p: Params, model: str):
    from ._geometry import path_radius, tilted_geometry

    return path_radius(p.object) if model == "paper" else tilted_geometry(p.object).u_s


def stand_in(params: Params) -> Params:
    """The default parameter set with the static settings of ``params`` (so that it has the same pytree
    structure): the valid stand-in evaluated in place of invalid rows."""
    return jax.tree_util.tree_unflatten(jax.tree_util.tree_structure(params), jax.tree_util.tree_leaves(Params()))


def _safe_metrics(p: Params, safe: Params, model: str):
    bad = violations(p)
    valid = bad == 0
    # Double-where: evaluate invalid rows at a valid stand-in so that no NaN reaches valid rows' gradients.
    q = jax.tree_util.tree_map(lambda x, y: jnp.where(valid, x, y), p, safe)
    m = ANALYTIC_MODELS[model].metrics(q)
    nan = jnp.nan
    masked = {
        k: (jnp.where(valid, v, nan) if k not in ("slips", "status", "flags") else v) for k, v in m._asdict().items()
    }
    flags = jnp.where(valid, m.flags, bad)
    masked["flags"] = flags
    masked["status"] = _metrics.status_from_flags(flags)
    masked["slips"] = jnp.where(valid, m.slips, False)
    return _metrics.Metrics(**masked)


@functools.partial(jax.jit, static_argnames=("in_axes", "model"))
def _evaluate_jit(params, in_axes, model, safe):
    return jax.vmap(lambda q: _safe_metrics(q, safe, model), in_axes=(in_axes,))(params)


DEFAULT_CHUNK = 32768


def evaluate(params: Params, in_axes, model: str = "rolling", chunk_size: int | None = None) -> _metrics.Metrics:
    """Metrics for a batch: ``params`` with leaves batched along axis 0 where ``in_axes`` says 0.

    Returns :class:`~pdm.Metrics` of arrays of shape (N,). Invalid rows carry NaN values, ``status`` 2 and the
    broken rules in ``flags``. Batches larger than ``chunk_size`` (default 32768) run as fixed-shape chunks (the
    last one padded) so that one compiled function is reused and memory stays bounded; chunks are dealt round-
    robin to the local devices (both CPU cores with ``--xla_force_host_platform_device_count=2``, or all GPUs)
    and dispatched asynchronously, so the devices work concurrently.
    """
    _check_model(model)
    if model == "twin":
        from . import _twin

        return _twin.evaluate(params, in_axes)
    chunk = int(chunk_size or DEFAULT_CHUNK)
    flat_p, tree = jax.tree_util.tree_flatten(params)
    flat_a = jax.tree_util.tree_flatten(in_axes, is_leaf=lambda x: x is None)[0]
    sizes = {np.shape(x)[0] for x, a in zip(flat_p, flat_a) if a == 0}
    n = sizes.pop() if sizes else 1
    safe = stand_in(params)
    if n <= chunk:
        return _evaluate_jit(shard_batch(params, in_axes), in_axes, model, safe)
    devices = jax.local_devices()
    outs = []
    for k, start in enumerate(range(0, n, chunk)):
        idx = np.minimum(np.arange(start, start + chunk), n - 1)  # pad the last chunk with its last row
        dev = devices[k % len(devices)]
        part = [jax.device_put(np.asarray(x)[idx], dev) if a == 0 else x for x, a in zip(flat_p, flat_a)]
        outs.append(_evaluate_jit(jax.tree_util.tree_unflatten(tree, part), in_axes, model, safe))
    return jax.tree_util.tree_map(lambda *xs: np.concatenate([np.asarray(x) for x in xs])[:n], *outs)


def shard_batch(params: Params, in_axes):
    """Spread the batched leaves over all local devices along the batch axis (both CPU cores when JAX runs with
    ``--xla_force_host_platform_device_count=2``; every GPU on a multi-GPU host). The jitted vmap then runs
    SPMD-partitioned. No-op on one device or when the batch does not divide evenly."""
    devices = jax.local_devices()
    flat_p, tree = jax.tree_util.tree_flatten(params)
    flat_a = jax.tree_util.tree_flatten(in_axes, is_leaf=lambda x: x is None)[0]
    leaves = [x for x, a in zip(flat_p, flat_a) if a == 0]
    if len(devices) < 2 or not leaves or leaves[0].shape[0] % len(devices):
        return params
    from jax.sharding import Mesh, NamedSharding, PartitionSpec

    mesh = Mesh(np.array(devices), ("batch",))
    batched = NamedSharding(mesh, PartitionSpec("batch"))
    out = [jax.device_put(x, batched) if a == 0 else x for x, a in zip(flat_p, flat_a)]
    return jax.tree_util.tree_unflatten(tree, out)

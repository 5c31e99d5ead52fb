"""Rows of a batch: the one implementation of sizing, slicing, chunking, padding, masking and sharding.

A batch is a :class:`~pdm.Params` whose leaves are arrays along axis 0 where ``in_axes`` says 0 (see
:func:`pdm.batch`). Invalid rows are *data*: every row's broken rules are computed by
:func:`pdm.core.params.violations`, the row is evaluated on a valid stand-in instead (so that neither values nor
gradients of valid rows can see a NaN: the double-``where`` pattern), and its outputs are masked afterwards.
Batches run in fixed-size chunks, the last one padded by repeating its last row, so one compiled function serves
every chunk; a chunk is spread over all local devices when their number divides it.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from ..core import metrics as _metrics
from ..core.params import Params, get, no_validation, violations

__all__ = [
    "UNIFORM_PATHS",
    "batch_size",
    "check_uniform",
    "chunks",
    "first_row",
    "is_axis",
    "leaf_axes",
    "mask_metrics",
    "masked",
    "place",
    "replicate",
    "shard",
    "stand_in",
    "take_rows",
]

#: Leaves that set the step count of a time-stepped model: one value per batch.
UNIFORM_PATHS = ("simulation.duration", "twin.timestep")


def is_axis(x) -> bool:
    """Leaf predicate for ``in_axes`` trees (None or an int)."""
    return x is None or isinstance(x, int)


def leaf_axes(in_axes) -> list:
    """The axis (0 or None) of every leaf of a batch, in ``jax.tree_util.tree_leaves`` order."""
    return jax.tree_util.tree_leaves(in_axes, is_leaf=is_axis)


def batch_size(params: Params, in_axes) -> int:
    """N, the common length of the batched leaves (1 when nothing is batched)."""
    sizes = {int(np.shape(x)[0]) for x, a in zip(jax.tree_util.tree_leaves(params), leaf_axes(in_axes)) if a == 0}
    if len(sizes) > 1:
        raise ValueError(f"batched leaves have different lengths: {sorted(sizes)}")
    return sizes.pop() if sizes else 1


def check_uniform(in_axes, paths=UNIFORM_PATHS):
    """Refuse a batch that varies a leaf that must be uniform (it sets the step count)."""
    for path in paths:
        if get(in_axes, path) == 0:
            raise ValueError(f"{path} must be the same for the whole batch (it sets the step count)")


def take_rows(params: Params, in_axes, idx) -> Params:
    """Rows ``idx`` (an int array, or one int for an unbatched row) of the batched leaves (NumPy, on the host)."""
    leaves, tree = jax.tree_util.tree_flatten(params)
    return jax.tree_util.tree_unflatten(
        tree, [_take(x, idx) if a == 0 else x for x, a in zip(leaves, leaf_axes(in_axes))]
    )


def _take(x, idx):
    """Rows of one leaf: NumPy on the host, JAX indexing for a traced leaf (a batch under ``jax.grad``)."""
    return x[idx] if isinstance(x, jax.core.Tracer) else np.asarray(x)[idx]


def first_row(params: Params, in_axes) -> Params:
    """Row 0 as an unbatched parameter set (not validated: it supplies static and uniform settings)."""
    with no_validation():
        return take_rows(params, in_axes, 0)


def chunks(n: int, size: int):
    """Row indices of fixed-size chunks covering 0..n-1, the last one padded by repeating row n-1 (so every chunk
    has one shape and reuses one compiled function). Yields (indices (size,), number of real rows)."""
    for start in range(0, n, size):
        yield np.minimum(np.arange(start, start + size), n - 1), min(size, n - start)


def stand_in(p: Params) -> Params:
    """The valid row evaluated in place of invalid ones: the defaults for object, platform and contact, ``p``'s
    static settings and its (uniform) simulation and twin leaves, so that it has ``p``'s pytree structure and
    step count. ``p`` is one row (see :func:`first_row`)."""
    with no_validation():
        d = Params(vehicle=p.vehicle)  # a vehicle's parts are kept (no row rule tests them yet: docs/vehicle.md)
        leaves_p, tree = jax.tree_util.tree_flatten(p)
    leaves_d = jax.tree_util.tree_leaves(d)
    paths = [jax.tree_util.keystr(k) for k, _ in jax.tree_util.tree_flatten_with_path(p)[0]]
    keep = (".simulation", ".twin", ".vehicle")
    out = [lp if k.startswith(keep) else ld for k, lp, ld in zip(paths, leaves_p, leaves_d)]
    with no_validation():
        return jax.tree_util.tree_unflatten(tree, out)


def masked(p: Params, safe: Params):
    """(the row actually evaluated, its violation bits) for one parameter set (traceable)."""
    bad = violations(p)
    return jax.tree_util.tree_map(lambda x, y: jnp.where(bad == 0, x, y), p, safe), bad


def mask_metrics(m: _metrics.Metrics, bad) -> _metrics.Metrics:
    """Invalid rows: NaN values, the broken rules as flags, status 'invalid'."""
    valid = bad == 0
    out = {k: (jnp.where(valid, v, jnp.nan) if k not in _metrics.NON_FLOAT else v) for k, v in m._asdict().items()}
    flags = jnp.where(valid, m.flags, bad)
    out["flags"] = flags
    out["status"] = _metrics.status_from_flags(flags)
    out["slips"] = jnp.where(valid, m.slips, False)
    out["window_limited"] = jnp.where(valid, m.window_limited, False)
    return _metrics.Metrics(**out)


def _mesh():
    devices = jax.local_devices()
    if len(devices) < 2:
        return None
    from jax.sharding import Mesh

    return Mesh(np.array(devices), ("rows",))


def shard(rows: Params, in_axes, size: int) -> Params:
    """Spread a chunk's batched leaves over all local devices along the rows (both CPU cores with
    ``setup_jax(host_devices=2)``; every GPU of a multi-GPU host); the jitted vmap then runs SPMD-partitioned.
    Unchanged on one device or when the device count does not divide ``size``."""
    mesh = _mesh()
    if mesh is None or size % mesh.size:
        return rows
    from jax.sharding import NamedSharding, PartitionSpec

    split = NamedSharding(mesh, PartitionSpec("rows"))
    leaves, tree = jax.tree_util.tree_flatten(rows)
    return jax.tree_util.tree_unflatten(
        tree, [jax.device_put(x, split) if a == 0 else x for x, a in zip(leaves, leaf_axes(in_axes))]
    )


def place(rows: Params, in_axes, device) -> Params:
    """Put a chunk's batched leaves on one device (chunks dealt round-robin: each device runs whole chunks, no
    cross-device step inside a compiled call)."""
    leaves, tree = jax.tree_util.tree_flatten(rows)
    return jax.tree_util.tree_unflatten(
        tree, [jax.device_put(x, device) if a == 0 else x for x, a in zip(leaves, leaf_axes(in_axes))]
    )


def replicate(tree, size: int):
    """Place ``tree`` (e.g. an ``mjx.Model`` template) on every device when :func:`shard` splits a chunk."""
    mesh = _mesh()
    if mesh is None or size % mesh.size:
        return tree
    from jax.sharding import NamedSharding, PartitionSpec

    return jax.device_put(tree, NamedSharding(mesh, PartitionSpec()))

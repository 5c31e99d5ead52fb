"""The contact twin behind the one model interface (:class:`pdm.models.protocol.BatchedModel`): how its batches
are chunked, the per-row MJX kernel, the native MuJoCo host pipeline, and its derivative modes.

The engine (:mod:`pdm.models.batch`) asks this object, never the name 'twin':

* MJX (``twin.backend: mjx``, and every AD derivative whatever the backend): a per-row kernel
  :class:`TwinKernel` traced inside the engine's compiled chunk, with the ``mjx.Model`` template as context;
* native MuJoCo (``twin.backend: mujoco``): a host pipeline per chunk (:meth:`TwinModel.host_chunk`: model fields
  in JAX, a ``mujoco.batch`` rollout, the same analysis in JAX);
* ``twin.derivatives: central``: central differences of native runs (:meth:`TwinModel.central_differences`).
"""

from __future__ import annotations

import dataclasses
import functools

import jax
import numpy as np

from ...core import registry as _registry
from ...core.params import Params, replace
from .. import rows
from ..protocol import ChunkPlan
from . import analysis as twin_analysis
from . import mjx as twin_mjx
from . import native as twin_native
from .mjcf import frame_timestep, initial_qpos, model_fields

__all__ = ["MODEL", "NATIVE_MIN_CHUNK", "TwinKernel", "TwinModel"]

NATIVE_MIN_CHUNK = 1024  # native twin: rows per mujoco.batch call (few calls keep the thread pool busy)


@dataclasses.dataclass(frozen=True)
class TwinKernel:
    """The twin's metrics of one row on MJX (hashable: a static argument of the engine's compiled chunks), with
    its static step layout: ``spf`` steps per frame, ``n_frames`` frames. ``blocked`` False: a simulation's working
    set is its own, the engine does not cut its chunks into cache-sized blocks."""

    spf: int
    n_frames: int
    blocked = False

    def __call__(self, p: Params, ctx):
        return twin_mjx.run_row(ctx, p, self.spf, self.n_frames)[2]


@functools.partial(jax.jit, static_argnames=("in_axes",))
def _native_inputs(chunk, in_axes, safe):
    """Per-row model fields (dict of (C, ...)), initial qpos (C, 7) of the rows actually simulated."""

    def one(p):
        q, _ = rows.masked(p, safe)
        return model_fields(q), initial_qpos(q)

    return jax.vmap(one, in_axes=(in_axes,))(chunk)


@functools.partial(jax.jit, static_argnames=("in_axes",))
def _native_analyse(chunk, in_axes, safe, rec):
    def one(p, r):
        q, bad = rows.masked(p, safe)
        return rows.mask_metrics(twin_analysis.analyse(q, r)[2], bad)

    return jax.vmap(one, in_axes=(in_axes, 0))(chunk, rec)


@functools.partial(jax.jit, static_argnames=("in_axes", "spf", "n_frames"))
def _mjx_record_chunk(mx, chunk, in_axes, safe, spf, n_frames):
    return jax.vmap(lambda p: twin_mjx.record_row(mx, rows.masked(p, safe)[0], spf, n_frames), in_axes=(in_axes,))(
        chunk
    )


_analyse_one = jax.jit(twin_analysis.analyse)  # one wrapper: compiled once per shape and process


class TwinModel:
    """The twin (:class:`pdm.models.protocol.BatchedModel`)."""

    info = _registry.get("twin")

    def plan(self, p0: Params, n: int, chunk_size: int | None, derivatives: bool = False) -> ChunkPlan:
        """MJX: ``twin.chunk_size`` rows (small batches padded to a power of two), the template as context;
        native: at least :data:`NATIVE_MIN_CHUNK` rows per host call, no kernel."""
        _, spf = frame_timestep(p0)
        if p0.twin.backend == "mjx" or derivatives:
            size = int(chunk_size) if chunk_size else twin_mjx.chunk_rows(p0, n)
            return ChunkPlan(size, TwinKernel(spf, int(p0.simulation.n_frames)), twin_mjx.template(p0))
        size = int(chunk_size) if chunk_size else max(1, min(max(int(p0.twin.chunk_size), NATIVE_MIN_CHUNK), n))
        return ChunkPlan(size, None, None)

    def check_uniform(self, in_axes) -> None:
        rows.check_uniform(in_axes)

    def host_record(self, chunk, in_axes, safe) -> twin_analysis.TwinRecord:
        """The per-frame records of a chunk on native MuJoCo (its rows' model fields written into one template)."""
        fields, q0 = _native_inputs(chunk, in_axes, safe)
        return twin_native.native_record(safe, {k: np.asarray(v) for k, v in fields.items()}, np.asarray(q0))

    def host_chunk(self, chunk, in_axes, safe):
        return _native_analyse(chunk, in_axes, safe, self.host_record(chunk, in_axes, safe))

    def record_chunk(self, chunk, in_axes, safe, plan: ChunkPlan, ctx):
        """Per-frame records of one chunk: on the host (``plan.kernel`` None) or on MJX with the template ``ctx``."""
        if plan.kernel is None:
            return self.host_record(chunk, in_axes, safe)
        return _mjx_record_chunk(ctx, chunk, in_axes, safe, plan.kernel.spf, plan.kernel.n_frames)

    def record_one(self, p: Params) -> twin_analysis.TwinRecord:
        """The per-frame twin record of one parameter set on ``p.twin.backend``."""
        if p.twin.backend == "mjx":
            return twin_mjx.record_one(p)
        fields = jax.tree_util.tree_map(lambda x: np.asarray(x)[None], model_fields(p))
        rec = twin_native.native_record(p, fields, np.asarray(initial_qpos(p))[None])
        return twin_analysis.TwinRecord(*(x[0] for x in rec))

    def simulate_one(self, p: Params):
        """(Trajectory, TwinSlip, Metrics) of one parameter set (:func:`pdm.models.twin.analysis.analyse`)."""
        return _analyse_one(p, self.record_one(p))

    def derivative_context(self):
        return twin_mjx.finite_cone_derivatives()

    def check_derivatives(self, p0: Params, mode: str) -> None:
        if mode == "reverse" and int(p0.twin.iterations) != 1:
            raise ValueError("reverse mode needs twin.iterations = 1 (MJX's constraint solver is a while_loop)")

    def central_differences(self, p0: Params) -> bool:
        return p0.twin.derivatives == "central"

    def host_params(self, p0: Params) -> Params:
        """``p0`` on the host backend (central differences run native MuJoCo)."""
        return replace(p0, {"twin.backend": "mujoco"})


#: This model behind the one interface; registered in :mod:`pdm.core.registry`.
MODEL = TwinModel()

"""The one interface of a fidelity level: what the engine (:mod:`pdm.models.batch`) may ask a model.

Every model is an object with ``info`` (its :class:`pdm.core.registry.ModelInfo`: name, display name,
:class:`~pdm.core.registry.Capability` flags, settings section). What else it provides follows from its
capabilities:

* ``ROW_KERNEL`` -- :class:`RowModel`: ``metrics(p) -> Metrics`` and ``trajectory(p) -> Trajectory``, pure JAX of ONE
  :class:`~pdm.core.params.Params` (the engine vmaps, blocks and jits them); with ``ON_CIRCLE`` also
  ``pivot_radius(p)`` [m], the radius of the circle the small wheel centre moves on (about its pivot);
* ``BATCHED`` -- :class:`BatchedModel`: a pipeline over whole chunks (the twin: MJX with a per-batch template, or
  native MuJoCo on the host), see its methods.

The analytical models are :class:`AnalyticModel` values (a frozen dataclass of their functions: hashable, so the
engine's compiled chunk functions take the kernel as a static argument).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any, NamedTuple, Protocol, runtime_checkable

from ..core.metrics import Metrics
from ..core.params import Params
from ..core.registry import ModelInfo
from ..core.trajectory import Trajectory

__all__ = ["AnalyticModel", "BatchedModel", "ChunkPlan", "Model", "RowModel"]


@runtime_checkable
class Model(Protocol):
    """Any fidelity level."""

    info: ModelInfo


@runtime_checkable
class RowModel(Model, Protocol):
    """A pure-JAX model of one parameter set (capability ``ROW_KERNEL``)."""

    def metrics(self, p: Params) -> Metrics: ...

    def trajectory(self, p: Params) -> Trajectory: ...


class ChunkPlan(NamedTuple):
    """How a batched model runs one batch: ``size`` rows per chunk; ``kernel`` a hashable callable
    ``(p, ctx) -> Metrics`` of one row traced inside the engine's compiled chunk (None: a host pipeline,
    :meth:`BatchedModel.host_chunk`); ``ctx`` the per-batch context the kernel reads (e.g. an ``mjx.Model``
    template; replicated or placed on each device by the engine)."""

    size: int
    kernel: Callable | None
    ctx: Any = None


@runtime_checkable
class BatchedModel(Model, Protocol):
    """A model that runs whole chunks (capability ``BATCHED``)."""

    def plan(self, p0: Params, n: int, chunk_size: int | None, derivatives: bool) -> ChunkPlan:
        """The chunking of a batch of ``n`` rows whose first row is ``p0`` (``derivatives``: for jacobian)."""
        ...

    def host_chunk(self, chunk: Params, in_axes, safe: Params) -> Metrics:
        """Metrics of one chunk by the host pipeline (invalid rows already replaced by ``safe``: masked here)."""
        ...

    def check_uniform(self, in_axes) -> None:
        """Refuse a batch whose static layout differs between rows."""
        ...

    def simulate_one(self, p: Params):
        """(Trajectory, slip, Metrics) of one parameter set."""
        ...

    def derivative_context(self):
        """A context manager in force while the engine traces derivatives of this model."""
        ...

    def check_derivatives(self, p0: Params, mode: str) -> None:
        """Refuse a derivative mode this batch cannot do (a one-line message)."""
        ...

    def central_differences(self, p0: Params) -> bool:
        """True when this batch's derivatives are central differences of host runs (not AD)."""
        ...


@dataclasses.dataclass(frozen=True)
class AnalyticModel:
    """A :class:`RowModel` made of plain functions. ``pivot_radius`` only with capability ``ON_CIRCLE``."""

    info: ModelInfo
    metrics: Callable[[Params], Metrics]
    trajectory: Callable[[Params], Trajectory]
    pivot_radius: Callable[[Params], Any] | None = None

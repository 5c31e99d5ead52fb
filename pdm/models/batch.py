"""The fidelity levels behind one interface, and the one batch engine that evaluates and differentiates them.

``paper`` -- the published model (:mod:`pdm.models.paper`); ``rolling`` -- exact rigid rolling
(:mod:`pdm.models.rolling`); ``twin`` -- the MuJoCo contact twin (:mod:`pdm.models.twin`), native MuJoCo or MJX;
``penalty`` -- ADAMS-style penalty contact with regularised friction in JAX (:mod:`pdm.models.penalty`).

* :func:`metrics` / :func:`simulate` / :func:`state_at` take ONE parameter set;
* :func:`evaluate` (metrics) and :func:`jacobian` (forward-mode derivatives of metrics w.r.t. parameters) take a
  batch: ``params`` with leaves batched along axis 0 where ``in_axes`` says 0. Both run the same machinery for
  every model (:mod:`pdm.models.rows`): fixed-size chunks (the last padded), invalid rows evaluated on a valid
  stand-in and masked (status 'invalid', the broken rules in ``flags``), whole chunks dealt round-robin to the
  local devices (a lone chunk of the twin on MJX sharded over them instead) and dispatched asynchronously, up to
  :data:`MAX_IN_FLIGHT` ahead of the one being collected; inside an analytical model's chunk, ``lax.map`` over
  cache-sized blocks of :data:`BLOCK_ROWS` rows.

What differs per model is only the *kernel*, the function of one row: a per-row model's ``metrics(p)``; a batched
model's :class:`~pdm.models.protocol.ChunkPlan` kernel (the twin on MJX: ``analyse(record_row(template, p))``) or
its host pipeline (the twin on native MuJoCo: its model fields, a ``mujoco.batch`` rollout, the same analysis). The twin's derivatives are always MJX forward mode at the twin's
settings, whichever backend runs its forward pass (native MuJoCo has no derivatives); see ``docs/twin.md`` for
which of them are reliable.

The engine asks the model object (:mod:`pdm.models.registry`, :mod:`pdm.models.protocol`) for its capabilities
and kernels, never its name. Adding a model: one module defining ``MODEL`` and one line in
:mod:`pdm.core.registry`; ``docs/architecture.md`` walks through it.
"""

from __future__ import annotations

import dataclasses
import functools
import warnings
from collections import deque
from collections.abc import Callable, Sequence

import jax
import jax.numpy as jnp
import numpy as np

from ..core import kernels as _kernels
from ..core import metrics as _metrics
from ..core import registry as _registry
from ..core.derivatives import plain_ad_active
from ..core.errors import ConfigError
from ..core.metrics import DIFFERENTIABLE_OUTPUTS
from ..core.motion import hermite_interp
from ..core.names import did_you_mean
from ..core.params import Params, get, leaf_paths, replace
from ..core.params import batch as make_batch
from ..core.registry import Capability
from . import rows
from .protocol import ChunkPlan
from .registry import model as _model
from .twin import analysis as twin_analysis

__all__ = [
    "ANALYTIC_MODELS",  # noqa: F822 (module __getattr__: a view of the registry)
    "DIFFERENTIABLE_OUTPUTS",
    "MODELS",  # noqa: F822
    "evaluate",
    "jacobian",
    "jacobian_table",
    "metrics",
    "simulate",
    "state_at",
    "trajectory_state",
]

DEFAULT_CHUNK = 32768  # analytical models: rows per compiled call
MAX_IN_FLIGHT = 4  # chunks dispatched ahead of the one being copied back: the devices never wait for the host


def __getattr__(name: str):
    """``MODELS`` (every registered name) and ``ANALYTIC_MODELS`` (name -> per-row model object): derived views of
    the registry (:mod:`pdm.core.registry`), computed on access so that a model registered later is in them."""
    if name == "MODELS":
        return _registry.names()
    if name == "ANALYTIC_MODELS":
        return {n: _model(n) for n in _registry.analytic_names()}
    if name == "NATIVE_MIN_CHUNK":
        from .twin.model import NATIVE_MIN_CHUNK

        return NATIVE_MIN_CHUNK
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def check_model(model: str, params: Params | None = None):
    """A :class:`ConfigError` unless ``model`` is registered and, for a parameter set with a vehicle, runs one
    (capability ``VEHICLE``)."""
    info = _registry.get(model)
    if params is not None and params.vehicle is not None and not info.has(Capability.VEHICLE):
        raise ConfigError(
            "model", model, "does not run a vehicle (vehicle:): use " + " or ".join(_registry.vehicle_models())
        )


def _row_model(model: str, what: str, p: Params | None = None):
    """The per-row model object of ``model`` (a batched model has no function of one parameter set)."""
    check_model(model, p)
    m = _model(model)
    if not m.info.has(Capability.ROW_KERNEL):
        raise ValueError(f"the {model} is a batched simulation: use pdm.{what}(..., model={model!r})")
    return m


# ----------------------------------------------------------------------------------------------- one parameter set
def metrics(p: Params, model: str = "rolling") -> _metrics.Metrics:
    """Metrics of one parameter set under an analytical model (jittable; the twin runs batched: :func:`evaluate`)."""
    return _row_model(model, "evaluate", p).metrics(p)


def simulate(p: Params, model: str = "rolling"):
    """Time-sampled :class:`~pdm.Trajectory` of one parameter set (``simulation.n_frames`` samples).

    Analytical models run as one compiled call per (model, static settings) and process: from host code, the
    trajectory's thousands of small operations would otherwise each dispatch (and first compile) on their own --
    tens of seconds of a fit's report on 2 cores. Inside a JAX transformation the call is inlined as usual."""
    check_model(model, p)
    m = _model(model)
    if not m.info.has(Capability.ROW_KERNEL):
        return m.simulate_one(p)[0]
    return _trajectory(p, m)


@functools.partial(jax.jit, static_argnames=("model",))
def _trajectory(p: Params, model):
    return model.trajectory(p)


def trajectory_state(tr, times):
    """Heading (cubic Hermite with its rate) and small-wheel-centre xyz (linear) of a sampled trajectory at
    ``times`` [s]."""
    heading = hermite_interp(tr.t, tr.theta, tr.theta_dot, times)
    xyz = jnp.stack([jnp.interp(times, tr.t, tr.small_center[:, i]) for i in range(3)], axis=-1)
    return heading, xyz


def state_at(p: Params, times, model: str = "rolling"):
    """Heading [rad] and small-wheel-centre position [m] (trajectory frame, shape (..., 3)) at ``times`` [s].

    Cubic Hermite interpolation of the simulated trajectory (RK4, error far below 1e-9 rad at the default
    sampling) for the analytical models; linear for the twin's sampled frames.
    """
    times = jnp.asarray(times, dtype=jnp.result_type(float))
    check_model(model, p)
    m = _model(model)
    if not m.info.has(Capability.ROW_KERNEL):  # a batched simulation is host code (native MuJoCo or a jitted MJX run)
        return _trajectory_state(simulate(p, model), times)
    return _state_at(p, times, m)


_trajectory_state = jax.jit(trajectory_state)


@functools.partial(jax.jit, static_argnames=("model",))
def _state_at(p: Params, times, model):
    """:func:`state_at` of an analytical model, one compiled call per (model, static settings, shape of times)."""
    tr = model.trajectory(p)
    heading, xy = trajectory_state(tr, times)
    if model.info.has(Capability.ON_CIRCLE) and p.vehicle is None:  # a vehicle's reference axle may be at any angle
        # The small wheel centre is on a circle about the model's pivot: place it exactly at the heading.
        xy0 = tr.small_center[0]
        pivot_r = model.pivot_radius(p)
        xy = jnp.stack(
            [
                xy0[0] - pivot_r + pivot_r * jnp.cos(heading),
                pivot_r * jnp.sin(heading),
                jnp.broadcast_to(xy0[2], heading.shape),
            ],
            axis=-1,
        )
    return heading, xy


# --------------------------------------------------------------------------------------------------------- kernels
@dataclasses.dataclass(frozen=True)
class _RowKernel:
    """The traced metrics of one row of a per-row model (hashable: a static argument of the compiled chunk
    functions; a batched model brings its own kernel, :class:`~pdm.models.protocol.ChunkPlan`). ``blocked``: the
    chunk is evaluated in cache-sized blocks (:func:`_blocked_vmap`)."""

    metrics: Callable
    blocked = True

    def __call__(self, p: Params, _ctx):  # the kernel interface (p, ctx); a per-row model has no context
        return self.metrics(p)


def _masked_metrics(p, safe, kernel, ctx):
    q, bad = rows.masked(p, safe)
    return rows.mask_metrics(kernel(q, ctx), bad)


#: Rows per cache-sized block inside an analytical model's compiled chunk (``lax.map`` over blocks, ``vmap``
#: within): a chunk's intermediates then stay in cache. Measured on this project's 2-core machine
#: (benchmarks/README.md): 10^6 rolling rows 3.46 s with 32,768-row kernels, 2.48 s with 4,096-row ones.
BLOCK_ROWS = 4096
#: The same for a chunk's Jacobian (every intermediate carries k tangents; measured where it is used).
JACOBIAN_BLOCK_ROWS = 256


def _blocked_vmap(f, chunk, in_axes, kernel, block: int = 0):
    """``jax.vmap(f, in_axes=(in_axes,))(chunk)``, evaluated in blocks of ``block`` (default :data:`BLOCK_ROWS`)
    rows by ``lax.map`` for a kernel that is ``blocked`` when the chunk divides into them (same values, a smaller
    working set).

    Why not ``jax.lax.map(f, rows, batch_size=block)``: measured slower here (benchmarks/README.md, issue 20:
    262,144 rolling rows 17.8 s against 10.2 s for this reshape-and-map, same session, loaded 2-core machine)."""
    block = block or BLOCK_ROWS
    size = rows.batch_size(chunk, in_axes)
    if not kernel.blocked or size <= block or size % block:
        return jax.vmap(f, in_axes=(in_axes,))(chunk)
    nb = size // block
    leaves, tree = jax.tree_util.tree_flatten(chunk)
    axes = rows.leaf_axes(in_axes)
    blocks = [x.reshape((nb, block, *x.shape[1:])) if a == 0 else x for x, a in zip(leaves, axes)]

    def one_block(i):
        sub = jax.tree_util.tree_unflatten(tree, [x[i] if a == 0 else x for x, a in zip(blocks, axes)])
        return jax.vmap(f, in_axes=(in_axes,))(sub)

    out = jax.lax.map(one_block, jnp.arange(nb))
    return jax.tree_util.tree_map(lambda y: y.reshape((size, *y.shape[2:])), out)


# ``plain``: whether :func:`pdm.core.derivatives.plain_ad` was on when the call was traced -- part of the compiled
# functions' cache key, so that the switch (read at trace time) is never answered by a function traced without it.
@functools.partial(jax.jit, static_argnames=("in_axes", "kernel", "plain"))
def _chunk_metrics(chunk, in_axes, safe, ctx, kernel, plain=False):
    return _blocked_vmap(lambda p: _masked_metrics(p, safe, kernel, ctx), chunk, in_axes, kernel)


@functools.partial(jax.jit, static_argnames=("in_axes", "kernel", "outputs", "wrt", "mode", "plain"))
def _chunk_jacobian(chunk, in_axes, safe, ctx, kernel, outputs, wrt, mode, plain=False):
    def one(p):
        x0 = jnp.stack([jnp.asarray(get(p, w), dtype=float) for w in wrt])

        def f(x):
            m = _masked_metrics(replace(p, dict(zip(wrt, x))), safe, kernel, ctx)
            y = jnp.stack([jnp.asarray(getattr(m, o), dtype=float) for o in outputs])
            return y, y

        jac, y = (jax.jacfwd if mode == "forward" else jax.jacrev)(f, has_aux=True)(x0)
        invalid = rows.masked(p, safe)[1] != 0
        # NaN, not 0, where a row is invalid or an output is not finite (t_quarter = inf when the quarter turn is
        # never reached: its derivative is undefined, not zero)
        undefined = invalid | ~jnp.isfinite(y)[:, None]
        return y, jnp.where(undefined, jnp.nan, jac), x0

    # k tangents multiply the working set: smaller blocks. Measured (issue 30, 32,768 rows x 13 tangents, 2 cores,
    # one session): 0.30 s in blocks of 128-256 rows, 0.33 s of 512, 0.37 s of 1,024, 0.35-0.37 s of 2,048-4,096
    # (earlier: 65,536 rows 0.80 s in blocks of 2,048 against 1.13 s unblocked)
    return _blocked_vmap(one, chunk, in_axes, kernel, block=JACOBIAN_BLOCK_ROWS)


def _kept_name(model: str, kernel) -> str | None:
    """The name of a chunk's kernel for a kernel store (:mod:`pdm.core.kernels`): a per-row model's metrics
    defined in pdm, whose source is in every key; None (traced in every process) for anything else -- a model
    defined outside pdm, a batched model's plan."""
    if not isinstance(kernel, _RowKernel):
        return None
    module, qualname = getattr(kernel.metrics, "__module__", "") or "", getattr(kernel.metrics, "__qualname__", "")
    if not module.startswith("pdm.") or not qualname or "<" in qualname:
        return None
    return f"pdm.models.batch._chunk_metrics[{model}: {module}.{qualname}]"


def _setup(params, in_axes, model: str, chunk_size: int | None, derivatives: bool = False):
    """(n, the model, stand-in, :class:`~pdm.models.protocol.ChunkPlan`) of a batch: the model's chunking policy."""
    check_model(model, params)
    m = _model(model)
    n = rows.batch_size(params, in_axes)
    p0 = rows.first_row(params, in_axes)
    safe = rows.stand_in(p0)
    if m.info.has(Capability.ROW_KERNEL):
        # A batch of one default chunk or less is cut into one chunk per device, dealt round-robin like the rest
        # (a chunk split over the devices by sharding would cross devices inside the blocked lax.map).
        ndev = len(jax.local_devices())
        size = int(chunk_size) if chunk_size else min(DEFAULT_CHUNK, -(-n // ndev))
        return n, m, safe, ChunkPlan(size, _RowKernel(m.metrics), None)
    m.check_uniform(in_axes)
    return n, m, safe, m.plan(p0, n, chunk_size, derivatives)


def _traced(tree) -> bool:
    return any(isinstance(x, jax.core.Tracer) for x in jax.tree_util.tree_leaves(tree))


def _map_chunks(params, in_axes, n: int, size: int, run: Callable, ctx=None, progress=None):
    """Run ``run(chunk, ctx)`` over fixed-size chunks, up to :data:`MAX_IN_FLIGHT` ahead (JAX dispatch is asynchronous), and
    concatenate the real rows of every output leaf (NumPy). ``progress(k)`` after each chunk's k rows are done."""
    outs, inflight = [], deque()
    devices = jax.local_devices()
    # One chunk: split it over the devices. Several: deal whole chunks round-robin (faster on CPU host devices:
    # no cross-device step inside a compiled call).
    round_robin = n > size and len(devices) > 1
    if round_robin:
        ctxs = [jax.device_put(ctx, d) for d in devices] if ctx is not None else [None] * len(devices)
    else:
        ctx = rows.replicate(ctx, size) if ctx is not None else None

    def collect():
        out, real = inflight.popleft()
        out = jax.tree_util.tree_map(lambda x: np.asarray(x)[:real], out)
        outs.append(out)
        if progress is not None:
            progress(real)

    for k, (idx, real) in enumerate(rows.chunks(n, size)):
        chunk = rows.take_rows(params, in_axes, idx)
        if round_robin:
            d = k % len(devices)
            inflight.append((run(rows.place(chunk, in_axes, devices[d]), ctxs[d]), real))
        else:
            inflight.append((run(rows.shard(chunk, in_axes, size), ctx), real))
        if len(inflight) > MAX_IN_FLIGHT:
            collect()
    while inflight:
        collect()
    return jax.tree_util.tree_map(lambda *xs: np.concatenate(xs), *outs)


def evaluate(params: Params, in_axes, model: str = "rolling", chunk_size: int | None = None, progress=None):
    """Metrics for a batch: :class:`~pdm.Metrics` of NumPy arrays of shape (N,).

    Invalid rows carry NaN values, status 'invalid' and the broken rules in ``flags``; a twin simulation that
    blows up is status 'failed' (flag 256). ``chunk_size`` rows per compiled call (default: 32,768 for the
    analytical models, ``twin.chunk_size`` for MJX, >= 1,024 for native MuJoCo); the last chunk is padded so that
    one compiled function serves every chunk. For the twin, ``simulation.duration`` and ``twin.timestep`` must not
    vary within the batch (they set the step count). ``progress(k)`` is called as chunks of k rows finish.
    """
    n, m, safe, plan = _setup(params, in_axes, model, chunk_size)
    kernel = plan.kernel
    if kernel is not None and _traced(params):
        # Under a JAX transformation (jax.grad of a loss over a batch): one traced call, no chunks, no host copy.
        return _chunk_metrics(params, in_axes, safe, plan.ctx, kernel, plain_ad_active())
    if kernel is None:  # a host pipeline per chunk (native MuJoCo)
        run = lambda chunk, _ctx: m.host_chunk(chunk, in_axes, safe)  # noqa: E731
    else:
        plain = plain_ad_active()
        fun = lambda chunk, safe, c: _chunk_metrics(chunk, in_axes, safe, c, kernel, plain)  # noqa: E731
        name, statics = _kept_name(model, kernel), f"in_axes={in_axes!r} plain={plain}"
        run = lambda chunk, c: _kernels.call(name, fun, statics, chunk, safe, c)  # noqa: E731
    return _metrics.Metrics(*_map_chunks(params, in_axes, n, plan.size, run, plan.ctx, progress))


def jacobian(
    params: Params,
    in_axes,
    model: str = "rolling",
    outputs: Sequence[str] = DIFFERENTIABLE_OUTPUTS,
    wrt: Sequence[str] | None = None,
    chunk_size: int | None = None,
    mode: str = "forward",
    progress=None,
) -> dict[str, np.ndarray]:
    """Derivatives of ``outputs`` w.r.t. the parameters ``wrt`` (dotted paths; default: those batched in
    ``in_axes``) at every row of a batch, SI units.

    Returns ``{"value": (N, n_out), "jacobian": (N, n_out, n_wrt), "x": (N, n_wrt), "outputs", "wrt"}``; invalid
    rows are NaN. ``mode`` 'forward' (``jax.jacfwd``: k tangents in one pass) or 'reverse' (``jax.jacrev``; the
    twin only with ``twin.iterations = 1``: MJX's constraint solver is a ``while_loop``). The twin is
    differentiated on MJX whatever ``twin.backend`` says (its chunks default to ``twin.chunk_size`` rows), or,
    with ``twin.derivatives: central``, by central differences of native MuJoCo runs (:data:`FD_REL_STEP`).
    """
    if mode not in ("forward", "reverse"):
        raise ValueError(f"mode must be 'forward' or 'reverse', got {mode!r}")
    outputs = tuple(o for o in outputs if o in DIFFERENTIABLE_OUTPUTS)
    if wrt is None:
        wrt = [q for q in leaf_paths() if get(in_axes, q) == 0]
    wrt = tuple(wrt)
    valid = set(leaf_paths())
    for w in wrt:
        if w not in valid:
            raise ConfigError(w, w, f"is not a continuous parameter{did_you_mean(w, valid)}")
    m = _model(model)
    p0 = rows.first_row(params, in_axes)
    if m.info.has(Capability.CENTRAL) and m.central_differences(p0):
        return _central(params, in_axes, model, outputs, wrt, chunk_size, progress)
    n, m, safe, plan = _setup(params, in_axes, model, chunk_size, derivatives=True)
    if m.info.has(Capability.BATCHED):
        m.check_derivatives(p0, mode)

    def run(chunk, c):
        if m.info.has(Capability.BATCHED):
            with m.derivative_context():  # affects tracing only
                return _chunk_jacobian(chunk, in_axes, safe, c, plan.kernel, outputs, wrt, mode, plain_ad_active())
        return _chunk_jacobian(chunk, in_axes, safe, c, plan.kernel, outputs, wrt, mode, plain_ad_active())

    y, jac, x = _map_chunks(params, in_axes, n, plan.size, run, plan.ctx, progress)
    return {"value": y, "jacobian": jac, "x": x, "outputs": outputs, "wrt": wrt}


#: Relative step of the twin's central differences (``twin.derivatives: central``): large against the soft
#: contacts' step-to-step jitter, small against the metrics' curvature; tests/test_twin_sensitivity.py checks it.
FD_REL_STEP = 0.01


def _central(params, in_axes, model: str, outputs, wrt, chunk_size, progress):
    """:func:`jacobian` by central differences of the model's host runs (the twin on native MuJoCo): per row
    1 + 2k simulations (each parameter of ``wrt`` stepped by +-1 % of its value), one batch for the whole table."""
    n = rows.batch_size(params, in_axes)
    p0 = rows.first_row(params, in_axes)
    every = rows.take_rows(params, in_axes, np.arange(n))
    batched = [q for q in leaf_paths() if get(in_axes, q) == 0]
    cols = {q: np.broadcast_to(np.asarray(get(every, q), dtype=float), (n,)) for q in {*batched, *wrt}}
    k = len(wrt)
    x = np.stack([cols[w] for w in wrt], axis=1)  # (n, k)
    h = FD_REL_STEP * np.where(x != 0, np.abs(x), 1.0)
    reps = 1 + 2 * k
    big = {q: np.repeat(v, reps) for q, v in cols.items()}
    for j, w in enumerate(wrt):
        col = big[w].reshape(n, reps).copy()
        col[:, 1 + 2 * j] += h[:, j]
        col[:, 2 + 2 * j] -= h[:, j]
        big[w] = col.ravel()
    b, ax = make_batch(_model(model).host_params(p0), big)
    m = evaluate(b, ax, model, chunk_size=chunk_size, progress=progress)
    y = np.stack([np.asarray(getattr(m, o), dtype=float) for o in outputs], axis=1).reshape(n, reps, len(outputs))
    with np.errstate(invalid="ignore"):  # inf - inf: t_quarter never reached; NaN says "undefined"
        jac = np.stack([(y[:, 1 + 2 * j] - y[:, 2 + 2 * j]) / (2 * h[:, j : j + 1]) for j in range(k)], axis=2)
    jac = np.where(np.isfinite(y[:, :1, :].transpose(0, 2, 1)), jac, np.nan)
    return {"value": y[:, 0], "jacobian": jac, "x": x, "outputs": tuple(outputs), "wrt": tuple(wrt)}


def jacobian_table(p: Params, wrt, outputs=DIFFERENTIABLE_OUTPUTS, model: str = "rolling", mode: str = "forward"):
    """:func:`jacobian` of ONE parameter set as a table: ``{"value": {output: float}, "jacobian": {output: {path:
    d output / d path}}, "nonfinite": [(output, path), ...]}`` (SI). A non-finite derivative stays NaN/inf in the
    table, is listed under ``"nonfinite"`` and raises a :class:`RuntimeWarning` -- it is never silently dropped."""

    b, ax = make_batch(p, {"platform.slope": [float(p.platform.slope)]})
    res = jacobian(b, ax, model, outputs, wrt, mode=mode)
    return report_jacobian(res["value"][0], res["jacobian"][0], list(res["wrt"]), list(res["outputs"]))


def report_jacobian(value, jac, paths, outputs) -> dict:
    """The table of :func:`jacobian_table` from arrays ``value`` (n_out,) and ``jac`` (n_out, n_paths)."""
    value, jac = np.asarray(value), np.asarray(jac)
    table = {o: {k: float(jac[i, j]) for j, k in enumerate(paths)} for i, o in enumerate(outputs)}
    bad = [(o, k) for i, o in enumerate(outputs) for j, k in enumerate(paths) if not np.isfinite(jac[i, j])]
    if bad:
        warnings.warn(f"non-finite derivatives (d output / d parameter): {bad}", RuntimeWarning, stacklevel=3)
    return {"value": {o: float(value[i]) for i, o in enumerate(outputs)}, "jacobian": table, "nonfinite": bad}


# ------------------------------------------------------------------------------------------------ twin trajectories
@functools.partial(jax.jit, static_argnames=("in_axes",))
def _twin_analyse_batch(chunk, in_axes, safe, rec):
    def one(p, r):
        q, bad = rows.masked(p, safe)
        traj, slip, m = twin_analysis.analyse(q, r)
        return traj, slip, rows.mask_metrics(m, bad)

    return jax.vmap(one, in_axes=(in_axes, 0))(chunk, rec)


def twin_record_batch(params: Params, in_axes):
    """Per-frame twin records (:class:`~pdm.models.twin.analysis.TwinRecord`, arrays (N, n_frames, ...)) of a batch
    on ``twin.backend``, in the engine's chunks (invalid rows run on the stand-in)."""
    n, m, safe, plan = _setup(params, in_axes, "twin", None)

    def run(chunk, c):
        return m.record_chunk(chunk, in_axes, safe, plan, c)

    return twin_analysis.TwinRecord(*_map_chunks(params, in_axes, n, plan.size, run, plan.ctx))


def twin_simulate_batch(params: Params, in_axes):
    """(Trajectory, TwinSlip, Metrics) of a twin batch: every field with a leading axis N (trajectories (N,
    n_frames, ...)). Invalid rows carry the stand-in's motion and masked metrics (status 'invalid')."""
    rec = twin_record_batch(params, in_axes)
    safe = rows.stand_in(rows.first_row(params, in_axes))
    n = rows.batch_size(params, in_axes)
    out = _twin_analyse_batch(rows.take_rows(params, in_axes, np.arange(n)), in_axes, safe, rec)
    return jax.tree_util.tree_map(np.asarray, out)


def twin_record_one(p: Params):
    """The per-frame twin record of one parameter set on ``p.twin.backend``."""
    return _model("twin").record_one(p)


def twin_simulate_one(p: Params):
    """(Trajectory, TwinSlip, Metrics) of one parameter set on the twin (see :func:`pdm.models.twin.analysis.analyse`)."""
    return _model("twin").simulate_one(p)

"""The contact twin (``--model twin``): the object as a free rigid body in MuJoCo, touching the surface by soft
contacts with Coulomb friction -- slip, contact compliance and the wheels' real shape included.

Two backends run the one model of :mod:`pdm._mjcf` (same fields, same initial state, same post-processing):

* ``twin.backend = "mujoco"`` -- native MuJoCo through :class:`mujoco.batch.Batch`, one thread per core, each
  simulation's parameter-dependent fields written with ``Batch.expand``; fast on CPU;
* ``twin.backend = "mjx"`` -- MJX (:mod:`pdm._twin_mjx`), vmapped over a batched ``mjx.Model`` in fixed-size
  chunks with one compilation; differentiable in forward mode (:func:`jacobian`).

Both record, every frame (``simulation.n_frames`` over ``simulation.duration``; the step is the largest one
<= ``twin.timestep`` that divides the frame interval), the free joint's qpos/qvel at the frame and the force of
the surface on each wheel averaged over the frame's steps (impulse / frame time: a lightly loaded wheel's soft
contact can switch off for single steps, see ``docs/twin.md``); :func:`analyse` turns that record into the shared
:class:`pdm._rolling.Trajectory`, slip velocities and :class:`pdm.Metrics` (through :mod:`pdm._metrics`).

Measured quantities (all in the surface frame of the rolling model; positions in m, forces in N):

* heading theta: the angle of the axle's projection on the surface, unwrapped; theta-dot from the angular velocity;
* the contact point of each wheel: the lowest point of the rim circle on the face towards the small wheel (small
  wheel: outer face, big wheel: inner face -- where the rolling model's contacts are); its material velocity
  v_G + omega x (p - G), projected on the surface, is the slip velocity;
* N_i: the normal component of the contact force on wheel i; mu_i = |friction| / N_i, the friction coefficient
  the contact actually used (the lateral split between two rigid contacts is settled by the contacts'
  compliance, so this is an upper bound of the least friction the rolling model reports, and it saturates at
  ``mu_static`` when friction is short);
* energy: kinetic + gravitational (the contact springs' energy excluded), 0 at the release.

Metrics (see :mod:`pdm._metrics` for the definitions shared with the analytical models): ``R_max`` and ``t_quarter``
from the sampled path; ``a0`` = |v_G| / t at the first frame at or after ``SETTLE_TIME`` = 50 ms (the soft
contact's release transient has decayed; the acceleration has not changed measurably); ``mu_required_max`` = the
largest measured mu_i from 50 ms until the heading first reaches pi/2 (the window of the paper's bound (49));
``slips`` also when a contact slid in that window (flag 512: slip speed above ``twin.slip_ratio`` times the wheel
centre's speed) or a wheel lost contact for a whole frame (flag 64: frame-averaged N_i <= 0); non-finite states
give flag 256 (status "failed"), never an exception.
"""

from __future__ import annotations

import functools
import os
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from . import _metrics
from ._geometry import G0, path_radius
from ._mjcf import (
    build_mjcf,
    compile_model,
    frame_timestep,
    initial_qpos,
    mean_sensor_forces,
    model_fields,
    object_layout,
    sensor_forces,
)
from ._params import Params
from ._rolling import Trajectory, to_world

__all__ = [
    "TwinRecord",
    "TwinSlip",
    "analyse",
    "build_mjcf",
    "evaluate",
    "jacobian",
    "record_batch",
    "render_snapshots",
    "simulate_batch",
    "simulate_one",
    "simulate_one_full",
]

SETTLE_TIME = 0.05  # s: the soft contact's release transient is over (see the module docstring)


class TwinRecord(NamedTuple):
    """What a backend records per frame, shapes (n_frames, ...): free-joint ``qpos`` (7: CoG position m,
    quaternion), ``qvel`` (6: CoG velocity m/s in the surface frame, angular velocity rad/s in the body frame),
    ``f_small``/``f_big`` (3: net force of the surface on each wheel, N, surface frame)."""

    qpos: object
    qvel: object
    f_small: object
    f_big: object


class TwinSlip(NamedTuple):
    """Slip at the two contacts, shapes (n_frames, 2) for velocities (m/s, surface x/y) and (n_frames,) for speeds.
    ``ratio_*`` is the slip speed divided by the wheel centre's speed (0 where the centre is at rest)."""

    v_small: object
    v_big: object
    speed_small: object
    speed_big: object
    ratio_small: object
    ratio_big: object


def _quat_to_mat(q):
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    n = w * w + x * x + y * y + z * z
    s = 2.0 / n
    return jnp.stack(
        [
            jnp.stack([1 - s * (y * y + z * z), s * (x * y - w * z), s * (x * z + w * y)], -1),
            jnp.stack([s * (x * y + w * z), 1 - s * (x * x + z * z), s * (y * z - w * x)], -1),
            jnp.stack([s * (x * z - w * y), s * (y * z + w * x), 1 - s * (x * x + y * y)], -1),
        ],
        -2,
    )


def _safe_norm(v, axis=-1):
    """|v| with a zero (not NaN) derivative at v = 0."""
    sq = jnp.sum(v * v, axis=axis)
    pos = sq > 0
    return jnp.where(pos, jnp.sqrt(jnp.where(pos, sq, 1.0)), 0.0)


def frame_times(p: Params):
    """The sampling grid t_k = k * duration / (n_frames - 1) [s], shape (n_frames,)."""
    n = int(p.simulation.n_frames)
    return jnp.linspace(0.0, 1.0, n) * p.simulation.duration


def analyse(p: Params, rec: TwinRecord, t=None):
    """Record of one run -> (Trajectory, TwinSlip, Metrics). Pure JAX, one parameter set (vmap for batches)."""
    t = frame_times(p) if t is None else t
    lay = object_layout(p)
    hb = 0.5 * p.object.wheel_width
    beta = p.platform.slope
    qpos, qvel = jnp.asarray(rec.qpos), jnp.asarray(rec.qvel)
    x_g, v_g = qpos[:, :3], qvel[:, :3]
    rot = _quat_to_mat(qpos[:, 3:7])  # (F, 3, 3) body -> surface
    omega = jnp.einsum("fij,fj->fi", rot, qvel[:, 3:6])  # world-frame angular velocity
    e = rot[:, :, 0]  # axle direction, small -> big
    c_s = x_g + lay["x_small"] * e
    c_b = x_g + lay["x_big"] * e
    # Lowest rim point: on the face towards the small-wheel side while the axle rises (e_z > 0).
    zhat = jnp.array([0.0, 0.0, 1.0])
    w = zhat - e[:, 2:3] * e
    w = w / jnp.maximum(_safe_norm(w)[:, None], 1e-12)
    side = jnp.where(e[:, 2:3] >= 0, -1.0, 1.0) * hb

    def contact(c, r):
        pt = c + side * e - r * w
        vel = v_g + jnp.cross(omega, pt - x_g)
        return pt, vel[:, :2]

    p_s, vs = contact(c_s, p.object.r_small)
    p_b, vb = contact(c_b, p.object.r_big)
    heading = jnp.unwrap(jnp.arctan2(e[:, 1], e[:, 0]))
    e_dot = jnp.cross(omega, e)
    exy2 = jnp.maximum(e[:, 0] ** 2 + e[:, 1] ** 2, 1e-300)
    theta_dot = (e[:, 0] * e_dot[:, 1] - e[:, 1] * e_dot[:, 0]) / exy2
    g_vec = G0 * jnp.stack([jnp.zeros_like(beta), jnp.sin(beta), -jnp.cos(beta)])
    inertia = jnp.stack([lay["I_a"], lay["I_t"], lay["I_t"]])
    kinetic = 0.5 * lay["M"] * jnp.sum(v_g**2, -1) + 0.5 * jnp.sum(inertia * qvel[:, 3:6] ** 2, -1)
    energy = kinetic - lay["M"] * ((x_g - x_g[0]) @ g_vec)
    f_s, f_b = jnp.asarray(rec.f_small), jnp.asarray(rec.f_big)
    N_s, N_b = f_s[:, 2], f_b[:, 2]

    def ratio(f, N):
        pos = N > 0
        return jnp.where(pos, _safe_norm(f[:, :2]) / jnp.where(pos, N, 1.0), jnp.inf)

    mu_s, mu_b = ratio(f_s, N_s), ratio(f_b, N_b)
    speed_s, speed_b = _safe_norm(vs), _safe_norm(vb)

    def slip_ratio(speed, c):
        vc = _safe_norm(v_g + jnp.cross(omega, c - x_g))
        return jnp.where(vc > 0, speed / jnp.where(vc > 0, vc, 1.0), 0.0)

    ratio_s, ratio_b = slip_ratio(speed_s, c_s), slip_ratio(speed_b, c_b)
    # Trajectory frame: the small wheel centre's initial projection is the origin (it starts above (0, 0)).
    origin = jnp.stack([c_s[0, 0], c_s[0, 1], jnp.zeros_like(c_s[0, 0])])
    cog = x_g - origin
    traj = Trajectory(
        t=t,
        theta=heading,
        theta_dot=theta_dot,
        small_center=c_s - origin,
        big_center=c_b - origin,
        small_contact=p_s - origin,
        big_contact=p_b - origin,
        cog=cog,
        cog_world=to_world(cog, beta),
        N_small=N_s,
        N_big=N_b,
        mu_small=mu_s,
        mu_big=mu_b,
        energy=energy,
    )
    slip = TwinSlip(vs, vb, speed_s, speed_b, ratio_s, ratio_b)
    # Window of the friction bound: before the heading first reaches pi/2 (the whole run if it never does).
    t_q = _metrics.first_crossing_time(t, heading)
    window = (t <= t_q) & (t >= SETTLE_TIME - 1e-12)
    mu_req = jnp.max(jnp.where(window, jnp.maximum(mu_s, mu_b), 0.0))
    slid = jnp.any(window & (jnp.maximum(ratio_s, ratio_b) > p.twin.slip_ratio))
    lifted = jnp.any(window & ((N_s <= 0) | (N_b <= 0)))
    k_a = jnp.minimum(jnp.argmax(t >= SETTLE_TIME - 1e-12), t.shape[0] - 1)
    k_a = jnp.where(jnp.any(t >= SETTLE_TIME - 1e-12), k_a, t.shape[0] - 1)
    a0 = _safe_norm(v_g[k_a]) / jnp.maximum(t[k_a], 1e-300)
    finite = jnp.all(jnp.isfinite(qpos)) & jnp.all(jnp.isfinite(qvel))
    flags = jnp.where(lifted, 64, 0) | jnp.where(finite, 0, 256)
    m = _metrics.from_trajectory(
        t,
        traj.small_center,
        jnp.where(finite, heading, jnp.nan),
        path_radius(p.object),
        a0,
        mu_req,
        p.contact.mu_static,
        slid=slid,
        flags=flags,
    )
    return traj, slip, m


# ------------------------------------------------------------------------------------------------ batch plumbing
_UNIFORM = ("simulation.duration", "twin.timestep")  # they set the step count: one value per batch


def _batch_size(params: Params, in_axes) -> int:
    sizes = {
        int(np.shape(x)[0])
        for x, a in zip(jax.tree_util.tree_leaves(params), jax.tree_util.tree_leaves(in_axes, is_leaf=_is_axis))
        if a == 0
    }
    if len(sizes) > 1:
        raise ValueError(f"batched leaves have different lengths: {sorted(sizes)}")
    return sizes.pop() if sizes else 1


def _is_axis(x):
    return x is None or isinstance(x, int)


def _check_uniform(in_axes):
    from ._params import get

    for path in _UNIFORM:
        if get(in_axes, path) == 0:
            raise ValueError(f"{path} must be the same for the whole batch in the twin (it sets the step count)")


def _take_rows(params: Params, in_axes, idx):
    """Rows ``idx`` (an int array) of the batched leaves; unbatched leaves unchanged."""
    leaves, tree = jax.tree_util.tree_flatten(params)
    axes = jax.tree_util.tree_leaves(in_axes, is_leaf=_is_axis)
    return jax.tree_util.tree_unflatten(tree, [np.asarray(x)[idx] if a == 0 else x for x, a in zip(leaves, axes)])


def _chunks(n: int, size: int):
    """Row indices of fixed-size chunks covering 0..n-1; the last one padded by repeating row n-1 (so every chunk
    has the same shape and reuses one compiled function). Yields (indices, number of real rows)."""
    for start in range(0, n, size):
        idx = np.arange(start, start + size)
        real = min(size, n - start)
        yield np.minimum(idx, n - 1), real


def safe_params(p: Params) -> Params:
    """A valid stand-in with ``p``'s static settings and its (uniform) simulation and twin sections: invalid rows
    are simulated on it, then masked, so that a bad row can neither raise nor leak NaNs into other rows."""
    from ._params import _no_validation

    d = Params()
    with _no_validation():
        leaves_p, tree = jax.tree_util.tree_flatten(p)
    leaves_d = jax.tree_util.tree_leaves(d)
    paths = [jax.tree_util.keystr(k) for k, _ in jax.tree_util.tree_flatten_with_path(p)[0]]
    out = [lp if (".simulation" in k or ".twin" in k) else ld for k, lp, ld in zip(paths, leaves_p, leaves_d)]
    return jax.tree_util.tree_unflatten(tree, out)


def masked(p: Params, safe: Params):
    """(row actually simulated, violation bits) for one parameter set."""
    from ._models import violations

    bad = violations(p)
    q = jax.tree_util.tree_map(lambda x, y: jnp.where(bad == 0, x, y), p, safe)
    return q, bad


def mask_metrics(m: _metrics.Metrics, bad) -> _metrics.Metrics:
    """Invalid rows: NaN values, the broken rules as flags, status 'invalid'."""
    valid = bad == 0
    out = {
        k: (jnp.where(valid, v, jnp.nan) if k not in ("slips", "status", "flags") else v)
        for k, v in m._asdict().items()
    }
    flags = jnp.where(valid, m.flags, bad)
    out["flags"] = flags
    out["status"] = _metrics.status_from_flags(flags)
    out["slips"] = jnp.where(valid, m.slips, False)
    return _metrics.Metrics(**out)


@functools.partial(jax.jit, static_argnames=("in_axes",))
def _row_inputs(params, in_axes, safe):
    """Per-row model fields (dict of (C, ...)), initial qpos (C, 7) and violation bits (C,)."""

    def one(p):
        q, bad = masked(p, safe)
        return model_fields(q), initial_qpos(q), bad

    return jax.vmap(one, in_axes=(in_axes,))(params)


@functools.partial(jax.jit, static_argnames=("in_axes",))
def _analyse_rows(params, in_axes, safe, rec):
    def one(p, r):
        q, bad = masked(p, safe)
        return mask_metrics(analyse(q, r)[2], bad)

    return jax.vmap(one, in_axes=(in_axes, 0))(params, rec)


# --------------------------------------------------------------------------------------------- native backend
def _threads(p: Params) -> int:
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
    per-simulation arrays (N, ...) (from :func:`pdm._mjcf.model_fields`), ``qpos0`` is (N, 7). Returns a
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
    b = mujoco.batch.Batch(template, nsim=n, nthread=_threads(p0) if nthread is None else nthread)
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


def _evaluate_native(params: Params, in_axes) -> _metrics.Metrics:
    n = _batch_size(params, in_axes)
    # Rows per native call: at least 1024 (few calls, busy threads), at most what bounds the records' memory.
    size = max(1, min(max(int(params.twin.chunk_size), 1024), n))
    safe = safe_params(_first_row(params, in_axes))
    parts = []
    for idx, real in _chunks(n, size):
        rows = _take_rows(params, in_axes, idx)
        fields, q0, _ = _row_inputs(rows, in_axes, safe)
        rec = native_record(safe, {k: np.asarray(v) for k, v in fields.items()}, np.asarray(q0))
        m = _analyse_rows(rows, in_axes, safe, rec)
        parts.append(jax.tree_util.tree_map(lambda x, real=real: np.asarray(x)[:real], m))
    return _metrics.Metrics(*(np.concatenate([getattr(pt, f) for pt in parts]) for f in _metrics.Metrics._fields))


def _first_row(params: Params, in_axes) -> Params:
    """Row 0 as an unbatched parameter set (not validated: it only supplies static and uniform settings)."""
    return _take_rows(params, in_axes, 0)


# ------------------------------------------------------------------------------------------------ public API
def evaluate(params: Params, in_axes) -> _metrics.Metrics:
    """Twin metrics for a batch (leaves batched along axis 0 where ``in_axes`` is 0): :class:`~pdm.Metrics` of
    NumPy arrays (N,). Backend from ``twin.backend``. Invalid rows: NaN values, status 'invalid'; rows whose
    simulation blew up: flag 256, status 'failed'. ``simulation.duration`` and ``twin.timestep`` must not vary."""
    _check_uniform(in_axes)
    if params.twin.backend == "mjx":
        from . import _twin_mjx

        return _twin_mjx.evaluate(params, in_axes)
    return _evaluate_native(params, in_axes)


def record_one(p: Params) -> TwinRecord:
    """The per-frame record of one parameter set on ``p.twin.backend``."""
    if p.twin.backend == "mjx":
        from . import _twin_mjx

        return _twin_mjx.record_one(p)
    fields = jax.tree_util.tree_map(lambda x: np.asarray(x)[None], model_fields(p))
    rec = native_record(p, fields, np.asarray(initial_qpos(p))[None])
    return TwinRecord(*(x[0] for x in rec))


@functools.partial(jax.jit, static_argnames=("in_axes",))
def _analyse_batch(params, in_axes, safe, rec):
    def one(p, r):
        q, bad = masked(p, safe)
        traj, slip, m = analyse(q, r)
        return traj, slip, mask_metrics(m, bad)

    return jax.vmap(one, in_axes=(in_axes, 0))(params, rec)


def record_batch(params: Params, in_axes) -> TwinRecord:
    """Per-frame records of a batch, arrays (N, n_frames, ...), on ``twin.backend`` (invalid rows run on the
    stand-in of :func:`safe_params`)."""
    _check_uniform(in_axes)
    if params.twin.backend == "mjx":
        from . import _twin_mjx

        return _twin_mjx.record_batch(params, in_axes)
    n = _batch_size(params, in_axes)
    safe = safe_params(_first_row(params, in_axes))
    idx = np.arange(n)
    fields, q0, _ = _row_inputs(_take_rows(params, in_axes, idx), in_axes, safe)
    return native_record(safe, {k: np.asarray(v) for k, v in fields.items()}, np.asarray(q0))


def simulate_batch(params: Params, in_axes):
    """(Trajectory, TwinSlip, Metrics) of a batch: every field with a leading axis N (trajectories (N, n_frames,
    ...)). Invalid rows carry the stand-in's motion and masked metrics (status 'invalid')."""
    rec = record_batch(params, in_axes)
    safe = safe_params(_first_row(params, in_axes))
    n = _batch_size(params, in_axes)
    rows = _take_rows(params, in_axes, np.arange(n))
    out = _analyse_batch(rows, in_axes, safe, rec)
    return jax.tree_util.tree_map(np.asarray, out)


def simulate_one_full(p: Params):
    """(Trajectory, TwinSlip, Metrics) of one parameter set (see :func:`analyse`)."""
    return jax.jit(analyse)(p, record_one(p))


def simulate_one(p: Params) -> Trajectory:
    """The twin's :class:`pdm._rolling.Trajectory` (``simulation.n_frames`` samples over the duration)."""
    return simulate_one_full(p)[0]


def jacobian(p: Params, paths, outputs=("t_quarter", "R_max", "d_max", "a0", "mu_required_max"), mode="forward"):
    """Derivatives of twin metrics (on MJX, whatever ``twin.backend`` says): see :func:`pdm._twin_mjx.jacobian`."""
    from . import _twin_mjx

    return _twin_mjx.jacobian(p, paths, outputs, mode)


# -------------------------------------------------------------------------------------------------- snapshots
_RENDER_SCRIPT = r"""
import json, sys
import numpy as np
import mujoco
import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt

job = json.load(open(sys.argv[1]))
m = mujoco.MjModel.from_xml_string(job["xml"])
d = mujoco.MjData(m)
w, h = job["size"]
r = mujoco.Renderer(m, height=h, width=w)
cam = mujoco.MjvCamera()
cam.type = mujoco.mjtCamera.mjCAMERA_FREE
cam.lookat[:] = job["lookat"]
cam.distance = job["distance"]
cam.elevation = -62.0
cam.azimuth = 90.0
path = np.asarray(job["path"])
circle = np.asarray(job["circle"])


def line(scene, a, b, rgba, width):
    if scene.ngeom >= scene.maxgeom:
        return
    g = scene.geoms[scene.ngeom]
    mujoco.mjv_initGeom(g, mujoco.mjtGeom.mjGEOM_CAPSULE, np.zeros(3), np.zeros(3), np.eye(3).ravel(), np.asarray(rgba, np.float32))
    mujoco.mjv_connector(g, mujoco.mjtGeom.mjGEOM_CAPSULE, width, np.asarray(a, float), np.asarray(b, float))
    scene.ngeom += 1


fig, axes = plt.subplots(2, 3, figsize=(3 * w / 100, 2 * h / 100), dpi=100)
for ax, frame in zip(axes.ravel(), job["frames"]):
    d.qpos[:] = frame["qpos"]
    mujoco.mj_forward(m, d)
    r.update_scene(d, camera=cam)
    for a, b in zip(circle[:-1], circle[1:]):
        line(r.scene, a, b, (0, 0, 0, 1), 0.003)
    k = frame["k"]
    for a, b in zip(path[: k][:-1], path[1: k]):
        line(r.scene, a, b, (0.5, 0.5, 0.5, 1), 0.006)
    line(r.scene, job["P"], np.asarray(job["P"]) + [0, 0, 0.03], (0.8, 0, 0, 1), 0.008)
    ax.imshow(r.render())
    ax.set_title(frame["title"], fontsize=9)
    ax.axis("off")
fig.suptitle(job["suptitle"], fontsize=10)
fig.tight_layout()
fig.savefig(job["out"])
print("ok")
"""


def _poses_from_trajectory(p: Params, traj, idx):
    """Free-joint qpos for the frames ``idx`` from the wheel centres (the spin about the axle is not recorded and
    does not show on plain cylinders): x-axis along the axle, y-axis horizontal."""
    import mujoco

    x_s = float(object_layout(p)["x_small"])
    sc, bc = np.asarray(traj.small_center), np.asarray(traj.big_center)
    out = []
    for i in idx:
        e = bc[i] - sc[i]
        e = e / np.linalg.norm(e)
        y = np.cross([0.0, 0.0, 1.0], e)
        y /= np.linalg.norm(y)
        z = np.cross(e, y)
        rot = np.stack([e, y, z], axis=1)
        quat = np.empty(4)
        mujoco.mju_mat2Quat(quat, rot.ravel())
        cog = sc[i] - x_s * e  # the CoG is the body origin; the small centre sits at x_small on the axle
        out.append(np.concatenate([cog, quat]))
    return out


def render_snapshots(p: Params, traj, path_png: str, n: int = 6, size=(480, 360), timeout: float = 120.0) -> str:
    """Six snapshots of the object on the incline along its path (like the paper's Figs. 8 and 11), as a PNG.

    Draws with MuJoCo's offscreen renderer when an OpenGL backend works (tried in a subprocess, so that a missing
    or crashing GL cannot take this process down: ``MUJOCO_GL`` if set, else EGL, then OSMesa); otherwise with
    the matplotlib 3-D drawing of :func:`pdm._plots.snapshots_figure`. Works for any model's
    :class:`~pdm._rolling.Trajectory` (the pose is rebuilt from the wheel centres; the trajectory frame is the
    twin's world frame). The view looks down on the surface; gray: the small wheel centre's path so far, black:
    the circle of eq. (7) about P (red mark). Returns the method used: ``"mujoco-egl"``, ``"mujoco-osmesa"``,
    ``"mujoco-glfw"`` or ``"matplotlib"``.
    """
    import json
    import subprocess
    import sys
    import tempfile

    t = np.asarray(traj.t)
    idx = np.linspace(0, len(t) - 1, n).round().astype(int)
    poses = _poses_from_trajectory(p, traj, idx)
    sc = np.asarray(traj.small_center)
    R = float(path_radius(p.object))
    phi = np.linspace(0.0, np.pi, 90)
    circle = np.stack([-R + R * np.cos(phi), R * np.sin(phi), np.full_like(phi, 0.002)], axis=1)
    pts = np.concatenate([sc[:, :2], np.asarray(traj.big_center)[:, :2], circle[:, :2]])
    lo, hi = pts.min(0), pts.max(0)
    lookat = [float((lo[0] + hi[0]) / 2), float((lo[1] + hi[1]) / 2), 0.0]
    span = float(max(hi[0] - lo[0], (hi[1] - lo[1]) * size[0] / size[1]))
    path = np.concatenate([sc[:, :2], np.full((len(sc), 1), 0.002)], axis=1)
    job = {
        "xml": build_mjcf(p, sensors=False),
        "size": list(size),
        "lookat": lookat,
        "distance": 1.25 * span + 0.3,
        "path": path.tolist(),
        "circle": circle.tolist(),
        "P": [-R, 0.0, 0.0],
        "frames": [
            {
                "qpos": q.tolist(),
                "k": int(i) + 1,
                "title": f"t = {t[i]:.2f} s, heading {np.degrees(np.asarray(traj.theta)[i]):.0f} deg",
            }
            for q, i in zip(poses, idx)
        ],
        "suptitle": "Six snapshots (seen from above the surface; down the slope is up in the picture); "
        "black: circle (7) about P (red), gray: small wheel's path",
        "out": str(path_png),
    }
    backends = [os.environ["MUJOCO_GL"]] if os.environ.get("MUJOCO_GL") else ["egl", "osmesa"]
    with tempfile.TemporaryDirectory() as tmp:
        job_path = os.path.join(tmp, "job.json")
        with open(job_path, "w") as fh:
            json.dump(job, fh)
        for gl in backends:
            env = dict(os.environ, MUJOCO_GL=gl, PYOPENGL_PLATFORM=gl if gl != "glfw" else "")
            try:
                res = subprocess.run(
                    [sys.executable, "-c", _RENDER_SCRIPT, job_path],
                    env=env,
                    capture_output=True,
                    text=True,
                    timeout=timeout,
                )
            except (OSError, subprocess.TimeoutExpired):
                continue
            if res.returncode == 0 and os.path.isfile(path_png):
                return f"mujoco-{gl}"
    from ._plots import snapshots_figure

    snapshots_figure(p, "twin", traj, str(path_png), n=n)
    return "matplotlib"

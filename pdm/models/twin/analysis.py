"""The contact twin (``--model twin``), its analysis: the object as a free rigid body in MuJoCo, touching the surface by soft
contacts with Coulomb friction -- slip, contact compliance and the wheels' real shape included.

Two backends run the one model of :mod:`pdm.models.twin.mjcf` (same fields, same initial state, same post-processing):

* ``twin.backend = "mujoco"`` -- native MuJoCo through :class:`mujoco.batch.Batch`, one thread per core, each
  simulation's parameter-dependent fields written with ``Batch.expand``; fast on CPU;
* ``twin.backend = "mjx"`` -- MJX (:mod:`pdm.models.twin.mjx`), vmapped over a batched ``mjx.Model`` in fixed-size
  chunks with one compilation; differentiable in forward mode (:func:`jacobian`).

Both record, every frame (``simulation.n_frames`` over ``simulation.duration``; the step is the largest one
<= ``twin.timestep`` that divides the frame interval), the free joint's qpos/qvel at the frame and the force of
the surface on each wheel averaged over the frame's steps (impulse / frame time: a lightly loaded wheel's soft
contact can switch off for single steps, see ``docs/twin.md``); :func:`analyse` turns that record into the shared
:class:`pdm.core.trajectory.Trajectory`, slip velocities and :class:`pdm.Metrics` (through :mod:`pdm.core.metrics`).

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

Metrics (see :mod:`pdm.core.metrics` for the definitions shared with the analytical models): ``R_max`` and ``t_quarter``
from the sampled path; ``a0`` = |v_G| / t at the first frame at or after ``SETTLE_TIME`` = 50 ms (the soft
contact's release transient has decayed; the acceleration has not changed measurably); ``mu_required_max`` = the
largest measured mu_i from 50 ms until the heading first reaches pi/2 (the window of the paper's bound (49));
``slips`` also when a contact slid in that window (flag 512: slip speed above ``twin.slip_ratio`` times the wheel
centre's speed) or a wheel lost contact for a whole frame (flag 64: frame-averaged N_i <= 0); non-finite states
give flag 256 (status "failed"), never an exception.
"""

from __future__ import annotations

from typing import NamedTuple

import jax.numpy as jnp

from ...core import metrics as _metrics
from ...core.geometry import G0, path_radius
from ...core.params import Params
from ...core.trajectory import Trajectory, to_world
from ..rolling import window_reference
from .mjcf import object_layout

__all__ = ["SETTLE_TIME", "TwinRecord", "TwinSlip", "analyse", "frame_times"]

SETTLE_TIME = _metrics.SETTLE_TIME  # s: the soft contact's release transient is over (see the module docstring)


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
        window=window_reference(p),
        creep=_creep(t, e, vs, vb, speed_s, speed_b),
    )
    return traj, slip, m


def _creep(t, e, vs, vb, speed_s, speed_b):
    """Lateral creep of each contact [m] (trapezoid integral of its slip velocity along the axle's projection,
    positive away from P) and the peak slip speeds [m/s] after the release transient (:data:`SETTLE_TIME`)."""
    exy = e[:, :2] / jnp.maximum(_safe_norm(e[:, :2])[:, None], 1e-12)
    dt = jnp.diff(t)

    def integral(v):
        lat = jnp.sum(v * exy, -1)
        return jnp.sum(0.5 * (lat[1:] + lat[:-1]) * dt)

    after = t >= SETTLE_TIME - 1e-12
    return (
        integral(vs),
        integral(vb),
        jnp.max(jnp.where(after, speed_s, 0.0)),
        jnp.max(jnp.where(after, speed_b, 0.0)),
    )

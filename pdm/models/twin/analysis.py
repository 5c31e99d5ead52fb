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
from ...core.flags import Flag
from ...core.geometry import G0, path_radius
from ...core.metrics import settled
from ...core.params import Params
from ...core.rigid import quat_to_mat, rim_contact, safe_norm, unit_quat
from ...core.rolling_dynamics import window_reference
from ...core.trajectory import Trajectory, to_world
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


def frame_times(p: Params):
    """The sampling grid t_k = k * duration / (n_frames - 1) [s], shape (n_frames,)."""
    n = int(p.simulation.n_frames)
    return jnp.linspace(0.0, 1.0, n) * p.simulation.duration


def analyse(p: Params, rec: TwinRecord, t=None):
    """Record of one run -> (Trajectory, TwinSlip, Metrics). Pure JAX, one parameter set (vmap for batches)."""
    t = frame_times(p) if t is None else t
    traj, slip, v_g, e = _kinematics(p, rec, t)
    finite = jnp.all(jnp.isfinite(jnp.asarray(rec.qpos))) & jnp.all(jnp.isfinite(jnp.asarray(rec.qvel)))
    return traj, slip, _measure(p, t, traj, slip, v_g, e, finite)


def _kinematics(p: Params, rec: TwinRecord, t):
    """(Trajectory, TwinSlip, CoG velocity (F, 3) [m/s], axle direction (F, 3)) of a record: contact points, their
    slip, heading, forces and energy in the trajectory frame."""
    lay = object_layout(p)
    hb = 0.5 * p.object.wheel_width
    beta = p.platform.slope
    qpos, qvel = jnp.asarray(rec.qpos), jnp.asarray(rec.qvel)
    x_g, v_g = qpos[:, :3], qvel[:, :3]
    rot = quat_to_mat(unit_quat(qpos[:, 3:7]))  # (F, 3, 3) body -> surface (a recorded qpos may drift off |q| = 1)
    omega = jnp.einsum("fij,fj->fi", rot, qvel[:, 3:6])  # world-frame angular velocity
    e = rot[:, :, 0]  # axle direction, small -> big
    c_s = x_g + lay["x_small"] * e
    c_b = x_g + lay["x_big"] * e
    # Lowest rim point: on the face towards the small-wheel side while the axle rises (e_z > 0).
    w, side = rim_contact(e, hb)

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
        return jnp.where(pos, safe_norm(f[:, :2]) / jnp.where(pos, N, 1.0), jnp.inf)

    mu_s, mu_b = ratio(f_s, N_s), ratio(f_b, N_b)
    speed_s, speed_b = safe_norm(vs), safe_norm(vb)

    def slip_ratio(speed, c):
        vc = safe_norm(v_g + jnp.cross(omega, c - x_g))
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
    return traj, slip, v_g, e


def _measure(p: Params, t, traj: Trajectory, slip: TwinSlip, v_g, e, finite) -> _metrics.Metrics:
    """The metrics of a run from its trajectory and slip (``finite``: the record has no NaN/inf)."""
    heading, mu_s, mu_b, N_s, N_b = traj.theta, traj.mu_small, traj.mu_big, traj.N_small, traj.N_big
    # Window of the friction bound: before the heading first reaches pi/2 (the whole run if it never does).
    t_q = _metrics.first_crossing_time(t, heading)
    window = (t <= t_q) & settled(t)
    mu_req = jnp.max(jnp.where(window, jnp.maximum(mu_s, mu_b), 0.0))
    slid = jnp.any(window & (jnp.maximum(slip.ratio_small, slip.ratio_big) > p.twin.slip_ratio))
    lifted = jnp.any(window & ((N_s <= 0) | (N_b <= 0)))
    k_a = jnp.minimum(jnp.argmax(settled(t)), t.shape[0] - 1)
    k_a = jnp.where(jnp.any(settled(t)), k_a, t.shape[0] - 1)
    a0 = safe_norm(v_g[k_a]) / jnp.maximum(t[k_a], 1e-300)
    flags = jnp.where(lifted, Flag.LIFT_OFF, 0) | jnp.where(finite, 0, Flag.NON_FINITE)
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
        creep=_creep(t, e, slip.v_small, slip.v_big, slip.speed_small, slip.speed_big),
    )
    return m


def _creep(t, e, vs, vb, speed_s, speed_b):
    """Lateral creep of each contact [m] (trapezoid integral of its slip velocity along the axle's projection,
    positive away from P) and the peak slip speeds [m/s] after the release transient (:data:`SETTLE_TIME`)."""
    exy = e[:, :2] / jnp.maximum(safe_norm(e[:, :2])[:, None], 1e-12)
    dt = jnp.diff(t)

    def integral(v):
        lat = jnp.sum(v * exy, -1)
        return jnp.sum(0.5 * (lat[1:] + lat[:-1]) * dt)

    after = settled(t)
    return (
        integral(vs),
        integral(vb),
        jnp.max(jnp.where(after, speed_s, 0.0)),
        jnp.max(jnp.where(after, speed_b, 0.0)),
    )

"""The twin's scene of a planned run: the twin's MJCF (:func:`pdm.models.twin.mjcf.build_mjcf`) plus the stop as
geometry and rolling resistance as MuJoCo rolling friction, and the end of that run measured in native MuJoCo.

What the scene adds to the twin's model (edited with ``mujoco.MjSpec``, never by text):

* **the stop**: an edge is a box (a wall normal to the surface, 10 mm thick, 4 m long, taller than the object)
  whose face lies on the edge's line, on the side away from the release; a post is a cylinder of the stop's radius,
  normal to the surface, as tall. Explicit contact pairs join it to both wheels and to the axle (the twin's axle
  does not collide with the floor, but it can meet a post). Same friction, solref and solimp as the wheels;
* **rolling resistance** (``contact.rolling_resistance`` c_rr > 0): the wheels get ``condim`` 6 and MuJoCo's rolling
  friction coefficient c_rr r_i (a length: MuJoCo bounds the rolling torque by it times the normal force, and the
  rigid model's resistance moment of wheel i is c_rr r_i N_i), and 20 noslip iterations, so the twin can come to
  rest (without them MuJoCo's soft rolling constraint creeps through the dead band to theta = pi/2). The wheels'
  sliding coefficient in that contact is :data:`CONE_MU` (at least ``contact.mu_static``): MuJoCo's elliptic cone
  bounds the *joint* norm |(f_t / mu, tau_roll / mu_roll)| <= N, so with the real mu the lateral friction the swing
  needs takes its share of the rolling torque (measured: tau_roll 0.99-0.999 of mu_roll N on two wheels, 0.89 while
  the small wheel chatters off the floor; 1.2 % less energy lost per half swing than c_rr r_i N_i, the rest heading
  0.6 deg off after 12 half swings). With CONE_MU the rolling torque is mu_roll N to 1e-4; the wheels' sliding is
  not what a rest run checks (the plan holds mu_required <= mu_static / safety on the fastest, first swing), and
  :attr:`TwinEnd.mu_used` reports the friction the twin's contacts used, to compare with ``contact.mu_static``;
* **the integrator**: RK4 at the twin's time step (MuJoCo's semi-implicit Euler at 0.5 ms gains energy: without
  rolling resistance its first swing turns 0.27 deg beyond the energy integral's pi - theta_0, RK4's 0.03 deg;
  with resistance that is most of the remaining rest difference -- benchmarks/README.md, issue 27);
* the release heading (``release.heading``) through the twin's initial pose (:func:`initial_qpos`).

:func:`simulate_end` runs the scene step by step (``mujoco.mj_step``, the twin's time step) and measures what
:func:`pdm.core.ending.end_state` predicts: the first contact with the stop (time, the small wheel centre's position,
heading and speed at that step), or the rest (the time from which the small wheel centre's speed stays below
``v_rest``, and the configuration at the end of the run).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ...core.ending import STOP_EDGE, STOP_POST, Stop
from ...core.params import Params
from .mjcf import build_mjcf, initial_qpos, object_layout

__all__ = ["CONE_MU", "EDGE_THICKNESS", "TwinEnd", "scene_spec", "scene_xml", "simulate_end"]

EDGE_THICKNESS = 0.01  # m
EDGE_LENGTH = 4.0  # m
NOSLIP_ITERATIONS = 20  # with rolling resistance (see scene_spec)
# the wheels' sliding coefficient where they carry rolling friction (see the module docstring): the cone's share of
# a lateral friction f_t = 0.3 N is then (0.3 / CONE_MU)^2 / 2 = 5e-4 of the rolling torque at most
CONE_MU = 10.0
_WHEELS = ("small", "big")


class TwinEnd(NamedTuple):
    """The end of a twin run (SI, platform frame as the rigid model's): ``heading`` [rad], ``x``, ``y`` [m] of the
    small wheel centre; ``time`` [s] (contact, or from when the speed stays below ``v_rest``); ``speed`` [m/s] of
    the small wheel centre then; ``hit``/``at_rest``; ``mu_used``: the largest |tangential| / normal force of a
    wheel's floor contact over the run's frames (every 10 ms; what the twin's friction had to supply); ``t``,
    ``path`` (frames (n,), (n, 2)) and ``headings`` (n,) of the run (every 10 ms) for figures."""

    heading: float
    x: float
    y: float
    time: float
    speed: float
    hit: bool
    at_rest: bool
    mu_used: float
    t: np.ndarray
    path: np.ndarray
    headings: np.ndarray


def scene_spec(p: Params, stop: Stop | None = None):
    """``mujoco.MjSpec`` of the twin with the stop and rolling friction (see the module docstring)."""
    import mujoco

    spec = mujoco.MjSpec.from_string(build_mjcf(p, sensors=False))
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_RK4
    crr = float(p.contact.rolling_resistance)
    radii = {"small": float(p.object.r_small), "big": float(p.object.r_big)}
    wheel = {g.name: g for g in spec.geoms if g.name in _WHEELS}
    if crr > 0:
        # MuJoCo's soft rolling constraint creeps under a torque below its limit (the object would drift to
        # theta = pi/2 through the resistance's dead band); noslip iterations hold it: measured, the twin then
        # rests within 0.4 deg of the rigid model instead of at pi/2
        spec.option.noslip_iterations = max(int(p.twin.noslip_iterations), NOSLIP_ITERATIONS)
        for name, g in wheel.items():
            g.condim = 6
            g.friction = [max(float(p.contact.mu_static), CONE_MU), 0.0, crr * radii[name]]
    if stop is not None and int(stop.kind) in (STOP_EDGE, STOP_POST):
        height = 2.0 * float(p.object.r_big) + 0.05
        g = spec.worldbody.add_geom()
        g.name = "stop"
        g.contype = 0
        g.conaffinity = 0
        g.rgba = [0.55, 0.2, 0.2, 1.0]
        ref = wheel["small"]
        g.friction, g.solref, g.solimp = [float(p.contact.mu_static), 0.0, 0.0], ref.solref, ref.solimp
        if int(stop.kind) == STOP_EDGE:
            a = float(stop.angle)
            n = np.array([-math.sin(a), math.cos(a)])
            c = float(n @ [float(stop.x), float(stop.y)])
            if c < 0:
                n, c = -n, -c
            centre = n * (c + 0.5 * EDGE_THICKNESS)
            tang = np.array([math.cos(a), math.sin(a)])
            foot = float(tang @ [float(stop.x), float(stop.y)])
            centre = centre + tang * foot
            g.type = mujoco.mjtGeom.mjGEOM_BOX
            g.size = [0.5 * EDGE_LENGTH, 0.5 * EDGE_THICKNESS, 0.5 * height]
            g.pos = [centre[0], centre[1], 0.5 * height]
            g.quat = [math.cos(0.5 * a), 0.0, 0.0, math.sin(0.5 * a)]
        else:
            g.type = mujoco.mjtGeom.mjGEOM_CYLINDER
            g.size = [float(stop.radius), 0.5 * height, 0.0]
            g.pos = [float(stop.x), float(stop.y), 0.5 * height]
        for name in (*_WHEELS, "axle"):
            pair = spec.add_pair()
            pair.geomname1, pair.geomname2 = "stop", name
            pair.condim = 3
            pair.friction = [float(p.contact.mu_static)] * 2 + [0.0, 0.0, 0.0]
            pair.solref, pair.solimp = ref.solref, ref.solimp
    return spec


def scene_xml(p: Params, stop: Stop | None = None) -> str:
    """The scene's MJCF text (what ``pdm-sim plan --out`` hands over; load it with ``mujoco.MjModel.from_xml_path``
    and set qpos to the keyframe ``release``)."""
    spec = scene_spec(p, stop)
    key = spec.add_key()
    key.name = "release"
    key.qpos = [float(v) for v in np.asarray(initial_qpos(p))]
    spec.compile()
    return spec.to_xml()


def _any_stop_contact(m, d, stop_id) -> bool:
    """Whether the stop touches the object in the current state (a collision pass at the frame's end)."""
    import mujoco

    mujoco.mj_kinematics(m, d)
    mujoco.mj_collision(m, d)
    g1, g2, dist = d.contact.geom1[: d.ncon], d.contact.geom2[: d.ncon], d.contact.dist[: d.ncon]
    return bool(np.any(((g1 == stop_id) | (g2 == stop_id)) & (dist <= 0)))


def simulate_end(p: Params, stop: Stop | None = None, duration: float = 60.0, v_rest: float = 1e-3) -> TwinEnd:
    """Run the scene in native MuJoCo for at most ``duration`` s: the first contact with the stop, or the rest."""
    import mujoco

    spec = scene_spec(p, stop)
    m = spec.compile()
    m.opt.timestep = float(p.twin.timestep)
    d = mujoco.MjData(m)
    d.qpos[:] = np.asarray(initial_qpos(p), dtype=float)
    mujoco.mj_forward(m, d)
    lay = object_layout(p)
    xs = float(lay["x_small"])
    stop_id = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "stop")
    dt = float(m.opt.timestep)
    n_steps = math.ceil(duration / dt)
    every = max(1, round(0.01 / dt))
    ts, path, heads, speeds = [], [], [], []

    def state():
        mujoco.mj_kinematics(m, d)  # after mj_step, xpos/xmat are those of the step's start
        R = d.xmat[1].reshape(3, 3)
        e = R[:, 0]
        c = d.xpos[1] + xs * e
        v = d.qvel[:3] + np.cross(R @ d.qvel[3:6], xs * e)  # qvel[3:6]: body-frame angular velocity
        return c, math.atan2(e[1], e[0]), float(np.hypot(v[0], v[1]))

    hit = False
    last_fast = 0.0
    unwrap = None
    wheel_ids = {mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, n) for n in _WHEELS}
    f6 = np.zeros(6)
    mu_used = 0.0

    def friction_used():
        # |f_t| / N of each wheel's floor contact (the contacts of the state before the last step)
        nonlocal mu_used
        for i in range(d.ncon):
            con = d.contact[i]
            if stop_id >= 0 and stop_id in (con.geom1, con.geom2):
                continue
            if con.geom1 in wheel_ids or con.geom2 in wheel_ids:
                mujoco.mj_contactForce(m, d, i, f6)
                if f6[0] > 1e-9:
                    mu_used = max(mu_used, math.hypot(f6[1], f6[2]) / f6[0])

    def sample():
        nonlocal unwrap, last_fast
        friction_used()
        c, h, v = state()
        unwrap = h if unwrap is None else unwrap + (h - unwrap + math.pi) % (2 * math.pi) - math.pi
        if v > v_rest:
            last_fast = d.time
        return c, unwrap, v

    def touching():
        # d.contact holds the contacts of the state before the last step (mj_step detects, then integrates)
        if stop_id < 0 or not d.ncon:
            return False
        g1, g2, dist = d.contact.geom1[: d.ncon], d.contact.geom2[: d.ncon], d.contact.dist[: d.ncon]
        return bool(np.any(((g1 == stop_id) | (g2 == stop_id)) & (dist <= 0)))

    # Frames of ``every`` steps run inside MuJoCo (mj_step's nstep); a frame in which the stop is touched is
    # replayed step by step from its saved start, so the contact is found at the step, at the speed before it.
    c, h, v = sample()
    k = 0
    while k < n_steps and not hit:
        ts.append(d.time)
        path.append(c[:2].copy())
        heads.append(h)
        speeds.append(v)
        saved = (d.time, d.qpos.copy(), d.qvel.copy(), d.qacc_warmstart.copy())
        mujoco.mj_step(m, d, nstep=every)
        if stop_id >= 0 and (touching() or _any_stop_contact(m, d, stop_id)):
            d.time, d.qpos[:], d.qvel[:], d.qacc_warmstart[:] = saved
            mujoco.mj_forward(m, d)
            for _ in range(every):
                pre = state()
                mujoco.mj_step(m, d)
                if touching():
                    hit = True
                    c, _, v = pre
                    h = unwrap + (pre[1] - unwrap + math.pi) % (2 * math.pi) - math.pi
                    d.time -= dt
                    break
                sample()
            if not hit:
                c, h, v = sample()
        else:
            c, h, v = sample()
        k += every
    at_rest = not hit and (d.time - last_fast) > 1.0
    return TwinEnd(
        heading=h,
        x=float(c[0]),
        y=float(c[1]),
        time=float(d.time if hit else last_fast),
        speed=v if hit else 0.0,
        hit=hit,
        at_rest=bool(at_rest),
        mu_used=mu_used,
        t=np.asarray(ts),
        path=np.asarray(path),
        headings=np.asarray(heads),
    )

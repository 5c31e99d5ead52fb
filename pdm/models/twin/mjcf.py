"""The twin's MuJoCo model: one MJCF layout, and the parameter-dependent model fields as a pure JAX function.

Layout (fixed for every parameter set, so that one compiled model serves a whole batch):

* world frame = the surface frame of :mod:`pdm.models.rolling` (x across the slope, y DOWN the slope, z the normal); the
  incline is the direction of gravity, g (0, sin(beta), -cos(beta)), over a horizontal plane ``floor`` at z = 0;
* one free body ``object`` whose frame origin is the CoG (so the free joint's linear velocity is the CoG's and the
  kinetic energy splits without cross terms) and whose x-axis is the axle, from the small towards the big wheel;
  mass and the diagonal inertia (I_a axial, I_tG transverse, from :func:`pdm.core.geometry.tilted_geometry`) are set
  explicitly, never from the geoms (MJX has no ``set_const``);
* geoms, in this order: 0 ``floor`` (plane), 1 ``small`` and 2 ``big`` (cylinders of the wheels' radii and width b,
  coaxial with the axle), 3 ``axle`` (a capsule of ``axle_radius`` between the inner faces, drawn but not
  colliding: it never touches the surface and a contact pair would only cost solver time);
* friction: the wheels carry ``contact.mu_static``, the floor 0. MuJoCo takes the larger of the two geoms'
  coefficients, so the object's friction is the one that counts, and derivatives w.r.t. ``mu_static`` reach it;
* solref/solimp: the same values on every geom, so MuJoCo's mixing of the two geoms' values returns them exactly;
* initial state: at rest, axle perpendicular to the slope's gradient (Fig. 5), both rims touching the surface at
  zero penetration, the small wheel's centre above the origin.

:func:`model_fields` returns every field of ``mujoco.MjModel`` / ``mjx.Model`` that depends on a continuous
parameter, with the shapes of the compiled model, including the ones the compiler would derive (``body_invweight0``,
``dof_invweight0``, ``geom_rbound``, ``geom_aabb``, ``body_subtreemass``): writing them into a compiled template
gives the same model as compiling :func:`build_mjcf` for that parameter set (checked in the tests).
"""

from __future__ import annotations

import functools
import math

import jax.numpy as jnp
import numpy as np

from ...core.geometry import G0, tilted_geometry
from ...core.params import Params

__all__ = [
    "BODY",
    "GEOM_AXLE",
    "GEOM_BIG",
    "GEOM_FLOOR",
    "GEOM_SMALL",
    "build_mjcf",
    "compile_model",
    "initial_qpos",
    "mean_sensor_forces",
    "model_fields",
    "sensor_forces",
]

BODY = 1  # the object's body id (0 is the world)
GEOM_FLOOR, GEOM_SMALL, GEOM_BIG, GEOM_AXLE = 0, 1, 2, 3
FLOOR_FRICTION = 0.0  # below any mu_static: MuJoCo uses max(geom1, geom2), so the object's value counts

# MJX (JAX implementation) and both backends ignore these features of the model; disabling them skips their code.
_INTEGRATORS = {"euler": "Euler", "implicitfast": "implicitfast", "rk4": "RK4"}


def _f(x) -> str:
    """A float for the XML, exactly (repr round-trips)."""
    return repr(float(x))


def _v(*xs) -> str:
    return " ".join(_f(x) for x in xs)


def object_layout(p: Params) -> dict:
    """Positions along the axle (body frame, origin at the CoG) and the initial pose, for one parameter set.

    Returns a dict of JAX scalars: ``x_small``, ``x_big`` (wheel centres on the body x-axis, m), ``M`` (kg),
    ``I_a``, ``I_t`` (kg m^2, axial and transverse about the CoG), ``alpha`` (axle tilt, rad) and the CoG's initial
    position ``cog0`` (3,) in the surface frame (m).
    """
    geo = tilted_geometry(p.object)
    # the apex A lies u_s behind the small wheel centre's release (the origin) along the axle's heading
    # (release.heading, 0 for the paper's release), the CoG d_G beyond A
    psi = p.release.heading
    cog0 = jnp.stack([(geo.d_G - geo.u_s) * jnp.cos(psi), (geo.d_G - geo.u_s) * jnp.sin(psi), geo.z_G])
    return {
        "x_small": geo.s_s - geo.s_G,
        "x_big": geo.s_b - geo.s_G,
        "M": geo.M,
        "I_a": geo.I_a,
        "I_t": geo.I_tG,
        "alpha": geo.alpha,
        "cog0": cog0,
    }


def initial_qpos(p: Params):
    """Free-joint qpos (7,) at the release: CoG position, then the quaternion of a rotation by -alpha about y
    (which turns the body x-axis from the surface up to the axle's direction (cos alpha, 0, sin alpha)), preceded
    by the release heading psi about z: q = (cos psi/2, 0, 0, sin psi/2) (cos a/2, 0, sin a/2, 0), a = -alpha."""
    lay = object_layout(p)
    half = -0.5 * lay["alpha"]
    hz = 0.5 * jnp.asarray(p.release.heading, dtype=float) + jnp.zeros_like(half)
    c, s, cz, sz = jnp.cos(half), jnp.sin(half), jnp.cos(hz), jnp.sin(hz)
    return jnp.concatenate([lay["cog0"], jnp.stack([cz * c, -sz * s, cz * s, sz * c])])


def model_fields(p: Params) -> dict:
    """Every parameter-dependent model field, shapes as in the compiled model (nbody 2, ngeom 4, nv 6).

    Keys are MjModel field names, ``opt.<name>`` for options. Pure and jittable: vmap it for a batch (MJX) or
    evaluate it on a batch of parameters and write rows into ``mujoco.batch.Batch.expand`` (native).
    """
    o, c, tw = p.object, p.contact, p.twin
    lay = object_layout(p)
    M, I_a, I_t = (jnp.asarray(lay[k], dtype=float) for k in ("M", "I_a", "I_t"))
    xs, xb = lay["x_small"], lay["x_big"]
    hb = 0.5 * o.wheel_width
    zero = jnp.zeros_like(M)
    one = jnp.ones_like(M)
    # Axle capsule between the inner faces; its half-length excludes the hemispherical caps.
    ax_c = 0.5 * (xs + xb)
    ax_half = jnp.maximum(0.5 * (xb - xs) - hb - o.axle_radius, 1e-6)
    rot_w = (1.0 / I_a + 2.0 / I_t) / 3.0  # mean of the inverse principal inertias: mj_setConst's invweight0
    beta = p.platform.slope
    solref = jnp.stack([tw.solref_timeconst, tw.solref_dampratio])
    solimp = jnp.stack([tw.solimp_dmin, tw.solimp_dmax, tw.solimp_width, 0.5 * one, 2.0 * one])
    mu = c.mu_static
    wheel_friction = jnp.stack([mu, zero, zero])
    floor_friction = jnp.stack([FLOOR_FRICTION * one, zero, zero])
    # geom_aabb: local box (centre, half-sizes); the plane's is a fixed constant of the compiler.
    big = 1e10
    rmax = jnp.maximum(o.r_small, o.r_big)
    return {
        "body_mass": jnp.stack([zero, M]),
        "body_subtreemass": jnp.stack([M, M]),
        "body_inertia": jnp.stack([jnp.stack([zero] * 3), jnp.stack([I_a, I_t, I_t])]),
        "body_invweight0": jnp.stack([jnp.stack([zero] * 2), jnp.stack([1.0 / M, rot_w])]),
        "dof_invweight0": jnp.stack([1.0 / M, 1.0 / M, 1.0 / M, rot_w, rot_w, rot_w]),
        "geom_size": jnp.stack(
            [
                jnp.stack([zero, zero, one]),
                jnp.stack([o.r_small, hb, zero]),
                jnp.stack([o.r_big, hb, zero]),
                jnp.stack([o.axle_radius, ax_half, zero]),
            ]
        ),
        "geom_pos": jnp.stack(
            [
                jnp.stack([zero] * 3),
                jnp.stack([xs, zero, zero]),
                jnp.stack([xb, zero, zero]),
                jnp.stack([ax_c, zero, zero]),
            ]
        ),
        "geom_rbound": jnp.stack([zero, jnp.hypot(o.r_small, hb), jnp.hypot(o.r_big, hb), ax_half + o.axle_radius]),
        "geom_aabb": jnp.stack(
            [
                jnp.stack([zero, zero, -0.5 * big * one, big * one, big * one, 0.5 * big * one]),
                jnp.stack([zero, zero, zero, o.r_small, o.r_small, hb]),
                jnp.stack([zero, zero, zero, o.r_big, o.r_big, hb]),
                jnp.stack([zero, zero, zero, o.axle_radius, o.axle_radius, ax_half + o.axle_radius]),
            ]
        ),
        "geom_friction": jnp.stack([floor_friction, wheel_friction, wheel_friction, wheel_friction]),
        "geom_solref": jnp.stack([solref] * 4),
        "geom_solimp": jnp.stack([solimp] * 4),
        # Native mid-phase boxes (body frame, centre and half-sizes): the root around both wheels, then each wheel.
        "bvh_aabb": jnp.stack(
            [
                jnp.stack([zero, zero, -0.5 * big * one, big * one, big * one, 0.5 * big * one]),
                jnp.stack([0.5 * (xs + xb), zero, zero, 0.5 * (xb - xs) + hb, rmax, rmax]),
                jnp.stack([xs, zero, zero, hb, o.r_small, o.r_small]),
                jnp.stack([xb, zero, zero, hb, o.r_big, o.r_big]),
            ]
        ),
        "dof_M0": jnp.stack([M, M, M, I_a, I_t, I_t]),
        "opt.gravity": G0 * jnp.stack([zero, jnp.sin(beta), -jnp.cos(beta)]),
        "opt.impratio": tw.impratio * one,
    }


def build_mjcf(p: Params, sensors: bool = True, timestep: float | None = None) -> str:
    """MJCF XML of the twin for ONE parameter set (concrete scalars).

    ``sensors`` adds one ``contact`` sensor per wheel (its contacts with the floor), read by both backends.
    ``timestep`` overrides ``twin.timestep`` (the backends use a step that divides the frame interval).
    """
    fl = {k: np.asarray(v, dtype=float) for k, v in model_fields(p).items()}
    q0 = np.asarray(initial_qpos(p), dtype=float)
    t = p.twin
    dt = float(t.timestep) if timestep is None else float(timestep)
    M = fl["body_mass"][1]
    I = fl["body_inertia"][1]

    def geom_attrs(i):
        return (
            f'friction="{_v(*fl["geom_friction"][i])}" solref="{_v(*fl["geom_solref"][i])}" '
            f'solimp="{_v(*fl["geom_solimp"][i])}" condim="{int(t.condim)}"'
        )

    sz, pos = fl["geom_size"], fl["geom_pos"]
    sensor_xml = ""
    if sensors:
        # The deepest contact of each wheel with the floor (a tilted sharp-edged wheel touches at one rim point;
        # MJX's extra plane-cylinder points never touch): force in the contact frame plus that frame, see
        # :func:`sensor_forces`.
        data = 'num="1" data="force normal tangent" reduce="mindist"'
        sensor_xml = (
            "  <sensor>\n"
            f'    <contact name="contact_small" geom1="floor" geom2="small" {data}/>\n'
            f'    <contact name="contact_big" geom1="floor" geom2="big" {data}/>\n'
            "  </sensor>\n"
        )
    custom = ""
    if int(t.max_contacts) > 0:
        # MJX only (native MuJoCo ignores it): keep the deepest contacts. Its plane-cylinder test makes 3 per wheel,
        # of which at most one touches; native MuJoCo makes one per wheel. Fewer rows, same contact set.
        custom = f'  <custom><numeric name="max_contact_points" data="{int(t.max_contacts)}"/></custom>\n'
    return f"""<mujoco model="pdm_twin">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{_f(dt)}" gravity="{_v(*fl["opt.gravity"])}" cone="{t.cone}" impratio="{_f(fl["opt.impratio"])}"
          iterations="{int(t.iterations)}" ls_iterations="{int(t.ls_iterations)}"
          noslip_iterations="{int(t.noslip_iterations)}" integrator="{_INTEGRATORS[t.integrator]}">
    <flag actuation="disable" frictionloss="disable" limit="disable" equality="disable" spring="disable"
          damper="disable" eulerdamp="disable" filterparent="disable" autoreset="disable"/>
  </option>
  <visual><global offwidth="1280" offheight="960"/></visual>
  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.82 0.82 0.80" rgb2="0.74 0.74 0.72" width="512" height="512"/>
    <material name="grid" texture="grid" texrepeat="40 40" texuniform="true"/>
  </asset>
{custom}  <worldbody>
    <light pos="0 0.6 3" dir="0 0 -1" directional="true"/>
    <geom name="floor" type="plane" size="0 0 1" material="grid" {geom_attrs(GEOM_FLOOR)}/>
    <body name="object" pos="{_v(*q0[:3])}" quat="{_v(*q0[3:])}">
      <freejoint name="free"/>
      <inertial pos="0 0 0" mass="{_f(M)}" diaginertia="{_v(*I)}"/>
      <geom name="small" type="cylinder" size="{_v(sz[1, 0], sz[1, 1])}" pos="{_v(*pos[1])}" zaxis="1 0 0"
            rgba="0.75 0.45 0.2 1" {geom_attrs(GEOM_SMALL)}/>
      <geom name="big" type="cylinder" size="{_v(sz[2, 0], sz[2, 1])}" pos="{_v(*pos[2])}" zaxis="1 0 0"
            rgba="0.2 0.4 0.75 1" {geom_attrs(GEOM_BIG)}/>
      <geom name="axle" type="capsule" size="{_v(sz[3, 0], sz[3, 1])}" pos="{_v(*pos[3])}" zaxis="1 0 0"
            contype="0" conaffinity="0" rgba="0.3 0.3 0.3 1" {geom_attrs(GEOM_AXLE)}/>
    </body>
  </worldbody>
{sensor_xml}</mujoco>
"""


@functools.lru_cache(maxsize=16)
def _compile_cached(xml: str):
    import mujoco

    return mujoco.MjModel.from_xml_string(xml)


def compile_model(p: Params, sensors: bool = True, timestep: float | None = None):
    """``mujoco.MjModel`` of :func:`build_mjcf` (cached by XML text; treat the result as read-only)."""
    return _compile_cached(build_mjcf(p, sensors=sensors, timestep=timestep))


def frame_timestep(p: Params) -> tuple[float, int]:
    """(dt, substeps): the largest step <= ``twin.timestep`` that divides the frame interval
    duration / (n_frames - 1) exactly, and the number of steps per frame. Both concrete (they set array shapes)."""
    interval = float(p.simulation.duration) / (int(p.simulation.n_frames) - 1)
    n = max(1, math.ceil(interval / float(p.twin.timestep) - 1e-9))
    return interval / n, n


def sensor_forces(sensordata, xp=jnp):
    """Force of the floor on each wheel, world (= surface) frame, from the contact sensors' data (..., 18).

    The force is (f_n, f_t1, f_t2) in the contact frame (n, t, n x t); all zero when the wheel does not touch.
    Returns (f_small, f_big), each (..., 3), N. ``xp`` is ``jax.numpy`` or ``numpy``.
    """
    s = sensordata.reshape(*sensordata.shape[:-1], 2, 9)
    f, n, t = s[..., 0:3], s[..., 3:6], s[..., 6:9]
    b = xp.stack(
        [
            n[..., 1] * t[..., 2] - n[..., 2] * t[..., 1],
            n[..., 2] * t[..., 0] - n[..., 0] * t[..., 2],
            n[..., 0] * t[..., 1] - n[..., 1] * t[..., 0],
        ],
        axis=-1,
    )
    world = f[..., 0:1] * n + f[..., 1:2] * t + f[..., 2:3] * b
    return world[..., 0, :], world[..., 1, :]


def mean_sensor_forces(sensordata, steps: int):
    """Frame averages of :func:`sensor_forces` from per-step data (N, frames * steps, 18), NumPy, cheaply.

    The force is averaged over each frame's ``steps`` steps in the contact frame, then turned to the world frame
    with the frame the contact had while present. Exact for contacts with a plane, whose frame is the plane's
    whenever the contact exists (and whose force is zero when it does not). Returns (N, frames, 6): small wheel
    xyz, big wheel xyz.
    """
    n_rows, n_steps = sensordata.shape[:2]
    s = sensordata.reshape(n_rows, n_steps // steps, steps, 2, 9)
    present = np.any(s[..., 3:6] != 0, axis=-1).mean(axis=2)[..., None]  # (N, F, 2, 1): share of steps in contact
    mean = s.mean(axis=2)  # (N, F, 2, 9)
    scale = np.where(present > 0, 1.0 / np.where(present > 0, present, 1.0), 0.0)
    frame = np.concatenate([mean[..., 0:3], mean[..., 3:9] * scale], axis=-1)
    fs, fb = sensor_forces(frame.reshape(n_rows, n_steps // steps, 18), xp=np)
    return np.concatenate([fs, fb], axis=-1)

"""The ADAMS-style penalty-contact model (``--model penalty``): the object as one free rigid body on the plane, with
the normal force and the regularised friction of MSC.ADAMS's solid contacts, in pure JAX (jit, vmap, jacfwd).

Why: the paper's Tables 1-3 come from MSC.ADAMS, whose contacts are not rigid. Two of its documented choices
matter here (sources below):

* normal force, the IMPACT function: F_n = k delta^e + step(delta, 0, 0, d, c_max) * delta_dot (never < 0),
  with ``step`` ADAMS's cubic STEP (smoothstep: h0 + (h1 - h0) u^2 (3 - 2u), u = (x - x0)/(x1 - x0) clipped);
* regularised friction, "Contact Friction Force Calculation": the coefficient is a function of the slip speed
  v, mu(0) = 0, mu = step(v, -v_s, mu_s, v_s, -mu_s) for |v| < v_s (i.e. mu_s (3x - x^3)/2 with x = v / v_s, a
  linear "viscous" law 1.5 mu_s N / v_s near v = 0), step(|v|, v_s, mu_s, v_d, mu_d) for v_s < |v| < v_d, and
  mu_d beyond. Every friction force therefore needs a slip velocity: the lateral friction that holds the object
  on its circle comes with a lateral creep that carries it outward.

Sources (adams.thisaray.com, MSC Adams 2019+ online help, checked Dec 2026):
``adams_view/contact_friction_force.html`` (the mu(v) law above, v_s = STICTION_TRANSITION_VELOCITY,
v_d = FRICTION_TRANSITION_VELOCITY); ``adams_view/building_models_contacts.11.10.html`` ("Contact Parameters for
Parts with Small Mass": default stiffness 1e5 N/mm, damping 10 N s/mm, exponent 2.2, "chosen for parts whose
mass is on the order of 1.0 kg and which are made of steel", and the advice to reduce them for light parts);
the CONTACT statement (``adams_solver/state_contact.html``, DMAX: cubic STEP from 0 to full damping at DMAX).
The friction-velocity defaults 100 mm/s and 1000 mm/s are Adams View's contact-dialog defaults as commonly
quoted; the pages found do not print them (the joint-friction statement's default v_s is 0.1 length units/s,
i.e. 100 mm/s in mm-s units).

Model (all SI, surface frame of the rolling model: x across the slope along the initial axle, y down the slope,
z along the normal; gravity g (0, sin beta, -cos beta)):

* state: CoG position and velocity, quaternion (body -> surface; body x along the axle, small -> big wheel),
  body angular velocity; the same mass, CoG and inertia about the CoG (diag(I_a, I_tG, I_tG)) as the other models
  (:func:`pdm.core.geometry.tilted_geometry`);
* contacts: each sharp-edged wheel (radius r, width b) touches the plane at the lowest point of its lower rim
  circle (the face towards the small wheel while the axle rises, as in the rolling model and the twin) -- the
  exact lowest point of a cylinder; penetration delta = -z of that point, delta_dot = -(material velocity)_z
  (exact: the lowest point is an extremum, so its height changes with the material point's velocity);
* stiffness is given as ADAMS's value in N/mm^e: F = k (delta / 1 mm)^e, so ``penalty.stiffness`` is the force
  at 1 mm penetration (N) whatever e is;
* friction F_t = -mu(|v_t|) F_n v_t / |v_t| with v_t the contact point's tangential material velocity. Below
  v_s the factor mu/|v| is the polynomial 1.5 mu_s (1 - |v|^2 / (3 v_s^2)) / v_s of |v|^2 (no norm at all); above
  v_s the norm is evaluated only where it exceeds v_s > 0, so every derivative stays finite without smoothing.

Integration: classical RK4 at a fixed step, ``penalty.substeps`` steps per trajectory frame, under
``lax.scan`` (quaternion renormalised each step); the dissipated energy, the creep integrals and the running
metrics ride along in the carry. RK4 rather than a symplectic scheme: the model is strongly dissipative (friction,
contact damping), the contact force is C^1 in the state, and a fourth-order method reaches the 1e-4 relative
accuracy the comparisons need at a step set by the contact's natural frequency, not by accuracy
(``benchmarks/records/penalty.md``: convergence study). Stability needs omega_n dt < ~2.8 with the contact's natural
frequency omega_n = sqrt(e N / (delta m)) (delta the static penetration): ~2400 rad/s for the wooden object at
ADAMS's default stiffness, so the default 20 substeps (0.5 ms at 10 ms frames) keep a factor 2.3; stiffnesses
above ~1e6 N/mm^e on light objects, or v_s below ~10 mm/s (friction relaxation rate 1.5 mu_s N / (v_s m)), need
more substeps. A run that leaves the stability region penetrates deeper than 1 mm or jumps off the plane (both
wheels out of contact at once) and is flagged 256 ("failed").

Outputs: :func:`metrics` (:class:`pdm.Metrics`, the shared definitions of :mod:`pdm.core.metrics`: R_max as the
largest distance of the small wheel centre's projection from P over every step, t_quarter by linear
interpolation of the unwrapped heading between steps, a0 = |v_G| / t at 50 ms as in the twin, mu_required_max the
largest used |F_t| / F_n from 50 ms to t_quarter; ``slips`` also when a contact slides, i.e. its slip speed exceeds
v_s in that window, flag 512), :func:`trajectory` (the shared :class:`pdm.core.trajectory.Trajectory`) and
:func:`creep` (:class:`Creep`: lateral creep distance and peak slip speed per wheel).
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

from ..core import metrics as _metrics
from ..core import registry as _registry
from ..core import rolling_dynamics as _rd
from ..core.flags import Flag
from ..core.geometry import G0, path_radius, tilted_geometry
from ..core.metrics import settled
from ..core.params import Params
from ..core.rigid import quat_mul, quat_to_mat, rim_contact, rk4_step
from ..core.trajectory import Trajectory, to_world
from .protocol import AnalyticModel

__all__ = [
    "MODEL",
    "Creep",
    "PenaltyRun",
    "friction_factor",
    "metrics",
    "run",
    "smoothstep",
    "trajectory",
]

SETTLE_TIME = _metrics.SETTLE_TIME  # s, as for the twin: a0 and the friction window start after the release transient
DELTA_REF = 1e-3  # m: ADAMS's stiffness in N/mm^e is the force at 1 mm penetration
MAX_PENETRATION = 1e-3  # m: deeper means a blown-up run (static penetrations are ~10 um at the defaults)


class Creep(NamedTuple):
    """Slip outputs of one run (scalars; arrays (N,) for batches). ``lateral_*`` [m]: the integral over the run
    of the contact point's slip velocity along the axle's projection on the surface (positive outward, away from
    the circle's centre P); ``peak_slip_*`` [m/s]: the largest slip speed |v_t| of the contact. 0 for the rigid
    models (in :class:`pdm.Metrics` as ``creep_*`` / ``peak_slip_*``)."""

    lateral_small: object
    lateral_big: object
    peak_slip_small: object
    peak_slip_big: object


def smoothstep(x, x0, h0, x1, h1):
    """ADAMS STEP(x, x0, h0, x1, h1): h0 for x <= x0, h1 for x >= x1, h0 + (h1 - h0) u^2 (3 - 2u) between."""
    u = jnp.clip((x - x0) / (x1 - x0), 0.0, 1.0)
    return h0 + (h1 - h0) * u * u * (3.0 - 2.0 * u)


def friction_factor(v2, mu_s, mu_d, v_s, v_d):
    """mu(|v|) / |v| [s/m] of ADAMS's contact friction as a function of v2 = |v|^2 (finite at v = 0).

    |v| < v_s: step(v, -v_s, mu_s, v_s, -mu_s) = -mu_s (3x - x^3)/2, x = v/v_s, so mu/|v| = mu_s (3 - x^2)/(2 v_s);
    v_s <= |v| < v_d: step(|v|, v_s, mu_s, v_d, mu_d) / |v|; beyond: mu_d / |v|.
    """
    inside = v2 < v_s * v_s
    low = mu_s * (3.0 - v2 / (v_s * v_s)) / (2.0 * v_s)
    speed = jnp.sqrt(jnp.where(inside, v_s * v_s, v2))  # never the norm of a vanishing vector
    high = smoothstep(speed, v_s, mu_s, v_d, mu_d) / speed
    return jnp.where(inside, low, high)


class _Body(NamedTuple):
    """Constants of one parameter set (scalars)."""

    M: object
    inertia: object  # (3,) body-frame principal moments about the CoG, kg m^2
    x_wheel: object  # (2,) wheel centres on the body x-axis from the CoG (small, big), m
    r_wheel: object  # (2,) radii, m
    half_width: object
    g_vec: object  # (3,) gravity, m/s^2, surface frame
    k: object
    e: object
    c: object
    d: object
    mu_s: object
    mu_d: object
    v_s: object
    v_d: object


def _body(p: Params) -> _Body:
    geo = tilted_geometry(p.object)
    beta = p.platform.slope
    pen, con = p.penalty, p.contact
    return _Body(
        M=geo.M,
        inertia=jnp.stack([geo.I_a, geo.I_tG, geo.I_tG]),
        x_wheel=jnp.stack([geo.s_s - geo.s_G, geo.s_b - geo.s_G]),
        r_wheel=jnp.stack([p.object.r_small, p.object.r_big]),
        half_width=0.5 * p.object.wheel_width,
        g_vec=G0 * jnp.stack([jnp.zeros_like(beta), jnp.sin(beta), -jnp.cos(beta)]),
        k=pen.stiffness,
        e=pen.exponent,
        c=pen.damping,
        d=pen.penetration,
        mu_s=con.mu_static,
        mu_d=con.mu_dynamic,
        v_s=pen.stiction_velocity,
        v_d=pen.friction_velocity,
    )


class _Contacts(NamedTuple):
    """Both contacts at one state, shapes (2, ...) (small, big)."""

    point: object  # (2, 3) contact points, m
    vel: object  # (2, 3) material velocity of the contact points, m/s
    force: object  # (2, 3) force of the plane on the body, N
    normal: object  # (2,) F_n, N
    elastic: object  # (2,) k (delta/1mm)^e, N
    delta: object  # (2,) penetration, m
    delta_dot: object  # (2,) m/s
    lateral: object  # (3,) unit vector: the axle's projection on the surface (outward: small -> big)
    rot: object  # (3, 3) body -> surface


def _contacts(b: _Body, x, v, q, w) -> _Contacts:
    rot = quat_to_mat(q)
    e_ax = rot[:, 0]
    omega = rot @ w
    up, side = rim_contact(e_ax, b.half_width)  # the lowest rim point of each wheel (lower face)
    rel = (b.x_wheel + side)[:, None] * e_ax[None, :] - b.r_wheel[:, None] * up[None, :]  # (2, 3) from the CoG
    point = x[None, :] + rel
    vel = v[None, :] + jnp.cross(omega[None, :], rel)
    delta = -point[:, 2]
    delta_dot = -vel[:, 2]
    pos = delta > 0
    ratio = jnp.where(pos, delta, DELTA_REF) / DELTA_REF  # double-where: no log(0) in d/de
    elastic = jnp.where(pos, b.k * ratio**b.e, 0.0)
    damp = smoothstep(delta, 0.0, 0.0, b.d, b.c)
    normal = jnp.where(pos, jnp.maximum(elastic + damp * delta_dot, 0.0), 0.0)
    vt = vel[:, :2]
    fac = friction_factor(jnp.sum(vt * vt, -1), b.mu_s, b.mu_d, b.v_s, b.v_d)
    ft = -(fac * normal)[:, None] * vt
    force = jnp.concatenate([ft, normal[:, None]], axis=-1)
    lat = jnp.stack([e_ax[0], e_ax[1], jnp.zeros_like(e_ax[0])])
    lat = lat / jnp.sqrt(jnp.sum(lat * lat))
    return _Contacts(point, vel, force, normal, elastic, delta, delta_dot, lat, rot)


def _derivative(b: _Body, s):
    """Time derivative of the integrated state (x, v, q, w, dissipated energy, lateral creep (2,))."""
    x, v, q, w = s[0], s[1], s[2], s[3]
    c = _contacts(b, x, v, q, w)
    rel = c.point - x[None, :]
    f_tot = jnp.sum(c.force, 0)
    torque_w = jnp.sum(jnp.cross(rel, c.force), 0)
    torque_b = c.rot.T @ torque_w
    acc = f_tot / b.M + b.g_vec
    w_dot = (torque_b - jnp.cross(w, b.inertia * w)) / b.inertia
    q_dot = 0.5 * quat_mul(q, jnp.concatenate([jnp.zeros(1, w.dtype), w]))
    # Dissipated power: friction -F_t . v_t plus the normal force's non-elastic part (F_n - F_el) delta_dot.
    p_diss = -jnp.sum(c.force[:, :2] * c.vel[:, :2]) + jnp.sum((c.normal - c.elastic) * c.delta_dot)
    creep_rate = c.vel @ c.lateral
    return (v, acc, q_dot, w_dot, p_diss, creep_rate)


def _rk4(b: _Body, s, dt):
    """One RK4 step of the state (:func:`pdm.core.rigid.rk4_step`), the quaternion renormalised after it."""
    x, v, q, w, diss, cr = rk4_step(lambda y: _derivative(b, y), s, dt)
    return (x, v, q / jnp.sqrt(jnp.sum(q * q)), w, diss, cr)


def initial_state(p: Params, b: _Body | None = None):
    """Release state: the rolling model's pose at heading 0 (axle tilted by alpha about y), lowered so that each
    wheel sinks by its static penetration (N_i / k)^(1/e) 1 mm under the rigid model's release loads N_i, at rest."""
    b = _body(p) if b is None else b
    geo = tilted_geometry(p.object)
    d = _rd.dynamics(p)
    cf = _rd.contact_forces(d, 0.0, 0.0, d.accel(0.0, 0.0))
    loads = jnp.stack([cf.N_s, cf.N_b])
    delta0 = DELTA_REF * (jnp.maximum(loads, 0.0) / b.k) ** (1.0 / b.e)
    # Contacts lie on the x axis at rho_i - d_G from the CoG; tilting by phi about y lowers them by phi X_i.
    X = jnp.stack([geo.rho_s, geo.rho_b]) - geo.d_G
    phi = (delta0[1] - delta0[0]) / (X[1] - X[0])
    dz = -delta0[0] + phi * X[0]
    half = 0.5 * (phi - geo.alpha)
    z = jnp.zeros_like(half)
    x0 = jnp.stack([-geo.u_s + geo.d_G, z, geo.z_G + dz])
    q0 = jnp.stack([jnp.cos(half), z, jnp.sin(half), z])
    zero3 = jnp.zeros(3, dtype=x0.dtype)
    return (x0, zero3, q0, zero3, jnp.zeros_like(half), jnp.zeros(2, dtype=x0.dtype))


class _Running(NamedTuple):
    """Quantities tracked over every step (scalars unless noted)."""

    theta: object  # unwrapped heading of the axle's projection, rad
    dist_max: object  # largest distance of the small wheel centre's projection from P, m
    t_quarter: object  # first time the heading reaches pi/2 (inf until then), s
    mu_max: object  # largest |F_t| / F_n over both contacts in the friction window
    n_min: object  # smallest normal force in that window, N
    slid: object  # a slip speed exceeded v_s in that window
    a0: object  # |v_G| / t at the first step at or after SETTLE_TIME
    peak_slip: object  # (2,) largest slip speed, m/s
    delta_max: object  # largest penetration, m (a step beyond RK4's stability limit shows here first)
    airborne: object  # both wheels off the plane at once (never in a sane run: it starts in equilibrium)


class PenaltyRun(NamedTuple):
    """One run: metrics, creep outputs and (when recorded) the per-frame trajectory and state."""

    metrics: _metrics.Metrics
    creep: Creep
    trajectory: Trajectory | None
    dissipated: object  # dissipated energy at each frame (n_frames,), J (None unless recorded)
    elastic_energy: object  # contact spring energy at each frame, J


def _heading(rot):
    return jnp.arctan2(rot[1, 0], rot[0, 0])


def _small_center(b: _Body, x, rot):
    return x + b.x_wheel[0] * rot[:, 0]


def _frame_values(b, s, origin):
    """Per-frame record (a Trajectory row without t, theta, theta_dot, energy) plus the elastic energy."""
    x, v, q, w = s[0], s[1], s[2], s[3]
    c = _contacts(b, x, v, q, w)
    e_ax = c.rot[:, 0]
    cs = x + b.x_wheel[0] * e_ax - origin
    cb = x + b.x_wheel[1] * e_ax - origin
    ratio = jnp.where(
        c.normal > 0, jnp.sqrt(jnp.sum(c.force[:, :2] ** 2, -1)) / jnp.where(c.normal > 0, c.normal, 1.0), jnp.inf
    )
    omega = c.rot @ w
    e_dot = jnp.cross(omega, e_ax)
    theta_dot = (e_ax[0] * e_dot[1] - e_ax[1] * e_dot[0]) / (e_ax[0] ** 2 + e_ax[1] ** 2)
    kin = 0.5 * b.M * jnp.sum(v * v) + 0.5 * jnp.sum(b.inertia * w * w)
    u_el = jnp.sum(jnp.where(c.delta > 0, c.elastic * jnp.maximum(c.delta, 0.0), 0.0)) / (b.e + 1.0)
    return {
        "small_center": cs,
        "big_center": cb,
        "small_contact": c.point[0] - origin,
        "big_contact": c.point[1] - origin,
        "cog": x - origin,
        "N_small": c.normal[0],
        "N_big": c.normal[1],
        "mu_small": ratio[0],
        "mu_big": ratio[1],
        "theta_dot": theta_dot,
        "kinetic": kin,
        "elastic": u_el,
        "x": x,
    }


def _running_start(b: _Body, s0, R):
    """(the trajectory frame's origin, P, the :class:`_Running` record at the release)."""
    rot0 = quat_to_mat(s0[2])
    c0 = _small_center(b, s0[0], rot0)
    origin = jnp.stack([c0[0], c0[1], jnp.zeros_like(c0[0])])
    P = origin[:2] - jnp.stack([R, jnp.zeros_like(R)])
    inf = jnp.inf * jnp.ones_like(R)
    run0 = _Running(
        theta=_heading(rot0),
        dist_max=jnp.sqrt(jnp.sum((c0[:2] - P) ** 2)),
        t_quarter=inf,
        mu_max=jnp.zeros_like(R),
        n_min=inf,
        slid=jnp.asarray(False),
        a0=jnp.nan * jnp.ones_like(R),
        peak_slip=jnp.zeros(2, dtype=R.dtype),
        delta_max=jnp.zeros_like(R),
        airborne=jnp.asarray(False),
    )
    return origin, P, run0


def _advance(b: _Body, P, dt, carry, k):
    """One RK4 step (step index ``k``) and the running metrics updated from the state it reaches."""
    half_pi = 0.5 * jnp.pi
    s, r = carry
    t0 = k * dt
    s1 = _rk4(b, s, dt)
    t1 = t0 + dt
    c = _contacts(b, s1[0], s1[1], s1[2], s1[3])
    th_raw = _heading(c.rot)
    theta = r.theta + jnp.mod(th_raw - r.theta + jnp.pi, 2 * jnp.pi) - jnp.pi  # unwrap
    cs = _small_center(b, s1[0], c.rot)
    dist = jnp.sqrt(jnp.sum((cs[:2] - P) ** 2))
    crossed = (theta >= half_pi) & (r.theta < half_pi) & jnp.isinf(r.t_quarter)
    frac = (half_pi - r.theta) / jnp.where(crossed, theta - r.theta, 1.0)
    t_q = jnp.where(crossed, t0 + frac * dt, r.t_quarter)
    in_window = settled(t1) & jnp.isinf(r.t_quarter)
    ft = jnp.sqrt(jnp.sum(c.force[:, :2] ** 2, -1))
    mu = jnp.max(ft / jnp.where(c.normal > 0, c.normal, 1.0) * (c.normal > 0))
    speed2 = jnp.sum(c.vel[:, :2] ** 2, -1)
    speed = jnp.sqrt(jnp.maximum(speed2, 1e-300))
    a0_now = jnp.isnan(r.a0) & settled(t1)
    r1 = _Running(
        theta=theta,
        dist_max=jnp.maximum(r.dist_max, dist),
        t_quarter=t_q,
        mu_max=jnp.where(in_window, jnp.maximum(r.mu_max, mu), r.mu_max),
        n_min=jnp.where(in_window, jnp.minimum(r.n_min, jnp.min(c.normal)), r.n_min),
        slid=r.slid | (in_window & jnp.any(speed2 > b.v_s**2)),
        a0=jnp.where(a0_now, jnp.sqrt(jnp.sum(s1[1] ** 2)) / t1, r.a0),
        peak_slip=jnp.maximum(r.peak_slip, speed),
        delta_max=jnp.maximum(r.delta_max, jnp.max(c.delta)),
        airborne=r.airborne | (jnp.max(c.delta) <= 0),
    )
    return (s1, r1), None


def _run_metrics(p: Params, R, s_end, r_end: _Running) -> tuple[_metrics.Metrics, Creep]:
    """:class:`pdm.Metrics` and :class:`Creep` from the end state and the running record."""
    m = _metrics.make(
        R=R,
        R_max=r_end.dist_max,
        t_quarter=r_end.t_quarter,
        a0=r_end.a0,
        mu_required_max=r_end.mu_max,
        mu_static=p.contact.mu_static,
        lifted=r_end.n_min <= 0,
        slid=r_end.slid,
        # a penetration beyond MAX_PENETRATION, or the object leaving the plane, means the step exceeded RK4's
        # stability limit: "non-finite result" (status failed)
        flags=jnp.where((r_end.delta_max > MAX_PENETRATION) | r_end.airborne, Flag.NON_FINITE, 0),
        window=_rd.window_reference(p),
        creep=(s_end[5][0], s_end[5][1], r_end.peak_slip[0], r_end.peak_slip[1]),
    )
    return m, Creep(s_end[5][0], s_end[5][1], r_end.peak_slip[0], r_end.peak_slip[1])


def _recorded_trajectory(p: Params, b: _Body, s0, origin, theta0, rec):
    """(Trajectory, dissipated energy per frame, elastic energy per frame) from the per-frame records."""
    sim, beta = p.simulation, p.platform.slope
    n_frames = int(sim.n_frames)
    vals, diss, theta = rec
    first = _frame_values(b, s0, origin)
    vals = {k: jnp.concatenate([first[k][None], v], 0) for k, v in vals.items()}
    diss = jnp.concatenate([jnp.zeros(1, diss.dtype), diss])
    theta = jnp.concatenate([theta0[None], theta])
    t = jnp.linspace(0.0, 1.0, n_frames) * sim.duration
    grav = b.M * ((vals["x"] - s0[0][None, :]) @ b.g_vec)
    energy = vals["kinetic"] - grav  # kinetic + gravitational, 0 at the release (contact springs excluded)
    cog = vals["cog"]
    traj = Trajectory(
        t=t,
        theta=theta,
        theta_dot=vals["theta_dot"],
        small_center=vals["small_center"],
        big_center=vals["big_center"],
        small_contact=vals["small_contact"],
        big_contact=vals["big_contact"],
        cog=cog,
        cog_world=to_world(cog, beta),
        N_small=vals["N_small"],
        N_big=vals["N_big"],
        mu_small=vals["mu_small"],
        mu_big=vals["mu_big"],
        energy=energy,
    )
    return traj, diss, vals["elastic"]


def run(p: Params, record: bool = False) -> PenaltyRun:
    """Simulate one parameter set over ``simulation.duration``: (n_frames - 1) frames of ``penalty.substeps`` RK4
    steps each. ``record`` (static) also returns the per-frame trajectory. Pure JAX: jit/vmap/jacfwd it."""
    b = _body(p)
    sim = p.simulation
    n_frames, sub = int(sim.n_frames), int(p.penalty.substeps)
    dt = sim.duration / ((n_frames - 1) * sub)
    R = jnp.asarray(path_radius(p.object), dtype=float)
    s0 = initial_state(p, b)
    origin, P, run0 = _running_start(b, s0, R)

    def frame(carry, j):
        carry, _ = jax.lax.scan(lambda c, k: _advance(b, P, dt, c, k), carry, j * sub + jnp.arange(sub))
        if not record:
            return carry, None
        return carry, (_frame_values(b, carry[0], origin), carry[0][4], carry[1].theta)

    (s_end, r_end), rec = jax.lax.scan(frame, (s0, run0), jnp.arange(n_frames - 1))
    m, cr = _run_metrics(p, R, s_end, r_end)
    if not record:
        return PenaltyRun(m, cr, None, None, None)
    traj, diss, elastic = _recorded_trajectory(p, b, s0, origin, run0.theta, rec)
    return PenaltyRun(m, cr, traj, diss, elastic)


def metrics(p: Params) -> _metrics.Metrics:
    """:class:`pdm.Metrics` of one parameter set (jittable, vmappable, differentiable in forward mode)."""
    return run(p).metrics


@jax.jit
def trajectory(p: Params) -> Trajectory:
    """The shared :class:`pdm.core.trajectory.Trajectory` (``simulation.n_frames`` samples over the duration; jitted)."""
    return run(p, record=True).trajectory


#: This model behind the one interface (:mod:`pdm.models.protocol`); registered in :mod:`pdm.core.registry`.
MODEL = AnalyticModel(_registry.get("penalty"), metrics, trajectory)

"""Where a run ends, in the rigid rolling model: the rest configuration, or the first contact with a stop.

The object turns about the fixed apex A (:mod:`pdm.core.rolling_dynamics`): one coordinate, the heading theta, and
the small wheel centre on the circle of radius u_s about A. Released at rest at ``release.heading`` theta_0, it
swings about theta = pi/2; rolling resistance (c_rr > 0) takes energy out of every swing, and the object stops for
good at the first turning point theta_k where the resistance can hold it,

    G |cos(theta_k)| <= C (H0 + H1 sin(theta_k))          (the static rolling-resistance moment, c_rr N r per wheel).

**Half swings in closed form.** Between two turning points the motion has one direction s = sign(cos theta_a),
and with phi = s (theta - theta_a) >= 0, w = theta'^2 obeys the linear equation

    dw/dphi + q w = (2 / J) (s G cos(theta_a + s phi) - C H0 - C H1 sin(theta_a + s phi)),   q = 2 C H2 / J,

(the rolling model's equation of motion with the resistance opposing the motion), whose solution from w(0) = 0 is
a closed form (the same integrals as the first swing's ``RollingDynamics.w``). The next turning point is its
first root on (0, |pi - 2 theta_a|] (w(pi - theta_a) <= 0: the resistance only takes energy out), found and
differentiated by :func:`pdm.core.motion.theta_max`; the swing's time by :func:`pdm.core.motion.swing`. A fixed
number of half swings (:data:`N_SWINGS`) runs in one ``lax.scan``; once the object holds, nothing changes.

**Rest.** The rest configuration is the heading where it holds (and the small wheel centre's x, y there,
platform frame). Its time is the moment from which the small wheel centre's speed stays below ``v_rest``
(:data:`V_REST`, 1 mm/s by default): the end of the last half swing whose peak speed exceeds it, less the part of
that swing spent below it. The time the object really stops (the last turning point) is reported too. Without
rolling resistance the object swings for ever: ``at_rest`` is False.

**Stop.** A :class:`Stop` on the platform -- a straight edge (a wall normal to the surface, taller than the
object) or a post (a cylinder normal to the surface at a point, taller than the object) -- ends the rigid run at
the first contact: the smallest time at which the gap between the object (both wheels and the axle, each a
cylinder) and the stop closes. For a wall the gap is the distance of the wall to the object's support point in the
wall's normal, h(n) = c . n + l |a . n| + r sqrt(1 - (a . n)^2) for a cylinder of centre c, axis a, half length l,
radius r; for a post it is the distance in the surface plane from the post's axis to each part's projection
(max over directions d of d . Q - h(d), a signed distance of a convex set) less the post's radius. Each half
swing's gap is sampled on a grid of headings, the first sign change bisected and the root differentiated by the
implicit function theorem; configuration, time and the small wheel centre's speed at contact are reported.
A stop that the object touches at the release (gap <= 0) is refused by the callers (``starts_clear``).

Everything is pure JAX of one :class:`~pdm.core.params.Params` (vmap for batches) and differentiable in forward and
reverse mode through the roots (IFT) and the envelope theorem (the post's direction of closest approach).
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
from jax import lax

from . import motion as _motion
from .geometry import TiltedGeometry
from .params import Params
from .rolling_dynamics import RollingDynamics, contact_forces, dynamics, exp_integrals

__all__ = [
    "N_SWINGS",
    "STOP_EDGE",
    "STOP_NONE",
    "STOP_POST",
    "V_REST",
    "EndState",
    "Stop",
    "end_state",
    "part_cylinders",
    "stop_gap",
]

N_SWINGS = 64  # half swings followed (static): c_rr = 0.001 on a 2.7 deg slope rests after about 37
V_REST = 1e-3  # m/s: the default speed below which the object counts as at rest
STOP_NONE, STOP_EDGE, STOP_POST = 0, 1, 2
_N_GRID = 33  # headings per half swing on which the speed is sampled
# headings per half swing on which the stop's gap is sampled: <= pi / 256 = 0.7 deg apart (12 mm of arc at 1 m
# from A); a contact window narrower than that is found by the parabola through the smallest gap (a graze)
_N_GAP = 257
_N_BISECT = 40
_N_DIR = 48  # directions on which the post's distance is maximised before refinement


class Stop(NamedTuple):
    """A stop on the platform [SI, platform frame: x along the contour line, y down the slope, origin at the small
    wheel centre's release]. ``kind`` :data:`STOP_NONE` | :data:`STOP_EDGE` | :data:`STOP_POST`; ``x``, ``y`` a
    point of the edge's line / the post's axis [m]; ``angle`` the edge line's direction from the x axis [rad];
    ``radius`` the post's radius [m]. The edge blocks the side of its line away from the release. A Python int
    ``kind`` is static (only that stop's gap is computed: :data:`STOP_NONE` skips the search); an array kind
    computes both and selects."""

    kind: object = STOP_NONE
    x: object = 0.0
    y: object = 0.0
    angle: object = 0.0
    radius: object = 0.0


class EndState(NamedTuple):
    """The end of a run (SI; platform frame). ``heading`` [rad], ``x``, ``y`` [m] of the small wheel centre at the
    end: the rest configuration (no stop, or the stop missed), or at the first contact with the stop; ``time`` [s]
    (rest: from when the speed stays below ``v_rest``; stop: the contact); ``speed`` [m/s] of the small wheel
    centre then; ``t_stop`` [s] when the rigid object stops moving (rest) or hits (stop); ``at_rest``,
    ``hit`` (bool); ``starts_clear``: the object does not touch the stop at the release; ``swings``: half swings
    made; ``mu_required``: the largest friction coefficient needed on the first swing (up to the contact);
    ``peak_speed`` [m/s] of the small wheel centre on the first swing; ``turns``, ``turn_times`` (n_swings,): the
    heading [rad] and time [s] of every turning point reached (NaN after the last)."""

    heading: object
    x: object
    y: object
    time: object
    speed: object
    t_stop: object
    at_rest: object
    hit: object
    starts_clear: object
    swings: object
    mu_required: object
    peak_speed: object
    turns: object
    turn_times: object


class Cylinder(NamedTuple):
    """One part as a cylinder: ``c`` (3,) centre [m]; ``a`` (3,) unit axis; ``half`` half length and ``r`` radius [m]."""

    c: object
    a: object
    half: object
    r: object


def _apex(geo: TiltedGeometry, heading0):
    """A [m] (2,): the fixed apex, u_s behind the small wheel centre's release (the origin) along the axle."""
    return -geo.u_s * jnp.stack([jnp.cos(heading0), jnp.sin(heading0)])


def part_cylinders(p: Params, theta) -> tuple[Cylinder, Cylinder, Cylinder]:
    """(small wheel, big wheel, axle) at heading ``theta`` [rad], platform frame, as :class:`Cylinder`s."""
    d = dynamics(p)
    geo = d.geo
    o = p.object
    ca, sa = jnp.cos(geo.alpha), jnp.sin(geo.alpha)
    e1 = jnp.stack([jnp.cos(theta), jnp.sin(theta)])
    A = _apex(geo, p.release.heading)
    axis = jnp.concatenate([ca * e1, sa[None]])

    def at(s):  # a point on the axle line at distance s from A
        return jnp.concatenate([A + s * ca * e1, (s * sa)[None]])

    L = o.axle_length / ca
    half_b = 0.5 * o.wheel_width
    return (
        Cylinder(at(geo.s_s), axis, half_b, o.r_small),
        Cylinder(at(geo.s_b), axis, half_b, o.r_big),
        Cylinder(at(geo.s_ax), axis, 0.5 * (L - o.wheel_width), o.axle_radius),
    )


def _support(cyl: Cylinder, d2):
    """h(d) [m]: the largest d . p over the cylinder for a direction d (2,) in the surface plane (unit)."""
    ad = cyl.a[0] * d2[0] + cyl.a[1] * d2[1]
    return cyl.c[0] * d2[0] + cyl.c[1] * d2[1] + cyl.half * jnp.abs(ad) + cyl.r * jnp.sqrt(jnp.maximum(1 - ad**2, 0.0))


def _edge_normal(stop: Stop):
    """The edge's unit normal pointing from the release side into the wall, and the line's offset c = n . P."""
    n = jnp.stack([-jnp.sin(stop.angle), jnp.cos(stop.angle)])
    c = n[0] * stop.x + n[1] * stop.y
    sgn = jnp.where(c >= 0, 1.0, -1.0)  # the release (origin) is on the side n . p < c
    return sgn * n, sgn * c


def _post_distance(cyl: Cylinder, q2):
    """Signed distance [m] in the surface plane from the point q (2,) to the cylinder's projection: max over unit
    directions d of d . q - h(d). A grid and parabolic steps under stop_gradient, then one evaluation at the
    maximiser (exact derivatives by the envelope theorem)."""
    sg = lax.stop_gradient

    def f(ang):
        d2 = jnp.stack([jnp.cos(ang), jnp.sin(ang)])
        return d2 @ q2 - _support(cyl, d2)

    cs = jax.tree_util.tree_map(sg, cyl)
    qs = sg(q2)

    def fs(ang):
        d2 = jnp.stack([jnp.cos(ang), jnp.sin(ang)])
        return d2 @ qs - _support(cs, d2)

    angs = jnp.linspace(0.0, 2 * jnp.pi, _N_DIR, endpoint=False)
    vals = jax.vmap(fs)(angs)
    i = jnp.argmax(vals)
    a, h = angs[i], 2 * jnp.pi / _N_DIR
    for _ in range(4):
        fm, f0, fp = fs(a - h), fs(a), fs(a + h)
        curv = fm - 2 * f0 + fp
        step = jnp.where(curv < 0, 0.5 * h * (fm - fp) / jnp.where(curv < 0, curv, -1.0), 0.0)
        a = a + jnp.clip(step, -h, h)
        h = 0.5 * h
    return f(sg(a))


def stop_gap(p: Params, stop: Stop, theta):
    """Gap [m] between the object at heading ``theta`` and the stop: > 0 clear, <= 0 touching (inf: no stop)."""
    kind = stop.kind
    static = isinstance(kind, int | np.integer)  # a Python kind: only that stop's gap is traced
    if static and kind == STOP_NONE:
        return jnp.inf + 0.0 * jnp.asarray(theta, dtype=float)
    parts = part_cylinders(p, theta)

    def edge():
        n, c = _edge_normal(stop)
        return c - jnp.max(jnp.stack([_support(cyl, n) for cyl in parts]))

    def post():
        q = jnp.stack([jnp.asarray(stop.x, dtype=float), jnp.asarray(stop.y, dtype=float)])
        return jnp.min(jnp.stack([_post_distance(cyl, q) for cyl in parts])) - stop.radius

    if static:
        return edge() if kind == STOP_EDGE else post()
    kind = jnp.asarray(kind)
    return jnp.where(kind == STOP_EDGE, edge(), jnp.where(kind == STOP_POST, post(), jnp.inf))


def _half_swing_w(d: RollingDynamics, theta_a, s):
    """w(phi) = theta'^2 [1/s^2] on the half swing from the turning point theta_a in direction s (closed form)."""
    q = 2 * d.C * d.H2 / d.J
    A_c = s * d.G * jnp.cos(theta_a) - d.C * d.H1 * jnp.sin(theta_a)
    A_s = -d.G * jnp.sin(theta_a) - s * d.C * d.H1 * jnp.cos(theta_a)

    def w(phi):
        i_c, i_s, i_1, *_ = exp_integrals(q, phi)
        return (2 / d.J) * (A_c * i_c + A_s * i_s - d.C * d.H0 * i_1)

    return w


def _holds(d: RollingDynamics, theta):
    """True where the static rolling-resistance moment holds the object at rest at heading theta."""
    drive = d.G * jnp.abs(jnp.cos(theta))
    return drive <= d.C * (d.H0 + d.H1 * jnp.sin(theta)) + 1e-12 * d.G


def end_state(p: Params, stop: Stop | None = None, v_rest=V_REST, n_swings: int = N_SWINGS) -> EndState:
    """The end of the run of ``p`` (rigid rolling, released at ``release.heading``): rest, or first contact with
    ``stop``. See the module docstring for the method; :class:`EndState` for the outputs."""
    stop = Stop() if stop is None else stop
    d = dynamics(p)
    d_sg = jax.tree_util.tree_map(lax.stop_gradient, d)
    geo = d.geo
    th0 = jnp.asarray(p.release.heading, dtype=float)
    A = _apex(geo, th0)
    w_lim = (v_rest / geo.u_s) ** 2
    u_grid = jnp.asarray(np.linspace(0.0, 1.0, _N_GRID))
    gap_grid = jnp.asarray(np.linspace(0.0, 1.0, _N_GAP))

    def gap(th):
        return stop_gap(p, stop, th)

    no_stop = isinstance(stop.kind, int | np.integer) and stop.kind == STOP_NONE
    starts_clear = gap(th0) > 0

    def contact(th_s, s, phi_max, go):
        """(touches, the heading offset phi of the first contact on this swing; IFT-differentiable)."""
        phg = lax.stop_gradient(phi_max) * gap_grid
        gaps = jax.vmap(lambda ph: lax.stop_gradient(gap(th_s + s * ph)))(phg)
        closed = gaps <= 0
        # a graze between two samples: the parabola through the smallest sample and its neighbours
        i = jnp.clip(jnp.argmin(gaps), 1, _N_GAP - 2)
        gm, g0, gp = gaps[i - 1], gaps[i], gaps[i + 1]
        curv = gm - 2 * g0 + gp
        h = phg[1] - phg[0]
        ph_v = phg[i] + jnp.where(curv > 0, jnp.clip(0.5 * h * (gm - gp) / jnp.where(curv > 0, curv, 1.0), -h, h), 0.0)
        graze = ~jnp.any(closed) & (lax.stop_gradient(gap(th_s + s * ph_v)) <= 0)
        j = jnp.where(graze, i, jnp.argmax(closed))
        touches = go & (jnp.any(closed) | graze) & (j > 0)
        lo = jnp.where(graze, jnp.where(ph_v > phg[i], phg[i], phg[i - 1]), phg[jnp.maximum(j - 1, 0)])
        hi = jnp.where(graze, ph_v, phg[j])

        def bisect(_, b):
            lo, hi = b
            mid = 0.5 * (lo + hi)
            c = lax.stop_gradient(gap(th_s + s * mid)) <= 0
            return jnp.where(c, lo, mid), jnp.where(c, mid, hi)

        lo, hi = lax.fori_loop(0, _N_BISECT, bisect, (lo, hi))
        ph_c = jnp.where(touches, hi, 0.5 * phi_max)
        g_fn = lambda ph: gap(th_s + s * ph)  # noqa: E731
        dg = lax.stop_gradient(jax.grad(g_fn)(lax.stop_gradient(ph_c)))
        dg = jnp.where(touches & (dg != 0), dg, 1.0)
        ph_c = lax.stop_gradient(ph_c) - g_fn(lax.stop_gradient(ph_c)) / dg * touches  # IFT step
        return touches, ph_c

    def step(carry, k):
        th_a, t_a, moving, hit, hit_th, hit_t, hit_v, t_set, n_sw = carry
        go = moving & ~hit & ~_holds(d_sg, th_a)
        s = jnp.where(jnp.cos(th_a) >= 0, 1.0, -1.0)
        th_s = jnp.where(go, th_a, 0.0)  # a well-defined swing where nothing moves (its results are discarded)
        upper = jnp.maximum(jnp.abs(jnp.pi - 2 * lax.stop_gradient(th_s)), 1e-6)
        w = _half_swing_w(d, th_s, s)
        w_nd = _half_swing_w(d_sg, lax.stop_gradient(th_s), s)
        phi_max = _motion.theta_max(w, upper=upper, w_nodiff=w_nd)
        sw = _motion.swing(w, phi_max)
        phis = lax.stop_gradient(phi_max) * u_grid
        w_grid = jax.vmap(w_nd)(phis)
        # the stop: first sign change of the gap on this swing
        if no_stop:
            touches, ph_c = jnp.asarray(False), 0.5 * phi_max
        else:
            touches, ph_c = contact(th_s, s, phi_max, go)
        t_c = t_a + sw.time_at_heading(ph_c)
        v_c = geo.u_s * jnp.sqrt(jnp.maximum(w(ph_c), 0.0))
        # rest: the last time on this swing the speed exceeds v_rest (grid, linear in heading)
        fast = w_grid > w_lim
        last = (_N_GRID - 1) - jnp.argmax(fast[::-1])
        b_lo, b_hi = phis[last], phis[jnp.minimum(last + 1, _N_GRID - 1)]

        def bisect_w(_, b):
            lo, hi = b
            mid = 0.5 * (lo + hi)
            c = w_nd(mid) > w_lim
            return jnp.where(c, mid, lo), jnp.where(c, hi, mid)

        ph_last = lax.fori_loop(0, _N_BISECT, bisect_w, (b_lo, b_hi))[0]
        t_fast = t_a + sw.time_at_heading(ph_last)
        th_next = th_s + s * phi_max
        t_next = t_a + sw.t_turn
        # a creeping swing just outside the dead band (its quadrature ill-conditioned, or longer than ~3 h): the
        # object is at rest where it is
        go = go & jnp.isfinite(sw.t_turn) & (sw.t_turn < 1e4)
        touches = touches & go
        new = (
            jnp.where(go & ~touches, th_next, th_a),
            jnp.where(go & ~touches, t_next, t_a),
            moving & (go | hit),
            hit | touches,
            jnp.where(touches, th_s + s * ph_c, hit_th),
            jnp.where(touches, t_c, hit_t),
            jnp.where(touches, v_c, hit_v),
            jnp.where(go & jnp.any(fast), t_fast, t_set),
            n_sw + go,
        )
        first = (k == 0) & go
        turn = jnp.where(go & ~touches, th_next, jnp.nan), jnp.where(go & ~touches, t_next, jnp.nan)
        return new, (jnp.where(first, sw.th_max, 0.0), jnp.where(first, jnp.max(w_grid), 0.0), *turn)

    z = jnp.zeros_like(th0)
    init = (th0, z, starts_clear, jnp.asarray(False), th0, jnp.asarray(jnp.inf), z, z, jnp.asarray(0))
    (th_end, t_end, moving, hit, hit_th, hit_t, hit_v, t_set, n_sw), (phi_first, w_first, turns, turn_t) = lax.scan(
        step, init, jnp.arange(n_swings)
    )
    at_rest = ~hit & ~moving & starts_clear  # stopped: held by the resistance (or creeping, see above)
    heading = jnp.where(hit, hit_th, th_end)
    xy = A + geo.u_s * jnp.stack([jnp.cos(heading), jnp.sin(heading)])
    # required friction on the first swing, up to the contact (the fastest swing: the largest lateral force)
    s0 = jnp.where(jnp.cos(th0) >= 0, 1.0, -1.0)
    w0 = _half_swing_w(d, th0, s0)
    ph_end = jnp.where(hit & (n_sw <= 1), jnp.abs(hit_th - th0), phi_first[0])
    phs = jnp.maximum(ph_end, 1e-9) * u_grid

    def mu_at(ph):
        th = th0 + s0 * ph
        ww = jnp.maximum(w0(ph), 0.0)
        acc = (d.G * jnp.cos(th) - s0 * d.C * (d.H0 + d.H1 * jnp.sin(th) + d.H2 * ww)) / d.J
        return contact_forces(d, th, jnp.sqrt(ww), acc, w=ww).mu

    mu_req = jnp.max(jax.vmap(mu_at)(phs))
    return EndState(
        heading=heading,
        x=xy[0],
        y=xy[1],
        time=jnp.where(hit, hit_t, jnp.where(at_rest, t_set, jnp.inf)),
        speed=jnp.where(hit, hit_v, 0.0),
        t_stop=jnp.where(hit, hit_t, jnp.where(at_rest, t_end, jnp.inf)),
        at_rest=at_rest,
        hit=hit,
        starts_clear=starts_clear,
        swings=n_sw,
        mu_required=mu_req,
        peak_speed=geo.u_s * jnp.sqrt(jnp.max(w_first)),
        turns=turns,
        turn_times=turn_t,
    )

"""The exact rigid-rolling model (``--model rolling``).

Assumptions (all of them):

* rigid object: two solid, sharp-edged cylinders of width b, coaxial, joined by an axle that is massless unless
  ``object.axle_mass`` > 0 (then a solid rod between the wheels' inner face centres); rigid flat surface;
* both wheels roll without slipping and never lose contact (checked: the required friction coefficients and
  the normal forces are reported, and a combination that needs more than ``mu_static`` or lifts a wheel is flagged);
* each wheel touches the surface at the lowest point of one rim circle (small wheel: outer edge, big wheel: inner
  edge, because the axle is tilted by alpha, see :mod:`pdm.core.geometry`);
* optional rolling resistance: each normal force acts ahead of its contact point by c_rr * r_i (the classic
  F_rr = c_rr N). Its moment opposes the rolling; 0 by default (the paper's neglect);
* the lateral (along the contact line) friction split between the two wheels is statically indeterminate for a
  rigid body with two point contacts; we report the split that minimises the larger of the two wheels' required
  friction coefficients, i.e. the least friction with which rolling without slip is possible.

Kinematics, the equation of motion J theta'' = G cos(theta) - C (H0 + H1 sin(theta) + H2 theta'^2) and the contact
forces are derived once, in :mod:`pdm.core.rolling_dynamics` (shared with the penalty model and the twin's window
reference); this module turns them into the trajectory and the metrics.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from ..core import metrics as _metrics
from ..core import motion as _motion
from ..core import registry as _registry
from ..core import rolling_dynamics as _rd
from ..core.derivatives import gradient_rule
from ..core.geometry import G0, TiltedGeometry, tilted_geometry
from ..core.params import Params
from ..core.rolling_dynamics import ContactForces, RollingDynamics, contact_forces, dynamics, window_reference
from ..core.trajectory import Trajectory, to_world
from . import vehicle as _vehicle
from .protocol import AnalyticModel

# The equation of motion and the contact forces live in pdm.core.rolling_dynamics (shared with the penalty model
# and the twin's window reference); re-exported here, where a reader of this model looks for them.
__all__ = [
    "MODEL",
    "ContactForces",
    "RollingDynamics",
    "contact_forces",
    "dynamics",
    "metrics",
    "points_on_surface",
    "trajectory",
    "window_reference",
]

_N_MU = 13  # heading samples on [0, pi/2] for the maximum required friction coefficient


_N_REFINE = 3  # successive-parabola steps refining the heading of the largest required friction


def _argmax_over_heading(f, hi):
    """The maximiser of f(theta) on [0, hi] (``f`` returns (value, aux)): a grid, then parabolic refinement around
    the best node, all under stop_gradient; the maximum's derivatives are those of f at this point with the point
    held fixed, exact by the envelope theorem (d/dp max_theta f = df/dp at the maximiser; at an end point of
    [0, hi] likewise, which is why the end point theta = hi keeps its own derivatives).
    Returns the maximiser and ``aux`` on the grid (no derivatives)."""
    sg = jax.lax.stop_gradient
    hi_sg = sg(hi)
    h = hi_sg / (_N_MU - 1)
    thetas = jnp.linspace(0.0, 1.0, _N_MU) * hi_sg
    vals, aux = sg(jax.vmap(f)(thetas))
    i = jnp.argmax(vals)
    th, f0 = thetas[i], vals[i]
    th_best, f_best = th, f0
    for _ in range(_N_REFINE):
        fm, fp = sg(f(jnp.maximum(th - h, 0.0))[0]), sg(f(jnp.minimum(th + h, hi_sg))[0])
        curv = fm - 2 * f0 + fp
        step = jnp.where(curv < 0, 0.5 * h * (fm - fp) / jnp.where(curv < 0, curv, -1.0), 0.0)
        th = jnp.clip(th + jnp.clip(step, -h, h), 0.0, hi_sg)
        f0 = sg(f(th)[0])
        better = f0 > f_best
        th_best, f_best = jnp.where(better, th, th_best), jnp.where(better, f0, f_best)
        h = 0.5 * h
    # keep the end point exact (theta = hi moves with the parameters when hi = theta_max < pi/2)
    return jnp.where(th_best >= hi_sg, hi, th_best), aux


# What the required friction at one heading reads of the dynamics (contact_forces, w and accel), in this order:
_MU_GEO = ("M", "d_G", "rho_s", "rho_b")
_MU_DYN = ("beta", "J", "G", "C", "H0", "H1", "H2", "I31", "cot_a")


def _mu_of(z):
    """The required friction coefficient at one heading from z = (the fields of :data:`_MU_GEO`, of
    :data:`_MU_DYN`, theta) (14,); every other field of the dynamics is unused (zero)."""
    zero = jnp.zeros_like(z[0])
    geo = TiltedGeometry(*([zero] * len(TiltedGeometry._fields)))._replace(**dict(zip(_MU_GEO, z[:4])))
    d = RollingDynamics(geo, *([zero] * (len(RollingDynamics._fields) - 1)))._replace(**dict(zip(_MU_DYN, z[4:13])))
    th = z[13]
    w = d.w(th)
    return contact_forces(d, th, None, d.accel(th, 0.0, w), w=w).mu


#: The required friction at the maximiser, differentiated by its gradient (one reverse pass per row) instead of
#: k tangents through the contact forces and the least-friction split (pdm.core.derivatives).
_mu_at = gradient_rule(_mu_of)


def _max_over_heading(d: RollingDynamics, hi):
    """(max over 0 <= theta <= hi of the required friction, min over the grid of the smaller normal load)."""

    def mu_and_load(th):
        w = d.w(th)
        cf = contact_forces(d, th, None, d.accel(th, 0.0, w), w=w)
        return cf.mu, jnp.minimum(cf.N_s, cf.N_b)

    th_best, n_grid = _argmax_over_heading(mu_and_load, hi)
    z = jnp.stack([getattr(d.geo, k) for k in _MU_GEO] + [getattr(d, k) for k in _MU_DYN] + [th_best])
    return _mu_at(z), n_grid


def metrics(p: Params) -> _metrics.Metrics:
    """All metrics for one parameter set, exactly (closed forms, Chebyshev quadrature and IFT roots); a vehicle's
    (``p.vehicle``, :mod:`pdm.models.vehicle`) when the parameter set carries one."""
    if p.vehicle is not None:  # structural (part of the pytree): one branch per compiled program
        return _vehicle.metrics(p)
    d = dynamics(p)
    geo = d.geo
    R, th_max, t_at_quarter, th_peak = _rd.first_swing(p, d)
    starts = d.starts()
    quarter = jnp.minimum(0.5 * jnp.pi, th_max)
    t_q = jnp.where(th_max > 0.5 * jnp.pi, t_at_quarter, jnp.inf)
    window = _rd.window(d, R, th_max, th_peak)  # (R_max over the run, over the half turn)
    a0 = geo.d_G * d.accel(0.0, 0.0)
    mu_max, n_grid = _max_over_heading(d, quarter)
    n_min = jnp.min(n_grid)
    return _metrics.make(
        R=R,
        R_max=window[0],
        t_quarter=jnp.where(starts, t_q, jnp.inf),
        a0=jnp.where(starts, a0, 0.0),
        mu_required_max=mu_max,
        mu_static=p.contact.mu_static,
        lifted=n_min <= 0,
        stalled=~starts,
        window=window,
    )


def _accel_both_ways(d: RollingDynamics, eps=1e-3):
    """theta'' for either rolling direction: the resistance moment follows -sign(theta'), smoothed over
    |theta'| < eps rad/s so that RK4 stays accurate through the turning points."""

    def f(theta, theta_dot):
        drive = d.G * jnp.cos(theta)
        resist = d.C * (d.H0 + d.H1 * jnp.sin(theta) + d.H2 * theta_dot**2)
        acc = (drive - resist * jnp.tanh(theta_dot / eps)) / d.J
        return jnp.where(d.starts(), acc, 0.0)

    return f


def points_on_surface(d: RollingDynamics, theta, radius, height, heading0=0.0):
    """Position of a body point at projected distance ``radius`` from A and ``height`` above the surface; A lies
    u_s behind the origin (the small wheel centre's release) along the release heading ``heading0``."""
    geo = d.geo
    x = -geo.u_s * jnp.cos(heading0) + radius * jnp.cos(theta)
    y = -geo.u_s * jnp.sin(heading0) + radius * jnp.sin(theta)
    return jnp.stack([x, y, jnp.broadcast_to(height, jnp.shape(theta))], axis=-1)


def trajectory(p: Params) -> Trajectory:
    """theta(t) by RK4 (both swing directions, rolling resistance included) and every tracked point (a vehicle's:
    :func:`pdm.models.vehicle.trajectory`)."""
    if p.vehicle is not None:
        return _vehicle.trajectory(p)
    d = dynamics(p)
    geo = d.geo
    sim = p.simulation
    accel = _accel_both_ways(d)
    psi = p.release.heading  # the release heading (0: the paper's); the frame stays the platform's
    t, th, thd = _motion.integrate(accel, sim.duration, sim.n_frames, sim.substeps, theta0=psi)
    thdd = jax.vmap(accel)(th, thd)
    cf = jax.vmap(lambda a, b, c: contact_forces(d, a, b, c))(th, thd, thdd)
    cog = points_on_surface(d, th, geo.d_G, geo.z_G, psi)
    energy = 0.5 * d.J * thd**2 - geo.M * G0 * jnp.sin(d.beta) * geo.d_G * (jnp.sin(th) - jnp.sin(psi))
    return Trajectory(
        t=t,
        theta=th,
        theta_dot=thd,
        small_center=points_on_surface(d, th, geo.u_s, geo.h_s, psi),
        big_center=points_on_surface(d, th, geo.u_b, geo.h_b, psi),
        small_contact=points_on_surface(d, th, geo.rho_s, 0.0, psi),
        big_contact=points_on_surface(d, th, geo.rho_b, 0.0, psi),
        cog=cog,
        cog_world=to_world(cog, d.beta),
        N_small=cf.N_s,
        N_big=cf.N_b,
        mu_small=cf.mu_s,
        mu_big=cf.mu_b,
        energy=energy,
    )


def pivot_radius(p: Params):
    """The radius of the small wheel centre's (a vehicle's reference wheel centre's) circle about A [m]."""
    return tilted_geometry(p.object).u_s if p.vehicle is None else _vehicle.pivot_radius(p)


#: This model behind the one interface (:mod:`pdm.models.protocol`); registered in :mod:`pdm.core.registry`. Its
#: small wheel centre moves on the circle of radius u_s about A (a vehicle's reference wheel on its own circle).
MODEL = AnalyticModel(_registry.get("rolling"), metrics, trajectory, pivot_radius=pivot_radius)

"""The exact one-degree-of-freedom rolling motion of an apex-compatible vehicle (:mod:`pdm.core.vehicle`), pure JAX.

Kinematics (docs/vehicle.md). Every wheel's rim touches the surface at a point whose contact line (the line of
zero velocity of its axle assembly) passes through A, so A is fixed and the chassis turns about the normal n
through A: angular velocity theta' n. Axle assembly k (its wheels and collars) turns in the chassis about a_k; pure
rolling makes its angular velocity parallel to its contact line e_k = (a_k - sin(alpha_k) n) / cos(alpha_k):
omega_k = theta' n + psi_k' a_k with psi_k' = -theta' / sin(alpha_k), i.e. omega_k = -theta' cot(alpha_k) e_k --
the rolling model's omega for the paper's object.

Dynamics (Lagrange). Each assembly is axially symmetric, so its inertia tensor about A does not change as it spins:
kinetic energy T = J theta'^2 / 2 with

    J = sum_k cos^2(alpha_k) (I_a,k cot^2(alpha_k) + I_t,k) + I_nn(chassis, about A),

I_a,k axial, I_t,k transverse about A. With y down the slope, the potential of the whole is
V(theta) = -g sin(beta) M (x_G sin(theta) + y_G cos(theta)), (x_G, y_G) the CoG on the surface at the release.
So, with G = M g sin(beta) x_G and G_y = M g sin(beta) y_G,

    J theta'' = G cos(theta) - G_y sin(theta),      theta'^2 = w(theta) = (2 / J) (G sin(theta) + G_y (cos(theta) - 1)),

a pendulum from rest at theta = 0 to the turning point theta_max = 2 atan2(G, G_y) (pi for the paper's object,
G_y = 0). Times and headings come from :mod:`pdm.core.motion` exactly as for the rolling model (the same calls:
the paper's object as a one-axle vehicle reproduces :func:`pdm.models.rolling.metrics` to the last bit or a few
ulp, see tests/test_vehicle.py). No rolling resistance here (the paper's neglect).
"""

from __future__ import annotations

from typing import Any, NamedTuple

import jax
import jax.numpy as jnp

from . import motion as _motion
from .geometry import G0
from .metrics import circle_distance_from_P
from .vehicle import Vehicle, composite

__all__ = ["VehicleDynamics", "VehicleMetrics", "VehicleTrajectory", "dynamics", "metrics", "trajectory"]


class VehicleDynamics(NamedTuple):
    """Coefficients of the vehicle's equation of motion (scalars, SI)."""

    M: Any  # total mass, kg
    J: Any  # effective moment of inertia for theta, kg m^2
    G: Any  # M g sin(beta) x_G, N m
    G_y: Any  # M g sin(beta) y_G, N m
    R: Any  # the reference wheel's eq. (7) radius: its touching rim centre's distance from A on the surface, m
    u_ref: Any  # the reference wheel centre's distance from A on the surface, m
    ref_center: Any  # the reference wheel centre at the release, (3,) m (A at the origin)
    cog: Any  # the CoG at the release, (3,) m
    beta: Any
    x_G: Any  # the CoG on the surface at the release, m (the d_G of the paper's object)
    y_G: Any

    def accel(self, theta, theta_dot=None):
        """theta'' [rad/s^2] (conservative: independent of theta')."""
        return (self.G * jnp.cos(theta) - self.G_y * jnp.sin(theta)) / self.J

    def w(self, theta):
        """theta'^2 [1/s^2] at heading theta during the first swing (the energy integral)."""
        return (2 / self.J) * (self.G * jnp.sin(theta) + self.G_y * (jnp.cos(theta) - 1))

    def potential(self, theta):
        """V(theta) [J], 0 at the release."""
        return -(self.G * jnp.sin(theta) + self.G_y * (jnp.cos(theta) - 1))

    def theta_turn(self):
        """The turning point of the first swing [rad], closed form: 2 atan2(G, G_y)."""
        return 2 * jnp.arctan2(self.G, self.G_y)

    def starts(self):
        """True when gravity turns the vehicle forward (theta > 0) from the release."""
        return self.G > 0


def dynamics(v: Vehicle, slope) -> VehicleDynamics:
    """The coefficients for vehicle ``v`` on a surface of ``slope`` beta [rad]. Assumes ``v`` apex-compatible
    (:func:`pdm.core.vehicle.require_compatible`; the kinematics above hold only then)."""
    c = composite(v)
    M = c.M
    J = None
    d_x = None
    d_y = None
    for k, ax in enumerate(v.axles):
        ca, sa = jnp.cos(ax.tilt), jnp.sin(ax.tilt)
        cot_a = ca / sa
        J_k = ca**2 * (c.I_a_axle[k] * cot_a**2 + c.I_t_axle[k])
        frac = c.M_axle[k] / M
        d_k = c.s_G_axle[k] * ca  # the assembly CoG's distance from A on the surface
        x_k = frac * d_k * jnp.cos(ax.angle)
        y_k = frac * d_k * jnp.sin(ax.angle)
        J = J_k if J is None else J + J_k
        d_x = x_k if d_x is None else d_x + x_k
        d_y = y_k if d_y is None else d_y + y_k
    if v.payloads:
        J = J + c.I_chassis[2, 2]
        d_x = d_x + c.moment_chassis[0] / M
        d_y = d_y + c.moment_chassis[1] / M
    beta = jnp.asarray(slope)
    Mg = M * G0
    G = Mg * jnp.sin(beta) * d_x
    G_y = Mg * jnp.sin(beta) * d_y
    i = v.reference
    w = v.wheels[i]
    ax = v.axles[w.axle]
    ca = jnp.cos(ax.tilt)
    R = (w.position - 0.5 * w.width) * ca if v.path_radius is None else v.path_radius
    return VehicleDynamics(M, J, G, G_y, R, w.position * ca, w.position * ax.direction(), c.cog, beta, d_x, d_y)


class VehicleMetrics(NamedTuple):
    """The path and timing metrics of one vehicle run (the rolling model's definitions, :mod:`pdm.core.metrics`)."""

    R: Any  # eq. (7) radius of the reference wheel, m
    R_max: Any  # the reference wheel centre's largest distance from P over the run, m
    t_quarter: Any  # time to turn by pi/2, s (inf when the swing turns back earlier or the vehicle does not start)
    t_turn: Any  # time of the first turning point, s
    theta_max: Any  # the first turning point, rad
    a0: Any  # the CoG's acceleration at the release, m/s^2


def metrics(v: Vehicle, slope, duration) -> VehicleMetrics:
    """Metrics of vehicle ``v`` released from rest on ``slope`` [rad], run for ``duration`` [s]: the calls of
    :func:`pdm.core.rolling_dynamics.first_swing` and :func:`pdm.models.rolling.metrics` on this w(theta)."""
    d = dynamics(v, slope)
    d_sg = jax.lax.stop_gradient(d)
    th_max = _motion.theta_max(d.w, upper=d_sg.theta_turn(), w_nodiff=d_sg.w)
    sw = _motion.swing(d.w, th_max)
    th_peak = sw.heading_at_time(duration)
    starts = d.starts()
    quarter = jnp.minimum(0.5 * jnp.pi, th_max)
    t_q = jnp.where(th_max > 0.5 * jnp.pi, sw.time_at_heading(quarter), jnp.inf)
    r_win = circle_distance_from_P(d.R, d.u_ref, th_peak)
    d_G = jnp.hypot(d.x_G, d.y_G)
    a0 = d_G * d.accel(0.0)
    return VehicleMetrics(
        R=d.R,
        R_max=jnp.where(starts, r_win, d.R),
        t_quarter=jnp.where(starts, t_q, jnp.inf),
        t_turn=jnp.where(starts, sw.t_turn, jnp.inf),
        theta_max=jnp.where(starts, th_max, 0.0),
        a0=jnp.where(starts, a0, 0.0),
    )


class VehicleTrajectory(NamedTuple):
    """Samples over [0, duration] (shape (n,) or (n, 3); positions in the surface frame with A at the origin)."""

    t: Any
    theta: Any
    theta_dot: Any
    ref_center: Any  # the reference wheel centre, m
    cog: Any  # the composite CoG, m
    energy: Any  # T + V, J (V = 0 at the release): constant to the integrator's error


def _turn(points, theta):
    """Points (3,) turned by theta about the normal through A: (n, 3)."""
    c, s = jnp.cos(theta)[:, None], jnp.sin(theta)[:, None]
    x, y, z = points
    return jnp.concatenate([c * x - s * y, s * x + c * y, jnp.broadcast_to(z, c.shape)], axis=1)


def trajectory(v: Vehicle, slope, duration, n_frames: int = 601, substeps: int = 4) -> VehicleTrajectory:
    """theta(t) by fixed-step RK4 (:func:`pdm.core.motion.integrate`) and the tracked points; both swing
    directions (the motion is conservative)."""
    d = dynamics(v, slope)
    t, th, thd = _motion.integrate(lambda a, b: jnp.where(d.starts(), d.accel(a), 0.0), duration, n_frames, substeps)
    energy = 0.5 * d.J * thd**2 + d.potential(th)
    return VehicleTrajectory(t, th, thd, _turn(d.ref_center, th), _turn(d.cog, th), energy)


# ------------------------------------------------------------------------------------------------ normal loads
class NormalLoads(NamedTuple):
    """Normal forces of the surface on the wheels at one instant, and how far the vehicle is from tipping.

    ``N`` (n_wheels,) [N]: exact where the loads are statically determinate (one axle with two wheels; three wheels
    not on one line), else the least-squares (minimum-norm) split of the three balance equations -- then they are
    one of many admissible splits. ``cop`` (2,) [m]: the centre of pressure on the surface (chassis frame), the
    one point every split shares. ``margin`` [m]: its distance inside the contacts' support (the segment of the
    contact line for one axle, the convex hull otherwise); <= 0 means no split keeps every wheel loaded: the
    vehicle tips (a wheel's load goes to zero), whatever the split. ``determinate``: whether ``N`` is unique."""

    N: Any
    cop: Any
    margin: Any
    determinate: bool

    @property
    def tips(self):
        return self.margin <= 0


def contact_points(v: Vehicle):
    """Each wheel's contact point in the chassis frame (the surface frame at the release), (n_wheels, 3) [m]: the
    lowest point of its rim nearer A, (s - b/2) a - r u with u the unit normal to a in its vertical plane."""
    pts = []
    for w in v.wheels:
        ax = v.axles[w.axle]
        a = ax.direction()
        up = jnp.stack([-jnp.sin(ax.tilt) * jnp.cos(ax.angle), -jnp.sin(ax.tilt) * jnp.sin(ax.angle), jnp.cos(ax.tilt)])
        pts.append((w.position - 0.5 * w.width) * a - w.radius * up)
    return jnp.stack(pts)


def _moment_of_momentum_rate(v: Vehicle, theta_dot, theta_ddot):
    """dH_A/dt in the chassis frame [N m]: h theta'' + theta'^2 n x h, h = sum_k I_A,k c_k + I_chassis n with
    omega_k = theta' c_k, c_k = n - a_k / sin(alpha_k) (each axle assembly's tensor turns with the chassis only:
    it is axially symmetric)."""
    c = composite(v)
    n = jnp.array([0.0, 0.0, 1.0])
    h = c.I_chassis @ n
    for k, ax in enumerate(v.axles):
        a = ax.direction()
        aa = jnp.outer(a, a)
        I_k = c.I_a_axle[k] * aa + c.I_t_axle[k] * (jnp.eye(3) - aa)
        h = h + I_k @ (n - a / jnp.sin(ax.tilt))
    return h * theta_ddot + theta_dot**2 * jnp.cross(n, h)


def normal_loads(v: Vehicle, slope, theta, theta_dot, theta_ddot=None) -> NormalLoads:
    """Normal loads at heading theta [rad] and rate theta' [rad/s] (theta'' from the equation of motion unless
    given). In the chassis frame: sum N_i = M g cos(beta) (every CoG keeps its height), and the moments about the
    two surface axes through A, sum N_i (p_i x n) = dH_A/dt - r_G x M g (the friction forces lie in the surface,
    through lines of A: no moment about those axes)."""
    d = dynamics(v, slope)
    theta_ddot = d.accel(theta) if theta_ddot is None else theta_ddot
    c = composite(v)
    g = G0 * jnp.stack([jnp.sin(theta) * jnp.sin(d.beta), jnp.cos(theta) * jnp.sin(d.beta), -jnp.cos(d.beta)])
    dH = _moment_of_momentum_rate(v, theta_dot, theta_ddot)
    rhs_m = dH - jnp.cross(c.cog, c.M * g)
    P = contact_points(v)
    n_tot = c.M * G0 * jnp.cos(d.beta)
    # sum N_i p_iy = rhs_x, -sum N_i p_ix = rhs_y, sum N_i = n_tot
    A = jnp.stack([P[:, 1], -P[:, 0], jnp.ones(P.shape[0])])
    b = jnp.stack([rhs_m[0], rhs_m[1], n_tot])
    N = jnp.linalg.pinv(A) @ b
    cop = jnp.stack([-rhs_m[1], rhs_m[0]]) / n_tot
    xy = P[:, :2]
    if len(v.axles) == 1:
        e = jnp.stack([jnp.cos(v.axles[0].angle), jnp.sin(v.axles[0].angle)])
        rho = xy @ e
        t = cop @ e
        margin = jnp.minimum(t - jnp.min(rho), jnp.max(rho) - t)
        determinate = len(v.wheels) == 2
    else:
        margin = _hull_margin(xy, cop)
        determinate = len(v.wheels) == 3
    return NormalLoads(N, cop, margin, determinate)


def _hull_margin(xy, q):
    """Signed distance [m] of q inside the convex hull of the points xy (n, 2), n >= 3 not all on one line: the
    least distance to a supporting line through two of the points (every point on its inner side); negative
    outside. O(n^3), trace-friendly (n is the number of wheels)."""
    n = xy.shape[0]
    best = jnp.inf
    for i in range(n):
        for j in range(n):
            if i == j:
                continue
            e = xy[j] - xy[i]
            normal = jnp.stack([-e[1], e[0]]) / jnp.linalg.norm(e)  # left of i -> j
            side = (xy - xy[i]) @ normal
            supporting = jnp.all(side >= -1e-12)
            best = jnp.where(supporting, jnp.minimum(best, (q - xy[i]) @ normal), best)
    return best

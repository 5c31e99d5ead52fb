"""The paper's model exactly as published (``--model paper``), typos corrected (docs/paper_corrections.md).

Equations: linear acceleration of the CoG a(theta) (41), angular accelerations (42)-(43), the friction sum (40),
the no-slip bound (49) (with (48) corrected to mu M' g cos(beta0), as (47) gives), K (53) and V(theta) (54).
The heading follows from the paper's own relations: ds = R dtheta and V = ds/dt (Sec. 5.1), so
theta' = V / R, theta'^2 = 2 K sin(theta) / R and theta'' = a(theta) / R. The small wheel moves on the circle of
radius R about P exactly (eq. (7)); the paper's model has no deviation d_max by construction.

The paper neglects the x-components of the centrifugal force and of the weight, the axle's mass and tilt
(wheel centres at heights r_ws and r_wb), and the wheels' width in the contact geometry (Sec. 4).
"""

from __future__ import annotations

from typing import NamedTuple

import jax.numpy as jnp

from ..core import metrics as _metrics
from ..core import motion as _motion
from ..core import registry as _registry
from ..core.geometry import G0, PaperGeometry, paper_geometry, path_radius
from ..core.params import Params
from ..core.trajectory import Trajectory, to_world
from .protocol import AnalyticModel

__all__ = ["PaperDynamics", "dynamics", "metrics", "quantities", "trajectory"]


class PaperDynamics(NamedTuple):
    geo: PaperGeometry
    beta: object
    D: object  # common denominator of (41)-(43), (49): I_XZ r_ws + I_X R + z_bar r_ws M' (R + x_bar)
    K: object  # eq. (53), m/s^2

    def w(self, theta):
        """theta'^2 = V^2 / R^2 = 2 K sin(theta) / R, from (54)."""
        return 2 * self.K * jnp.sin(theta) / self.geo.R

    def accel(self, theta):
        """theta'' = a(theta) / R with a from (41) (a function of the heading alone)."""
        return self.K * jnp.cos(theta) / self.geo.R


def dynamics(p: Params) -> PaperDynamics:
    g = paper_geometry(p.object)
    rs = p.object.r_small
    D = g.I_XZ * rs + g.I_X * g.R + g.z_bar * rs * g.M * (g.R + g.x_bar)
    K = (g.R + g.x_bar) * g.z_bar * rs * g.M * G0 * jnp.sin(p.platform.slope) / D  # (53)
    return PaperDynamics(g, p.platform.slope, D, K)


class PaperQuantities(NamedTuple):
    a: object  # (41), m/s^2
    omega_dot_Z: object  # (42), rad/s^2
    omega_dot_X: object  # (43), rad/s^2
    friction_sum: object  # (40), f_wb + f_ws, N
    mu_bound: object  # (49), the least mu for no slip
    V: object  # (54), m/s


def quantities(p: Params, theta) -> PaperQuantities:
    """The paper's (40)-(43), (49), (54) at heading ``theta`` [rad] (any shape)."""
    d = dynamics(p)
    g, rs, beta = d.geo, p.object.r_small, d.beta
    num = g.z_bar * rs * g.M * G0 * jnp.sin(beta) * jnp.cos(theta)
    a = (g.R + g.x_bar) * num / d.D  # (41)
    return PaperQuantities(
        a=a,
        omega_dot_Z=-num / d.D,  # (42)
        omega_dot_X=g.z_bar * g.R * g.M * G0 * jnp.sin(beta) * jnp.cos(theta) / d.D,  # (43)
        friction_sum=a / (g.z_bar * (g.R + g.x_bar)) * (g.I_XZ + g.I_X * g.R / rs),  # (40)
        mu_bound=(g.I_XZ * rs + g.I_X * g.R) * jnp.tan(beta) * jnp.cos(theta) / d.D,  # (49)
        V=jnp.sqrt(2 * g.R * d.K * jnp.maximum(jnp.sin(theta), 0.0)),  # (54)
    )


def metrics(p: Params) -> _metrics.Metrics:
    d = dynamics(p)
    R = d.geo.R
    # Closed forms: t_quarter = sqrt(R / 2K) int_0^{pi/2} sin^{-1/2}; the same quadrature as the rolling model.
    t_q = _motion.swing(d.w, jnp.pi).time_at_heading(0.5 * jnp.pi)
    q0 = quantities(p, 0.0)
    return _metrics.make(
        R=R,
        R_max=R,  # the small wheel stays on the circle of radius R about P
        t_quarter=t_q,
        a0=q0.a,
        mu_required_max=q0.mu_bound,  # (49) is largest at theta = 0 (cos theta = 1) on [0, pi/2]
        mu_static=p.contact.mu_static,
    )


def trajectory(p: Params):
    """The paper's motion as a :class:`pdm.core.trajectory.Trajectory` (same frame and fields). Contacts lie directly
    below the centres, as the paper assumes; per-wheel normal forces and the energy are not part of the paper's
    model and are NaN; ``mu_*`` is the bound (49) along the motion."""
    d = dynamics(p)
    g = d.geo
    sim = p.simulation
    t, th, thd = _motion.integrate(lambda th, _rate: d.accel(th), sim.duration, sim.n_frames, sim.substeps)

    def on_circle(radius, height):
        x = -g.R + radius * jnp.cos(th)
        return jnp.stack([x, radius * jnp.sin(th), jnp.broadcast_to(height, th.shape)], -1)

    cog = on_circle(g.R + g.x_bar, g.z_bar)
    mu = quantities(p, th).mu_bound
    nan = jnp.full_like(th, jnp.nan)
    return Trajectory(
        t=t,
        theta=th,
        theta_dot=thd,
        small_center=on_circle(g.R, p.object.r_small),
        big_center=on_circle(g.R + p.object.axle_length, p.object.r_big),
        small_contact=on_circle(g.R, 0.0),
        big_contact=on_circle(g.R + p.object.axle_length, 0.0),
        cog=cog,
        cog_world=to_world(cog, d.beta),
        N_small=nan,
        N_big=nan,
        mu_small=mu,
        mu_big=mu,
        energy=nan,
    )


__all__ += ["MODEL", "PaperQuantities"]

#: This model behind the one interface (:mod:`pdm.models.protocol`); registered in :mod:`pdm.core.registry`.
MODEL = AnalyticModel(_registry.get("paper"), metrics, trajectory, pivot_radius=lambda p: path_radius(p.object))

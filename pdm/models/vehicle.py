"""The rolling model of a vehicle (issue 28): the row functions :mod:`pdm.models.rolling` runs when a parameter
set carries one (``Params.vehicle``; capability ``VEHICLE`` in :mod:`pdm.core.registry`).

The motion is :mod:`pdm.core.vehicle_dynamics`' exact one-DOF rolling of an apex-compatible body (docs/vehicle.md):
R, R_max, t_quarter and a0 by the rolling model's own quadratures and roots, so that the paper's object as a
one-axle vehicle gives its metrics (tests/test_vehicle_model.py). What this module adds:

* the **window** (R_max over the run and over the first half turn, as :func:`pdm.core.rolling_dynamics.window`):
  d_max_half_turn and window_limited mean what they mean for the object;
* **tipping**: the least margin of the centre of pressure inside the contacts' support over the first swing (13
  headings on [0, theta_max], :func:`pdm.core.vehicle_dynamics.normal_loads`); <= 0 sets the lift-off flag: some
  wheel's normal load must go to zero (a flag, status 'slips', never an error);
* **friction**: ``mu_required_max`` is, for a vehicle, the friction the whole body needs, |sum f_i| / sum N_i
  (the in-plane force that turns the CoG, over the normal load), its largest value on [0, min(pi/2, theta_max)].
  Every split of that force over the wheels needs at least this coefficient at some wheel, so a row flagged
  'friction exceeded' surely slips; the least-friction split per wheel (which can only be larger) is not built,
  so a row not flagged may still slip at one wheel. For the paper's object it is therefore not the rolling
  model's per-wheel value (docs/vehicle.md).

No rolling resistance and no release heading yet: :func:`pdm.core.params.replace` refuses to set them with a
vehicle (:data:`pdm.core.params.VEHICLE_UNREAD`).
"""

from __future__ import annotations

from typing import Any, NamedTuple

import jax
import jax.numpy as jnp

from ..core import metrics as _metrics
from ..core import vehicle_dynamics as _vd
from ..core.geometry import G0
from ..core.params import Params
from ..core.trajectory import Trajectory, to_world
from ..core.vehicle import Vehicle, composite

__all__ = ["VehicleSummary", "mass_and_inertia", "metrics", "pivot_radius", "summary", "trajectory"]

_N_GRID = 13  # headings on the swing for the tipping margin and the friction bound (the rolling model's 13)


class VehicleSummary(NamedTuple):
    """What a vehicle run reports besides :class:`~pdm.core.metrics.Metrics` (scalars, SI): the first turning
    point and its time, the least tipping margin over the first swing (m; <= 0: tips), the mass, the CoG at the
    release (3,), the effective inertia J of the heading (kg m^2), and whether the normal loads are statically
    determinate."""

    theta_max: Any
    t_turn: Any
    tip_margin: Any
    mass: Any
    cog: Any
    J: Any
    determinate: bool


def _swing(p: Params):
    v = p.vehicle
    d = _vd.dynamics(v, p.platform.slope)
    m = _vd.metrics(v, p.platform.slope, p.simulation.duration)
    return v, d, m


def _friction_ratio(v: Vehicle, d: _vd.VehicleDynamics, theta):
    """|sum of the in-plane contact forces| / sum of the normal loads at heading theta of the first swing: the
    force that turns the CoG about the normal through A, less the weight's in-plane part, in the chassis frame."""
    w = jnp.maximum(d.w(theta), 0.0)
    acc = d.accel(theta)
    x, y = d.cog[0], d.cog[1]
    a = jnp.stack([-acc * y - w * x, acc * x - w * y])  # theta'' n x r_G - theta'^2 r_G (in the surface)
    g = G0 * jnp.sin(d.beta) * jnp.stack([jnp.sin(theta), jnp.cos(theta)])
    return jnp.hypot(*(a - g)) / (G0 * jnp.cos(d.beta))


def _tip_margin(v: Vehicle, d: _vd.VehicleDynamics, theta):
    w = jnp.maximum(d.w(theta), 0.0)
    return _vd.normal_loads(v, d.beta, theta, jnp.sqrt(w)).margin


def _grid(hi):
    return jnp.linspace(0.0, 1.0, _N_GRID) * jax.lax.stop_gradient(hi)


def metrics(p: Params) -> _metrics.Metrics:
    """Every metric of one vehicle (see the module docstring for what tipping and friction mean here)."""
    v, d, m = _swing(p)
    starts = d.starts()
    th_max = jnp.where(starts, m.theta_max, 0.0)
    r_half = jnp.where(starts, _metrics.circle_distance_from_P(d.R, d.u_ref, jnp.minimum(th_max, jnp.pi)), d.R)
    mu = jnp.max(jax.vmap(lambda th: _friction_ratio(v, d, th))(_grid(jnp.minimum(0.5 * jnp.pi, th_max))))
    margin = jnp.min(jax.vmap(lambda th: _tip_margin(v, d, th))(_grid(th_max)))
    return _metrics.make(
        R=m.R,
        R_max=m.R_max,
        t_quarter=m.t_quarter,
        a0=m.a0,
        mu_required_max=mu,
        mu_static=p.contact.mu_static,
        lifted=margin <= 0,
        stalled=~starts,
        window=(m.R_max, r_half),
    )


def summary(p: Params) -> VehicleSummary:
    """The :class:`VehicleSummary` of one vehicle."""
    v, d, m = _swing(p)
    margin = jnp.min(jax.vmap(lambda th: _tip_margin(v, d, th))(_grid(jnp.where(d.starts(), m.theta_max, 0.0))))
    determinate = _vd.normal_loads(v, d.beta, 0.0, 0.0).determinate
    return VehicleSummary(m.theta_max, m.t_turn, margin, d.M, d.cog, d.J, determinate)


def pivot_radius(p: Params):
    """The reference wheel centre's distance from A on the surface [m]: the radius of its circle."""
    return _vd.dynamics(p.vehicle, p.platform.slope).u_ref


def _largest(v: Vehicle) -> int:
    """The wheel drawn as the trajectory's 'big' wheel: the largest radius (the last of equals)."""
    radii = [float(w.radius) if not isinstance(w.radius, jax.core.Tracer) else i for i, w in enumerate(v.wheels)]
    return max(range(len(radii)), key=lambda i: (radii[i], i))


def trajectory(p: Params) -> Trajectory:
    """theta(t) by RK4 (:func:`pdm.core.vehicle_dynamics.trajectory`) as a :class:`~pdm.core.trajectory.Trajectory`:
    'small' is the reference wheel, 'big' the largest one; the frame's origin is the reference wheel centre's
    start projected on the surface (for the paper's object, the rolling model's frame). N_small / N_big are those
    wheels' normal loads (the minimum-norm split where they are indeterminate); mu_* are not computed (NaN)."""
    v, sim = p.vehicle, p.simulation
    d = _vd.dynamics(v, p.platform.slope)
    tr = _vd.trajectory(v, p.platform.slope, sim.duration, sim.n_frames, sim.substeps)
    shift = jnp.stack([d.ref_center[0], d.ref_center[1], 0.0])
    big = _largest(v)
    w_big = v.wheels[big]
    c_big = w_big.position * v.axles[w_big.axle].direction()
    contacts = _vd.contact_points(v)
    ref = v.reference
    loads = jax.vmap(lambda th, thd: _vd.normal_loads(v, d.beta, th, thd).N)(tr.theta, tr.theta_dot)

    def turned(point):
        return _vd._turn(point, tr.theta) - shift

    nan = jnp.full_like(tr.theta, jnp.nan)
    cog = tr.cog - shift
    return Trajectory(
        t=tr.t,
        theta=tr.theta,
        theta_dot=tr.theta_dot,
        small_center=tr.ref_center - shift,
        big_center=turned(c_big),
        small_contact=turned(contacts[ref]),
        big_contact=turned(contacts[big]),
        cog=cog,
        cog_world=to_world(cog, d.beta),
        N_small=loads[:, ref],
        N_big=loads[:, big],
        mu_small=nan,
        mu_big=nan,
        energy=tr.energy,
    )


def mass_and_inertia(p: Params):
    """(M [kg], the 3x3 inertia about the CoG at the release [kg m^2], surface frame): what ``pdm-sim run``
    prints as the body's mass and inertia."""
    c = composite(p.vehicle)
    r = c.cog
    shift = c.M * (jnp.dot(r, r) * jnp.eye(3) - jnp.outer(r, r))
    return c.M, c.inertia_A - shift

"""Metric definitions, one set for every model (paper, rolling, twin).

Each metric mirrors a quantity of the paper (Sec. 5):

* ``R`` [m] -- the predicted path radius of eq. (7), "Calculated radius" of Tables 1-3; P, the centre of that
  circle, lies at distance R from the small wheel centre's start, on the initial axle line, away from the big wheel;
* ``R_max`` [m] -- the largest distance of the small wheel centre (projected on the surface) from P over
  0 <= t <= ``simulation.duration``: the peak of Fig. 9, column R_max of Tables 1-3;
* ``d_max`` [m] = R_max - R, maximum deviation from the predicted path (column d_max);
* ``d_rel`` = d_max / R, a fraction (the tables print it in %, under a "(degree)" header);
* ``t_quarter`` [s] -- the time at which the axle's heading has turned by pi/2 (column t_{pi/2}); inf if never;
* ``a0`` [m/s^2] -- acceleration of the CoG at the release (eq. (41) at theta = 0 for the paper's model);
* ``mu_required_max`` -- the largest friction coefficient needed to roll without slip for 0 <= theta <= pi/2
  (the paper's bound (49); the exact per-wheel counterpart of (44)-(45) for the rolling model, the measured
  |f|/N for the twin);
* ``slip_margin`` = mu_static - mu_required_max; ``slips`` -- True when the margin is negative, a wheel lifts
  off, or (twin) a contact actually slid;
* ``status`` -- 0 ok, 1 slips, 2 invalid, 3 failed (see :data:`STATUS`); ``flags`` -- bit mask of reasons
  (see :func:`describe_flags`).
"""

from __future__ import annotations

from typing import NamedTuple

import jax.numpy as jnp
import numpy as np

__all__ = [
    "FLAGS",
    "METRIC_NAMES",
    "STATUS",
    "Metrics",
    "circle_distance_from_P",
    "describe_flags",
    "distance_from_P",
    "from_trajectory",
    "make",
]

STATUS = ("ok", "slips", "invalid", "failed")

# Reason bits. Invalid inputs first (status 'invalid'), then physical outcomes.
FLAGS = {
    1: "object.r_big must be larger than object.r_small",
    2: "sizes and density must be positive",
    4: "platform.slope must be in (0, 90) deg",
    8: "friction and rolling resistance must be >= 0",
    16: "object.axle_length must exceed the wheel width and r_big - r_small",
    32: "does not start rolling: rolling resistance holds it (c_rr cos(alpha) >= tan(slope))",
    64: "a wheel lifts off the surface",
    128: "required friction exceeds contact.mu_static",
    256: "non-finite result",
    512: "a contact slid in the twin simulation",
}
INVALID_MASK = 1 | 2 | 4 | 8 | 16 | 32
SLIP_MASK = 64 | 128 | 512
FAILED_MASK = 256

METRIC_NAMES = (
    "R",
    "R_max",
    "d_max",
    "d_rel",
    "t_quarter",
    "a0",
    "mu_required_max",
    "slip_margin",
    "slips",
    "status",
    "flags",
)


class Metrics(NamedTuple):
    """Metrics of one parameter set (scalars) or a batch (arrays of shape (N,)); SI units."""

    R: object
    R_max: object
    d_max: object
    d_rel: object
    t_quarter: object
    a0: object
    mu_required_max: object
    slip_margin: object
    slips: object
    status: object
    flags: object


def distance_from_P(xy, R):
    """Distance [m] of small-wheel-centre positions ``xy`` (..., >=2; trajectory frame) from P = (-R, 0)."""
    return jnp.hypot(xy[..., 0] + R, xy[..., 1])


def circle_distance_from_P(R, u, theta):
    """Distance from P of a point on the circle of radius ``u`` about A = (-u, 0), at heading theta.

    For the paper's model u = R (distance R always); for the rolling model u = R + (b/2) cos(alpha) > R and the
    distance grows monotonically with theta on [0, pi], so its maximum over a run is at the largest heading.
    """
    dx = R - u * (1 - jnp.cos(theta))
    dy = u * jnp.sin(theta)
    return jnp.hypot(dx, dy)


def status_from_flags(flags):
    return jnp.where(
        (flags & INVALID_MASK) != 0,
        2,
        jnp.where((flags & FAILED_MASK) != 0, 3, jnp.where((flags & SLIP_MASK) != 0, 1, 0)),
    )


def make(*, R, R_max, t_quarter, a0, mu_required_max, mu_static, lifted=False, stalled=False, slid=False, flags=0):
    """Assemble :class:`Metrics` from the primary quantities (one definition of the derived ones)."""
    d_max = R_max - R
    margin = mu_static - mu_required_max
    flags = (
        jnp.asarray(flags, dtype=jnp.int32)
        | jnp.where(stalled, 32, 0)
        | jnp.where(lifted, 64, 0)
        | jnp.where(margin < 0, 128, 0)
        | jnp.where(slid, 512, 0)
    )
    # a lifted wheel makes the required friction infinite: that is the reason "lifts off", not a failure
    finite = jnp.isfinite(R_max) & jnp.isfinite(a0) & (jnp.isfinite(mu_required_max) | lifted) & ~jnp.isnan(t_quarter)
    flags = flags | jnp.where(finite | stalled, 0, 256)
    slips = (flags & SLIP_MASK) != 0
    return Metrics(
        R=R,
        R_max=R_max,
        d_max=d_max,
        d_rel=d_max / R,
        t_quarter=t_quarter,
        a0=a0,
        mu_required_max=mu_required_max,
        slip_margin=margin,
        slips=slips,
        status=status_from_flags(flags),
        flags=flags,
    )


def first_crossing_time(t, heading, level=0.5 * np.pi):
    """Time at which ``heading`` first reaches ``level`` on a sampled run, by linear interpolation between the
    bracketing frames (inf if never). Used for the twin, whose motion is only known on a time grid."""
    above = heading >= level
    idx = jnp.argmax(above)
    reached = jnp.any(above)
    i0 = jnp.maximum(idx - 1, 0)
    h0, h1 = heading[i0], heading[idx]
    frac = jnp.where(h1 > h0, (level - h0) / jnp.where(h1 > h0, h1 - h0, 1.0), 0.0)
    t_cross = t[i0] + frac * (t[idx] - t[i0])
    return jnp.where(reached, t_cross, jnp.inf)


def from_trajectory(t, small_xy, heading, R, a0, mu_required_max, mu_static, slid=False, flags=0):
    """Metrics from a sampled run (the twin): R_max = max over frames of the distance from P; t_quarter by
    interpolating the heading's first crossing of pi/2."""
    d = distance_from_P(small_xy, R)
    return make(
        R=R,
        R_max=jnp.max(d),
        t_quarter=first_crossing_time(t, heading),
        a0=a0,
        mu_required_max=mu_required_max,
        mu_static=mu_static,
        slid=slid,
        flags=flags,
    )


def describe_flags(flags: int) -> str:
    """Human reasons for a flag mask ('' when none)."""
    flags = int(flags)
    return "; ".join(msg for bit, msg in FLAGS.items() if flags & bit)

"""Metric definitions, one set for every model (paper, rolling, twin, penalty).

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
* ``d_max_half_turn`` [m] -- the deviation over the full first half turn in the rigid rolling model (the
  window-free d_max); ``window_limited`` -- True when ``simulation.duration`` ends before d_max reaches 99 %
  of it (:data:`WINDOW_TOL`): R_max and d_max of such a row describe the window, not the path;
* ``creep_small``/``creep_big`` [m] -- the lateral creep of each wheel's contact over the run (the integral of its
  slip velocity along the axle's projection, positive away from P); ``peak_slip_small``/``peak_slip_big`` [m/s] --
  the largest slip speed of each contact: 0 for the rigid models (paper, rolling), measured by the twin and the
  penalty model;
* ``status`` -- 0 ok, 1 slips, 2 invalid, 3 failed (:class:`pdm.core.flags.Status`); ``flags`` -- bit mask of
  reasons (:class:`pdm.core.flags.Flag`, :func:`describe_flags`).
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from .flags import FAILED_MASK, FLAG_TEXT, INVALID_MASK, SLIP_MASK, Flag, Status

__all__ = [
    "DIFFERENTIABLE_OUTPUTS",
    "FLAGS",
    "METRIC_NAMES",
    "OUTPUT_DIMENSIONS",
    "STATUS",
    "Flag",
    "Metrics",
    "Status",
    "circle_distance_from_P",
    "describe_flags",
    "distance_from_P",
    "from_trajectory",
    "make",
    "settled",
]

#: Status names by value and flag texts by bit: derived views of :class:`~pdm.core.flags.Status` and
#: :class:`~pdm.core.flags.Flag` (the stored values and texts; see :mod:`pdm.core.flags`).
STATUS = tuple(s.text for s in Status)
FLAGS = {int(bit): text for bit, text in FLAG_TEXT.items()}

#: Outputs with derivatives (the others are flags, or slip measurements that only contact models have).
DIFFERENTIABLE_OUTPUTS = (
    "R",
    "R_max",
    "d_max",
    "d_rel",
    "t_quarter",
    "a0",
    "mu_required_max",
    "slip_margin",
    "d_max_half_turn",
)
#: The physical dimension of every float output (units: pdm.core.units.DIMENSIONS for SI, DISPLAY for people) --
#: the one table the results store, the report, the comparison and the data readers take their units from.
OUTPUT_DIMENSIONS = {
    "R": "length",
    "R_max": "length",
    "d_max": "length",
    "d_rel": "dimensionless",
    "t_quarter": "time",
    "a0": "acceleration",
    "mu_required_max": "dimensionless",
    "slip_margin": "dimensionless",
    "d_max_half_turn": "length",
    "creep_small": "length",
    "creep_big": "length",
    "peak_slip_small": "velocity",
    "peak_slip_big": "velocity",
}
#: Outputs that are not floats (never NaN-masked).
NON_FLOAT = ("slips", "status", "flags", "window_limited")
#: A maximum over the run (R_max, d_max) is window-limited when the deviation reached within
#: ``simulation.duration`` is below (1 - WINDOW_TOL) of its value over the full first half turn.
WINDOW_TOL = 0.01
#: Time after the release from which the contact models (twin, penalty) measure a0 and the friction they use: their
#: soft contacts' release transient has decayed by then, the acceleration has not changed measurably.
SETTLE_TIME = 0.05


def settled(t):
    """True from :data:`SETTLE_TIME` on (times ``t`` [s], any shape): the window in which the contact models measure
    a0 and the friction they use. 1e-12 s of slack: a frame or step time computed as k * dt that should equal
    SETTLE_TIME must not fall just below it by rounding."""
    return t >= SETTLE_TIME - 1e-12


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
    d_max_half_turn: object
    window_limited: object
    creep_small: object
    creep_big: object
    peak_slip_small: object
    peak_slip_big: object


# A kept kernel's output (pdm.io.kernels): jax.export serialises only the NamedTuples it was told about.
jax.export.register_namedtuple_serialization(Metrics, serialized_name="pdm.Metrics")

#: Every metric, in :class:`Metrics` order (the names of ``pdm-sim run --json`` and of sweep outputs).
METRIC_NAMES = Metrics._fields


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
        Status.INVALID,
        jnp.where(
            (flags & FAILED_MASK) != 0, Status.FAILED, jnp.where((flags & SLIP_MASK) != 0, Status.SLIPS, Status.OK)
        ),
    )


def make(
    *,
    R,
    R_max,
    t_quarter,
    a0,
    mu_required_max,
    mu_static,
    lifted=False,
    stalled=False,
    slid=False,
    flags=0,
    window=None,
    creep=None,
):
    """Assemble :class:`Metrics` from the primary quantities (one definition of the derived ones).

    ``window``: (R_max over the run, R_max over the full first half turn) of the rigid rolling model [m] -- the
    reference that says whether ``simulation.duration`` was long enough for R_max and d_max to mean what the paper
    means (``window_limited``; ``d_max_half_turn`` is the window-free deviation). None: no deviation to miss (the
    paper's model stays on its circle). ``creep``: (lateral creep of the small and the big wheel's contact [m],
    their peak slip speeds [m/s]); None for a model that rolls without slip (all 0)."""
    d_max = R_max - R
    margin = mu_static - mu_required_max
    # a sampled model (the twin) reports lift-off as its flag
    lifted = lifted | ((jnp.asarray(flags) & Flag.LIFT_OFF) != 0)
    flags = (
        jnp.asarray(flags, dtype=jnp.int32)
        | jnp.where(stalled, Flag.NO_START, 0)
        | jnp.where(lifted, Flag.LIFT_OFF, 0)
        | jnp.where(margin < 0, Flag.FRICTION_EXCEEDED, 0)
        | jnp.where(slid, Flag.SLID, 0)
    )
    # a lifted wheel makes the required friction infinite: that is the reason "lifts off", not a failure
    finite = jnp.isfinite(R_max) & jnp.isfinite(a0) & (jnp.isfinite(mu_required_max) | lifted) & ~jnp.isnan(t_quarter)
    flags = flags | jnp.where(finite | stalled, 0, Flag.NON_FINITE)
    slips = (flags & SLIP_MASK) != 0
    if window is None:
        d_half, limited = jnp.zeros_like(jnp.asarray(R_max, dtype=float)), jnp.asarray(False)
    else:
        r_win, r_half = window
        d_half = r_half - R
        limited = (r_win - R) < (1.0 - WINDOW_TOL) * d_half
    zero = jnp.zeros_like(jnp.asarray(R_max, dtype=float))
    cs, cb, vs, vb = (zero, zero, zero, zero) if creep is None else creep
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
        d_max_half_turn=d_half,
        window_limited=limited,
        creep_small=cs,
        creep_big=cb,
        peak_slip_small=vs,
        peak_slip_big=vb,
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


def from_trajectory(
    t, small_xy, heading, R, a0, mu_required_max, mu_static, slid=False, flags=0, window=None, creep=None
):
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
        window=window,
        creep=creep,
    )


def describe_flags(flags: int) -> str:
    """Human reasons for a flag mask ('' when none)."""
    flags = int(flags)
    return "; ".join(msg for bit, msg in FLAGS.items() if flags & bit)

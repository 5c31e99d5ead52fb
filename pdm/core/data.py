"""Measured data as validated SI arrays: a tracked trajectory and a summary table (read by :mod:`pdm.io.measurements`,
fitted by :mod:`pdm.inverse.fit`)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from .geometry import G0
from .metrics import OUTPUT_DIMENSIONS
from .units import display, display_unit

__all__ = ["MEASURABLE", "PLAUSIBLE_RATIO", "SummaryTable", "TrackedRun", "implausible"]

#: Metrics a summary table may carry: name -> (dimension for parse_quantity, default unit when the header has
#: none: the paper's display unit of that dimension).
MEASURABLE = {
    m: (OUTPUT_DIMENSIONS[m], display_unit(OUTPUT_DIMENSIONS[m])[0])
    for m in ("t_quarter", "R_max", "d_max", "d_rel", "R", "a0")
}


@dataclasses.dataclass(frozen=True)
class TrackedRun:
    """A tracked run in SI: ``t`` (n,) s, strictly increasing; ``xy`` (n, 2) m in the trajectory frame;
    ``heading`` (n,) rad or None; ``weight`` (n,) dimensionless (ones when the file has none)."""

    t: np.ndarray
    xy: np.ndarray
    heading: np.ndarray | None
    weight: np.ndarray
    source: str = ""

    @property
    def n(self) -> int:
        return int(self.t.shape[0])

    def window(self, t_min: float | None = None, t_max: float | None = None) -> TrackedRun:
        """The frames with t_min <= t <= t_max [s]."""
        keep = np.ones(self.n, bool)
        if t_min is not None:
            keep &= self.t >= t_min
        if t_max is not None:
            keep &= self.t <= t_max
        h = None if self.heading is None else self.heading[keep]
        return TrackedRun(self.t[keep], self.xy[keep], h, self.weight[keep], self.source)


@dataclasses.dataclass(frozen=True)
class SummaryTable:
    """A summary table in SI. ``settings``: dotted path -> (n_runs,) values (NaN where a row leaves the base
    value); ``measured``: metric -> (n_runs,) values (NaN = not measured); ``sigma``: metric -> (n_runs,) standard
    deviations (NaN = not given); ``labels``: one per run."""

    settings: dict[str, np.ndarray]
    measured: dict[str, np.ndarray]
    sigma: dict[str, np.ndarray]
    labels: list[str]
    source: str = ""

    @property
    def n(self) -> int:
        return len(self.labels)


#: How far a measured R or R_max may stand from the eq. (7) radius of its own row before it is called a unit error:
#: the exact model's R_max exceeds R by about b cos(alpha) (3 % for the basic object), ADAMS' by 4.6 % (Table 1),
#: creep a little more; a factor of 2 either way is no physics of this mechanism, and a header in mm over values in
#: metres is a factor of 1000.
PLAUSIBLE_RATIO = 2.0
#: The longest t_quarter taken as data, as a multiple of the free-fall bound below: inertia (at most a factor
#: sqrt(2) for wheels: m / (m + I/r^2) >= 1/2) and the paper's rolling resistances slow the object by well under
#: it; a time in ms under a header in s is a factor of 1000.
SLOWEST = 20.0


def implausible(metric: str, value: float, R: float, slope: float) -> str | None:
    """Why a measured ``metric`` [SI] cannot be a run of an object whose eq. (7) radius is ``R`` [m] on a slope of
    ``slope`` [rad] -- a sign, a fraction given as percent, a header's unit off by a power of ten -- or None.

    The bounds are physics, not fits: a rolling object accelerates at most as a frictionless block, g sin(slope)
    (``a0``); its small wheel moves from the start to the quarter-turn point, R sqrt(2) away, at no more than that
    acceleration, so ``t_quarter >= sqrt(2 sqrt(2) R / (g sin(slope)))``, and at most :data:`SLOWEST` times that;
    R and R_max within :data:`PLAUSIBLE_RATIO` of eq. (7); ``d_max >= 0``; ``d_rel`` a fraction in [0, 1)."""
    g = G0 * math.sin(slope)
    unit = display_unit(OUTPUT_DIMENSIONS[metric])[0]
    shown = f"{display(value, OUTPUT_DIMENSIONS[metric]):.4g} {unit}".strip()
    if not math.isfinite(value):
        return f"{shown} is not a finite number"
    if metric == "d_rel":
        if not 0 <= value < 1:
            return f"d_rel {value:g} is not a fraction in [0, 1) (for percent write the header 'd_rel [%]')"
        return None
    if metric == "d_max":
        return f"d_max {shown} is negative" if value < 0 else None
    if value <= 0:
        return f"{metric} {shown} must be positive"
    if metric in ("R", "R_max"):
        ratio = value / R
        if not 1 / PLAUSIBLE_RATIO <= ratio <= PLAUSIBLE_RATIO:
            return (
                f"{metric} {shown} is {ratio:.3g} x the eq. (7) radius of this row ({display(R, 'length'):.1f} mm): "
                "is the header's unit right?"
            )
    if metric == "a0" and value > g * (1 + 1e-9):
        return f"a0 {shown} exceeds g sin(slope) = {g:.4g} m/s^2, which no rolling object can: is the unit right?"
    if metric == "t_quarter":
        fastest = math.sqrt(2 * math.sqrt(2) * R / g)
        if not fastest <= value <= SLOWEST * fastest:
            return (
                f"t_quarter {shown} is outside the {fastest:.3g}-{SLOWEST * fastest:.3g} s this row's object can take "
                "(free fall along the slope is the fastest): is the header's unit right?"
            )
    return None

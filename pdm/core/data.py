"""Measured data as validated SI arrays: a tracked trajectory and a summary table (read by :mod:`pdm.io.measurements`,
fitted by :mod:`pdm.inverse.fit`)."""

from __future__ import annotations

import dataclasses

import numpy as np

from .metrics import OUTPUT_DIMENSIONS
from .units import display_unit

__all__ = ["MEASURABLE", "SummaryTable", "TrackedRun"]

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

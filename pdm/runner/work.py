"""How much work a batch is, before any of it starts: :func:`estimate_work` (one run, a sweep, a tolerance study).

Its own module so that ``pdm-sim run`` does not import the sweep machinery (the results store, Dask) to ask."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from ..core import registry as _registry
from ..core.limits import Work, check_work, steps_per_row
from ..core.params import Params

__all__ = ["estimate_work"]


def estimate_work(p: Params, model: str, rows: int, cols: Mapping[str, np.ndarray] | None = None) -> Work:
    """The work of ``rows`` rows of ``model`` at ``p`` (:mod:`pdm.core.limits`; swept durations and time steps
    at their extremes), refused beyond the limit with the setting that lifts it."""
    sim = p.simulation
    duration, dt = float(sim.duration), float(p.twin.timestep)
    if cols is not None and len(cols.get("simulation.duration", ())):
        duration = max(duration, float(np.max(cols["simulation.duration"])))
    if cols is not None and len(cols.get("twin.timestep", ())):
        dt = min(dt, float(np.min(cols["twin.timestep"])))
    per_row = steps_per_row(model, int(sim.n_frames), duration, int(p.penalty.substeps), dt)
    field, value = {
        _registry.Stepping.TIMESTEP: ("twin.timestep", f"{dt:g} s over {duration:g} s"),
        _registry.Stepping.SUBSTEPS: (
            "penalty.substeps",
            f"{int(p.penalty.substeps)} x {int(sim.n_frames) - 1} frames",
        ),
    }.get(_registry.get(model).stepping, ("simulation.n_frames", int(sim.n_frames)))
    return check_work(field, value, model, rows, per_row)

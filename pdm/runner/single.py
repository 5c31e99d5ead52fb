"""One run (``pdm-sim run``): every metric of one parameter set, its mass and inertia, as the JSON document
``--json`` prints; and a fit spec run from its file (``pdm-sim fit SPEC``)."""

from __future__ import annotations

import functools
import sys

import jax
import numpy as np

from ..core import registry as _registry
from ..core.config import resolved_inputs
from ..core.flags import Status
from ..core.geometry import paper_geometry, tilted_geometry
from ..core.jsonsafe import json_number
from ..core.metrics import describe_flags
from ..core.params import Params, batch
from ..inverse.fit import fit
from ..io import specs as _specs
from ..models import batch as _batch
from .sweep import estimate_work

__all__ = ["fit_spec", "run_one"]


@functools.partial(jax.jit, static_argnames=("paper",))
def _mass_inertia(obj, paper: bool):
    """(M, 3x3 inertia about the CoG) of the paper's or the tilted geometry: one compiled call (op by op, the
    geometry's ~25 scalar operations each compiled a kernel: ~2 s of a single run on 2 loaded cores)."""
    if paper:
        g = paper_geometry(obj)
        return g.M, g.inertia_matrix()
    g = tilted_geometry(obj)
    return g.M, g.inertia_about_cog()


def run_one(params: Params, model: str) -> dict:
    """Everything ``pdm-sim run --json`` prints, for one parameter set (SI units; non-finite values as None)."""

    _batch.check_model(model)
    work = estimate_work(params, model, 1)
    if work.seconds > 10:
        print(
            f"pdm-sim: {model} run: {work.steps:,.0f} steps: at least ~{work.seconds:,.0f} s on 2 cores (estimate)",
            file=sys.stderr,
            flush=True,
        )
    b, axes = batch(params, {"platform.slope": [float(params.platform.slope)]})
    m = _batch.evaluate(b, axes, model=model)
    m = type(m)(*(np.asarray(x)[0] for x in m))
    mass, inertia = _mass_inertia(params.object, _registry.get(model).has(_registry.Capability.PAPER_GEOMETRY))
    mass, inertia = float(mass), np.asarray(inertia)

    num = json_number
    out = {"model": model}
    for k in ("R", "R_max", "d_max", "d_rel", "t_quarter", "a0", "mu_required_max", "slip_margin"):
        out[k] = num(getattr(m, k))
    out["d_max_half_turn"] = num(m.d_max_half_turn)
    out["window_limited"] = bool(m.window_limited)
    for k in ("creep_small", "creep_big", "peak_slip_small", "peak_slip_big"):  # 0 for the rigid models
        out[k] = num(getattr(m, k))
    out["slips"] = bool(m.slips)
    out["status"] = Status(int(m.status)).text
    out["reason"] = describe_flags(int(m.flags))
    out["mass"] = num(mass)
    out["inertia"] = [[num(v) for v in row] for row in inertia.tolist()]
    out["params"] = resolved_inputs(params)
    return out


def fit_spec(path, overrides=None):
    """Load a fit spec (``configs/fit_*.yaml``) and run it: a :class:`~pdm.inverse.fit.FitResult`."""

    return fit(_specs.load_fit_spec(path, overrides))

"""One run (``pdm-sim run``): every metric of one parameter set, its mass and inertia (:class:`RunResult`, which
the command line serialises).

A run answers one question, so its compiled kernels go through the kernel store (:mod:`pdm.io.kernels`): a warm
process reads the programs back instead of tracing the model (the same bits either way)."""

from __future__ import annotations

import dataclasses
import functools
import sys
from collections.abc import Mapping
from typing import Any

import jax
import numpy as np

from ..core import kernels as _kernels
from ..core import registry as _registry
from ..core.config import resolved_inputs
from ..core.flags import Status
from ..core.geometry import paper_geometry, tilted_geometry
from ..core.jsonsafe import json_number
from ..core.metrics import Metrics, describe_flags
from ..core.params import VEHICLE_UNREAD, Params, batch
from ..core.vehicle import Vehicle, apex_mismatch
from ..io import kernels as _kept
from ..models import batch as _batch
from ..models import vehicle as _vehicle
from ..models.vehicle import VehicleSummary
from .work import estimate_work

__all__ = ["RunResult", "run_one"]


@functools.partial(jax.jit, static_argnames=("paper",))
def _mass_inertia(obj, paper: bool):
    """(M, 3x3 inertia about the CoG) of the paper's or the tilted geometry: one compiled call (op by op, the
    geometry's ~25 scalar operations each compiled a kernel: ~2 s of a single run on 2 loaded cores)."""
    if paper:
        g = paper_geometry(obj)
        return g.M, g.inertia_matrix()
    g = tilted_geometry(obj)
    return g.M, g.inertia_about_cog()


@dataclasses.dataclass(frozen=True)
class RunResult:
    """One run of one parameter set (:func:`run_one`): every metric (``metrics``, a one-row
    :class:`~pdm.core.metrics.Metrics` of NumPy scalars, SI), the object's mass (kg) and 3x3 inertia about its CoG
    (kg m^2, the path-based frame of Fig. 6, signs as in (50)), and the resolved inputs (SI, by dotted path).
    :meth:`to_json` is the document ``pdm-sim run --json`` prints."""

    model: str
    metrics: Metrics
    mass: float
    inertia: np.ndarray
    params: Mapping[str, Any]
    #: a vehicle run's turning point, tipping margin, CoG, ... (:class:`pdm.models.vehicle.VehicleSummary`, NumPy)
    #: and its parts (SI, as :func:`vehicle_parts` lists them); None for the paper's object
    vehicle: VehicleSummary | None = None
    parts: Mapping[str, Any] | None = None

    @property
    def status(self) -> Status:
        return Status(int(self.metrics.status))

    @property
    def reason(self) -> str:
        return describe_flags(int(self.metrics.flags))

    def value(self, name: str) -> float | None:
        """A metric as a float, None where it is not finite (what the JSON document and the text show as n/a)."""
        return json_number(getattr(self.metrics, name))

    def to_json(self) -> dict:
        """The ``--json`` document: SI units, non-finite values as None (key order as documented in the README)."""
        m, num = self.metrics, json_number
        out = {"model": self.model}
        for k in JSON_METRICS:
            out[k] = num(getattr(m, k))
        out["window_limited"] = bool(m.window_limited)
        for k in ("creep_small", "creep_big", "peak_slip_small", "peak_slip_big"):  # 0 for the rigid models
            out[k] = num(getattr(m, k))
        out["slips"] = bool(m.slips)
        out["status"] = self.status.text
        out["reason"] = self.reason
        out["mass"] = num(self.mass)
        out["inertia"] = [[num(v) for v in row] for row in np.asarray(self.inertia).tolist()]
        out["params"] = dict(self.params)
        if self.vehicle is not None:  # only for a vehicle: the object's document is unchanged
            v = self.vehicle
            out["vehicle"] = {
                "theta_max": num(v.theta_max),
                "t_turn": num(v.t_turn),
                "tip_margin": num(v.tip_margin),
                "tips": bool(v.tip_margin <= 0),
                "cog": [num(x) for x in np.asarray(v.cog).tolist()],
                "J": num(v.J),
                "loads_determinate": bool(v.determinate),
                **dict(self.parts or {}),
            }
        return out


#: The metrics of the ``--json`` document before ``window_limited``, in the README's order.
JSON_METRICS = ("R", "R_max", "d_max", "d_rel", "t_quarter", "a0", "mu_required_max", "slip_margin", "d_max_half_turn")


def run_one(params: Params, model: str) -> RunResult:
    """Every metric of one parameter set, its mass and inertia (:class:`RunResult`; ``.to_json()`` is what
    ``pdm-sim run --json`` prints)."""

    _batch.check_model(model, params)
    work = estimate_work(params, model, 1)
    if work.seconds > 10:
        print(
            f"pdm-sim: {model} run: {work.steps:,.0f} steps: at least ~{work.seconds:,.0f} s on 2 cores (estimate)",
            file=sys.stderr,
            flush=True,
        )
    b, axes = batch(params, {"platform.slope": [float(params.platform.slope)]})
    with _kernels.kept(_kept.store()):
        m = _batch.evaluate(b, axes, model=model)
        paper = _registry.get(model).has(_registry.Capability.PAPER_GEOMETRY)
        if params.vehicle is None:
            mass, inertia = _kernels.call(
                "pdm.runner.single._mass_inertia",
                lambda obj: _mass_inertia(obj, paper),
                f"paper={paper}",
                params.object,
            )
    m = type(m)(*(np.asarray(x)[0] for x in m))
    if params.vehicle is not None:
        mass, inertia, summary = _vehicle_mass_summary(params)
        inputs = {k: v for k, v in resolved_inputs(params).items() if not k.startswith(VEHICLE_UNREAD)}
        summary = VehicleSummary(*(np.asarray(x) for x in summary[:-1]), bool(summary.determinate))
        return RunResult(model, m, float(mass), np.asarray(inertia), inputs, summary, vehicle_parts(params.vehicle))
    return RunResult(model, m, float(mass), np.asarray(inertia), resolved_inputs(params))


@jax.jit
def _vehicle_mass_summary(p: Params):
    """(M, inertia about the CoG, :class:`~pdm.models.vehicle.VehicleSummary`) of a vehicle: one compiled call."""
    mass, inertia = _vehicle.mass_and_inertia(p)
    return mass, inertia, _vehicle.summary(p)


def vehicle_parts(v: Vehicle) -> dict[str, Any]:
    """The parts of a vehicle as the ``--json`` document lists them (SI): every axle, wheel (with its mass and apex
    mismatch), collar and payload, and the reference wheel of the path metrics."""

    def f(x):
        return json_number(np.asarray(x, float))

    mismatch = np.asarray(apex_mismatch(v), float)
    return {
        "reference_wheel": v.reference,
        "axles": [{"angle": f(a.angle), "tilt": f(a.tilt)} for a in v.axles],
        "wheels": [
            {
                "axle": w.axle,
                "radius": f(w.radius),
                "width": f(w.width),
                "position": f(w.position),
                "density": f(w.density),
                "mass": f(w.mass),
                "apex_mismatch": f(mismatch[i]),
            }
            for i, w in enumerate(v.wheels)
        ],
        "collars": [
            {"axle": c.axle, "mass": f(c.mass), "position": f(c.position), "radius": f(c.radius), "length": f(c.length)}
            for c in v.collars
        ],
        "payloads": [
            {
                "mass": f(p.mass),
                "cog": [f(x) for x in np.asarray(p.cog, float)],
                "inertia": [[f(x) for x in row] for row in np.asarray(p.inertia, float)],
            }
            for p in v.payloads
        ],
    }

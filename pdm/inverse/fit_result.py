"""The result of a fit (:class:`FitResult`, with its JSON form) and the residual statistics it reports per dataset
and per comparison case (pure; :func:`pdm.inverse.fit.fit` makes it, :mod:`pdm.report.fit` shows it)."""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING

import numpy as np

from ..core.data import MEASURABLE
from ..core.jsonsafe import json_number
from ..core.params import get
from . import stats as _stats

if TYPE_CHECKING:
    from .fit import FitProblem

__all__ = ["FitResult", "comparison", "residual_stats"]


# --------------------------------------------------------------------------------------------------- results
@dataclasses.dataclass
class FitResult:
    """A finished fit (all SI). ``values``/``stderr``/``ci95`` by parameter name; ``correlation`` (n, n) in the
    order of ``names``; ``cost`` = 0.5 * RSS (RSS in squared sigmas); ``s2`` = RSS / (m - n); ``residual_stats``
    per dataset label; ``history`` list of {iteration, cost, grad_inf} (cost normalised by m)."""

    model: str
    names: list[str]
    dims: list[str]
    initial: dict[str, float]
    values: dict[str, float]
    stderr: dict[str, float]
    ci95: dict[str, tuple[float, float]]
    correlation: np.ndarray
    covariance: np.ndarray
    cost: float
    rss: float
    m: int
    n: int
    s2: float
    converged: bool
    message: str
    iterations: int
    history: list[dict]
    residual_stats: dict[str, dict]
    at_bound: list[str]
    covariance_mode: str
    comparison: dict = dataclasses.field(default_factory=dict)
    uncertainty: _stats.Uncertainty | None = None  # pdm.inverse.stats.uncertainty (method, diagnostics, ...)
    problem: FitProblem | None = dataclasses.field(default=None, repr=False)
    predictions: list | None = dataclasses.field(default=None, repr=False)
    x: np.ndarray | None = dataclasses.field(default=None, repr=False)
    jacobian: np.ndarray | None = dataclasses.field(default=None, repr=False)  # (m, n) dr/dx at the optimum
    residuals: np.ndarray | None = dataclasses.field(default=None, repr=False)  # (m,) weighted

    def to_json(self) -> dict:
        """The ``--json`` object: {"params", "stderr", "ci95", "cost", "converged", ...} (SI; NaN -> null)."""

        num = json_number

        return {
            "model": self.model,
            "params": {k: num(v) for k, v in self.values.items()},
            "stderr": {k: num(v) for k, v in self.stderr.items()},
            "ci95": {k: [num(a), num(b)] for k, (a, b) in self.ci95.items()},
            "initial": {k: num(v) for k, v in self.initial.items()},
            "correlation": {"names": self.names, "matrix": [[num(v) for v in row] for row in self.correlation]},
            "cost": num(self.cost),
            "rss": num(self.rss),
            "s2": num(self.s2),
            "n_data": self.m,
            "n_free": self.n,
            "dof": self.m - self.n,
            "covariance": self.covariance_mode,
            "converged": bool(self.converged),
            "message": self.message,
            "iterations": self.iterations,
            "at_bound": self.at_bound,
            "residuals": self.residual_stats,
            "comparison": self.comparison,
            "uncertainty": _stats.to_json(self.uncertainty, self.names),
            "history": [{k: (num(v) if isinstance(v, float) else v) for k, v in h.items()} for h in self.history],
        }


def comparison(problem: FitProblem, x) -> dict:
    """How much of the misfit the calibration explains: every measured metric (fitted or not) of the fitted model
    at the base config's values of the free parameters (``<model> (base)``) and at the fitted values, and of each
    ``compare`` model at the base values: {case: {dataset: stats}}, plus ``explained`` = 1 - rms(fitted) / rms(case)
    per case, dataset and quantity."""
    if not problem.compare:
        return {}
    x_base = np.array(
        [f.initial if f.name.startswith("time_offset") else float(get(problem.base, f.name)) for f in problem.free]
    )
    datasets = [
        dataclasses.replace(
            d,
            metrics=tuple(m for m in MEASURABLE if m in d.data.measured),
            sigma={m: np.ones(d.data.n) for m in d.data.measured},
        )
        if d.kind == "summary"
        else d
        for d in problem.datasets
    ]
    wide = dataclasses.replace(problem, datasets=datasets)
    cases = {f"{problem.model} (base)": residual_stats(wide, x_base)}
    for m in problem.compare:
        if m != problem.model:
            cases[f"{m} (base)"] = residual_stats(dataclasses.replace(wide, model=m), x_base)
    fitted = residual_stats(wide, x)
    explained = {}
    for case, st in cases.items():
        for label, entry in st.items():
            for k, v in entry.items():
                if isinstance(v, dict) and "rms" in v and v["rms"] > 0:
                    frac = 1.0 - fitted[label][k]["rms"] / v["rms"]
                    explained.setdefault(case, {}).setdefault(label, {})[k] = frac
                elif k == "position_rms" and v > 0:
                    explained.setdefault(case, {}).setdefault(label, {})[k] = 1.0 - fitted[label][k] / v
    cases[f"{problem.model} (fitted)"] = fitted
    cases["explained"] = explained
    return cases


def residual_stats(problem: FitProblem, x, r=None, preds=None) -> dict:
    """Per dataset: raw residual statistics in SI (tracked: position [m] and heading [rad]; summary: per metric);
    with the weighted residuals ``r``, also their rms in sigmas. ``preds``: the model at the data, if known."""
    out = {}
    preds = problem.predict(x) if preds is None else preds
    k = 0
    for d, pred in zip(problem.datasets, preds):
        nr = d.n_residuals
        entry = {"n": nr}
        if r is not None:
            rw = r[k : k + nr]
            entry["rms_sigma"] = float(np.sqrt(np.mean(rw**2))) if nr else None
        k += nr
        if d.kind == "trajectory":
            run = d.data
            heading, xy = pred
            e = np.asarray(xy) - run.xy
            dist = np.hypot(e[:, 0], e[:, 1])
            entry.update(
                {
                    "position_rms": float(np.sqrt(np.mean(dist**2))),
                    "position_max": float(dist.max()),
                    "x_mean": float(e[:, 0].mean()),
                    "y_mean": float(e[:, 1].mean()),
                }
            )
            if run.heading is not None:
                eh = np.asarray(heading) - run.heading
                entry.update({"heading_rms": float(np.sqrt(np.mean(eh**2))), "heading_max": float(np.abs(eh).max())})
        else:
            for name in d.metrics:
                meas = d.data.measured[name]
                ok = np.isfinite(meas)
                e = np.asarray(pred[name])[ok] - meas[ok]
                entry[name] = {
                    "rms": float(np.sqrt(np.mean(e**2))),
                    "max_abs": float(np.abs(e).max()),
                    "mean": float(e.mean()),
                    "rms_rel": float(np.sqrt(np.mean((e / meas[ok]) ** 2))),
                }
        out[d.label] = entry
    return out

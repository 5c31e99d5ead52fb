"""Fabrication tolerances: a tolerance study run as a custom-table sweep and its tolerance stage
(``pdm-sim tolerance``), and the robust stage of a design (``pdm-sim design`` with a ``robust:`` block): the
yield of both designs on fresh samples and their path bands."""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from ..core.jsonsafe import json_number
from ..core.params import batch
from ..core.params import get as get_path
from ..io.store import ResultsStore
from ..models import batch as _batch
from .progress import Phases
from .sweep import run_sweep

__all__ = ["RobustReport", "ToleranceRun", "check_yield", "run_robust", "run_tolerance"]


class ToleranceRun(NamedTuple):
    """What :func:`run_tolerance` did: the results folder, the summary (a pandas DataFrame, one row per sample,
    its ``attrs["pdm_state"]`` as :func:`run_sweep` sets it) and the tolerance stage's info (the JSON mapping
    written to ``tolerance.json``: counts, seconds, best halving, ...)."""

    out: Path
    summary: Any
    info: dict


def run_tolerance(
    tspec,
    out: str | Path | None = None,
    resume: bool = False,
    scheduler: str | None = None,
    progress: bool | None = None,
    overwrite: bool = False,
) -> ToleranceRun:
    """Run a tolerance study (:mod:`pdm.sweep.tolerance`): its table (Monte Carlo, Saltelli, halving blocks)
    through :func:`run_sweep` as a custom table -- chunked, resumable, a finished folder reported complete --,
    then the tolerance stage (:func:`pdm.analysis.tolerance.analyse`) written by the store. Tolerances that make
    more than ``max_invalid`` of the samples invalid are refused before anything is written. Returns a
    :class:`ToleranceRun` (``out, df, info = run_tolerance(...)`` unpacks it)."""
    import json

    import pandas as pd

    from ..analysis import tolerance as _tol_analysis
    from ..sweep import tolerance as _tol

    out = Path(out) if out is not None else Path("results") / tspec.sweep.name
    cols = _tol.design_table(tspec)
    _tol.check_invalid(tspec, cols)
    df = run_sweep(
        tspec.sweep,
        out=out,
        resume=resume,
        scheduler=scheduler,
        progress=progress,
        table=pd.DataFrame(cols),
        overwrite=overwrite,
    )
    with ResultsStore.reopen(out) as store:
        info = store.manifest.get("tolerance_results") or {}
        if not info.get("complete"):
            t0 = time.perf_counter()
            with Phases(progress) as phase:  # a phase of unknown length: one line past ~2 s, as elsewhere
                phase(f"{tspec.sweep.name}: tolerance stage (Jacobian, indices, path bands)")
                res = _tol_analysis.analyse(tspec, df, cols)
            store.write_csv("tolerance_stats.csv", res.stats)
            store.write_csv("tolerance_yield.csv", res.yields)
            store.write_csv("tolerance_shares.csv", res.shares)
            store.write_csv("tolerance_halving.csv", res.halving)
            store.write_parquet("tolerance_bands.parquet", res.bands)
            store.write_parquet("tolerance_paths.parquet", res.paths)
            info = {**res.info, "seconds": round(time.perf_counter() - t0, 3), "complete": True}
            store.write_text("tolerance.json", json.dumps(info, indent=1, default=float))
            store.manifest["tolerance_results"] = info
            store.write_manifest(fsync=True)
    return ToleranceRun(out, df, info)


@dataclasses.dataclass(frozen=True)
class RobustReport:
    """The robust stage of a design: the nominal and the robust design (free path -> SI), each one's yield on the
    same independent Monte Carlo check (another seed than the gradient's; ``(k, n, yield, low, high)``) and the
    p95 of |metric - centre| of its two-sided requirement (SI; NaN without one), their path bands (DataFrames of
    :func:`pdm.analysis.tolerance.bands`, with the sampled paths) and the optimiser's result."""

    nominal: dict
    robust: dict
    yield_nominal: tuple
    yield_robust: tuple
    bands_nominal: Any
    bands_robust: Any
    paths_nominal: Any
    paths_robust: Any
    R_nominal: float
    R_robust: float
    optimiser: Any
    p95_nominal: float = float("nan")
    p95_robust: float = float("nan")

    def to_json(self) -> dict:
        keys = ("k", "n", "yield", "low", "high")
        num = json_number

        return {
            "objective": self.optimiser.objective,
            "nominal": self.nominal,
            "robust": self.robust,
            "yield_nominal": dict(zip(keys, self.yield_nominal)),
            "yield_robust": dict(zip(keys, self.yield_robust)),
            "p95_deviation_nominal": num(self.p95_nominal),
            "p95_deviation_robust": num(self.p95_robust),
            "objective_on_gradient_samples": {
                "start": self.optimiser.smoothed_start,
                "end": self.optimiser.smoothed_end,
            },
            "iterations": self.optimiser.iterations,
            "message": self.optimiser.message,
        }


def check_yield(tspec, seed: int | None = None):
    """``((k, n, yield, low, high), p95)``: the yield of ``tspec``'s requirements on ``tspec.n_samples`` fresh
    scrambled Sobol' samples (``seed``, default the spec's) through the batch engine (slipping and invalid rows
    fail), and the p95 of |metric - centre| of its two-sided requirement (those rows as infinitely far; NaN when
    there is no single two-sided requirement)."""
    from ..analysis.tolerance import yield_of
    from ..inverse.robust import quantile_metric
    from ..sweep import tolerance as _tol

    dev = _tol.deviations(tspec, _tol.mc_scores(tspec, tspec.n_samples, tspec.sweep.seed if seed is None else seed))
    cols = {p: tspec.nominal[i] + dev[:, i] for i, p in enumerate(tspec.paths)}
    m = _batch.evaluate(*batch(tspec.sweep.base, cols), tspec.sweep.model)
    ok = np.asarray(m.status) == 0
    p95 = float("nan")
    try:
        req = quantile_metric(tspec)
        y = np.asarray(getattr(m, req.metric), dtype=float)
        d = np.where(ok & np.isfinite(y), np.abs(y - 0.5 * (req.low + req.high)), np.inf)
        p95 = float(np.percentile(d, 95))
    except ValueError:
        pass
    for r in tspec.requirements:
        ok = ok & r.holds(getattr(m, r.metric))
    return yield_of(ok), p95


def run_robust(plan, nominal_values: Mapping[str, float], progress: bool | None = None) -> RobustReport:
    """The robust stage (:mod:`pdm.inverse.robust`) from a nominal design's free values: gradient ascent of the
    smoothed CRN yield, then both designs checked on ``plan.tspec.n_samples`` independent samples (seed + 1000)
    and their path bands."""
    import pandas as pd

    from ..analysis import tolerance as _tol_analysis
    from ..inverse.robust import robust_yield
    from ..sweep import tolerance as _tol

    tn = _tol.at_point(plan.tspec, nominal_values)
    start = {p: float(get_path(tn.sweep.base, p)) for p in plan.bounds}
    with Phases(progress) as phases:  # one line per stage past ~2 s, as the other phases
        phases(f"robust design ({plan.objective}, common random numbers, L-BFGS-B)")
        res = robust_yield(
            tn, plan.bounds, start, tn.sweep.model, plan.n_gradient, plan.seed + 1, objective=plan.objective
        )
        tr = _tol.at_point(tn, res.values)
        check_seed = plan.seed + 1000  # independent of the gradient's samples (seed + 1)
        phases(f"robust design: both designs checked on {tn.n_samples:,d} fresh samples, and their bands")
        out = {}
        for key, ts in (("nominal", tn), ("robust", tr)):
            y, p95 = check_yield(ts, check_seed)
            t, xy, xyn, R = _tol_analysis.trajectories(ts, _tol.design_table(ts), np.arange(ts.n_paths), ts.sweep.model)
            keep = np.arange(min(32, xy.shape[0]))
            paths = pd.DataFrame(
                {
                    "sample": np.repeat(np.r_[-1, keep], t.size),
                    "t": np.tile(t, keep.size + 1),
                    "x": np.concatenate([xyn[:, 0], *(xy[k, :, 0] for k in keep)]),
                    "y": np.concatenate([xyn[:, 1], *(xy[k, :, 1] for k in keep)]),
                }
            )
            out[key] = (y, _tol_analysis.bands(t, xy, xyn, R), paths, R, p95)
    (y_n, bands_n, paths_n, R_n, p95_n), (y_r, bands_r, paths_r, R_r, p95_r) = out["nominal"], out["robust"]
    return RobustReport(
        nominal={**dict(nominal_values), **start},
        robust=res.values,
        yield_nominal=y_n,
        yield_robust=y_r,
        bands_nominal=bands_n,
        bands_robust=bands_r,
        paths_nominal=paths_n,
        paths_robust=paths_r,
        R_nominal=R_n,
        R_robust=R_r,
        optimiser=res,
        p95_nominal=p95_n,
        p95_robust=p95_r,
    )

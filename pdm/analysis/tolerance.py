"""Tolerance analysis of an evaluated Monte Carlo table (pure numerics: the runner writes what this returns).

Given a :class:`~pdm.sweep.tolerance.ToleranceSpec` and the engine's results for its table (the blocks of
:class:`~pdm.sweep.tolerance.Layout`), :func:`analyse` computes

* per metric: the Monte Carlo mean, std, p5 / p50 / p95, min / max over the finite samples beside the first-order
  (delta-method) propagation from the Jacobian at the nominal point, ``std_lin^2 = J Sigma J^T``
  (:func:`pdm.models.batch.jacobian`), and flags where they disagree (non-linearity, the slip region crossed);
* the yield: the fraction of the Monte Carlo samples that are status 'ok' and meet every requirement, and each
  requirement alone, with a 95 % binomial interval (``scipy.stats.binomtest(...).proportion_ci``, Wilson);
* which tolerance matters: each tolerance's share of each metric's variance, linearised (``J_i (Sigma J^T)_i /
  var``: sums to 1 with correlation too) and SALib's Sobol' total indices from the Saltelli block (indices of the
  independent scores: with a correlation they are those of the copula's independent factors);
* the tolerance that buys the most yield if halved: the yield of the first ``halving_rows`` samples beside the
  same samples with one deviation halved (common random numbers: the difference's standard error is that of the
  paired indicator differences, far below two independent estimates');
* path bands (:func:`trajectories`, :func:`bands`): R(t), the distance from the nominal P, over time, and the
  envelope of the small wheel's path about the nominal P as a function of the polar angle there (p5-p95 and
  min-max of ``n_paths`` samples), around the nominal path.

Rows that are invalid or slip are counted (``counts``), never dropped: their metrics are excluded from the
statistics (a slipping rigid-model row is still a number, an invalid one NaN), and they fail the yield.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping
from typing import NamedTuple

import jax
import numpy as np

from ..core import registry as _registry
from ..core.geometry import path_radius
from ..core.metrics import DIFFERENTIABLE_OUTPUTS, STATUS, distance_from_P
from ..core.params import batch, replace
from ..models import batch as _batch
from ..sweep.tolerance import ToleranceSpec, salib_problem

__all__ = ["ToleranceResult", "analyse", "bands", "linearised", "trajectories", "yield_of"]

#: (R_max - R_nominal) / R_nominal: d_rel measured from the designed P (a row of the statistics, not a metric).
APPARENT = "d_rel_from_nominal_P"
#: |std_lin / std_mc - 1| above this flags a metric as non-linear over its tolerance band.
LINEAR_TOL = 0.05
CONFIDENCE = 0.95


class ToleranceResult(NamedTuple):
    """What the tolerance stage writes (pandas DataFrames, SI) and its summary (``info``, JSON-able)."""

    stats: object
    yields: object
    shares: object
    halving: object
    bands: object
    paths: object
    info: dict


def yield_of(
    passed: np.ndarray, confidence: float = CONFIDENCE, method: str = "wilson"
) -> tuple[int, int, float, float, float]:
    """(k, n, k/n, low, high): the fraction of True in ``passed`` with its binomial interval (scipy's
    ``binomtest(k, n).proportion_ci``; Wilson by default: its coverage is checked in benchmarks/tolerance.py)."""
    from scipy.stats import binomtest

    passed = np.asarray(passed, dtype=bool)
    n, k = int(passed.size), int(passed.sum())
    if n == 0:
        return 0, 0, float("nan"), float("nan"), float("nan")
    ci = binomtest(k, n).proportion_ci(confidence_level=confidence, method=method)
    return k, n, k / n, float(ci.low), float(ci.high)


def linearised(tspec: ToleranceSpec, outputs, model: str):
    """(value (n_out,), J (n_out, D), var_lin (n_out,), shares (n_out, D)) at the nominal point, SI: the batch
    engine's forward-mode Jacobian and the delta method ``var = J Sigma J^T``."""
    b, ax = batch(tspec.sweep.base, {tspec.paths[0]: [tspec.nominal[0]]})
    res = _batch.jacobian(b, ax, model, tuple(outputs), tspec.paths)
    y, J = np.asarray(res["value"][0]), np.asarray(res["jacobian"][0])
    sigma = tspec.input_covariance()
    sj = J @ sigma  # (n_out, D)
    var = np.einsum("od,od->o", sj, J)
    with np.errstate(invalid="ignore", divide="ignore"):
        shares = J * sj / var[:, None]
    return dict(zip(res["outputs"], y)), J, var, shares, tuple(res["outputs"])


def _finite(y):
    y = np.asarray(y, dtype=float)
    return y[np.isfinite(y)]


def trajectories(tspec: ToleranceSpec, cols: Mapping[str, np.ndarray], rows: np.ndarray, model: str):
    """(t (F,), xy (K, F, 2) of the small wheel centre [m], nominal xy (F, 2), nominal R [m]) of the rows ``rows``
    of the table, through the engine's trajectory path (:func:`pdm.models.batch.simulate`, vmapped; the twin's
    batched simulation). The nominal run is the base point."""
    base = tspec.sweep.base
    upd = {p: np.asarray(cols[p])[rows] for p in tspec.paths}
    nom_b, nom_ax = batch(base, {tspec.paths[0]: [tspec.nominal[0]]})
    if _registry.get(model).has(_registry.Capability.BATCHED):
        tr = _batch.twin_simulate_batch(*batch(base, upd))[0]
        trn = _batch.twin_simulate_batch(nom_b, nom_ax)[0]
        t = np.asarray(trn.t[0])
        xy, xyn = np.asarray(tr.small_center)[..., :2], np.asarray(trn.small_center[0])[..., :2]
    else:
        b, ax = batch(base, upd)
        sim = jax.jit(jax.vmap(lambda p: _batch.simulate(p, model), in_axes=(ax,)))
        tr = sim(b)
        trn = _batch.simulate(replace(base, {}), model)
        t = np.asarray(trn.t)
        xy, xyn = np.asarray(tr.small_center)[..., :2], np.asarray(trn.small_center)[..., :2]
    R = float(path_radius(base.object))
    return t, xy, xyn, R


def bands(t, xy, xyn, R, n_angle: int = 181):
    """Path bands about the nominal P = (-R, 0): ``over_time`` (t, R(t) p5/p50/p95/min/max and the nominal's) and
    ``over_angle`` (polar angle about P, the same statistics of the distance from P at that angle, over each
    sample's first monotonic sweep of the angle), SI."""
    import pandas as pd

    r = np.asarray(distance_from_P(xy, R))  # (K, F)
    rn = np.asarray(distance_from_P(xyn, R))
    q = np.percentile(r, [5, 50, 95], axis=0)
    over_time = pd.DataFrame(
        {
            "kind": "time",
            "x": t,
            "nominal": rn,
            "p5": q[0],
            "p50": q[1],
            "p95": q[2],
            "min": r.min(axis=0),
            "max": r.max(axis=0),
        }
    )
    phi = np.arctan2(xy[..., 1], xy[..., 0] + R)  # (K, F) angle about P, 0 at the start
    phin = np.arctan2(xyn[:, 1], xyn[:, 0] + R)
    top = float(np.nanmax(phin[: _monotonic_len(phin)]))
    grid = np.linspace(0.0, top, n_angle)
    rs = np.full((xy.shape[0], n_angle), np.nan)
    for k in range(xy.shape[0]):
        m = _monotonic_len(phi[k])
        if m >= 2:
            rs[k] = np.interp(grid, phi[k, :m], r[k, :m], left=np.nan, right=np.nan)
    mn = _monotonic_len(phin)
    nom = np.interp(grid, phin[:mn], rn[:mn])
    with np.errstate(invalid="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # an angle no sample reaches: all-NaN column, NaN band
        qa = np.nanpercentile(rs, [5, 50, 95], axis=0)
        lo, hi = np.nanmin(rs, axis=0), np.nanmax(rs, axis=0)
    over_angle = pd.DataFrame(
        {"kind": "angle", "x": grid, "nominal": nom, "p5": qa[0], "p50": qa[1], "p95": qa[2], "min": lo, "max": hi}
    )
    return pd.concat([over_time, over_angle], ignore_index=True)


def _monotonic_len(phi) -> int:
    """Length of the prefix over which ``phi`` does not decrease (the first sweep of the angle)."""
    d = np.diff(np.asarray(phi))
    down = np.flatnonzero(d < 0)
    return int(down[0] + 1) if down.size else len(phi)


def analyse(tspec: ToleranceSpec, df, cols: Mapping[str, np.ndarray], model: str | None = None) -> ToleranceResult:
    """Everything the tolerance stage writes, from the summary ``df`` of the evaluated table (sample order) and
    the table's columns ``cols`` (for the trajectories): the statistics, yields, variance shares, halving gains,
    path bands and the summary info (:class:`ToleranceResult`)."""
    model = model or tspec.sweep.model
    lay = tspec.layout
    status = np.asarray(df["status"].to_numpy(), dtype=object)
    st_mc = status[0 : lay.n_mc]
    counts = {s: int(np.sum(st_mc == s)) for s in STATUS}
    outputs = [o for o in tspec.sweep.outputs if o in DIFFERENTIABLE_OUTPUTS and o in df]
    nominal, J, var_lin, shares_lin, lin_out = linearised(tspec, outputs, model)
    # the nominal point slips when its margin is negative (the Jacobian's values are the nominal metrics)
    nominal_slips = bool(nominal.get("slip_margin", 1.0) < 0)
    stats = _statistics(tspec, df, st_mc, lin_out, nominal, var_lin, counts["slips"], nominal_slips)
    yields = _yields(tspec, df, status)
    shares = _shares(tspec, df, lin_out, J, shares_lin)
    halving = _halving(tspec, df, status)
    band_df, path_df = _path_bands(tspec, cols, status, model)
    best = None
    if len(halving):
        best = {"parameter": str(halving["parameter"].iloc[0]), "gain": float(halving["gain"].iloc[0])}
    info = {
        "counts": counts,
        "n_samples": lay.n_mc,
        "layout": lay._asdict(),
        "nominal_slips": nominal_slips,
        "yield": {k: float(v) for k, v in yields.iloc[0][["yield", "low", "high"]].items()},
        "best_halving": best,
        "R_nominal": float(path_df.attrs.get("R_nominal", float("nan"))) if tspec.n_paths else None,
    }
    return ToleranceResult(stats, yields, shares, halving, band_df, path_df, info)


def _statistics(tspec, df, st_mc, lin_out, nominal, var_lin, n_slipping: int, nominal_slips: bool):
    """Per output the Monte Carlo statistics (SI) of the usable samples (ok or slipping) beside the nominal value
    and the linearised std, with the flags that say where the linearisation does not hold; plus the apparent
    d_rel measured from the designed P (:data:`APPARENT`) when R_max is among them."""
    import pandas as pd

    usable = (st_mc == "ok") | (st_mc == "slips")
    stat_rows = []
    for i, o in enumerate(lin_out):
        y = np.asarray(df[o].to_numpy(), dtype=float)[0 : len(st_mc)][usable]
        yf = _finite(y)
        n_nonfinite = int(y.size - yf.size)
        if yf.size:
            p5, p50, p95 = np.percentile(yf, [5, 50, 95])
            mean, std = float(yf.mean()), float(yf.std(ddof=1)) if yf.size > 1 else 0.0
        else:
            p5 = p50 = p95 = mean = std = float("nan")
        std_lin = float(np.sqrt(var_lin[i])) if np.isfinite(var_lin[i]) and var_lin[i] >= 0 else float("nan")
        flags = []
        ratio = std_lin / std if std > 0 else float("nan")
        if not np.isfinite(ratio) or abs(ratio - 1) > LINEAR_TOL:
            flags.append(
                f"non-linear: linearised std {ratio:.3g} x the Monte Carlo one"
                if np.isfinite(ratio)
                else "linearised std undefined"
            )
        if std > 0 and abs(mean - nominal[o]) > 0.25 * std:
            flags.append(f"mean shifted {(mean - nominal[o]) / std:+.2f} std from nominal")
        if n_slipping and not nominal_slips:
            flags.append(f"slip region crossed ({n_slipping:,d} samples slip)")
        if n_nonfinite:
            flags.append(f"{n_nonfinite:,d} non-finite samples left out")
        stat_rows.append(
            {
                "output": o,
                "nominal": float(nominal[o]),
                "mean": mean,
                "std": std,
                "p5": float(p5),
                "p50": float(p50),
                "p95": float(p95),
                "min": float(yf.min()) if yf.size else float("nan"),
                "max": float(yf.max()) if yf.size else float("nan"),
                "std_lin": std_lin,
                "std_ratio": ratio,
                "n": int(yf.size),
                "flag": "; ".join(flags),
            }
        )
    if "R_max" in lin_out:
        # What an experiment that measures from the *designed* P reports: (R_max - R_nominal) / R_nominal. Unlike
        # d_rel, each object's own R does not cancel, so the radius tolerances show in full (docs/tolerances.md).
        R0 = float(nominal["R"]) if "R" in nominal else float(path_radius(tspec.sweep.base.object))
        r = next(x for x in stat_rows if x["output"] == "R_max")
        stat_rows.append(
            {
                **{k: (r[k] - R0) / R0 for k in ("nominal", "mean", "p5", "p50", "p95", "min", "max")},
                **{k: r[k] / R0 for k in ("std", "std_lin")},
                "output": APPARENT,
                "std_ratio": r["std_ratio"],
                "n": r["n"],
                "flag": r["flag"],
            }
        )
    return pd.DataFrame(stat_rows)


def _passes(tspec: ToleranceSpec, df, status, rows: slice) -> np.ndarray:
    """Which of ``rows`` are good objects: status ok and every requirement met (bool array)."""
    good = status[rows] == "ok"
    for r in tspec.requirements:
        good = good & r.holds(df[r.metric].to_numpy()[rows])
    return good


def _yields(tspec: ToleranceSpec, df, status):
    """The Monte Carlo yield with its confidence interval: of every requirement at once (or of status ok when
    there are none), then of each requirement alone."""
    import pandas as pd

    mc = slice(0, tspec.layout.n_mc)
    ok_mc = status[mc] == "ok"
    k, n, y, lo, hi = yield_of(_passes(tspec, df, status, mc))
    yrows = [
        {
            "requirement": "all" if tspec.requirements else "status ok",
            "metric": "",
            "k": k,
            "n": n,
            "yield": y,
            "low": lo,
            "high": hi,
        }
    ]
    for r in tspec.requirements:
        holds = r.holds(df[r.metric].to_numpy()[mc]) & ok_mc
        k, n, y, lo, hi = yield_of(holds)
        yrows.append(
            {
                "requirement": f"{r.metric} {r.text}",
                "metric": r.metric,
                "k": k,
                "n": n,
                "yield": y,
                "low": lo,
                "high": hi,
            }
        )
    return pd.DataFrame(yrows)


def _shares(tspec: ToleranceSpec, df, lin_out, J, shares_lin):
    """Per (output, tolerance) the derivative, the linearised variance share and the Sobol' indices of the
    Saltelli block (SALib; NaN without one), ranked by the linearised share within each output."""
    import pandas as pd

    lay = tspec.layout
    st_total = {}
    if lay.n_sobol:
        from SALib.analyze import sobol as salib_sobol

        for o in lin_out:
            yv = np.asarray(df[o].to_numpy(), dtype=float)[lay.sobol_rows()]
            bad = ~np.isfinite(yv)
            if bad.all():
                continue
            yv = np.where(bad, np.nanmean(np.where(bad, np.nan, yv)), yv)
            if np.std(yv) == 0:
                continue
            res = salib_sobol.analyze(
                salib_problem(tspec), yv, calc_second_order=False, print_to_console=False, seed=tspec.sweep.seed + 2
            )
            st_total[o] = (np.asarray(res["ST"]), np.asarray(res["ST_conf"]), np.asarray(res["S1"]))
    share_rows = []
    for i, o in enumerate(lin_out):
        for j, p in enumerate(tspec.paths):
            st = st_total.get(o)
            share_rows.append(
                {
                    "output": o,
                    "parameter": p,
                    "derivative": float(J[i, j]),
                    "share_lin": float(shares_lin[i, j]),
                    "sobol_total": float(st[0][j]) if st else float("nan"),
                    "sobol_total_conf": float(st[1][j]) if st else float("nan"),
                    "sobol_first": float(st[2][j]) if st else float("nan"),
                }
            )
    shares = pd.DataFrame(share_rows)
    if len(shares):
        shares["rank"] = (
            shares.groupby("output")["share_lin"].rank(ascending=False, method="first", na_option="bottom").astype(int)
        )
    return shares


def _halving(tspec: ToleranceSpec, df, status):
    """The yield gain of halving each tolerance: the first n_half Monte Carlo samples with that deviation halved
    (common random numbers) against the same samples as drawn, best first."""
    import pandas as pd

    lay = tspec.layout
    half_rows = []
    if lay.n_half:
        base_pass = _passes(tspec, df, status, slice(0, lay.n_half))
        y0 = float(base_pass.mean())
        for i, p in enumerate(tspec.paths):
            hp = _passes(tspec, df, status, lay.half_rows(i))
            diff = hp.astype(float) - base_pass.astype(float)
            se = float(diff.std(ddof=1) / np.sqrt(diff.size)) if diff.size > 1 else float("nan")
            half_rows.append(
                {
                    "parameter": p,
                    "yield_base": y0,
                    "yield_halved": float(hp.mean()),
                    "gain": float(diff.mean()),
                    "gain_se": se,
                    "n": int(diff.size),
                }
            )
    halving = pd.DataFrame(half_rows, columns=["parameter", "yield_base", "yield_halved", "gain", "gain_se", "n"])
    if len(halving):
        halving = halving.sort_values("gain", ascending=False, kind="stable").reset_index(drop=True)
    return halving


def _path_bands(tspec: ToleranceSpec, cols, status, model: str):
    """(bands, paths): the path bands of a prefix of ``n_paths`` Monte Carlo samples (a Sobol' prefix is
    balanced) and up to 64 of those paths beside the nominal one (sample -1), SI; empty tables without paths."""
    import pandas as pd

    if not tspec.n_paths:
        band_df = pd.DataFrame(columns=["kind", "x", "nominal", "p5", "p50", "p95", "min", "max"])
        return band_df, pd.DataFrame(columns=["sample", "t", "x", "y", "status"])
    rows = np.arange(tspec.n_paths)
    t, xy, xyn, R = trajectories(tspec, cols, rows, model)
    band_df = bands(t, xy, xyn, R)
    keep = rows[: min(64, rows.size)]
    path_df = pd.DataFrame(
        {
            "sample": np.repeat(np.r_[-1, keep], t.size),
            "t": np.tile(t, keep.size + 1),
            "x": np.concatenate([xyn[:, 0], *(xy[k, :, 0] for k in keep)]),
            "y": np.concatenate([xyn[:, 1], *(xy[k, :, 1] for k in keep)]),
            "status": np.repeat(np.r_[["nominal"], status[keep]], t.size),
        }
    )
    path_df.attrs["R_nominal"] = R
    return band_df, path_df

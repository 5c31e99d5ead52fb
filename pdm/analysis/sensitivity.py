"""Which parameters matter: local derivatives at every combination (forward-mode AD) and global variance shares
(Sobol indices and Morris screening through SALib).

Local: ``grad.<output>.<param>`` = d output / d param in SI, and ``elasticity.<output>.<param>`` =
(d y / d p) (p / y) = d ln y / d ln p -- dimensionless, comparable across parameters (undefined, NaN, where y or p
is 0; the raw derivative is kept for those). Derivatives come from one batched ``jacfwd`` over the chosen
parameters (k tangents in one pass), exact for the analytical models. For the twin they come from MJX's forward
mode (see ``docs/twin.md`` for which are reliable).

Global: SALib's Saltelli/Sobol design (N (D + 2) rows without second-order indices) or Morris trajectories
(r (D + 1) rows) in the unit hypercube, mapped through each parameter's distribution by the sweep spec, evaluated
in batch, analysed in sample order.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..core import registry as _registry
from ..core.config import MATERIAL_PATH
from ..core.metrics import DIFFERENTIABLE_OUTPUTS
from ..core.params import Params, batch, get, leaf_paths, replace
from ..models import batch as _batch
from ..sweep import expand as _expand

#: Maxima over the run: meaningless where the run's window ends before a half turn (``window_limited``).
WINDOW_OUTPUTS = ("R_max", "d_max", "d_rel")

__all__ = [
    "DIFFERENTIABLE_OUTPUTS",
    "MAX_IMPUTED_FRACTION",
    "WINDOW_OUTPUTS",
    "base_point_sensitivity",
    "choose_paths",
    "comparable_range",
    "derivative_columns",
    "global_design_size",
    "global_indices",
    "local_sensitivity",
    "model_uses",
    "morris_indices",
    "path_table",
    "sobol_indices",
    "swept_range",
]


def derivative_columns(res: dict) -> dict[str, np.ndarray]:
    """``grad.<out>.<param>`` and ``elasticity.<out>.<param>`` columns (N,) from a :func:`pdm.models.batch.jacobian`
    result. Elasticity = (dy/dp)(p/y), NaN where y or p is 0 (the raw derivative is kept for those)."""
    y, jac, x = res["value"], res["jacobian"], res["x"]
    out = {}
    with np.errstate(divide="ignore", invalid="ignore"):
        for i, o in enumerate(res["outputs"]):
            for k, w in enumerate(res["wrt"]):
                g = jac[:, i, k]
                out[f"grad.{o}.{w}"] = g
                e = g * x[:, k] / y[:, i]
                out[f"elasticity.{o}.{w}"] = np.where((y[:, i] != 0) & (x[:, k] != 0) & np.isfinite(e), e, np.nan)
    return out


def local_sensitivity(
    params: Params,
    in_axes,
    model: str = "rolling",
    outputs: Sequence[str] = DIFFERENTIABLE_OUTPUTS,
    wrt: Sequence[str] | None = None,
    chunk_size: int | None = None,
    progress=None,
) -> dict[str, np.ndarray]:
    """Derivatives of ``outputs`` w.r.t. the parameters ``wrt`` (dotted paths; default: those varied in
    ``in_axes``) at every row of a batch, through the batch engine (:func:`pdm.models.batch.jacobian`: exact
    forward-mode AD for the analytical models, MJX forward mode for the twin). Returns columns
    ``grad.<out>.<param>`` and ``elasticity.<out>.<param>``, each of shape (N,); invalid rows are NaN."""
    if chunk_size is None and not _registry.get(model).has(
        _registry.Capability.BATCHED
    ):  # a batched model picks its own
        chunk_size = 8192
    res = _batch.jacobian(params, in_axes, model, outputs, wrt, chunk_size=chunk_size, progress=progress)
    return derivative_columns(res)


# ---------------------------------------------------------------------------------------------------- global
def _finite_or_mean(y: np.ndarray) -> tuple[np.ndarray, int]:
    """Sobol/Morris estimators need a value at every design point: non-finite outputs (invalid combinations,
    t_quarter = inf when the object never turns by pi/2) are replaced by the mean of the finite ones and counted."""
    bad = ~np.isfinite(y)
    if bad.all():
        return np.zeros_like(y), int(bad.sum())
    return np.where(bad, np.mean(y[~bad]), y), int(bad.sum())


def _analyse(func, X, names, outputs, analyze, keys):
    """Evaluate ``func`` on the design ``X`` and run one SALib ``analyze(y)`` per output; one row per
    (output, parameter) with the result fields ``keys`` (samples stay in SALib's order)."""
    Y = func(X)
    Y = Y if isinstance(Y, dict) else {"y": Y}
    rows = []
    for o, y in Y.items():
        if outputs is not None and o not in outputs:
            continue
        y, n_bad = _finite_or_mean(np.asarray(y, dtype=float))
        res = analyze(y)
        for j, name in enumerate(names):
            row = {"output": o, "parameter": name, **{k: float(res[k][j]) for k in keys}}
            rows.append(row | {"n_replaced": n_bad, "n_model_runs": len(X), "imputed_fraction": n_bad / len(X)})
    return rows


def _bootstrap_seed(seed: int) -> int:
    """SALib applies ``seed`` only when it is truthy (``if seed:``), so 0 would mean unseeded, irreproducible
    bootstrap intervals: pass seed + 1, never 0."""
    return int(seed) + 1


def sobol_indices(func, problem: dict, n_base: int, seed: int = 0, outputs: Sequence[str] | None = None):
    """First-order and total Sobol indices with 95% bootstrap intervals, SALib's Saltelli scheme.

    ``func(X)`` maps the (N (D + 2), D) design (in ``problem``'s bounds) to a dict of output arrays (or one array).
    Returns a list of rows {output, parameter, S1, S1_conf, ST, ST_conf, n_replaced, n_model_runs,
    imputed_fraction} (n_replaced design points replaced by the mean; see :data:`MAX_IMPUTED_FRACTION`).
    """
    from SALib.analyze import sobol as sobol_analyze
    from SALib.sample import sobol as sobol_sample

    X = sobol_sample.sample(problem, n_base, calc_second_order=False, seed=seed)

    def analyze(y):
        return sobol_analyze.analyze(
            problem, y, calc_second_order=False, print_to_console=False, seed=_bootstrap_seed(seed)
        )

    return _analyse(func, X, problem["names"], outputs, analyze, ("S1", "S1_conf", "ST", "ST_conf"))


def morris_indices(func, problem: dict, n_trajectories: int, num_levels: int = 4, seed: int = 0, outputs=None):
    """Morris elementary effects (mu*, sigma, mu*_conf) -- the cheap screening alternative, r (D + 1) runs."""
    from SALib.analyze import morris as morris_analyze
    from SALib.sample import morris as morris_sample

    X = morris_sample.sample(problem, n_trajectories, num_levels=num_levels, seed=_bootstrap_seed(seed))

    def analyze(y):
        return morris_analyze.analyze(
            problem, X, y, num_levels=num_levels, print_to_console=False, seed=_bootstrap_seed(seed)
        )

    return _analyse(func, X, problem["names"], outputs, analyze, ("mu_star", "mu_star_conf", "sigma"))


def global_design_size(spec, method: str) -> int:
    """Model runs of the spec's global analysis: N (D + 2) for Sobol (no second order), r (D + 1) for Morris."""
    sens, d = dict(spec.sensitivity or {}), len(spec.parameters)
    if method == "sobol":
        return int(sens.get("n_base", 1024)) * (d + 2)
    return int(sens.get("n_trajectories", 64)) * (d + 1)


def global_indices(spec, method: str | None = None, outputs: Sequence[str] | None = None, progress=None):
    """Sobol (or Morris) indices of a sweep spec's outputs over its swept ranges, the model evaluated in batch.

    The SALib design lives in the unit hypercube; ``pdm.sweep.expand.from_unit`` maps it through each parameter's
    distribution (uniform, log-uniform, normal, categorical), so the indices are those of the spec's input law.
    Returns (method, rows as a pandas DataFrame). ``progress(k)`` is called as model runs finish.
    """
    import pandas as pd

    sens = dict(spec.sensitivity or {})
    method = method or sens.get("global") or "sobol"
    outputs = list(outputs or sens.get("outputs") or [o for o in spec.outputs if o in DIFFERENTIABLE_OUTPUTS])
    problem = _expand.salib_problem(spec)
    problem = {k: problem[k] for k in ("num_vars", "names", "bounds")}
    seed = int(spec.seed or 0)

    def func(X):
        cols = _expand.from_unit(spec, X)
        table = pd.DataFrame({"sample": np.arange(len(X)), **cols})
        exp = _expand.expand_spec(spec, table)
        m = _batch.evaluate(exp.params, exp.in_axes, spec.model, progress=progress)
        limited = np.asarray(m.window_limited, dtype=bool)
        # Maxima over the run of runs whose window ends before a half turn describe the window, not the path:
        # they are left out (NaN: replaced by the mean of the others and counted in n_replaced, as SALib needs a
        # value at every design point).
        return {
            o: np.where(limited, np.nan, np.asarray(getattr(m, o), dtype=float))
            if o in WINDOW_OUTPUTS
            else np.asarray(getattr(m, o), dtype=float)
            for o in outputs
        }

    if method == "sobol":
        rows = sobol_indices(func, problem, int(sens.get("n_base", 1024)), seed=seed, outputs=outputs)
    elif method == "morris":
        rows = morris_indices(
            func,
            problem,
            int(sens.get("n_trajectories", 64)),
            num_levels=int(sens.get("num_levels", 4)),
            seed=seed,
            outputs=outputs,
        )
    else:
        raise ValueError(f"unknown global method {method!r}")
    return method, pd.DataFrame(rows)


# --------------------------------------------------------------------------------------------- base point
#: Ranges for the range-normalised effect of a parameter whose base value is 0 (an elasticity is undefined there).
TYPICAL_RANGES = {
    "contact.rolling_resistance": (0.0, 0.005, "typical c_rr of hard wheels on a hard surface, 0-0.005"),
    "object.axle_mass": (0.0, 0.05, "a light axle, 0-50 g"),
}
#: Every parameter with a non-zero base moves by +/- 10 % of its base (swept or not), so that the effects ranked
#: side by side are comparable; a swept parameter's change over its whole swept range is reported beside it.
RELATIVE_RANGE = 0.1
RELATIVE_SOURCE = "base +/- 10 %"

#: Above this fraction of design points replaced by the mean (window-limited, invalid or non-finite runs), an
#: output's Sobol/Morris indices describe the imputation as much as the model: they are not reported.
MAX_IMPUTED_FRACTION = 0.02


def model_uses(path: str, model: str) -> bool:
    """Whether ``model`` reads the parameter at ``path``: a section named after a model (``twin.``, ``penalty.``)
    holds that model's own settings and no other model's; ``simulation.`` is the run's window, not physics."""
    return _registry.uses(path, model)


def comparable_range(path: str, base_value: float) -> tuple[float, float, str]:
    """(low, high, where from) of the range a parameter's effect is ranked over: +/- 10 % of its base
    (:data:`RELATIVE_RANGE`), or a stated typical range where its base is 0 (:data:`TYPICAL_RANGES`; a relative
    range of 0 is empty)."""
    if base_value == 0 and path in TYPICAL_RANGES:
        lo, hi, why = TYPICAL_RANGES[path]
        return lo, hi, why
    if base_value == 0:
        return 0.0, 0.0, "base value 0 and no typical range"
    d = abs(base_value) * RELATIVE_RANGE
    return base_value - d, base_value + d, RELATIVE_SOURCE


def swept_range(spec, path: str) -> tuple[float, float] | None:
    """(low, high) of a parameter's swept range (or values) in the spec; None when it is not swept."""
    for p in spec.parameters:
        if p.path == path and p.values is None:
            lo, hi = p.bounds()
            return float(lo), float(hi)
        if p.path == path and not p.categorical and len(p.values) > 1:
            return float(min(p.values)), float(max(p.values))
    return None


def _end_values(spec, points: list[tuple[str, float]]):
    """Every output at the base point with one parameter moved to a value: one batched evaluation of
    ``[(path, value), ...]`` (row 0 is the base itself). Returns the :class:`~pdm.core.metrics.Metrics` arrays
    (len(points) + 1,)."""
    paths = sorted({p for p, _ in points})
    cols = {p: np.full(len(points) + 1, float(np.asarray(get(spec.base, p)))) for p in paths}
    for i, (p, v) in enumerate(points, start=1):
        cols[p][i] = v
    b, axes = batch(spec.base, cols)
    return _batch.evaluate(b, axes, spec.model)


WINDOW_SHARE = 0.1  # a window output's change is the window's when the runs fall short by 10 % of it or more


def _change(m, o: str, i_lo: int, i_hi: int) -> tuple[float, float, str]:
    """(output at the low end, at the high end, why the change is undefined or '') of rows i_lo, i_hi (row 0 is
    the base). A window output's change is undefined where an end is window-limited, and also where the window
    ends inside the half turn (d_max < d_max_half_turn, above the 99 % flag) at the base or an end by
    :data:`WINDOW_SHARE` of the change or more: then the change is mostly the window's, not the path's."""
    y = np.asarray(getattr(m, o), dtype=float)
    lo, hi = float(y[i_lo]), float(y[i_hi])
    if o in WINDOW_OUTPUTS and (bool(m.window_limited[i_lo]) or bool(m.window_limited[i_hi])):
        return lo, hi, "window-limited at an end"
    if not (np.isfinite(lo) and np.isfinite(hi)):
        return lo, hi, "not finite at an end"
    if o in WINDOW_OUTPUTS:
        rows = [0, i_lo, i_hi]
        short = np.asarray(m.d_max_half_turn, float)[rows] - np.asarray(m.d_max, float)[rows]
        if o == "d_rel":  # d_rel = d_max / R: its shortfall in its own (dimensionless) unit
            short = short / np.asarray(m.R, float)[rows]
        worst = float(np.max(short))
        if hi != lo and worst > 0 and worst >= WINDOW_SHARE * abs(hi - lo):
            return lo, hi, "window ends inside the half turn"
    return lo, hi, ""


def base_point_sensitivity(spec):
    """Derivatives of every output w.r.t. every continuous physical parameter the model uses at the spec's base
    point, and the output's actual change over each parameter's range (evaluated at the range's end points, the
    other parameters at their base).

    Rows: output, parameter, value (SI), grad (SI per SI), elasticity (NaN where the value or the output is 0),
    range_low/range_high/range_source (the comparable range, :func:`comparable_range`), y_base, y_low, y_high
    (the output there), ``range_effect`` = y_high - y_low (the actual change in the output's SI unit; NaN with the
    reason in ``range_note`` where an end is window-limited or not finite), ``linear_effect`` = grad x (high - low)
    (the derivative's linear extrapolation, which overstates the change of a non-linear output), and for a swept
    parameter ``swept_low``/``swept_high``/``swept_y_low``/``swept_y_high``/``swept_effect``/``swept_note``, the
    same over its whole swept range (NaN when not swept)."""
    import pandas as pd

    wrt = [p for p in leaf_paths() if not p.startswith("simulation.") and model_uses(p, spec.model)]
    if _registry.get(spec.model).has(
        _registry.Capability.BATCHED
    ):  # MJX derivatives: docs/twin.md says which are reliable
        wrt = [p for p in wrt if p in ("platform.slope", "object.r_small", "object.r_big", "contact.mu_static")]
    b, axes = batch(spec.base, {"platform.slope": [float(spec.base.platform.slope)]})
    cols = local_sensitivity(b, axes, spec.model, DIFFERENTIABLE_OUTPUTS, wrt)
    values = {w: float(np.asarray(get(spec.base, w))) for w in wrt}
    ranges = {w: comparable_range(w, values[w]) for w in wrt}
    sweeps = {w: r for w in wrt if (r := swept_range(spec, w)) is not None}
    points, index = [], {}
    for w in wrt:
        lo, hi, _ = ranges[w]
        index[w] = (len(points) + 1, len(points) + 2)
        points += [(w, lo), (w, hi)]
        if w in sweeps:
            index["swept:" + w] = (len(points) + 1, len(points) + 2)
            points += [(w, sweeps[w][0]), (w, sweeps[w][1])]
    m = _end_values(spec, points)
    rows = []
    for o in DIFFERENTIABLE_OUTPUTS:
        y0 = float(np.asarray(getattr(m, o), dtype=float)[0])
        for w in wrt:
            if f"grad.{o}.{w}" not in cols:
                continue
            grad = float(cols[f"grad.{o}.{w}"][0])
            lo, hi, src = ranges[w]
            y_lo, y_hi, note = _change(m, o, *index[w])
            row = {
                "output": o,
                "parameter": w,
                "value": values[w],
                "grad": grad,
                "elasticity": float(cols[f"elasticity.{o}.{w}"][0]),
                "range_low": lo,
                "range_high": hi,
                "range_source": src,
                "y_base": y0,
                "y_low": y_lo,
                "y_high": y_hi,
                "range_effect": np.nan if note else y_hi - y_lo,
                "range_note": note,
                "linear_effect": grad * (hi - lo),
                "swept_low": np.nan,
                "swept_high": np.nan,
                "swept_y_low": np.nan,
                "swept_y_high": np.nan,
                "swept_effect": np.nan,
                "swept_note": "",
            }
            if w in sweeps:
                s_lo, s_hi, s_note = _change(m, o, *index["swept:" + w])
                row |= {
                    "swept_low": sweeps[w][0],
                    "swept_high": sweeps[w][1],
                    "swept_y_low": s_lo,
                    "swept_y_high": s_hi,
                    "swept_effect": np.nan if s_note else s_hi - s_lo,
                    "swept_note": s_note,
                }
            rows.append(row)
    return pd.DataFrame(rows)


# -------------------------------------------------------------------------------------------------- paths
N_PATHS = 4


def choose_paths(df, k: int = N_PATHS) -> list[int]:
    """A few combinations to draw: the extremes of t_quarter and of R_max among the rows that roll ('ok';
    slipping rows only when none rolls) and cover a half turn in their window (a window-limited row barely moves:
    its path would be a dot on the figure)."""
    if "status" not in df:
        return []
    ok = df[df["status"] == "ok"]
    if ok.empty:
        ok = df[df["status"] == "slips"]
    if "window_limited" in ok and not ok["window_limited"].astype(bool).all():
        ok = ok[~ok["window_limited"].astype(bool)]
    if ok.empty:
        return []
    picks = []
    for col in ("t_quarter", "R_max"):
        if col in ok:
            v = ok[col].replace([np.inf, -np.inf], np.nan).dropna()
            if len(v):
                picks += [int(ok.loc[v.idxmin(), "sample"]), int(ok.loc[v.idxmax(), "sample"])]
    picks += [int(ok["sample"].iloc[len(ok) // 2])]
    seen = []
    for s in picks:
        if s not in seen:
            seen.append(s)
    return seen[:k]


def path_table(spec, table, samples):
    """Trajectories of the chosen samples (the twin's are drawn with the rolling model), SI, one row per time step:
    ``sample``, ``model``, ``status``, ``t`` [s], ``x``, ``y`` [m] (the small wheel's centre on the surface, the
    frame of :class:`pdm.core.trajectory.Trajectory`), ``heading`` [rad], ``R`` [m] (eq. 7, from the summary row;
    NaN without one) and ``param.<path>`` (the sample's parameter values, SI). The report shows them in the paper's
    units (:func:`pdm.report.paths.paths_in_display_units`)."""
    import pandas as pd

    frames = []
    for s in samples:
        row = table[table["sample"] == s].iloc[0]
        upd = {c: float(row[c]) for c in spec.numeric_columns if c != MATERIAL_PATH}
        p = replace(spec.base, upd)
        model = "rolling" if _registry.get(spec.model).has(_registry.Capability.BATCHED) else spec.model
        tr = _batch.simulate(p, model)
        xy = np.asarray(tr.small_center)
        frame = {
            "sample": s,
            "model": model,
            "status": str(row.get("status", "")),
            "t": np.asarray(tr.t),
            "x": xy[:, 0],
            "y": xy[:, 1],
            "heading": np.asarray(tr.theta),
            "R": float(row["R"]) if "R" in row else np.nan,
        }
        for c in spec.numeric_columns:
            frame[f"param.{c}"] = float(row[c])
        frames.append(pd.DataFrame(frame))
    return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()

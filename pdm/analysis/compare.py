"""The paper's Tables 1-3 beside our models: computed from already-read inputs (:mod:`pdm.io.tables` reads them).

For each paper table (a sweep spec with a ``reference:`` CSV of the paper's MSC.ADAMS values, e.g.
``sweeps/table1_slope.yaml``) the comparison holds, row by row, the paper's value, the paper's model
(``--model paper``), the rigid rolling model and the twin (when results for it exist, or when asked for), with relative differences. The analytical models are evaluated here on the table's
rows at the spec's stated settings; results folders of ``pdm-sim sweep`` add (or replace) sources -- including runs
made with other settings (``--set platform.slope=...``), which are labelled with the setting.

A row is *reproduced* by a source when t_pi/2 is within ``tol_t`` (relative, default 2 %) and R_max within
``tol_R`` (absolute, default 5 mm, i.e. d_max within 5 mm) of the paper. For a row that no source reproduces the
comparison fits the settings that would: the slope (rolling and paper models) and the rolling-resistance
coefficient at the stated slope that reproduce t_pi/2, the slope that reproduces R_max, and both together
(scipy.optimize). It also checks the paper's numbers against each other (R_max - R = d_max, d_rel = d_max / R,
the stated R against eq. (7), the masses) and finds rows repeated across tables.

One module (~600 lines) because it is one concept -- a paper table beside the models, its fits and its
consistency checks -- whose parts share the row matching and the verdict rules; the file side is :mod:`pdm.io.tables`.
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from ..core import registry as _registry
from ..core.errors import ConfigError
from ..core.geometry import path_radius, tilted_geometry
from ..core.metrics import OUTPUT_DIMENSIONS
from ..core.params import batch, field_info, get, replace
from ..core.units import display_unit, format_quantity
from ..models.batch import evaluate
from ..sweep.expand import expand_spec, sample_table

__all__ = ["QUANTITIES", "Comparison", "TableComparison", "compare_table", "cross_table", "deg_list", "display_table"]

#: quantity -> (display unit, factor SI -> display, label): the paper's units (d_rel in % as its tables print it).
QUANTITIES = {
    **{q: (*display_unit(OUTPUT_DIMENSIONS[q]), q) for q in ("R", "R_max", "d_max")},
    "d_rel": ("%", 100.0, "d_rel"),
    "t_quarter": (*display_unit("time"), "t_pi/2"),
    "mass": (*display_unit("mass"), "M'"),
}


_SLOPE_RANGE_DEG = (0.05, 30.0)


def _label(model: str) -> str:
    """A model's display name (the registry's), the name itself for one not registered."""
    return _registry.get(model).display if model in _registry.names() else model


# -------------------------------------------------------------------------------------------------- evaluation
_FIT_PATHS = ("platform.slope", "contact.rolling_resistance")


_FIT_SIZE = 8


class _RowModel:
    """One table row's parameter set under one model, with slope and rolling resistance adjustable; every call
    evaluates a batch of ``_FIT_SIZE`` (one compiled shape for all rows and tables)."""

    def __init__(self, base, model: str):
        self.base, self.model = base, model
        self.slope0 = float(get(base, "platform.slope"))
        self.crr0 = float(get(base, "contact.rolling_resistance"))

    def __call__(self, slope=None, crr=None):
        s = np.full(_FIT_SIZE, self.slope0 if slope is None else float(slope))
        c = np.full(_FIT_SIZE, self.crr0 if crr is None else float(crr))
        b, ax = batch(self.base, {"platform.slope": s, "contact.rolling_resistance": c})
        m = evaluate(b, ax, self.model)
        return {k: np.asarray(v)[0].item() for k, v in m._asdict().items()}


def _row_base(spec, row: Mapping[str, Any]):
    upd = {c: float(row[c]) for c in spec.numeric_columns}
    return replace(spec.base, upd)


def _fit_slope(rm: _RowModel, key: str, target: float):
    """Slope [rad] at which ``key`` equals ``target`` (brentq on log slope), or None when out of reach."""
    from scipy.optimize import brentq

    lo, hi = (math.log(math.radians(d)) for d in _SLOPE_RANGE_DEG)

    def f(x):
        v = rm(slope=math.exp(x))[key]
        return (v if math.isfinite(v) else 1e9) - target

    grid = np.linspace(lo, hi, 25)
    vals = [f(x) for x in grid]
    for a, b, fa, fb in zip(grid[:-1], grid[1:], vals[:-1], vals[1:]):
        if fa == 0:
            return math.exp(a)
        if fa * fb < 0:
            return math.exp(brentq(f, a, b, xtol=1e-12, rtol=1e-10))
    return None


def _fit_crr(rm: _RowModel, target_t: float):
    """Rolling-resistance coefficient (stated slope) at which t_pi/2 equals ``target_t``, or None."""
    from scipy.optimize import brentq

    def f(c):
        v = rm(crr=c)["t_quarter"]
        return (v if math.isfinite(v) else 1e9) - target_t

    if f(0.0) >= 0:
        return None
    hi = 1e-5
    while hi < 1.0 and f(hi) < 0:
        hi *= 2
    if hi >= 1.0:
        return None
    return brentq(f, 0.0 if hi == 1e-5 else hi / 2, hi, xtol=1e-14, rtol=1e-10)


def _fit_joint(rm: _RowModel, target_t: float, target_R: float, R: float, slope0: float | None = None):
    """Slope and rolling resistance that reproduce t_pi/2 and R_max together (least squares)."""
    from scipy.optimize import least_squares

    def res(x):
        m = rm(slope=math.radians(x[0]), crr=x[1] * 1e-3)
        t, r = m["t_quarter"], m["R_max"]
        if not (math.isfinite(t) and math.isfinite(r)):
            return np.array([10.0, 10.0])
        return np.array([(t - target_t) / target_t, (r - target_R) / max(target_R - R, 1e-3)])

    s0 = rm.slope0 if slope0 is None or not math.isfinite(slope0) else slope0
    x0 = np.array([math.degrees(s0), 0.1])
    sol = least_squares(res, x0, bounds=([_SLOPE_RANGE_DEG[0], 0.0], [_SLOPE_RANGE_DEG[1], 50.0]), diff_step=1e-4)
    m = rm(slope=math.radians(sol.x[0]), crr=sol.x[1] * 1e-3)
    return {
        "slope": math.radians(sol.x[0]),
        "rolling_resistance": sol.x[1] * 1e-3,
        "t_quarter": m["t_quarter"],
        "R_max": m["R_max"],
    }


# -------------------------------------------------------------------------------------------------- comparison
@dataclasses.dataclass
class TableComparison:
    """One paper table. ``long``: one row per (table row, quantity, source) in SI with ``rel_diff`` =
    (source - paper) / paper; ``wide``: the display table (paper units); ``fits``: settings that reproduce
    the rows (SI); ``checks``: the paper's numbers checked against each other; ``verdicts``: row x source ->
    'yes' | 't only' | 'R_max only' | 'no'."""

    name: str
    spec: Any
    reference: Any
    long: Any
    wide: Any
    fits: Any
    verdicts: Any
    checks: list[str]
    findings: list[str]
    sources: list[str]
    tol_t: float = 0.02
    tol_R: float = 0.005
    common_slope: float | None = None  # deg: the one slope all unreproduced rows fit (rolling, t_pi/2)


@dataclasses.dataclass
class Comparison:
    tables: dict[str, TableComparison]
    findings: list[str]

    def to_markdown(self) -> str:
        parts = []
        for t in self.tables.values():
            parts.append(f"## {t.name}: {t.spec.doc.get('description', '')}".rstrip(": "))
            parts.append("")
            parts.append(_markdown(display_table(t)))
            parts.append("")
            parts.append(
                "In brackets: (model - ADAMS) / ADAMS. Reproduced: t_pi/2 within "
                f"{t.tol_t * 100:g} % and R_max within {t.tol_R * 1e3:g} mm of the paper's ADAMS value."
            )
            parts.append("")
            parts.append(_markdown(t.verdicts))
            if t.fits is not None and len(t.fits):
                parts.append("")
                parts.append("Settings that reproduce the rows (fits):")
                parts.append("")
                parts.append(_markdown(_fits_display(t.fits)))
            if t.checks:
                parts.append("")
                parts.append("The paper's numbers checked against each other:")
                parts += [f"- {c}" for c in t.checks]
            if t.findings:
                parts.append("")
                parts += [f"- {f}" for f in t.findings]
            parts.append("")
        if self.findings:
            parts.append("## Across tables")
            parts.append("")
            parts += [f"- {f}" for f in self.findings]
            parts.append("")
        return "\n".join(parts)

    def to_dict(self) -> dict:
        return {
            name: {
                "rows": json.loads(t.long.to_json(orient="records")),
                "fits": json.loads(t.fits.to_json(orient="records")) if t.fits is not None else [],
                "verdicts": json.loads(t.verdicts.to_json(orient="index")),
                "checks": t.checks,
                "findings": t.findings,
            }
            for name, t in self.tables.items()
        } | {"findings": self.findings}


def _fmt(v, q=None) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "n/a" if v is None or math.isnan(v) else str(v)
    if isinstance(v, float):
        return f"{v:.4g}" if q is None else f"{v:.6g}"
    return str(v)


def _markdown(df) -> str:
    cols = [str(df.index.name or "")] + [str(c) for c in df.columns]
    lines = ["| " + " | ".join(cols) + " |", "|" + "|".join("---" for _ in cols) + "|"]
    for idx, row in df.iterrows():
        cells = [str(idx)] + [_fmt(v, True) if isinstance(v, float) else str(v) for v in row.tolist()]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


#: fit column -> (display header, kind): kind 'deg' (rad -> deg), 'mm' (m -> mm), '' as is
FIT_COLUMNS = {
    "stated_slope": ("stated slope [deg]", "deg"),
    "slope_for_t": ("rolling: slope for t_pi/2 [deg]", "deg"),
    "crr_for_t": ("rolling: c_rr for t_pi/2 at stated slope", ""),
    "R_max_bound": ("rolling: R_max bound [mm]", "mm"),
    "slope_for_R_max": ("rolling: slope for R_max [deg]", "deg"),
    "joint_slope": ("rolling: joint slope [deg]", "deg"),
    "joint_crr": ("rolling: joint c_rr", ""),
    "joint_t_quarter": ("joint t_pi/2 [s]", ""),
    "joint_R_max": ("joint R_max [mm]", "mm"),
    "joint_reproduces": ("joint reproduces", ""),
    "paper_slope_for_t": ("paper model: slope for t_pi/2 [deg]", "deg"),
}


def _fits_display(fits):
    df = fits.set_index("row")
    out = {}
    for c in df.columns:
        head, kind = FIT_COLUMNS.get(c, (c, ""))
        v = df[c]
        if kind == "deg":
            v = np.degrees(v.astype(float))
        elif kind == "mm":
            v = v.astype(float) * 1e3
        out[head] = v
    res = type(df)(out, index=df.index)
    return res


def display_table(t) -> Any:
    """The comparison in the paper's units: per quantity the paper's (ADAMS) value, then each source as
    'value (+x.x %)'."""
    import pandas as pd

    cols = {}
    for q in [q for q in QUANTITIES if q in set(t.long["quantity"])]:
        unit, f, lab = QUANTITIES[q]
        sub = t.long[t.long["quantity"] == q]
        first = sub[sub["source"] == sub["source"].iloc[0]]
        cols[f"{lab} [{unit}] ADAMS"] = [f"{v * f:.6g}" for v in first["paper"]]
        for src in t.sources:
            s = sub[sub["source"] == src]
            if len(s):
                cols[f"{lab} {src}"] = [
                    "n/a"
                    if not np.isfinite(v)
                    else f"{v * f:.5g} ({r * 100:+.1f}%)"
                    if np.isfinite(r)
                    else f"{v * f:.5g}"
                    for v, r in zip(s["value"], s["rel_diff"])
                ]
    return pd.DataFrame(cols, index=t.wide.index)


def _row_label(spec, row) -> str:
    parts = []
    for p in spec.swept_paths:
        v = row[p]
        if isinstance(v, str):
            parts.append(v)
        else:
            dim = field_info(p)["dim"]
            parts.append(format_quantity(float(v), dim, 5) if dim in ("length", "angle", "time", "mass") else f"{v:g}")
    return ", ".join(parts) or "base"


def _match_rows(spec, table, ref) -> list[int]:
    """Sample index of each reference row (by the swept parameters' values)."""
    keys = list(spec.swept_paths)
    for k in keys:
        if k not in ref:
            raise ConfigError(f"reference {spec.reference}", k, "lacks the swept parameter's column")
    idx = []
    for i in range(len(ref)):
        ok = np.ones(len(table), bool)
        for k in keys:
            col = table[k].to_numpy()
            if k == "object.material":
                ok &= col == ref[k].iloc[i]
            else:
                ok &= np.isclose(col.astype(float), float(ref[k].iloc[i]), rtol=1e-6, atol=0)
        hits = np.flatnonzero(ok)
        if len(hits) == 0:
            raise ConfigError(
                f"reference {spec.reference}", ref.iloc[i].to_dict(), "row matches no combination of the spec"
            )
        idx.append(int(table["sample"].to_numpy()[hits[0]]))
    return idx


def _evaluate_table(spec, model: str):
    """Metrics of the spec's rows under ``model`` (in-process), as a DataFrame indexed by sample. The analytical
    models go row by row through :class:`_RowModel` (one compiled shape for every table and fit); the twin
    as one batch."""
    import pandas as pd

    if _registry.get(model).has(_registry.Capability.BATCHED):
        exp = expand_spec(spec)
        m = evaluate(exp.params, exp.in_axes, model)
        df = pd.DataFrame({k: np.asarray(v) for k, v in m._asdict().items()})
        df.index = exp.table["sample"].to_numpy()
        return df
    table = sample_table(spec)
    rows = [_RowModel(_row_base(spec, table.iloc[i]), model)() for i in range(len(table))]
    return pd.DataFrame(rows, index=table["sample"].to_numpy())


def _masses(spec, table) -> np.ndarray:
    return np.array([float(tilted_geometry(_row_base(spec, table.iloc[i]).object).M) for i in range(len(table))])


def _override_label(stated_doc: Mapping, run_doc: Mapping) -> str:
    ps, pr = stated_doc.get("parameters") or {}, run_doc.get("parameters") or {}
    parts = []
    for k in sorted(set(ps) | set(pr)):
        if ps.get(k) != pr.get(k):
            body = pr.get(k)
            parts.append(f"{k}={body['value']}" if isinstance(body, Mapping) and "value" in body else k)
    return ", ".join(parts)


def compare_table(
    spec,
    ref,
    respec: Callable,
    results: Sequence[tuple[Mapping, Any]],
    models: list[str],
    fit: bool,
    tol_t: float,
    tol_R: float,
    extra: tuple[tuple[str, tuple[str, ...]], ...] = (),
) -> TableComparison:
    """One paper table (``spec`` with its reference values ``ref``, a DataFrame in SI) beside ``models`` evaluated
    here at the stated settings, beside the finished results ``results`` ((manifest, summary DataFrame) pairs of
    this table), and beside ``extra`` (model, overrides) runs; ``respec(overrides)`` gives the spec with
    ``--set`` overrides applied (e.g. ``["model=twin"]``)."""
    import pandas as pd

    table = sample_table(spec)
    samples = _match_rows(spec, table, ref)
    trows = table.set_index("sample").loc[samples].reset_index()
    labels = [_row_label(spec, trows.iloc[i]) for i in range(len(trows))]

    # Sources: computed at the stated settings, then results folders (same table name).
    sources: dict[str, Any] = {}
    for model in models:
        sources[_label(model)] = _evaluate_table(respec([f"model={model}"]), model)
    for model, overrides in extra:
        label = f"{_label(model)} [{', '.join(overrides)}]"
        sources[label] = _evaluate_table(respec([f"model={model}", *overrides]), model)
    for man, summary in results:
        if man.get("name") != spec.name or man.get("status") != "complete":
            continue
        label = _label(man["model"])
        suffix = _override_label(spec.doc, man.get("spec", {}))
        if suffix:
            label = f"{label} [{suffix}]"
        res = summary.set_index("sample")
        needed = [q for q in ("R_max", "t_quarter") if q in ref]
        if all(s in res.index for s in samples) and all(q in res for q in needed):
            sources[label] = res

    quantities = [q for q in ("R", "mass", "R_max", "d_max", "d_rel", "t_quarter") if q in ref]
    masses = _masses(spec, trows) if "mass" in quantities else None
    long_rows = []
    wide = {}
    for q in quantities:
        unit, f, lab = QUANTITIES[q]
        paper = ref[q].to_numpy(dtype=float)
        wide[f"{lab} [{unit}] ADAMS"] = paper * f
        for src, res in sources.items():
            if q == "mass":
                vals = masses
            else:
                if q not in res:
                    continue
                vals = np.array([float(res.loc[s, q]) for s in samples])
            rel = (vals - paper) / paper
            wide[f"{lab} [{unit}] {src}"] = vals * f
            wide[f"{lab} {src} Δ%"] = rel * 100
            for i in range(len(samples)):
                long_rows.append(
                    {
                        "table": spec.name,
                        "row": labels[i],
                        "sample": samples[i],
                        "quantity": q,
                        "source": src,
                        "paper": paper[i],
                        "value": vals[i],
                        "rel_diff": rel[i],
                    }
                )
    wide_df = pd.DataFrame(wide, index=pd.Index(labels, name=", ".join(spec.swept_paths) or "row"))
    long_df = pd.DataFrame(long_rows)

    # Verdicts.
    verdicts = {}
    for src, res in sources.items():
        col = []
        for i, s in enumerate(samples):
            ok_t = "t_quarter" not in ref or abs(float(res.loc[s, "t_quarter"]) / ref["t_quarter"].iloc[i] - 1) <= tol_t
            ok_R = "R_max" not in ref or abs(float(res.loc[s, "R_max"]) - ref["R_max"].iloc[i]) <= tol_R
            col.append("yes" if ok_t and ok_R else "t only" if ok_t else "R_max only" if ok_R else "no")
        verdicts[src] = col
    verdict_df = pd.DataFrame(verdicts, index=wide_df.index)

    checks = _consistency_checks(spec, ref, labels, trows)
    findings = []
    for src in sources:
        yes = [labels[i] for i, v in enumerate(verdicts[src]) if v == "yes"]
        t_only = [labels[i] for i, v in enumerate(verdicts[src]) if v == "t only"]
        findings.append(
            f"{src}: reproduces {len(yes)}/{len(labels)} rows"
            + (f" ({'; '.join(yes)})" if yes else "")
            + (f"; t_pi/2 only: {'; '.join(t_only)}" if t_only else "")
        )

    fits_df = None
    common_slope = None
    if fit and "t_quarter" in ref:
        fit_rows = []
        for i in range(len(samples)):
            if any(verdicts[src][i] == "yes" for src in sources):
                continue
            base = _row_base(spec, trows.iloc[i])
            R = float(path_radius(base.object))
            g = tilted_geometry(base.object)
            bound = 2 * float(g.u_s) - R
            row = {"row": labels[i], "stated_slope": float(base.platform.slope)}
            t_star = float(ref["t_quarter"].iloc[i])
            rm = _RowModel(base, "rolling")
            row["slope_for_t"] = _nan(_fit_slope(rm, "t_quarter", t_star))
            c = _fit_crr(rm, t_star)
            row["crr_for_t"] = _nan(c)
            if "R_max" in ref:
                r_star = float(ref["R_max"].iloc[i])
                row["R_max_bound"] = bound
                row["slope_for_R_max"] = _nan(_fit_slope(rm, "R_max", r_star)) if r_star < bound else float("nan")
                j = _fit_joint(rm, t_star, r_star, R, row["slope_for_t"])
                row["joint_slope"] = j["slope"]
                row["joint_crr"] = j["rolling_resistance"]
                row["joint_t_quarter"] = j["t_quarter"]
                row["joint_R_max"] = j["R_max"]
                row["joint_reproduces"] = bool(
                    abs(j["t_quarter"] / t_star - 1) <= tol_t and abs(j["R_max"] - r_star) <= tol_R
                )
            row["paper_slope_for_t"] = _nan(_fit_slope(_RowModel(base, "paper"), "t_quarter", t_star))
            fit_rows.append(row)
            findings.append(_fit_sentence(row, ref, i, labels[i], tol_R))
        fits_df = pd.DataFrame(fit_rows)
        if len(fit_rows) >= 2:
            s = fits_df["slope_for_t"].to_numpy(dtype=float)
            stated = fits_df["stated_slope"].to_numpy(dtype=float)
            if np.all(np.isfinite(s)) and np.ptp(np.degrees(s)) < 0.15 and np.all(np.abs(np.degrees(s - stated)) > 0.3):
                common_slope = round(float(np.degrees(np.median(s))), 1)
                findings.append(
                    f"all {len(s)} unreproduced rows fit one slope, {np.degrees(s.min()):.2f}-{np.degrees(s.max()):.2f} deg "
                    f"(rolling model, t_pi/2), not the stated {deg_list(stated)}: the table was most likely computed at "
                    f"{np.degrees(np.median(s)):.1f} deg"
                )
    t = TableComparison(
        spec.name, spec, ref, long_df, wide_df, fits_df, verdict_df, checks, findings, list(sources), tol_t, tol_R
    )
    t.common_slope = common_slope
    return t


def _nan(x):
    return float("nan") if x is None else float(x)


def deg_list(rad) -> str:
    vals = sorted({round(math.degrees(v), 3) for v in rad})
    return ", ".join(f"{v:g}" for v in vals) + " deg"


def _fit_sentence(row, ref, i, label, tol_R) -> str:
    bits = []
    s = row["slope_for_t"]
    if np.isfinite(s):
        bits.append(
            f"t_pi/2 {ref['t_quarter'].iloc[i]:g} s is reproduced by the rolling model at slope {math.degrees(s):.3f} deg"
        )
    c = row["crr_for_t"]
    if np.isfinite(c):
        bits.append(
            f"or at the stated {math.degrees(row['stated_slope']):g} deg with rolling resistance c_rr = {c:.2e}"
        )
    sp = row["paper_slope_for_t"]
    if np.isfinite(sp):
        bits.append(f"(paper model: slope {math.degrees(sp):.3f} deg)")
    if "R_max_bound" in row:
        r_star = ref["R_max"].iloc[i]
        if r_star > row["R_max_bound"] + tol_R:
            bits.append(
                f"its R_max {r_star * 1e3:.1f} mm exceeds what rigid rolling can give for any slope "
                f"(2 u_s - R = {row['R_max_bound'] * 1e3:.1f} mm: slip or lateral drift, the twin's domain)"
            )
        elif np.isfinite(row.get("slope_for_R_max", float("nan"))):
            bits.append(f"its R_max needs slope {math.degrees(row['slope_for_R_max']):.3f} deg")
        if row.get("joint_reproduces"):
            crr = row["joint_crr"]
            how = "without rolling resistance" if crr < 1e-6 else f"with c_rr {crr:.2e}"
            bits.append(f"t_pi/2 and R_max together at slope {math.degrees(row['joint_slope']):.3f} deg {how}")
    return f"row {label}: not reproduced at its stated settings; " + "; ".join(bits)


def _consistency_checks(spec, ref, labels, trows) -> list[str]:
    out = []
    R_eq7 = np.array([float(path_radius(_row_base(spec, trows.iloc[i]).object)) for i in range(len(trows))])
    R = ref["R"].to_numpy(dtype=float) if "R" in ref else R_eq7
    if "R" in ref:
        for i in range(len(ref)):
            if abs(R[i] - R_eq7[i]) > 0.5e-3:
                out.append(f"row {labels[i]}: stated R {R[i] * 1e3:g} mm differs from eq. (7) {R_eq7[i] * 1e3:.2f} mm")
    if {"R_max", "d_max"} <= set(ref):
        for i in range(len(ref)):
            d = ref["R_max"].iloc[i] - R[i]
            if abs(d - ref["d_max"].iloc[i]) > 0.002e-3:
                rel = ""
                if "d_rel" in ref:
                    which = (
                        "R_max - R"
                        if abs(d / R[i] - ref["d_rel"].iloc[i])
                        < abs(ref["d_max"].iloc[i] / R[i] - ref["d_rel"].iloc[i])
                        else "d_max"
                    )
                    rel = f"; d_rel {ref['d_rel'].iloc[i] * 100:g} % agrees better with {which}"
                out.append(
                    f"row {labels[i]}: R_max - R = {d * 1e3:.3f} mm but d_max is printed {ref['d_max'].iloc[i] * 1e3:g} mm{rel}"
                )
    if {"d_max", "d_rel"} <= set(ref):
        for i in range(len(ref)):
            r = ref["d_max"].iloc[i] / R[i]
            if abs(r - ref["d_rel"].iloc[i]) > 0.0006:
                out.append(
                    f"row {labels[i]}: d_max / R = {r * 100:.3f} % but d_rel is printed {ref['d_rel'].iloc[i] * 100:g} %"
                )
    if "mass" in ref:
        m = _masses(spec, trows)
        for i in range(len(ref)):
            if abs(m[i] / ref["mass"].iloc[i] - 1) > 0.005:
                out.append(
                    f"row {labels[i]}: M' {ref['mass'].iloc[i]:g} kg vs {m[i]:.4g} kg from the geometry and density"
                )
    for path in ("contact.mu_static", "contact.mu_dynamic"):
        if path in ref and path in trows:
            for i in range(len(ref)):
                if abs(trows[path].iloc[i] - ref[path].iloc[i]) > 1e-9:
                    out.append(
                        f"row {labels[i]}: {path} {ref[path].iloc[i]:g} in the paper, {trows[path].iloc[i]:g} in materials.yaml"
                    )
    if not out:
        out.append("consistent (R_max - R = d_max, d_rel = d_max / R" + (", R = eq. (7)" if "R" in ref else "") + ")")
    return out


def cross_table(tables: Mapping[str, TableComparison]) -> list[str]:
    """Rows with identical printed d_max and t_pi/2 in different tables, and the slopes they state."""
    out = []
    items = list(tables.values())
    for a_i, a in enumerate(items):
        for b in items[a_i + 1 :]:
            for i in range(len(a.reference)):
                for j in range(len(b.reference)):
                    ra, rb = a.reference.iloc[i], b.reference.iloc[j]
                    if (
                        all(k in ra and k in rb for k in ("d_max", "t_quarter"))
                        and ra["d_max"] == rb["d_max"]
                        and ra["t_quarter"] == rb["t_quarter"]
                    ):
                        sa = stated_slope(a, i)
                        sb = stated_slope(b, j)
                        note = (
                            f" although their stated slopes differ ({sa:g} vs {sb:g} deg)"
                            if abs(sa - sb) > 1e-6
                            else ""
                        )
                        out.append(
                            f"{a.name} row {a.wide.index[i]} and {b.name} row {b.wide.index[j]} print the same "
                            f"d_max {ra['d_max'] * 1e3:g} mm and t_pi/2 {ra['t_quarter']:g} s{note}"
                        )
    return out


def stated_slope(t: TableComparison, i: int) -> float:
    if "platform.slope" in t.reference:
        return round(math.degrees(float(t.reference["platform.slope"].iloc[i])), 6)
    return round(math.degrees(float(t.spec.base.platform.slope)), 6)

"""The HTML report of a results folder (``pdm-sim report DIR``): :func:`render` returns the page and its figures,
:func:`write_report` writes them.

The report reads only the folder (:func:`pdm.io.store.read_folder`: the summary, the sensitivity products, the
spec as run and the reference table copied there); no number is retyped or recomputed, except the spec, which is
rebuilt from the manifest. What it shows, for a person who thinks in mm, degrees and seconds:

* the object and settings, in the paper's units with a unit column;
* plain-language findings, each computed from the files -- among them how many rows slip, and how many rows'
  window (``simulation.duration``) ends before the object has turned far enough for R_max/d_max to saturate
  (``window_limited``: those rows are hatched on the R_max/d_max maps and left out of their statements);
* 1-D curves (a 1-D grid) with the paper's ADAMS values where the sweep is a paper table, or 2-D maps of each
  output and its derivatives (a 2-D grid) with the slip region hatched, the invalid region grey, the no-slip
  boundary drawn and labelled on every panel, derivatives on a symmetric-log diverging scale;
* tornado charts ranked by the range-normalised effect (defined where a base value is 0, so no parameter drops
  out), Sobol/Morris indices in rows of three, a few paths labelled with their parameters;
* tables with a unit column and sensible significant figures (no NaN, no round-off noise).

One module (~650 lines): the figures and tables of one HTML page share its unit and masking conventions
(``SHOW``, the slip/window overlays); the generic figures are in :mod:`pdm.report.figures`.
"""

from __future__ import annotations

import base64
import html
import math
from pathlib import Path

import numpy as np

from ..analysis.compare import compare_table, display_table
from ..analysis.sensitivity import WINDOW_OUTPUTS
from ..core.config import resolved_inputs
from ..core.errors import ConfigError
from ..core.metrics import OUTPUT_DIMENSIONS, WINDOW_TOL
from ..core.params import field_info
from ..core.units import display_unit
from ..io.files import atomic_write
from ..io.outputs import check_file_target
from ..io.specs import respec_from_manifest, spec_from_manifest
from ..io.store import read_folder
from ..io.tables import read_reference
from ..io.tolerance import is_tolerance_folder
from .figures import mpl, png_bytes

__all__ = ["SHOW", "render", "write_report"]

#: Outputs shown in the report, in this order, with their labels (dimensions: core.metrics.OUTPUT_DIMENSIONS).
SHOW = {
    "t_quarter": "t_quarter (time to turn by 90 deg)",
    "R_max": "R_max (largest distance from P)",
    "d_max": "d_max (deviation from the eq. (7) circle)",
    "R": "R (eq. 7)",
    "slip_margin": "slip margin (mu_static - mu_required)",
    "mu_required_max": "mu_required_max",
    "a0": "a0 (initial acceleration)",
    "d_max_half_turn": "d_max over the first half turn",
}
PAGE_PX = 1200  # the report's width: figures are made for it (12 in at 100 dpi)
GENERATOR = "pdm-sim report"


def _param_dim(path: str) -> str:
    try:
        return field_info(path).get("dim", "dimensionless")
    except KeyError:
        return "dimensionless"


def _pdisp(path: str):
    """(unit, factor) of a parameter in the paper's units."""
    return display_unit(_param_dim(path))


def _odisp(o: str):
    return display_unit(OUTPUT_DIMENSIONS.get(o, "dimensionless"))


def _label(path: str) -> str:
    unit, _ = _pdisp(path)
    return f"{path} [{unit}]" if unit else path


def _out_label(o: str) -> str:
    unit, _ = _odisp(o)
    name = SHOW.get(o, o)
    return f"{name} [{unit}]" if unit else name


def fmt(v, digits: int = 4, scale: float = 1.0) -> str:
    """A number for a table: ``digits`` significant figures, '' for NaN, 'inf' kept, round-off noise as 0."""
    try:
        v = float(v)
    except (TypeError, ValueError):
        return html.escape(str(v))
    if math.isnan(v):
        return ""
    if math.isinf(v):
        return "inf" if v > 0 else "-inf"
    if abs(v) < 1e-12 * max(1.0, abs(scale)):
        return "0"
    return f"{v:.{digits}g}"


class _Figures:
    """Figures of one report: PNG bytes with their file names and captions."""

    def __init__(self, stem: str):
        self.stem, self.items = stem, []

    def add(self, fig, name: str, caption: str):
        self.items.append((f"{self.stem}_{name}.png", caption, png_bytes(fig, dpi=100)))


def _grid(n: int, ncol: int = 3, w: float = 12.0, h: float = 3.4):
    """A wrapped grid of n panels, ``ncol`` per row, sized for the 1200 px page; surplus axes removed."""
    plt = mpl()
    ncol = max(1, min(ncol, n))
    nrow = math.ceil(n / ncol)
    fig, axs = plt.subplots(nrow, ncol, figsize=(w, h * nrow), squeeze=False)
    flat = list(axs.ravel())
    for a in flat[n:]:
        a.remove()
    return fig, flat[:n]


# ------------------------------------------------------------------------------------------------ 1-D sweeps
def _fig_1d(figs, df, outputs, x, ref=None):
    _, fx = _pdisp(x)
    d = df.sort_values(x)
    ok = d["status"] == "ok" if "status" in d else np.ones(len(d), bool)
    fig, axs = _grid(len(outputs))
    for a, o in zip(axs, outputs):
        _, fo = _odisp(o)
        a.plot(d[x] * fx, d[o] * fo, "o-", ms=3, color="tab:blue", label="model")
        if (~ok).any():
            s = d[~ok]
            a.plot(s[x] * fx, s[o] * fo, "x", color="tab:red", ms=7, label="slips / invalid")
        if "window_limited" in d and o in WINDOW_OUTPUTS and d["window_limited"].any():
            w = d[d["window_limited"].astype(bool)]
            a.plot(w[x] * fx, w[o] * fo, "s", mfc="none", color="k", ms=8, label="window too short")
        if ref is not None and o in ref and x in ref:
            a.plot(ref[x] * fx, ref[o] * fo, "D", color="tab:orange", ms=6, label="paper (ADAMS)")
        a.set_xlabel(_label(x))
        a.set_title(_out_label(o), fontsize=10)
        a.legend(fontsize=7)
    fig.tight_layout()
    figs.add(
        fig,
        f"1d_{x.replace('.', '_')}",
        f"Each output against {x}" + ("; orange diamonds: the paper's ADAMS values." if ref is not None else "."),
    )
    ecols = [o for o in outputs if f"elasticity.{o}.{x}" in d]
    if ecols:
        fig, axs = _grid(len(ecols))
        for a, o in zip(axs, ecols):
            a.plot(d[x] * fx, d[f"elasticity.{o}.{x}"], "o-", ms=3, color="tab:green")
            a.axhline(0, color="k", lw=0.5)
            a.set_xlabel(_label(x))
            a.set_title(f"elasticity d ln({o}) / d ln({x.split('.')[-1]})", fontsize=10)
        fig.tight_layout()
        figs.add(fig, f"1d_elasticity_{x.replace('.', '_')}", f"Elasticities of the outputs w.r.t. {x} (exact AD).")


def _fig_reference(figs, df, ref, outputs, labels):
    """Paper tables whose swept parameter is categorical (materials): the paper's values beside the model, row by row."""
    outs = [o for o in outputs if o in ref]
    if not outs:
        return
    fig, axs = _grid(len(outs))
    x = np.arange(len(labels))
    for a, o in zip(axs, outs):
        _, fo = _odisp(o)
        a.bar(x - 0.2, np.asarray(ref[o], float) * fo, 0.4, color="tab:orange", label="paper (ADAMS)")
        a.bar(x + 0.2, np.asarray(df[o], float)[: len(labels)] * fo, 0.4, color="tab:blue", label="model")
        a.set_xticks(x, labels, rotation=20, fontsize=8)
        a.set_title(_out_label(o), fontsize=10)
        a.legend(fontsize=7)
    fig.tight_layout()
    figs.add(fig, "paper_values", "The paper's ADAMS values beside the model's, row by row.")


# ------------------------------------------------------------------------------------------------ 2-D maps
def _fig_maps(figs, df, outputs, x, y):
    """Each output and its derivatives over the 2-D grid: slip region hatched, invalid grey, window-limited cells
    (R_max, d_max) hatched apart, the no-slip boundary labelled on every panel."""
    from matplotlib import colors
    from matplotlib.patches import Patch

    plt = mpl()
    _, fx = _pdisp(x)
    _, fy = _pdisp(y)

    def piv(col):
        return df.pivot_table(index=y, columns=x, values=col, aggfunc="first", dropna=False)

    status = df.pivot_table(index=y, columns=x, values="status", aggfunc="first")
    xs, ys = status.columns.to_numpy() * fx, status.index.to_numpy() * fy
    X, Y = np.meshgrid(xs, ys)
    slips = (status.values == "slips").astype(float)
    invalid = np.isin(status.values, ["invalid", "failed"]).astype(float)
    limited = piv("window_limited").values.astype(float) if "window_limited" in df else np.zeros_like(slips)
    margin = piv("slip_margin").values if "slip_margin" in df else None

    def overlay(a, o):
        handles = []
        if slips.any():
            a.contourf(X, Y, slips, levels=[0.5, 1.5], colors="none", hatches=["////"])
            a.contour(X, Y, slips, levels=[0.5], colors="k", linewidths=0.0)
            handles.append(
                Patch(facecolor="none", hatch="////", edgecolor="k", label="slips (rolling needs more friction)")
            )
        if invalid.any():
            a.contourf(X, Y, invalid, levels=[0.5, 1.5], colors=["0.6"])
            handles.append(Patch(facecolor="0.6", label="invalid / failed"))
        if o in WINDOW_OUTPUTS and limited.any():
            a.contourf(X, Y, limited, levels=[0.5, 1.5], colors="none", hatches=["..."])
            handles.append(Patch(facecolor="none", hatch="...", edgecolor="k", label="window < half turn (excluded)"))
        if margin is not None and np.nanmin(margin) < 0 < np.nanmax(margin):
            import matplotlib.patheffects as pe

            cs = a.contour(X, Y, margin, levels=[0.0], colors="k", linewidths=1.8)
            for c in getattr(cs, "collections", [cs]):
                c.set_path_effects([pe.Stroke(linewidth=4, foreground="white"), pe.Normal()])
            labels = a.clabel(cs, fmt={0.0: "no-slip boundary"}, fontsize=8, inline=True)
            for t in labels:
                t.set_bbox({"facecolor": "white", "edgecolor": "none", "alpha": 0.85, "pad": 1})
            handles.append(plt.Line2D([], [], color="k", lw=1.8, label="no-slip boundary (slip margin = 0)"))
        if handles:
            a.legend(handles=handles, fontsize=7, loc="upper right", framealpha=0.9)

    for o in outputs:
        _, fo = _odisp(o)
        grads = [c for c in (f"grad.{o}.{x}", f"grad.{o}.{y}") if c in df]
        fig, axs = _grid(1 + len(grads), ncol=3, h=3.9)
        vals = piv(o).values * fo
        shown = np.where((invalid > 0) | ((limited > 0) & (o in WINDOW_OUTPUTS)), np.nan, vals)
        shown = np.where(np.isfinite(shown), shown, np.nan)
        a = axs[0]
        im = a.pcolormesh(X, Y, np.ma.masked_invalid(shown), shading="auto", cmap="viridis")
        fig.colorbar(im, ax=a, label=_out_label(o))
        overlay(a, o)
        a.set_xlabel(_label(x))
        a.set_ylabel(_label(y))
        a.set_title(_out_label(o), fontsize=10)
        for a, g in zip(axs[1:], grads):
            wrt = g.split(".", 2)[2]
            uw, fw = _pdisp(wrt)
            uo, _ = _odisp(o)
            v = piv(g).values * fo / fw  # derivative in display units: (output unit) per (param unit)
            v = np.where((invalid > 0) | ((limited > 0) & (o in WINDOW_OUTPUTS)) | ~np.isfinite(v), np.nan, v)
            lim = float(np.nanmax(np.abs(v))) if np.isfinite(v).any() else 1.0
            lim = lim or 1.0
            small = float(np.nanpercentile(np.abs(v[np.isfinite(v)]), 10)) if np.isfinite(v).any() else lim
            linthresh = max(small, lim * 1e-4)
            norm = colors.SymLogNorm(linthresh=linthresh, vmin=-lim, vmax=lim, base=10)
            im = a.pcolormesh(X, Y, np.ma.masked_invalid(v), shading="auto", cmap="RdBu_r", norm=norm)
            fig.colorbar(im, ax=a, label=f"d {o} / d {wrt.split('.')[-1]} [{uo or '1'}/{uw or '1'}]")
            overlay(a, o)
            a.set_xlabel(_label(x))
            a.set_ylabel(_label(y))
            a.set_title(f"sensitivity of {o} to {wrt.split('.')[-1]}", fontsize=10)
        fig.tight_layout()
        figs.add(
            fig,
            f"map_{o}",
            f"Sensitivity map of {o}: its value and its exact derivatives (forward-mode AD, symmetric-log colour "
            f"scale) over the {x} x {y} grid. Hatched ////: the object slips there; grey: invalid combinations"
            + (
                "; dotted: the window ends before a half turn (values describe the window, not the path)"
                if o in WINDOW_OUTPUTS
                else ""
            )
            + "; black line: the no-slip boundary (slip margin = 0).",
        )


def _fig_scatter(figs, df, outputs, params):
    n = len(outputs) * len(params)
    fig, axs = _grid(n, ncol=min(3, len(params)) if len(params) > 1 else 3, h=3.0)
    k = 0
    ok = df["status"] == "ok" if "status" in df else np.ones(len(df), bool)
    for o in outputs:
        _, fo = _odisp(o)
        for p in params:
            _, fp = _pdisp(p)
            a = axs[k]
            k += 1
            a.plot(df.loc[ok, p] * fp, df.loc[ok, o] * fo, ".", ms=2, alpha=0.5, label="ok")
            if (~ok).any():
                a.plot(
                    df.loc[~ok, p] * fp,
                    df.loc[~ok, o] * fo,
                    ".",
                    ms=2,
                    alpha=0.5,
                    color="tab:red",
                    label="slips/invalid",
                )
            a.set_xlabel(_label(p), fontsize=8)
            a.set_ylabel(_out_label(o), fontsize=8)
    if axs:
        axs[0].legend(fontsize=7)
    fig.tight_layout()
    figs.add(
        fig, "scatter", "Every output against every swept parameter (one dot per combination; red: slips or invalid)."
    )


def _fig_tornado(figs, base, outputs):
    """One panel per output: the change of the output over each parameter's range (swept range, a typical range
    where the base is 0, else +/- 10 %), in the output's unit; every parameter listed."""
    outs = [o for o in outputs if o in set(base["output"])]
    if not outs:
        return
    n_par = base["parameter"].nunique()
    fig, axs = _grid(len(outs), ncol=3, h=0.32 * n_par + 1.8)
    for a, o in zip(axs, outs):
        unit, fo = _odisp(o)
        b = base[base["output"] == o].copy()
        b["effect"] = b["range_effect"].astype(float).fillna(0.0) * fo
        b = b.sort_values("effect", key=np.abs)
        labels = [p.split(".")[-1] for p in b["parameter"]]
        a.barh(labels, b["effect"], color=np.where(b["effect"] > 0, "tab:red", "tab:blue"))
        a.axvline(0, color="k", lw=0.6)
        a.set_title(f"{o}: change over each range", fontsize=10)
        a.tick_params(axis="y", labelsize=8)
        a.set_xlabel(f"change of {o} [{unit or '1'}]")
    fig.tight_layout()
    figs.add(
        fig,
        "tornado",
        "Tornado charts: the change of each output at the spec's base point when one parameter moves over its range "
        "(derivative x range: the swept range; for an unswept parameter +/- 10 % of its base, or a stated typical "
        "range where the base is 0, e.g. rolling resistance 0-0.005); longest bar = strongest driver.",
    )


def _fig_sobol(figs, sob, method):
    outs = list(dict.fromkeys(sob["output"]))
    fig, axs = _grid(len(outs), ncol=3, h=3.3)
    for a, o in zip(axs, outs):
        s = sob[sob["output"] == o]
        x = np.arange(len(s))
        if method == "sobol":
            a.bar(x - 0.2, s["S1"], 0.4, yerr=s["S1_conf"], capsize=3, label="first order S1")
            a.bar(x + 0.2, s["ST"], 0.4, yerr=s["ST_conf"], capsize=3, label="total ST")
            a.set_ylim(0, max(1.05, float(np.nanmax(s["ST"] + s["ST_conf"])) * 1.05))
        else:
            a.bar(x, s["mu_star"], 0.6, yerr=s["mu_star_conf"], capsize=3, label="mu*")
        a.set_xticks(x, [p.split(".")[-1] for p in s["parameter"]], rotation=20, fontsize=9)
        a.set_title(o, fontsize=11)
        a.legend(fontsize=8)
    fig.tight_layout()
    figs.add(
        fig,
        method,
        "Global sensitivity over the sweep's ranges: Sobol first-order (alone) and total (with interactions) "
        "indices with 95% bootstrap intervals (SALib)."
        if method == "sobol"
        else "Morris screening: mean absolute elementary effect mu* with its 95% interval (SALib).",
    )


def _fig_paths(figs, paths):
    plt = mpl()
    fig, a = plt.subplots(figsize=(8, 6.5))
    pcols = [c for c in paths.columns if c.startswith("param.")]
    for s, g in paths.groupby("sample"):
        parts = []
        for c in pcols:
            unit, f = _pdisp(c[6:])
            parts.append(f"{c[6:].split('.')[-1]} {float(g[c].iloc[0]) * f:.3g}{(' ' + unit) if unit else ''}")
        status = str(g["status"].iloc[0]) if "status" in g else ""
        label = ", ".join(parts) or f"sample {s}"
        label += f" ({status})" if status and status != "ok" else ""
        (line,) = a.plot(g["x_mm"], g["y_mm"], lw=1.5, label=label)
        R = float(g["R_mm"].iloc[0])
        if np.isfinite(R):
            phi = np.linspace(0, np.pi, 200)
            a.plot(-R + R * np.cos(phi), R * np.sin(phi), ls="--", lw=0.8, color=line.get_color())
    a.set_aspect("equal")
    a.invert_yaxis()
    a.set_xlabel("x [mm] (initial axle direction)")
    a.set_ylabel("y [mm] (down the slope)")
    a.legend(fontsize=8)
    a.set_title("Small wheel's path on the surface (dashed: eq. (7) circle)")
    figs.add(fig, "paths", "The path on the surface for a few combinations that roll (extremes of t_quarter, R_max).")


_CSS = """
body{font-family:system-ui,-apple-system,Segoe UI,Roboto,sans-serif;max-width:1200px;margin:2em auto;padding:0 1em;
color:#222;line-height:1.45}
h1{font-size:1.6em;border-bottom:2px solid #444}h2{font-size:1.25em;margin-top:2em;border-bottom:1px solid #bbb}
table{border-collapse:collapse;font-size:0.85em;margin:0.6em 0;max-width:100%}td,th{border:1px solid #ccc;
padding:2px 6px;text-align:right}th{background:#eee}figure{margin:1em 0}figcaption{font-size:0.9em;color:#444}
img{max-width:100%;height:auto}.note{color:#555;font-size:0.9em}.key{background:#f4f7ff;border-left:4px solid #36c;
padding:0.5em 1em}.warn{background:#fff6e5;border-left:4px solid #e90;padding:0.5em 1em}
.scroll{overflow-x:auto;max-width:100%}
"""


# ------------------------------------------------------------------------------------------------ findings
def _findings(df, base, sob, method, outputs) -> list[str]:
    """Plain-language statements, each computed from the results files."""
    out = []
    n = len(df)
    if "status" in df:
        counts = df["status"].value_counts()
        out.append(
            "Status of the combinations: "
            + ", ".join(f"{k} {v:,d} ({v / n * 100:.1f}%)" for k, v in counts.items())
            + "."
        )
    if "window_limited" in df:
        k = int(df["window_limited"].astype(bool).sum())
        if k:
            out.append(
                f"{k:,d} of {n:,d} rows do not cover a half turn within simulation.duration: their R_max and d_max "
                f"reach less than {100 * (1 - WINDOW_TOL):.0f}% of the half-turn deviation, so they describe the "
                "window, not the path. They are left out of the R_max/d_max maps (dotted) and statements."
            )
        else:
            out.append("Every row covers its first half turn within simulation.duration (R_max, d_max saturated).")
    if base is not None and len(base) and "range_effect" in base:
        for o in outputs:
            b = base[base["output"] == o].copy()
            if not len(b):
                continue
            unit, f = _odisp(o)
            b["abs"] = b["range_effect"].abs()
            top = b.sort_values("abs", ascending=False).head(3)
            parts = [
                f"{r.parameter} ({r.range_effect * f:+.3g} {unit or ''} over {r.range_source})".replace(" )", ")")
                for r in top.itertuples()
            ]
            out.append(f"At the base point, {o} is driven most by " + "; ".join(parts) + ".")
    if sob is not None and len(sob) and method == "sobol":
        for o in dict.fromkeys(sob["output"]):
            s = sob[sob["output"] == o].sort_values("ST", ascending=False)
            r = s.iloc[0]
            note = ""
            if o in WINDOW_OUTPUTS and "n_replaced" in s and int(s["n_replaced"].iloc[0]):
                note = (
                    f" ({int(s['n_replaced'].iloc[0]):,d} of {int(s['n_model_runs'].iloc[0]):,d} model runs were "
                    "window-limited, invalid or non-finite and were replaced by the mean of the others)"
                )
            out.append(
                f"Over the sweep's ranges, {r.parameter} explains {r.S1 * 100:.0f}% of the variance of {o} alone "
                f"({r.ST * 100:.0f}% with interactions){note}."
            )
    return out


# ------------------------------------------------------------------------------------------------ tables
def _table(rows, header) -> str:
    e = html.escape
    head = "".join(f"<th>{e(h)}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td>{c}</td>" for c in r) + "</tr>" for r in rows)
    return f"<div class='scroll'><table><tr style='background:#eee'>{head}</tr>{body}</table></div>"


def _settings_table(spec) -> str:

    e = html.escape
    inputs = resolved_inputs(spec.base)
    swept = {p.path: p for p in spec.parameters}
    rows = []
    for k, v in inputs.items():
        if k.startswith("twin.") and spec.model != "twin":
            continue
        unit, f = _pdisp(k)
        if k in swept:
            p = swept[k]
            if p.values is not None:
                val = "swept: " + ", ".join(fmt(x * f) if not isinstance(x, str) else e(x) for x in p.values)
            else:
                lo, hi = p.bounds()
                val = f"swept: {fmt(lo * f)} to {fmt(hi * f)}" + (f" ({p.num} points)" if p.num else "")
        else:
            val = fmt(v * f, 5)
        rows.append((f"<b style='float:left'>{e(k)}</b>", val, e(unit)))
    return _table(rows, ["parameter", "value", "unit"])


def _base_table(base) -> str:
    e = html.escape
    rows = []
    for r in base.itertuples():
        up, fp = _pdisp(r.parameter)
        uo, fo = _odisp(r.output)
        du = f"{uo or '1'}/{up or '1'}"
        rows.append(
            (
                e(r.output),
                e(r.parameter),
                fmt(r.value * fp),
                e(up),
                fmt(r.grad * fo / fp),
                e(du),
                fmt(r.elasticity, 3),
                f"{fmt(r.range_low * fp)} to {fmt(r.range_high * fp)} {e(up)}",
                f"{fmt(r.range_effect * fo, 3)} {e(uo)}",
            )
        )
    return _table(
        rows,
        ["output", "parameter", "base value", "unit", "derivative", "unit", "elasticity", "range", "change over range"],
    )


def _sobol_table(sob, method) -> str:
    keys = ("S1", "S1_conf", "ST", "ST_conf") if method == "sobol" else ("mu_star", "mu_star_conf", "sigma")
    rows = [
        (
            html.escape(r["output"]),
            html.escape(r["parameter"]),
            *(fmt(r[k], 3) for k in keys),
            str(int(r.get("n_replaced", 0))),
        )
        for _, r in sob.iterrows()
    ]
    return _table(rows, ["output", "parameter", *keys, "runs replaced"])


def _summary_table(df, spec) -> str:
    head = df.head(100)
    cols = [c for c in head.columns if not c.startswith(("grad.", "elasticity."))]
    header, conv = [], []
    for c in cols:
        if c in spec.parameter_columns and c != "object.material":
            unit, f = _pdisp(c)
            digits = 6
        elif c in SHOW:
            unit, f = _odisp(c)
            digits = 6
        else:
            unit, f, digits = "", 1.0, 6
        header.append(f"{c} [{unit}]" if unit else c)
        conv.append((c, f, digits))
    rows = []
    for _, r in head.iterrows():
        cells = []
        for c, f, digits in conv:
            v = r[c]
            if isinstance(v, (bool, np.bool_)):
                cells.append("yes" if v else "")
            elif isinstance(v, (int, float, np.integer, np.floating)) and c != "sample":
                cells.append(fmt(float(v) * f, digits))
            else:
                cells.append(html.escape(str(v)))
        rows.append(cells)
    return _table(rows, header)


# ------------------------------------------------------------------------------------------------ render
def render(results: str | Path, stem: str = "report"):
    """The report of a finished results folder: (HTML text, [(png file name, caption, PNG bytes), ...])."""
    results = Path(results)
    try:
        folder = read_folder(results)
    except ConfigError as e:
        raise ConfigError("report", str(results), f"is not a finished sweep folder ({e.rule})") from None
    man, df = folder["manifest"], folder["summary"]
    if is_tolerance_folder(man):  # pdm-sim tolerance: its own page (pdm.report.tolerance)
        from .tolerance import render_tolerance

        return render_tolerance(results, folder, stem)
    spec = spec_from_manifest(man, results)
    base = folder.get("base_sensitivity")
    ref = read_reference(folder["reference_file"]) if "reference_file" in folder else None  # SI, plain names
    method, sob = None, None
    for m in ("sobol", "morris"):
        if m in folder:
            method, sob = m, folder[m]
    paths = folder.get("paths")
    outputs = [o for o in SHOW if o in df and o not in ("R", "d_max_half_turn")]
    figs = _Figures(stem)
    xs = [p.path for p in spec.parameters if p.path in df and p.path != "object.material"]
    main_outputs = [o for o in ("t_quarter", "R_max", "d_max", "slip_margin") if o in df] or outputs
    if spec.method == "grid" and len(xs) == 1:
        _fig_1d(figs, df, main_outputs, xs[0], ref)
    elif spec.method == "grid" and len(xs) == 2:
        _fig_maps(figs, df, [o for o in ("t_quarter", "R_max", "slip_margin") if o in df] or outputs, *xs)
    elif xs:
        _fig_scatter(figs, df, main_outputs[:3], xs[:6])
    comparison_html, labels = "", None
    if ref is not None:
        try:
            t = compare_table(spec, ref, respec_from_manifest(man, results), [(man, df)], [], False, 0.02, 0.005)
            labels = list(t.wide.index)
            parts = [display_table(t).to_html(escape=True, na_rep=""), t.verdicts.to_html(escape=True)]
            parts += [f"<p class='note'>{html.escape(c)}</p>" for c in (t.checks + t.findings)]
            comparison_html = "".join(parts)
        except Exception as e:  # the comparison is a section, not the report: say why it is missing
            comparison_html = f"<p class='note'>Paper comparison unavailable: {html.escape(str(e))}</p>"
        if not xs and labels is not None:
            _fig_reference(figs, df, ref, main_outputs, labels)
    if base is not None and len(base):
        _fig_tornado(figs, base, [o for o in ("t_quarter", "R_max", "slip_margin") if o in set(base["output"])])
    if sob is not None and len(sob):
        _fig_sobol(figs, sob, method)
    if paths is not None and len(paths):
        _fig_paths(figs, paths)
    text = _html(man, spec, df, base, sob, method, figs, comparison_html, folder, results)
    return text, figs.items


def _html(man, spec, df, base, sob, method, figs, comparison_html, folder, results) -> str:
    e = html.escape
    n = len(df)
    findings = _findings(df, base, sob, method, [o for o in ("t_quarter", "R_max", "slip_margin") if o in df])
    parts = [
        "<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>",
        f"<meta name='generator' content='{GENERATOR}'>",
        "<meta name='viewport' content='width=device-width, initial-scale=1'>",
        f"<title>pdm-sim report: {e(spec.name)}</title><style>{_CSS}</style></head><body>",
        f"<h1>pdm-sim report: {e(spec.name)}</h1>",
        f"<p>{e(str(spec.doc.get('description', '')))}</p>",
        f"<p class='note'>model <b>{e(spec.model)}</b>, method {e(spec.method)}, {n:,d} combinations; "
        f"results folder <code>{e(str(results))}</code>; spec hash {e(str(man.get('spec_hash', ''))[:12])}; "
        f"pdm-sim {e(str(man.get('versions', {}).get('pdm-sim', '')))}</p>",
    ]
    if not folder.get("sensitivity_complete", True):
        parts.append(
            "<div class='warn'>The sensitivity stage of this folder did not finish: derivative-based "
            "figures may be missing (run <code>pdm-sim sensitivity SPEC --resume</code>).</div>"
        )
    parts += [
        "<div class='key'><b>What drives the motion</b><ul>"
        + "".join(f"<li>{e(f)}</li>" for f in findings)
        + "</ul></div>",
        "<h2>The object and the settings</h2>" + _settings_table(spec),
        "<h2>Figures</h2>",
    ]
    for fname, caption, data in figs.items:
        b64 = base64.b64encode(data).decode()
        parts.append(
            f"<figure><img alt='{e(caption)}' src='data:image/png;base64,{b64}'>"
            f"<figcaption>{e(caption)} (<code>{e(fname)}</code>)</figcaption></figure>"
        )
    if comparison_html:
        parts.append("<h2>Comparison with the paper</h2>" + comparison_html)
    if sob is not None:
        parts.append(f"<h2>Global indices ({e(method)})</h2>" + _sobol_table(sob, method))
    if base is not None and len(base):
        parts.append(
            "<h2>Local sensitivity at the base point</h2><p class='note'>Derivatives in the paper's units; "
            "the elasticity is blank where the base value is 0.</p>" + _base_table(base)
        )
    parts.append(
        f"<h2>Summary table</h2><p class='note'>First {min(n, 100):,d} of {n:,d} rows, in the paper's units (all of "
        f"them, SI, with the derivative columns, in <code>summary.csv</code> / <code>summary.parquet</code>).</p>"
        + _summary_table(df, spec)
    )
    parts.append("</body></html>")
    return "\n".join(parts)


def write_report(results: str | Path, out: str | Path | None = None, overwrite: bool = False) -> Path:
    """Write the HTML report of a results folder and its PNG figures beside it; returns the HTML path. An
    existing file of the same name that pdm-sim did not write is refused unless ``overwrite``."""
    results = Path(results)
    out = Path(out) if out else results / "report.html"
    if out.suffix.lower() not in (".html", ".htm"):
        raise ConfigError("--out", str(out), "must end with .html")
    if not out.resolve().parent.is_dir():
        raise ConfigError("--out", str(out), "folder does not exist")
    text, figures = render(results, out.stem)
    targets = [out, *(out.parent / f for f, _, _ in figures)]
    for t in targets:
        check_file_target(t, overwrite)
    for fname, _, data in figures:
        atomic_write(out.parent / fname, data, fsync=False)
    atomic_write(out, text)
    return out

"""The sweep report's figures other than the 2-D maps (:mod:`pdm.report.maps`): 1-D curves of a 1-D grid with
the paper's ADAMS values, the paper's values beside the model's for a categorical table, scatter plots of a
sampled sweep, tornado charts of the base point's end-point changes, the global indices (Sobol / Morris) and a
few paths on the surface. Each ``fig_*`` adds its figure(s) to a :class:`pdm.report.page.Figures`; SI in,
the paper's units on the axes (:mod:`pdm.report.formatting`)."""

from __future__ import annotations

import textwrap

import numpy as np

from ..analysis.sensitivity import MAX_IMPUTED_FRACTION, WINDOW_OUTPUTS
from .figures import mpl
from .formatting import fmt, output_display, output_label, param_display, param_label
from .page import grid
from .products import has_ends, imputed, note, range_text, sobol_reported

__all__ = ["VISIBLE_FRACTION", "fig_1d", "fig_paths", "fig_reference", "fig_scatter", "fig_sobol", "fig_tornado"]

VISIBLE_FRACTION = 0.02  # a path shorter than this fraction of the longest one would be a dot: not drawn


# ------------------------------------------------------------------------------------------------ 1-D sweeps
def fig_1d(figs, df, outputs, x, ref=None):
    """Each output against the one swept parameter ``x`` (slipping / invalid rows crossed, window-limited rows
    boxed, the paper's ADAMS values ``ref`` as diamonds), then the elasticities where the folder has them."""
    _, fx = param_display(x)
    d = df.sort_values(x)
    ok = d["status"] == "ok" if "status" in d else np.ones(len(d), bool)
    fig, axs = grid(len(outputs))
    for a, o in zip(axs, outputs):
        _, fo = output_display(o)
        a.plot(d[x] * fx, d[o] * fo, "o-", ms=3, color="tab:blue", label="model")
        if (~ok).any():
            s = d[~ok]
            a.plot(s[x] * fx, s[o] * fo, "x", color="tab:red", ms=7, label="slips / invalid")
        if "window_limited" in d and o in WINDOW_OUTPUTS and d["window_limited"].any():
            w = d[d["window_limited"].astype(bool)]
            a.plot(w[x] * fx, w[o] * fo, "s", mfc="none", color="k", ms=8, label="window too short")
        if ref is not None and o in ref and x in ref:
            a.plot(ref[x] * fx, ref[o] * fo, "D", color="tab:orange", ms=6, label="paper (ADAMS)")
        a.set_xlabel(param_label(x))
        a.set_title(output_label(o), fontsize=10)
        a.legend(fontsize=7)
    fig.tight_layout()
    figs.add(
        fig,
        f"1d_{x.replace('.', '_')}",
        f"Each output against {x}" + ("; orange diamonds: the paper's ADAMS values." if ref is not None else "."),
    )
    ecols = [o for o in outputs if f"elasticity.{o}.{x}" in d]
    if ecols:
        fig, axs = grid(len(ecols))
        for a, o in zip(axs, ecols):
            a.plot(d[x] * fx, d[f"elasticity.{o}.{x}"], "o-", ms=3, color="tab:green")
            a.axhline(0, color="k", lw=0.5)
            a.set_xlabel(param_label(x))
            a.set_title(f"elasticity d ln({o}) / d ln({x.split('.')[-1]})", fontsize=10)
        fig.tight_layout()
        figs.add(fig, f"1d_elasticity_{x.replace('.', '_')}", f"Elasticities of the outputs w.r.t. {x} (exact AD).")


def fig_reference(figs, df, ref, outputs, labels):
    """Paper tables whose swept parameter is categorical (materials): the paper's values beside the model, row by row."""
    outs = [o for o in outputs if o in ref]
    if not outs:
        return
    fig, axs = grid(len(outs))
    x = np.arange(len(labels))
    for a, o in zip(axs, outs):
        _, fo = output_display(o)
        a.bar(x - 0.2, np.asarray(ref[o], float) * fo, 0.4, color="tab:orange", label="paper (ADAMS)")
        a.bar(x + 0.2, np.asarray(df[o], float)[: len(labels)] * fo, 0.4, color="tab:blue", label="model")
        a.set_xticks(x, labels, rotation=20, fontsize=8)
        a.set_title(output_label(o), fontsize=10)
        a.legend(fontsize=7)
    fig.tight_layout()
    figs.add(fig, "paper_values", "The paper's ADAMS values beside the model's, row by row.")


def fig_scatter(figs, df, outputs, params):
    """Every output against every swept parameter of a sampled (not grid) sweep, one dot per combination."""
    n = len(outputs) * len(params)
    fig, axs = grid(n, ncol=min(3, len(params)) if len(params) > 1 else 3, h=3.0)
    k = 0
    ok = df["status"] == "ok" if "status" in df else np.ones(len(df), bool)
    for o in outputs:
        _, fo = output_display(o)
        for p in params:
            _, fp = param_display(p)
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
            a.set_xlabel(param_label(p), fontsize=8)
            a.set_ylabel(output_label(o), fontsize=8)
    if axs:
        axs[0].legend(fontsize=7)
    fig.tight_layout()
    figs.add(
        fig, "scatter", "Every output against every swept parameter (one dot per combination; red: slips or invalid)."
    )


# ------------------------------------------------------------------------------------------------ tornado
_TORNADO_CAPTION = (
    "Tornado charts: each output evaluated at the spec's base point with one parameter moved to the low (blue) "
    "and the high (red) end of its range, minus the base value (actual evaluations, not derivative x range). "
    "The ranges are comparable: +/- 10 % of every parameter's base, swept or not (a swept parameter's change "
    "over its whole swept range is in the findings and the base-point table); a parameter whose base is 0 "
    "(rolling resistance, axle mass) has no relative range and moves over the stated typical range printed "
    "beside it. Hatched bars: the change is the window's, not the path's (an end of the range is window-limited, "
    "or the window ends inside the half turn by a tenth of the change or more). Longest bar = strongest driver; each bar's range is printed beside its name."
)


def _tornado_panel(a, base, o: str) -> None:
    """One output's bars: the change from the base at each end of every parameter's comparable range (display
    units), the largest on top; parameters without effect named under the axis."""
    from matplotlib.patches import Patch

    unit, fo = output_display(o)
    b = base[base["output"] == o].copy()
    lo = (b["y_low"].astype(float) - b["y_base"].astype(float)) * fo
    hi = (b["y_high"].astype(float) - b["y_base"].astype(float)) * fo
    b["lo"], b["hi"] = lo.fillna(0.0), hi.fillna(0.0)
    b["size"] = (b["hi"] - b["lo"]).abs()
    scale = float(b["size"].max()) or 1.0
    none = b[b["size"] <= 1e-9 * scale]
    b = b[b["size"] > 1e-9 * scale].sort_values("size")
    labels = [f"{r.parameter.split('.')[-1]} {range_text(r)}" for r in b.itertuples()]
    y = np.arange(len(b))
    limited = np.array([bool(note(v)) for v in b["range_note"]]) if "range_note" in b else np.zeros(len(b), bool)
    hatch = ["//" if w else "" for w in limited]
    a.barh(y, b["lo"], color="tab:blue", hatch=hatch, edgecolor="k", lw=0.3, label="at the low end")
    a.barh(y, b["hi"], color="tab:red", hatch=hatch, edgecolor="k", lw=0.3, label="at the high end")
    a.set_yticks(y, labels)
    a.axvline(0, color="k", lw=0.6)
    y0 = float(base.loc[base["output"] == o, "y_base"].iloc[0]) * fo
    a.set_title(f"{o} (base {fmt(y0, 4)} {unit}".strip() + ")", fontsize=10)
    a.tick_params(axis="y", labelsize=8)
    xlabel = f"change from the base [{unit or '1'}]"
    if len(none):  # listed, not drawn as empty bars
        names = ", ".join(p.split(".")[-1] for p in none["parameter"])
        xlabel += "\n" + "\n".join(textwrap.wrap(f"no effect: {names}", 36))
    a.set_xlabel(xlabel, fontsize=9)
    handles = [Patch(color="tab:blue", label="at the low end"), Patch(color="tab:red", label="at the high end")]
    if limited.any():
        handles.append(Patch(facecolor="white", edgecolor="k", hatch="//", label="the window's change"))
    a.legend(handles=handles, fontsize=7, loc="lower right")


def fig_tornado(figs, base, outputs):
    """One panel per output: the output at the low and the high end of each parameter's comparable range
    (+/- 10 % of its base, or a stated typical range where the base is 0), relative to the base value -- actual
    end-point evaluations, not derivative x range; each bar labelled with its range. Parameters that do not
    change the output are listed under the panel instead of drawn as empty bars."""
    outs = [o for o in outputs if o in set(base["output"])]
    if not outs or not has_ends(base):
        return
    n_par = base["parameter"].nunique()
    fig, axs = grid(len(outs), ncol=3, h=0.34 * n_par + 2.2)
    for a, o in zip(axs, outs):
        _tornado_panel(a, base, o)
    fig.tight_layout()
    figs.add(fig, "tornado", _TORNADO_CAPTION)


# ------------------------------------------------------------------------------------------------ indices
def fig_sobol(figs, sob, method):
    """The global indices of each reported output (Sobol S1 and ST, or Morris mu*) with their 95 % intervals;
    outputs imputed beyond MAX_IMPUTED_FRACTION are named in the caption, not drawn."""
    sob, over = sobol_reported(sob)
    outs = list(dict.fromkeys(sob["output"]))
    if not outs:
        return
    frac = imputed(sob)
    fig, axs = grid(len(outs), ncol=3, h=3.3)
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
        a.set_title(f"{o} (imputed {frac[o] * 100:.1f} %)", fontsize=11)
        a.legend(fontsize=8)
    fig.tight_layout()
    left_out = (
        f" Not drawn: {', '.join(over)}, whose design points were more than {MAX_IMPUTED_FRACTION * 100:g} % "
        "imputed (see the findings)."
        if over
        else ""
    )
    figs.add(
        fig,
        method,
        (
            "Global sensitivity over the sweep's ranges: Sobol first-order (alone) and total (with interactions) "
            "indices with 95% bootstrap intervals (SALib); each title gives the fraction of design points replaced "
            "by the mean (imputed)."
            if method == "sobol"
            else "Morris screening: mean absolute elementary effect mu* with its 95% interval (SALib); each title "
            "gives the fraction of design points replaced by the mean (imputed)."
        )
        + left_out,
    )


# ------------------------------------------------------------------------------------------------ paths
def _path_label(g, pcols, s) -> str:
    """'r_small 30 mm, slope 2.7 deg (slips)': a path's legend entry, its parameters in display units."""
    parts = []
    for c in pcols:
        unit, f = param_display(c[6:])
        parts.append(f"{c[6:].split('.')[-1]} {fmt(float(g[c].iloc[0]) * f, 3)}{(' ' + unit) if unit else ''}")
    status = str(g["status"].iloc[0]) if "status" in g else ""
    label = ", ".join(parts) or f"sample {s}"
    return label + (f" ({status})" if status and status != "ok" else "")


def fig_paths(figs, paths):
    """The small wheel's path on the surface of a few samples (``paths.parquet``: columns ``x_mm``, ``y_mm``,
    ``R_mm`` -- already mm -- and ``param.<path>`` SI), each with its eq. (7) circle; paths too short to see are
    named in the caption instead."""
    plt = mpl()
    fig, a = plt.subplots(figsize=(12, 6.5))
    pcols = [c for c in paths.columns if c.startswith("param.")]
    groups = list(paths.groupby("sample"))
    extent = {s: float(np.nanmax(np.hypot(g["x_mm"], g["y_mm"]))) for s, g in groups}
    longest = max(extent.values(), default=0.0)
    hidden = []
    # Paths of one radius lie on top of each other: each is drawn wider than the next (and earlier, below it), so
    # that every path listed in the legend shows as a coloured band.
    widths = iter(np.linspace(1.6 + 2.2 * (len(groups) - 1), 1.6, len(groups)))
    for s, g in groups:
        label = _path_label(g, pcols, s)
        lw = next(widths)
        if not extent[s] > VISIBLE_FRACTION * longest:
            hidden.append(f"{label}: moves {fmt(extent[s], 3)} mm")
            continue
        (line,) = a.plot(g["x_mm"], g["y_mm"], lw=lw, label=label, solid_capstyle="butt")
        a.plot(g["x_mm"].iloc[-1], g["y_mm"].iloc[-1], "o", ms=5, color=line.get_color())
        R = float(g["R_mm"].iloc[0])
        if np.isfinite(R):
            phi = np.linspace(0, np.pi, 200)
            a.plot(-R + R * np.cos(phi), R * np.sin(phi), ls="--", lw=0.8, color=line.get_color())
    a.set_aspect("equal")
    a.invert_yaxis()
    a.set_xlabel("x [mm] (initial axle direction)")
    a.set_ylabel("y [mm] (down the slope)")
    a.legend(fontsize=8, loc="best")
    a.set_title("Small wheel's path on the surface (dashed: eq. (7) circle; dot: end of the window)")
    fig.tight_layout()
    figs.add(
        fig,
        "paths",
        "The path on the surface for a few combinations that roll and cover a half turn (extremes of t_quarter, "
        "R_max)." + (f" Not drawn (too short to see at this scale): {'; '.join(hidden)}." if hidden else ""),
    )

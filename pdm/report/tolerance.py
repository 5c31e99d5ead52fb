"""The report of a tolerance folder (``pdm-sim report DIR`` on the output of ``pdm-sim tolerance``).

Reads only the folder (:func:`pdm.io.tolerance.read_tolerance_folder`, the summary, the spec rebuilt from the
manifest) and shows, in the paper's units (mm, deg, s):

* the yield of the requirements with its 95 % interval, and how many samples were invalid or slip;
* the path band: the small wheel's path about the nominal P with the p5-p95 and min-max envelopes, and the same
  envelopes as the deviation from the nominal distance (the band is a few mm on a ~900 mm circle, invisible at
  full scale), and R(t), the distance from the nominal P over time, with its bands;
* a histogram of each main metric with the requirement's limits and the linearised normal density;
* the ranking: each tolerance's share of each metric's variance (linearised and Sobol' total), and the yield each
  halved tolerance would buy.
"""

from __future__ import annotations

import html
import math
from pathlib import Path

import numpy as np

from ..analysis.tolerance import APPARENT
from ..core.units import display
from ..io.store import SweepFolder
from ..io.tolerance import read_tolerance_folder, tolerance_spec_from_manifest
from .figures import mpl
from .formatting import fmt, output_display, param_display
from .page import Figures, figures_html, grid, page_head, table
from .tables import settings_table

__all__ = ["bands_figure", "render_tolerance"]

MAIN = ("R_max", "d_rel", "t_quarter", "slip_margin")
#: Rows of the statistics shown with the main metrics in the key findings.
KEY_ROWS = (*MAIN, APPARENT)


def _olabel(o: str) -> str:
    unit, _ = output_display(o)
    return f"{o} [{unit}]" if unit else o


def bands_figure(bands, paths, R: float, title: str = "", axes=None):
    """Three panels (path about P, its radial band, R(t) band) of one tolerance folder's bands; returns the
    figure (or draws into ``axes``, three matplotlib axes). SI in, mm/s on the axes."""
    plt = mpl()
    if axes is None:
        fig, axes = plt.subplots(1, 3, figsize=(12, 3.8))
        fig.subplots_adjust(wspace=0.38)
    else:
        fig = None
    ba = bands[bands["kind"] == "angle"]
    bt = bands[bands["kind"] == "time"]
    a = axes[0]
    for _, g in paths[paths["sample"] >= 0].groupby("sample"):
        a.plot(display(g["x"], "length"), display(g["y"], "length"), color="0.75", lw=0.5)
    nom = paths[paths["sample"] < 0]
    a.plot(display(nom["x"], "length"), display(nom["y"], "length"), color="k", lw=1.4, label="nominal")
    phi = ba["x"].to_numpy()
    for lo, hi, c, lab in (("min", "max", "#9ecae1", "min-max"), ("p5", "p95", "#3182bd", "p5-p95")):
        rl, rh = ba[lo].to_numpy(), ba[hi].to_numpy()
        xs = display(np.r_[-R + rl * np.cos(phi), (-R + rh * np.cos(phi))[::-1]], "length")
        ys = display(np.r_[rl * np.sin(phi), (rh * np.sin(phi))[::-1]], "length")
        a.fill(xs, ys, color=c, alpha=0.6, lw=0, label=lab)
    a.plot([display(-R, "length")], [0], "k+", ms=8)
    a.set_aspect("equal", adjustable="datalim")
    a.set_xlabel("x [mm] (along the initial axle)")
    a.set_ylabel("y [mm] (down the slope)")
    a.legend(fontsize=7, loc="best")
    a.set_title(f"{title}path band (+: nominal P)".strip(), fontsize=9)
    a = axes[1]
    deg = display(phi, "angle")
    nomr = ba["nominal"].to_numpy()
    a.fill_between(
        deg, display(ba["min"] - nomr, "length"), display(ba["max"] - nomr, "length"), color="#9ecae1", label="min-max"
    )
    a.fill_between(
        deg, display(ba["p5"] - nomr, "length"), display(ba["p95"] - nomr, "length"), color="#3182bd", label="p5-p95"
    )
    a.plot(deg, display(ba["p50"] - nomr, "length"), color="#08306b", lw=1, ls="--", label="median")
    a.axhline(0, color="k", lw=1)
    a.set_xlabel("angle about the nominal P [deg]")
    a.set_ylabel("distance from P - nominal [mm]")
    a.legend(fontsize=7)
    a.set_title(f"{title}band across the path".strip(), fontsize=9)
    a = axes[2]
    t = bt["x"].to_numpy()
    a.fill_between(t, display(bt["min"], "length"), display(bt["max"], "length"), color="#fdae6b", label="min-max")
    a.fill_between(t, display(bt["p5"], "length"), display(bt["p95"], "length"), color="#e6550d", label="p5-p95")
    a.plot(t, display(bt["nominal"], "length"), color="k", lw=1.2, label="nominal")
    a.set_xlabel("t [s]")
    a.set_ylabel("R(t): distance from nominal P [mm]")
    a.legend(fontsize=7)
    a.set_title(f"{title}R(t) band".strip(), fontsize=9)
    return fig


def _fig_hist(figs, df, stats, reqs, n_mc):
    outs = [o for o in MAIN if o in set(stats["output"])]
    if not outs:
        return
    fig, axs = grid(len(outs), ncol=min(4, len(outs)), h=3.0)
    st = stats.set_index("output")
    mc = df.iloc[:n_mc]
    usable = mc["status"].isin(["ok", "slips"]).to_numpy()
    for a, o in zip(axs, outs):
        f = output_display(o)[1]
        y = mc[o].to_numpy(dtype=float)[usable]
        y = y[np.isfinite(y)] * f
        a.hist(y, bins=60, density=True, color="#6baed6", edgecolor="none", label="Monte Carlo")
        mu, sd = st.loc[o, "nominal"] * f, st.loc[o, "std_lin"] * f
        if np.isfinite(sd) and sd > 0:
            xs = np.linspace(y.min(), y.max(), 200) if y.size else np.linspace(mu - 4 * sd, mu + 4 * sd, 200)
            a.plot(
                xs,
                np.exp(-0.5 * ((xs - mu) / sd) ** 2) / (sd * math.sqrt(2 * math.pi)),
                "k--",
                lw=1,
                label="linearised",
            )
        if y.size:
            pad = 0.15 * max(float(np.ptp(y)), 1e-12)
            a.set_xlim(y.min() - pad, y.max() + pad)
        title = []
        for r in reqs:
            if r.metric == o:
                title.append(r.text)
                for v in (r.low, r.high):
                    if np.isfinite(v):
                        a.axvline(v * f, color="#d62728", lw=1.2)
        a.set_title("requirement " + ", ".join(title) if title else "no requirement", fontsize=8)
        a.set_xlabel(_olabel(o))
        a.set_yticks([])
        a.legend(fontsize=7)
    fig.tight_layout()  # the page's figures keep one width (no tight bounding box): make room for the labels here
    figs.add(
        fig,
        "histograms",
        "Each metric over the Monte Carlo samples (bars), the linearised normal (dashed) and "
        "the requirement's limits (red).",
    )


def _fig_ranking(figs, shares, halving):
    outs = [o for o in MAIN if o in set(shares["output"])]
    n = len(outs) + (1 if len(halving) else 0)
    if not n:
        return
    fig, axs = grid(n, ncol=min(3, n), h=3.0)
    fig.subplots_adjust(hspace=0.45, wspace=0.35)  # room for the parameter names and the titles
    for a, o in zip(axs, outs):
        s = shares[shares["output"] == o].sort_values("share_lin")
        yy = np.arange(len(s))
        a.barh(yy - 0.2, s["share_lin"], height=0.4, color="#3182bd", label="linearised")
        a.barh(yy + 0.2, s["sobol_total"], height=0.4, color="#e6550d", label="Sobol' total")
        a.set_yticks(yy, [q.split(".")[-1] for q in s["parameter"]], fontsize=8)
        a.set_xlim(0, 1.05)
        a.set_title(f"share of var({o})", fontsize=9)
        a.legend(fontsize=7, loc="lower right")
    if len(halving):
        a = axs[-1]
        h = halving.sort_values("gain")
        yy = np.arange(len(h))
        a.barh(yy, h["gain"], xerr=1.96 * h["gain_se"], color="#31a354")
        a.set_yticks(yy, [q.split(".")[-1] for q in h["parameter"]], fontsize=8)
        a.set_title("yield gained by halving one tolerance", fontsize=9)
        a.axvline(0, color="k", lw=0.8)
    figs.add(
        fig,
        "ranking",
        "Which tolerance matters: its share of each metric's variance (linearised J Sigma J^T "
        "and SALib's Sobol' total index), and the yield bought by halving it (common random numbers, 95 % bars).",
    )


def _stats_table(stats) -> str:
    rows = []
    for r in stats.to_dict(orient="records"):
        unit, f = output_display(r["output"])
        rows.append(
            [
                f"<b style='float:left'>{html.escape(r['output'])}</b>",
                *(fmt(r[k] * f, 6) for k in ("nominal", "mean", "std", "std_lin", "p5", "p50", "p95", "min", "max")),
                html.escape(unit),
                html.escape(str(r.get("flag") or "") if isinstance(r.get("flag"), str) else ""),
            ]
        )
    head = [
        "metric",
        "nominal",
        "mean",
        "std (MC)",
        "std (linearised)",
        "p5",
        "p50",
        "p95",
        "min",
        "max",
        "unit",
        "flag",
    ]
    return table(rows, head)


def _yield_table(y) -> str:
    rows = [
        [
            html.escape(str(r["requirement"])),
            fmt(r["yield"], 5),
            f"{fmt(r['low'], 5)} - {fmt(r['high'], 5)}",
            f"{int(r['k']):,d}",
            f"{int(r['n']):,d}",
        ]
        for r in y.to_dict(orient="records")
    ]
    return table(rows, ["requirement", "yield", "95 % interval (Wilson)", "meet it", "samples"])


def _tol_table(tspec) -> str:
    rows = []
    for t in tspec.tolerances:
        unit, f = param_display(t.path)
        rows.append(
            [
                f"<b style='float:left'>{html.escape(t.path)}</b>",
                fmt(t.nominal * f, 6),
                html.escape(t.text),
                fmt(t.std * f, 4),
                html.escape(unit),
            ]
        )
    return table(rows, ["parameter", "nominal", "tolerance", "std", "unit"])


def _shares_table(shares) -> str:
    rows = []
    for r in shares.sort_values(["output", "rank"]).to_dict(orient="records"):
        rows.append(
            [
                html.escape(r["output"]),
                html.escape(r["parameter"]),
                str(r["rank"]),
                fmt(r["share_lin"], 3),
                fmt(r["sobol_total"], 3),
                fmt(r["sobol_total_conf"], 2),
            ]
        )
    return table(rows, ["metric", "tolerance", "rank", "share (linearised)", "Sobol' total", "+-"])


def render_tolerance(results: str | Path, folder: SweepFolder, stem: str = "report"):
    """(HTML text, [(png name, caption, bytes)]) of a finished tolerance folder (``folder`` from
    :func:`pdm.io.store.read_folder`)."""
    results = Path(results)
    man = folder.manifest
    tspec = tolerance_spec_from_manifest(man, results)
    prod = read_tolerance_folder(results)
    figs = _tolerance_figures(folder.summary, prod, tspec, stem)
    e = html.escape
    parts = [
        *page_head(f"pdm-sim tolerance report: {tspec.sweep.name}"),
        f"<p>{e(str(tspec.sweep.doc.get('description', '')))}</p>",
        f"<p class='note'>model <b>{e(tspec.sweep.model)}</b>, {tspec.n_samples:,d} scrambled Sobol' samples (seed "
        f"{tspec.sweep.seed}); results folder <code>{e(str(results))}</code>; spec hash "
        f"{e(str(man.get('spec_hash', ''))[:12])}</p>",
        "<div class='key'><b>The band the real objects fall in</b><ul>"
        + "".join(f"<li>{k}</li>" for k in _key_findings(prod))
        + "</ul></div>",
        "<h2>Tolerances</h2>" + _tol_table(tspec),
        "<h2>Yield</h2>" + _yield_table(prod.yields),
        "<h2>Figures</h2>",
        *figures_html(figs.items),
        "<h2>Metrics: Monte Carlo beside the delta method</h2><p class='note'>Flagged where the linearised std differs "
        "from the Monte Carlo one by more than 5 %, the mean moved by more than 0.25 std, or samples slip.</p>"
        + _stats_table(prod.stats),
        "<h2>Which tolerance matters</h2>" + _shares_table(prod.shares),
        "<h2>The nominal object</h2>" + settings_table(tspec.sweep),
        "</body></html>",
    ]
    return "\n".join(parts), figs.items


def _tolerance_figures(df, prod, tspec, stem: str) -> Figures:
    """The bands, the histograms and the ranking of a tolerance folder (``prod`` from
    :func:`pdm.io.tolerance.read_tolerance_folder`, ``df`` its summary)."""
    figs = Figures(stem)
    if len(prod.bands):
        fig = bands_figure(prod.bands, prod.paths, float(prod.info.R_nominal))
        fig.tight_layout()
        figs.add(
            fig,
            "bands",
            f"Path and R(t) bands of {tspec.n_paths} samples about the nominal path "
            "(p5-p95 dark, min-max light; the grey lines are 64 of the sampled paths).",
        )
    _fig_hist(figs, df, prod.stats, tspec.requirements, tspec.n_samples)
    _fig_ranking(figs, prod.shares, prod.halving)
    return figs


def _key_findings(prod) -> list[str]:
    """The key findings (HTML): the yield with its interval, the sample counts, the best halving, and the band
    of each main metric (p5-p95, Monte Carlo and linearised std) in the paper's units."""
    e = html.escape
    info = prod.info
    c = info.counts
    y0 = prod.yields.iloc[0]
    key = [
        f"Yield ({e(str(y0['requirement']))}): <b>{fmt(y0['yield'], 4)}</b>, 95 % interval {fmt(y0['low'], 4)} - "
        f"{fmt(y0['high'], 4)} over {int(y0['n']):,d} Monte Carlo samples.",
        f"Samples: {c['ok']:,d} ok, {c['slips']:,d} slip, {c['invalid']:,d} invalid, {c['failed']:,d} failed "
        "(slipping and invalid samples fail the yield; they are counted, not dropped).",
    ]
    if info.best_halving is not None:
        b = info.best_halving
        key.append(f"Halving the tolerance of <b>{e(b.parameter)}</b> buys the most yield: {b.gain:+.4f}.")
    for r in prod.stats.to_dict(orient="records"):
        if r["output"] in KEY_ROWS:
            unit, f = output_display(r["output"])
            key.append(
                f"{e(r['output'])}: p5-p95 {fmt(r['p5'] * f, 5)} - {fmt(r['p95'] * f, 5)} {e(unit)} "
                f"(std {fmt(r['std'] * f, 3)} Monte Carlo, {fmt(r['std_lin'] * f, 3)} linearised)"
                + (f" -- {e(r['flag'])}" if isinstance(r.get("flag"), str) and r["flag"] else "")
            )
    return key


def robust_figure(rep) -> bytes:
    """PNG: the nominal and the robust design's bands, one row each (a :class:`pdm.runner.RobustReport`)."""
    from .figures import png_bytes

    plt = mpl()
    fig, axs = plt.subplots(2, 3, figsize=(12, 7.4))
    fig.subplots_adjust(wspace=0.38, hspace=0.45)
    for row, (name, b, p, R, y) in enumerate(
        (
            ("nominal", rep.bands_nominal, rep.paths_nominal, rep.R_nominal, rep.yield_nominal),
            ("robust", rep.bands_robust, rep.paths_robust, rep.R_robust, rep.yield_robust),
        )
    ):
        bands_figure(b, p, R, title=f"{name} (yield {y[2]:.3f}): ", axes=axs[row])
    for j in (1, 2):  # one scale per column: the bands compare at a glance
        lo = min(axs[0, j].get_ylim()[0], axs[1, j].get_ylim()[0])
        hi = max(axs[0, j].get_ylim()[1], axs[1, j].get_ylim()[1])
        for row in (0, 1):
            axs[row, j].set_ylim(lo, hi)
    return png_bytes(fig, dpi=100)

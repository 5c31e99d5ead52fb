"""A fit's report: the markdown summary, its figures (data vs model, residuals against time, convergence) and the
terminal summary; everything returned as text or bytes (the CLI writes the files)."""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ..core.data import MEASURABLE
from ..core.params import field_info
from ..core.units import display, display_unit, format_quantity
from .figures import mpl, png_bytes
from .fit_text import human_lines, report_lines
from .overlay import with_fit_overlays

__all__ = ["figures", "fmt", "print_human", "render", "report_markdown"]

MM = display_unit("length")[0]
DEG = display_unit("angle")[0]


# ------------------------------------------------------------------------------------------- report & plots
def fmt(name: str, dim: str, v: float, digits: int = 6) -> str:
    if v is None or not math.isfinite(v):
        return "n/a"
    if dim == "time" and abs(v) < 1:  # short times (a release offset) in ms, where DISPLAY shows s
        return f"{v * 1e3:.{digits}g} ms"
    return format_quantity(v, dim, digits)


def render(result) -> dict[str, bytes | str]:
    """Every file of a fit's output folder by name: result.json, report.md, fit_<label>.png (data vs fitted),
    residuals_<label>.png and convergence.png (the caller writes them: :func:`pdm.io.outputs.write_folder`)."""
    files: dict[str, bytes | str] = {"result.json": json.dumps(result.to_json(), indent=2, allow_nan=False) + "\n"}
    figs = with_fit_overlays(result, figures(result))  # a tracked clip with the fitted path (issue 18)
    files.update(figs)
    files["report.md"] = report_markdown(result, list(figs))
    return files


def _tracking_flags(result) -> list[str]:
    """The tracker's flags of each tracked dataset (its CSV's ``# flag:`` lines, pdm.vision.checks): what the
    clip and rig disagreed on within the tracking's accuracy, stated beside the fit that used them."""
    from ..io.tracking import tracked_flags

    out = []
    problem = getattr(result, "problem", None)
    for d in getattr(problem, "datasets", None) or []:
        src = getattr(getattr(d, "data", None), "source", None)
        if getattr(d, "kind", None) == "trajectory" and src:
            out += [f"- tracking flag ({Path(str(src)).name}): {f}" for f in tracked_flags(src)]
    return ["**The tracker's flags** (within its 1 mm accuracy; docs/tracking.md):", "", *out, ""] if out else []


def report_markdown(result, images: Sequence[str] = ()) -> str:
    """A short human report (markdown)."""
    lines = [
        f"# Fit report ({result.model} model)",
        "",
        f"**{result.message}** after {result.iterations} L-BFGS "
        f"iterations; cost 0.5 RSS = {result.cost:.6g} with {result.m} residuals and {result.n} free parameters "
        f"(s^2 = RSS/(m-n) = {result.s2:.4g}; covariance: {result.covariance_mode}).",
        "",
    ]
    lines += _tracking_flags(result)
    lines += report_lines(result.uncertainty, result.names, result.dims, fmt)
    lines += ["| parameter | initial | fitted | std. error | 95% interval |", "|---|---|---|---|---|"]
    for k, dim in zip(result.names, result.dims):
        lo, hi = result.ci95[k]
        lines.append(
            f"| `{k}` | {fmt(k, dim, result.initial[k])} | {fmt(k, dim, result.values[k], 7)} | "
            f"{fmt(k, dim, result.stderr[k], 3)} | [{fmt(k, dim, lo)}, {fmt(k, dim, hi)}] |"
        )
    lines += [
        "",
        "Correlation matrix:",
        "",
        "| | " + " | ".join(f"`{n}`" for n in result.names) + " |",
        "|---" * (result.n + 1) + "|",
    ]
    for k, row in zip(result.names, result.correlation):
        lines.append(f"| `{k}` | " + " | ".join(f"{v:+.3f}" for v in row) + " |")
    lines += ["", "Residuals:", ""]
    for label, st in result.residual_stats.items():
        parts = [f"{st['n']} residuals, rms {st['rms_sigma']:.3g} sigma"]
        if "position_rms" in st:
            parts.append(
                f"position rms {display(st['position_rms'], 'length'):.3g} {MM} "
                f"(max {display(st['position_max'], 'length'):.3g} {MM})"
            )
            if "heading_rms" in st:
                parts.append(f"heading rms {display(st['heading_rms'], 'angle'):.3g} {DEG}")
        for mname in MEASURABLE:
            if mname in st:
                parts.append(f"{mname}: rms {_si_display(mname, st[mname]['rms'])} ({100 * st[mname]['rms_rel']:.3g}%)")
        lines.append(f"- **{label}**: " + "; ".join(parts))
    if result.comparison:
        lines += [
            "",
            "Comparison: rms misfit of every measured metric (fitted or not) for each model at the base config's "
            "values and for the fitted model; 'explained' = the share of that misfit the fitted model removes "
            "(negative: it is worse).",
            "",
        ]
        lines += ["| dataset | quantity | " + " | ".join(k for k in result.comparison if k != "explained") + " |"]
        cases = [k for k in result.comparison if k != "explained"]
        lines += ["|---|---|" + "---|" * len(cases)]
        fitted_case = cases[-1]
        for label, entry in result.comparison[fitted_case].items():
            for q, v in entry.items():
                if not (isinstance(v, dict) and "rms" in v) and q != "position_rms":
                    continue
                cells = []
                for c in cases:
                    st = result.comparison[c][label][q]
                    val = st["rms"] if isinstance(st, dict) else st
                    rel = f" ({100 * st['rms_rel']:.2f}%)" if isinstance(st, dict) else ""
                    ex = result.comparison["explained"].get(c, {}).get(label, {}).get(q)
                    exs = f", explained {100 * ex:.0f}%" if ex is not None else ""
                    cells.append(f"{_si_display(q, val)}{rel}{exs}")
                lines.append(f"| {label} | {q} | " + " | ".join(cells) + " |")
    if images:
        lines += [""] + [f"![{im}]({im})" for im in images]
    return "\n".join(lines) + "\n"


def _si_display(q: str, v: float) -> str:
    dim = MEASURABLE.get(q, ("length" if q.startswith("position") else "dimensionless",))[0]
    return format_quantity(v, dim)


def figures(result) -> dict[str, bytes]:
    """The fit's figures as PNG bytes by file name."""
    plt = mpl()
    out = {}
    problem, x = result.problem, result.x
    preds = result.predictions if result.predictions is not None else problem.predict(x)
    for i, (d, pred) in enumerate(zip(problem.datasets, preds)):
        safe = "".join(c if c.isalnum() or c in "-_" else "_" for c in d.label)
        if d.kind == "trajectory":
            run = d.data
            tt = np.linspace(run.t[0], run.t[-1], 400)
            _, xy_fit = problem.track_prediction(x, i, tt)
            _, xy_at = pred
            xy_fit, xy_at = display(np.asarray(xy_fit), "length"), display(np.asarray(xy_at), "length")
            fig, ax = plt.subplots(figsize=(6, 5))
            ax.plot(display(run.xy[:, 0], "length"), display(run.xy[:, 1], "length"), ".", ms=3, label="data")
            ax.plot(xy_fit[:, 0], xy_fit[:, 1], "-", label=f"fitted ({result.model})")
            ax.set_xlabel(f"x [{MM}]")
            ax.set_ylabel(f"y [{MM}] (down the slope)")
            ax.invert_yaxis()
            ax.set_aspect("equal", adjustable="datalim")
            ax.legend()
            ax.set_title(f"{d.label}: small wheel centre")
            out[f"fit_{safe}.png"] = png_bytes(fig)
            fig, ax = plt.subplots(figsize=(7, 3.5))
            e = xy_at - display(run.xy, "length")
            ax.plot(run.t, e[:, 0], ".-", ms=3, lw=0.5, label="x")
            ax.plot(run.t, e[:, 1], ".-", ms=3, lw=0.5, label="y")
            ax.axhline(0, color="k", lw=0.5)
            ax.set_xlabel("t [s]")
            ax.set_ylabel(f"model - data [{MM}]")
            if run.heading is not None:  # heading residual [deg] on its own axis
                ax2 = ax.twinx()
                eh = display(np.asarray(pred[0]) - run.heading, "angle")
                ax2.plot(run.t, eh, ".", ms=2, color="C2", label="heading")
                ax2.set_ylabel(f"heading: model - data [{DEG}]", color="C2")
            ax.legend(loc="upper left")
            diag = result.uncertainty.diagnostics.get(d.label) if result.uncertainty else None
            lag = ", ".join(f"{c} {v.lag1:.2f}" for c, v in diag.components().items()) if diag else ""
            ax.set_title(
                f"{d.label}: residuals vs time" + (f" (lag-1 autocorrelation {lag})" if lag else ""), fontsize=9
            )
            out[f"residuals_{safe}.png"] = png_bytes(fig)
        else:
            tab = d.data
            xs_name = next(iter(sorted(tab.settings)), None)
            xs = tab.settings[xs_name] if xs_name else np.arange(tab.n)
            xlab = xs_name or "run"
            if xs_name and field_info(xs_name).get("dim") in ("angle", "length"):
                dim = field_info(xs_name)["dim"]
                xs, xlab = display(xs, dim), f"{xs_name} [{display_unit(dim)[0]}]"
            fig, axes = plt.subplots(1, len(d.metrics), figsize=(4.5 * len(d.metrics), 3.8), squeeze=False)
            for ax, name in zip(axes[0], d.metrics):
                # lengths in mm and times in s (core.units); other metrics as plain numbers
                unit, sc = display_unit(MEASURABLE[name][0]) if MEASURABLE[name][0] in ("length", "time") else ("", 1.0)
                ax.errorbar(xs, tab.measured[name] * sc, yerr=d.sigma[name] * sc, fmt="o", label="data")
                ax.plot(xs, np.asarray(pred[name]) * sc, "s-", label=f"fitted ({result.model})")
                ax.set_xlabel(xlab)
                ax.set_ylabel(f"{name} [{unit}]" if unit else name)
                ax.legend()
            fig.suptitle(d.label)
            out[f"fit_{safe}.png"] = png_bytes(fig)
    fig, ax = plt.subplots(figsize=(5, 3.5))
    h = np.array([[r["cost"], r["grad_inf"]] for r in result.history])
    if len(h):
        ax.semilogy(np.arange(len(h)), np.maximum(h[:, 0], 1e-300), label="cost / m")
        ax.semilogy(np.arange(len(h)), np.maximum(h[:, 1], 1e-300), label="|grad|_inf")
    ax.set_xlabel("L-BFGS iteration")
    ax.legend()
    ax.set_title("convergence")
    out["convergence.png"] = png_bytes(fig)
    return out


def print_human(result):
    print(f"model        {result.model}")
    print(f"status       {result.message}")
    print(f"iterations   {result.iterations}; cost {result.cost:.6g}; m {result.m}, n {result.n}; s^2 {result.s2:.4g}")
    for k, dim in zip(result.names, result.dims):
        lo, hi = result.ci95[k]
        print(
            f"{k:32s} {fmt(k, dim, result.values[k], 7):>14s} +/- {fmt(k, dim, result.stderr[k], 3):>10s}"
            f"   95% [{fmt(k, dim, lo)}, {fmt(k, dim, hi)}]"
        )
    for label, st in result.residual_stats.items():
        s = f"residuals    {label}: rms {st['rms_sigma']:.3g} sigma"
        if "position_rms" in st:
            s += f", position rms {display(st['position_rms'], 'length'):.3g} {MM}"
        print(s)
    for line in human_lines(result.uncertainty, result.names, result.dims, fmt):
        print(line)

"""The HTML report of a results folder (``pdm-sim report DIR``): :func:`render` returns the page and its figures,
:func:`write_report` writes them.

The report reads only the folder (:func:`pdm.io.store.read_folder`: the summary, the sensitivity products, the
spec as run and the reference table copied there); no number is retyped or recomputed, except the spec, which is
rebuilt from the manifest. What it shows, for a person who thinks in mm, degrees and seconds:

* the object and the settings the model uses (another model's settings section is left out), in the paper's
  units with a unit column;
* plain-language findings, each computed from the files -- among them how many rows slip, and how many rows'
  window (``simulation.duration``) ends before the object has turned far enough for R_max/d_max to saturate
  (``window_limited``: those rows are dotted on the R_max/d_max maps and left out of their statements); the
  strongest drivers stated as the output's actual change between the end points of each parameter's range, never
  as derivative x range (a linear extrapolation of a non-linear output);
* 1-D curves (a 1-D grid) with the paper's ADAMS values where the sweep is a paper table, or 2-D maps of each
  output and its derivatives (a 2-D grid), every overlay on the cell edges: slipping cells hatched whole, the
  no-slip boundary along the edges between cells that roll and cells that slip, invalid cells grey, derivatives
  of window outputs also masked next to window-limited cells and wherever the window ends inside the half turn;
  each panel's colour scale chosen by the data (:func:`colour_scale`: sequential for one sign, diverging for
  two, log / symmetric-log only across decades; a uniform panel prints its value);
* tornado charts of the end-point changes over comparable ranges (+/- 10 % of every base; a stated typical range
  where the base is 0), each bar labelled with its range; Sobol/Morris indices in rows of three, withheld for an
  output with more than :data:`~pdm.analysis.sensitivity.MAX_IMPUTED_FRACTION` of its design points imputed and
  shown with the fraction otherwise; a few paths labelled with their parameters, every listed path visible;
* every figure :data:`PAGE_PX` wide; tables with a unit column, derivative units that read unambiguously
  (:func:`ratio_unit`), plain numbers with separators (:func:`fmt`), and a summary sample that represents the
  sweep (:func:`summary_sample`) with its flags first, within a 1,280 px screen.

One module (~1,000 lines): the figures and tables of one HTML page share its unit and masking conventions
(``SHOW``, the slip/window overlays); the generic figures are in :mod:`pdm.report.figures`.
"""

from __future__ import annotations

import base64
import html
import math
import re
import textwrap
from pathlib import Path
from typing import NamedTuple

import numpy as np

from ..analysis.compare import compare_table
from ..analysis.sensitivity import MAX_IMPUTED_FRACTION, WINDOW_OUTPUTS, model_uses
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
from .compare import display_table
from .figures import mpl, png_bytes
from .paths import paths_in_display_units

__all__ = ["SHOW", "colour_scale", "derivative_mask", "fmt", "ratio_unit", "render", "summary_sample", "write_report"]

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
    """A number for a table: ``digits`` significant figures in plain notation with thousands separators
    (``1,560``, ``3.337``, ``0.0123``), scientific only below 1e-4 or from 1e9 on; '' for NaN, 'inf' kept,
    round-off noise as 0, trailing zeros dropped (as ``%g`` does)."""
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
    if not 1e-4 <= abs(v) < 1e9:
        return f"{v:.{digits}g}"
    decimals = digits - 1 - math.floor(math.log10(abs(float(f"{v:.{digits}g}"))))
    if decimals <= 0:
        return f"{round(v, decimals):,.0f}"
    text = f"{v:,.{decimals}f}"
    return text.rstrip("0").rstrip(".") if "." in text else text


def ratio_unit(num: str, den: str) -> str:
    """The unit of a derivative d(num)/d(den), readable: ``mm/deg``, ``mm/(kg/m^3)``, ``s`` per dimensionless is
    ``s``, dimensionless per dimensionless ``''`` (dimensionless), ``1/deg``, ``(mm/s)/mm``."""
    num, den = num or "", den or ""
    if not den:
        return num
    if any(c in den for c in "/*^ "):
        den = f"({den})"
    if not num:
        return f"1/{den}"
    if any(c in num for c in "/ "):
        num = f"({num})"
    return f"{num}/{den}"


class _Figures:
    """Figures of one report: PNG bytes with their file names and captions."""

    def __init__(self, stem: str):
        self.stem, self.items = stem, []

    def add(self, fig, name: str, caption: str):
        # No tight bounding box: every figure is exactly PAGE_PX wide (12 in at 100 dpi), the page's width.
        self.items.append((f"{self.stem}_{name}.png", caption, png_bytes(fig, dpi=PAGE_PX // 12, tight=False)))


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
def _edges(c: np.ndarray) -> np.ndarray:
    """Cell edges (n + 1,) of cell centres ``c`` (n,): midpoints inside, half a cell beyond the outer centres (what
    ``pcolormesh(shading='auto')`` draws), so that overlays cover exactly the cells the colours fill."""
    c = np.asarray(c, dtype=float)
    if len(c) == 1:
        return np.array([c[0] - 0.5, c[0] + 0.5])
    mid = (c[1:] + c[:-1]) / 2
    return np.concatenate([[2 * c[0] - mid[0]], mid, [2 * c[-1] - mid[-1]]])


def _cells(xe, ye, mask, **kw):
    """A PolyCollection of the grid cells where ``mask`` (ny, nx) is true, on the cell edges ``xe``, ``ye``:
    hatching drawn per cell covers every flagged cell whole and no other (a contour of 0/1 values through the
    cell centres cuts cells in half and crosses boundaries drawn elsewhere)."""
    from matplotlib.collections import PolyCollection

    js, is_ = np.nonzero(mask)
    verts = [[(xe[i], ye[j]), (xe[i + 1], ye[j]), (xe[i + 1], ye[j + 1]), (xe[i], ye[j + 1])] for j, i in zip(js, is_)]
    return PolyCollection(verts, **kw)


def _cell_boundary(xe, ye, a_mask, b_mask) -> list:
    """Line segments along the cell edges between a cell of ``a_mask`` and a neighbouring cell of ``b_mask``
    (ny, nx): the boundary the grid resolves, on the same edges as the per-cell hatching."""
    segs = []
    ny, nx = a_mask.shape
    for j in range(ny):
        for i in range(nx - 1):
            if (a_mask[j, i] and b_mask[j, i + 1]) or (b_mask[j, i] and a_mask[j, i + 1]):
                segs.append([(xe[i + 1], ye[j]), (xe[i + 1], ye[j + 1])])
    for j in range(ny - 1):
        for i in range(nx):
            if (a_mask[j, i] and b_mask[j + 1, i]) or (b_mask[j, i] and a_mask[j + 1, i]):
                segs.append([(xe[i], ye[j + 1]), (xe[i + 1], ye[j + 1])])
    return segs


class ColourScale(NamedTuple):
    """How one panel's values are coloured: ``kind`` linear | log | symlog | uniform, the matplotlib norm and
    colour map, the colour-bar ticks (None: matplotlib's) and, for a uniform panel, the value to print."""

    kind: str
    norm: object
    cmap: str
    ticks: list | None
    value: float | None


UNIFORM_RTOL = 1e-3  # a panel whose values differ by less than this fraction of their magnitude is uniform
LOG_DECADES = 2.0  # one-signed data spanning more than this many decades get a log scale, two-signed a symlog one
ZERO_CHANGE = 1e-6  # a derivative worth less than this fraction of the output across its axis is shown as 0


def colour_scale(v: np.ndarray, cmap: str = "viridis") -> ColourScale:
    """The colour scale the values ``v`` (any shape, NaN ignored) need. One sign: a sequential map, linear, or
    logarithmic in the magnitude when it spans more than :data:`LOG_DECADES` decades; both signs: a diverging
    map centred on 0, linear, or symmetric-log with its linear part one decade wide and ticks only at 0 and at
    decades (labels never overlap); (nearly) one value: ``uniform``, printed in the panel instead of a scale."""
    from matplotlib import colors

    f = np.asarray(v, dtype=float)
    f = f[np.isfinite(f)]
    if not f.size:
        return ColourScale("uniform", colors.Normalize(0, 1), cmap, None, float("nan"))
    lo, hi = float(f.min()), float(f.max())
    mag = max(abs(lo), abs(hi))
    if mag == 0 or hi - lo <= UNIFORM_RTOL * mag:
        return ColourScale("uniform", colors.Normalize(lo - 1, hi + 1), cmap, None, float(np.median(f)))
    a = np.abs(f[f != 0])
    small = float(np.percentile(a, 10)) if a.size else mag
    if lo >= 0 or hi <= 0:
        seq = cmap if cmap != "RdBu_r" else ("Reds" if lo >= 0 else "Blues_r")
        if lo > 0 and math.log10(hi / lo) > LOG_DECADES:
            return ColourScale("log", colors.LogNorm(lo, hi), seq, None, None)
        return ColourScale("linear", colors.Normalize(lo, hi), seq, None, None)
    div = "RdBu_r"
    if math.log10(mag / small) <= LOG_DECADES:
        return ColourScale("linear", colors.CenteredNorm(0.0, mag), div, None, None)
    k0, k1 = math.floor(math.log10(small)), math.floor(math.log10(mag))
    step = max(1, math.ceil((k1 - k0 + 1) / 3))  # at most ~3 decade ticks a side
    dec = [10.0**k for k in range(k1, k0 - 1, -step)][::-1]
    norm = colors.SymLogNorm(linthresh=10.0**k0, linscale=1.0, vmin=-mag, vmax=mag, base=10)
    return ColourScale("symlog", norm, div, [-d for d in dec[::-1]] + [0.0] + dec, None)


def _panel(fig, a, xe, ye, v, label, unit, cmap="viridis"):
    """One map panel on the cell edges: colours on the scale :func:`colour_scale` picks, a colour bar (or, for a
    uniform panel, its value printed in the panel). Returns the scale used."""
    sc = colour_scale(v, cmap)
    im = a.pcolormesh(xe, ye, np.ma.masked_invalid(v), shading="flat", cmap=sc.cmap, norm=sc.norm)
    if sc.kind == "uniform":
        text = "no finite values" if not np.isfinite(sc.value) else f"uniform: {fmt(sc.value, 3)} {unit}".strip()
        a.text(
            0.5,
            0.5,
            text,
            transform=a.transAxes,
            ha="center",
            va="center",
            fontsize=11,
            bbox={"facecolor": "white", "edgecolor": "k", "alpha": 0.9},
        )
    else:
        from matplotlib.ticker import FixedLocator, FuncFormatter

        cb = fig.colorbar(im, ax=a, label=label)
        if sc.ticks is not None:
            cb.locator = FixedLocator(sc.ticks)
        # Tick labels as the tables write numbers: no offset text ("1e-6" over the title), no "1.56e+03".
        cb.formatter = FuncFormatter(lambda t, _pos: fmt(t, 3))
        cb.update_ticks()
    return sc


def derivative_mask(limited: np.ndarray, d_max=None, d_max_half_turn=None) -> np.ndarray:
    """Cells (ny, nx) whose derivatives of a window output (R_max, d_max, d_rel) are left out: the window-limited
    cells ``limited``, their eight neighbours, and every cell whose window ends inside the first half turn
    (``d_max`` < ``d_max_half_turn``, even above the 99 % that flags a row): there the maximum still grows with
    the window, and its derivative follows the window, not the path (issue 22: a spurious band of ~1 mm/deg along
    the edge of the window-limited region)."""
    from scipy import ndimage

    limited = np.asarray(limited, dtype=bool)
    mask = ndimage.binary_dilation(limited, structure=np.ones((3, 3), bool)) | limited
    if d_max is not None and d_max_half_turn is not None:
        with np.errstate(invalid="ignore"):
            mask |= np.asarray(d_max, float) < np.asarray(d_max_half_turn, float) * (1 - 1e-9)
    return mask


def _fig_maps(figs, df, outputs, x, y):
    """Each output and its derivatives over the 2-D grid, every overlay on the cell edges: slipping cells
    hatched, invalid ones grey, window-limited cells (R_max, d_max) dotted and left out (their derivatives, and
    those of their neighbours and of rows whose window ends inside the half turn, too), the no-slip boundary
    along the cell edges between cells that roll and cells that slip."""
    import matplotlib.patheffects as pe
    from matplotlib.collections import LineCollection
    from matplotlib.patches import Patch

    plt = mpl()
    _, fx = _pdisp(x)
    _, fy = _pdisp(y)

    def piv(col):
        return df.pivot_table(index=y, columns=x, values=col, aggfunc="first", dropna=False)

    status = df.pivot_table(index=y, columns=x, values="status", aggfunc="first")
    xe = _edges(status.columns.to_numpy() * fx)
    ye = _edges(status.index.to_numpy() * fy)
    slips = status.values == "slips"
    invalid = np.isin(status.values, ["invalid", "failed"])
    rolls = status.values == "ok"
    limited = piv("window_limited").values.astype(bool) if "window_limited" in df else np.zeros_like(slips)
    if {"d_max", "d_max_half_turn"} <= set(df):
        dmask = derivative_mask(limited, piv("d_max").values, piv("d_max_half_turn").values)
    else:
        dmask = derivative_mask(limited)
    boundary = _cell_boundary(xe, ye, slips, rolls)

    def overlay(a, o, window_mask, window_label):
        handles = []
        if slips.any():
            a.add_collection(_cells(xe, ye, slips, facecolors="none", edgecolors="k", linewidths=0, hatch="////"))
            handles.append(
                Patch(facecolor="none", hatch="////", edgecolor="k", label="slips (rolling needs more friction)")
            )
        if invalid.any():
            a.add_collection(_cells(xe, ye, invalid, facecolors="0.6", edgecolors="none"))
            handles.append(Patch(facecolor="0.6", label="invalid / failed"))
        if o in WINDOW_OUTPUTS and window_mask.any():
            a.add_collection(_cells(xe, ye, window_mask, facecolors="none", edgecolors="k", linewidths=0, hatch="..."))
            handles.append(Patch(facecolor="none", hatch="...", edgecolor="k", label=window_label))
        if boundary:
            lc = LineCollection(boundary, colors="k", linewidths=1.8)
            lc.set_path_effects([pe.Stroke(linewidth=4, foreground="white"), pe.Normal()])
            a.add_collection(lc)
            handles.append(plt.Line2D([], [], color="k", lw=1.8, label="no-slip boundary (between cells)"))
        a.set_xlim(xe[0], xe[-1])
        a.set_ylim(ye[0], ye[-1])
        if handles:
            a.legend(handles=handles, fontsize=7, loc="upper right", framealpha=0.9)

    for o in outputs:
        uo, fo = _odisp(o)
        grads = [c for c in (f"grad.{o}.{x}", f"grad.{o}.{y}") if c in df]
        fig, axs = _grid(1 + len(grads), ncol=3, h=3.9)
        vals = piv(o).values * fo
        window = o in WINDOW_OUTPUTS
        shown = np.where(invalid | (limited & window) | ~np.isfinite(vals), np.nan, vals)
        a = axs[0]
        _panel(fig, a, xe, ye, shown, _out_label(o), uo)
        overlay(a, o, limited, "window < half turn (excluded)")
        a.set_xlabel(_label(x))
        a.set_ylabel(_label(y))
        a.set_title(_out_label(o), fontsize=10)
        scales = []
        for a, g in zip(axs[1:], grads):
            wrt = g.split(".", 2)[2]
            uw, fw = _pdisp(wrt)
            v = piv(g).values * fo / fw  # derivative in display units: (output unit) per (param unit)
            v = np.where(invalid | (dmask & window) | ~np.isfinite(v), np.nan, v)
            # A derivative that moves the output by less than ZERO_CHANGE of its magnitude across the whole axis
            # is round-off (1e-32 mm/deg, or 1e-6 at a tie of the maximum): shown as 0, not given decades of scale.
            span = float(np.ptp(xe if wrt == x else ye))
            ymag = float(np.nanmax(np.abs(shown))) if np.isfinite(shown).any() else 0.0
            v = np.where(np.abs(v) * span <= ZERO_CHANGE * ymag, 0.0, v)
            du = ratio_unit(uo, uw)
            sc = _panel(fig, a, xe, ye, v, f"d {o} / d {wrt.split('.')[-1]} [{du or '1'}]", du, cmap="RdBu_r")
            scales.append(f"{wrt.split('.')[-1]}: {sc.kind}")
            overlay(a, o, dmask, "window < half turn, or next to it (excluded)")
            a.set_xlabel(_label(x))
            a.set_ylabel(_label(y))
            a.set_title(f"sensitivity of {o} to {wrt.split('.')[-1]}", fontsize=10)
        fig.tight_layout()
        drawn = (
            f"its value and its exact derivatives (forward-mode AD; colour scales: {', '.join(scales)}; a uniform "
            "panel prints its value)"
            if grads
            else "its value"
        )
        figs.add(
            fig,
            f"map_{o}",
            f"Sensitivity map of {o}: {drawn} over the {x} x {y} grid, one cell per combination. "
            "Hatched ////: the object slips there; grey: invalid combinations"
            + (
                "; dotted: the window ends before a half turn (values describe the window, not the path; the "
                "derivatives are also left out next to those cells and wherever the window ends inside the half "
                "turn)"
                if window
                else ""
            )
            + (
                "; black line: the no-slip boundary, along the edges between cells that roll and cells that slip."
                if boundary
                else "."
            ),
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


def _range_text(r) -> str:
    """'2.43-2.97 deg' : a base-table row's comparable range in display units."""
    up, fp = _pdisp(r.parameter)
    return f"{fmt(r.range_low * fp, 3)}-{fmt(r.range_high * fp, 3)} {up}".strip()


def _has_ends(base) -> bool:
    """Whether a base-sensitivity table has the end-point evaluations (folders made since issue 22)."""
    return {"y_low", "y_high", "y_base"} <= set(base)


def _fig_tornado(figs, base, outputs):
    """One panel per output: the output at the low and the high end of each parameter's comparable range
    (+/- 10 % of its base, or a stated typical range where the base is 0), relative to the base value -- actual
    end-point evaluations, not derivative x range; each bar labelled with its range. Parameters that do not
    change the output are listed under the panel instead of drawn as empty bars."""
    outs = [o for o in outputs if o in set(base["output"])]
    if not outs or not _has_ends(base):
        return
    n_par = base["parameter"].nunique()
    fig, axs = _grid(len(outs), ncol=3, h=0.34 * n_par + 2.2)
    for a, o in zip(axs, outs):
        unit, fo = _odisp(o)
        b = base[base["output"] == o].copy()
        lo = (b["y_low"].astype(float) - b["y_base"].astype(float)) * fo
        hi = (b["y_high"].astype(float) - b["y_base"].astype(float)) * fo
        b["lo"], b["hi"] = lo.fillna(0.0), hi.fillna(0.0)
        b["size"] = (b["hi"] - b["lo"]).abs()
        scale = float(b["size"].max()) or 1.0
        none = b[b["size"] <= 1e-9 * scale]
        b = b[b["size"] > 1e-9 * scale].sort_values("size")
        labels = [f"{r.parameter.split('.')[-1]} {_range_text(r)}" for r in b.itertuples()]
        y = np.arange(len(b))
        limited = np.array([bool(_note(v)) for v in b["range_note"]]) if "range_note" in b else np.zeros(len(b), bool)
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
        from matplotlib.patches import Patch

        handles = [Patch(color="tab:blue", label="at the low end"), Patch(color="tab:red", label="at the high end")]
        if limited.any():
            handles.append(Patch(facecolor="white", edgecolor="k", hatch="//", label="the window's change"))
        a.legend(handles=handles, fontsize=7, loc="lower right")
    fig.tight_layout()
    figs.add(
        fig,
        "tornado",
        "Tornado charts: each output evaluated at the spec's base point with one parameter moved to the low (blue) "
        "and the high (red) end of its range, minus the base value (actual evaluations, not derivative x range). "
        "The ranges are comparable: +/- 10 % of every parameter's base, swept or not (a swept parameter's change "
        "over its whole swept range is in the findings and the base-point table); a parameter whose base is 0 "
        "(rolling resistance, axle mass) has no relative range and moves over the stated typical range printed "
        "beside it. Hatched bars: the change is the window's, not the path's (an end of the range is window-limited, "
        "or the window ends inside the half turn by a tenth of the change or more). Longest bar = strongest driver; each bar's range is printed beside its name.",
    )


def _sobol_reported(sob):
    """(the rows of outputs whose indices are reported, {output: imputed fraction} of those that are not): an
    output with more than MAX_IMPUTED_FRACTION of its design points replaced by the mean is not reported."""
    frac = _imputed(sob)
    over = {o: f for o, f in frac.items() if f > MAX_IMPUTED_FRACTION}
    return sob[~sob["output"].isin(list(over))], over


def _imputed(sob) -> dict:
    """{output: fraction of its design points replaced by the mean} (folders made before the column existed:
    n_replaced / n_model_runs)."""
    out = {}
    for o, s in sob.groupby("output", sort=False):
        if "imputed_fraction" in s:
            out[o] = float(s["imputed_fraction"].iloc[0])
        else:
            out[o] = float(s["n_replaced"].iloc[0]) / float(s["n_model_runs"].iloc[0])
    return out


def _fig_sobol(figs, sob, method):
    sob, over = _sobol_reported(sob)
    outs = list(dict.fromkeys(sob["output"]))
    if not outs:
        return
    frac = _imputed(sob)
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


VISIBLE_FRACTION = 0.02  # a path shorter than this fraction of the longest one would be a dot: not drawn


def _fig_paths(figs, paths):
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
        parts = []
        for c in pcols:
            unit, f = _pdisp(c[6:])
            parts.append(f"{c[6:].split('.')[-1]} {fmt(float(g[c].iloc[0]) * f, 3)}{(' ' + unit) if unit else ''}")
        status = str(g["status"].iloc[0]) if "status" in g else ""
        label = ", ".join(parts) or f"sample {s}"
        label += f" ({status})" if status and status != "ok" else ""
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


_CSS = """
body{font-family:system-ui,-apple-system,Segoe UI,Roboto,sans-serif;max-width:1200px;margin:2em auto;padding:0 1em;
color:#222;line-height:1.45}
h1{font-size:1.6em;border-bottom:2px solid #444}h2{font-size:1.25em;margin-top:2em;border-bottom:1px solid #bbb}
table{border-collapse:collapse;font-size:0.85em;margin:0.6em 0;max-width:100%}td,th{border:1px solid #ccc;
padding:2px 6px;text-align:right}th{background:#eee}figure{margin:1em 0}figcaption{font-size:0.9em;color:#444}
img{max-width:100%;height:auto}.note{color:#555;font-size:0.9em}.key{background:#f4f7ff;border-left:4px solid #36c;
padding:0.5em 1em}.warn{background:#fff6e5;border-left:4px solid #e90;padding:0.5em 1em}
.scroll{overflow-x:auto;max-width:100%}
table.summary{font-size:0.75em}table.summary td{white-space:nowrap}table.summary th{vertical-align:bottom}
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
    if base is not None and len(base) and _has_ends(base):
        out += _effect_findings(base, outputs)
    if sob is not None and len(sob):
        reported, over = _sobol_reported(sob)
        if over:
            n_runs = int(sob["n_model_runs"].iloc[0])
            parts = [f"{o} ({f * 100:.0f} % of {n_runs:,d})" for o, f in over.items()]
            window = any(o in WINDOW_OUTPUTS for o in over)
            out.append(
                f"Global ({method}) indices not reported for " + ", ".join(parts) + ": that share of the design "
                "points was window-limited, invalid or not finite and would have been replaced by the mean, above "
                f"the {MAX_IMPUTED_FRACTION * 100:g} % this report accepts -- the indices would describe the "
                "imputation, not the model. "
                + (
                    "To get them, narrow the ranges to where the run covers a half turn (away from the small slopes "
                    "and large small-wheel radii of the window-limited region) or lengthen simulation.duration."
                    if window
                    else "To get them, narrow the ranges to where every run is valid and finite."
                )
            )
        frac = _imputed(reported)
        if method == "sobol":
            for o in [o for o in dict.fromkeys(reported["output"]) if o in outputs]:
                s = reported[reported["output"] == o].sort_values("ST", ascending=False)
                r = s.iloc[0]
                out.append(
                    f"Over the sweep's ranges, {r.parameter} explains {r.S1 * 100:.0f}% of the variance of {o} alone "
                    f"({r.ST * 100:.0f}% with interactions; imputed {frac[o] * 100:.1f} % of "
                    f"{int(r.n_model_runs):,d} runs)."
                )
    return out


def _note(v) -> str:
    """A note column's text ('' for an empty cell, which a CSV round trip turns into NaN)."""
    return v if isinstance(v, str) else ""


def _effect_findings(base, outputs) -> list[str]:
    """The base point's strongest drivers of each output, as the output's actual change over each parameter's
    comparable range (end points evaluated), and each swept parameter's change over its swept range."""
    out = []
    if "swept_low" in base:
        first = base.drop_duplicates("parameter")
        outside = first[(first["value"] < first["swept_low"]) | (first["value"] > first["swept_high"])]
        for r in outside.itertuples():
            up, fp = _pdisp(r.parameter)
            out.append(
                f"The base point (the spec's base config) lies outside the swept range of {r.parameter}: "
                f"{fmt(r.value * fp, 4)} {up} against {fmt(r.swept_low * fp, 3)} to {fmt(r.swept_high * fp, 3)} "
                f"{up}; the base-point statements below are about that point.".replace("  ", " ").replace(" ;", ";")
            )
    for o in outputs:
        b = base[base["output"] == o].copy()
        if not len(b):
            continue
        unit, f = _odisp(o)
        y0 = float(b["y_base"].iloc[0]) * f
        ok = b[np.isfinite(b["range_effect"].astype(float))].copy()
        ok["abs"] = ok["range_effect"].abs()
        top = ok[ok["abs"] > 0].sort_values("abs", ascending=False).head(3)
        parts = [
            f"{r.parameter} ({fmt(r.y_low * f, 4)} to {fmt(r.y_high * f, 4)} {unit} over {_range_text(r)}, "
            f"{r.range_source})".replace(" ,", ",").replace("  ", " ")
            for r in top.itertuples()
        ]
        if parts:
            out.append(
                f"At the base point ({o} = {fmt(y0, 4)} {unit}), {o} changes most with ".replace(" )", ")")
                + "; ".join(parts)
                + "."
            )
        notes = b[[bool(_note(v)) for v in b["range_note"]]] if "range_note" in b else b.iloc[:0]
        if len(notes):
            out.append(
                f"Not ranked for {o}: "
                + ", ".join(f"{r.parameter} ({r.range_note} of {_range_text(r)})" for r in notes.itertuples())
                + "; within simulation.duration its change there cannot be stated."
            )
        if "swept_effect" in b:
            for r in b[np.isfinite(b["swept_low"].astype(float))].itertuples():
                if not _note(r.swept_note) and abs(r.swept_effect) <= 1e-12 * max(abs(r.swept_y_low), 1e-300):
                    continue  # the output does not depend on it (mu_static and t_quarter): nothing to state
                up, fp = _pdisp(r.parameter)
                rng = f"{fmt(r.swept_low * fp, 3)} to {fmt(r.swept_high * fp, 3)} {up}".strip()
                if _note(r.swept_note):
                    out.append(
                        f"Across its swept range ({rng}), other parameters at the base, the change of {o} with "
                        f"{r.parameter} cannot be stated: {_note(r.swept_note)}."
                    )
                else:
                    out.append(
                        f"Across its swept range, other parameters at the base, {r.parameter} takes {o} from "
                        f"{fmt(r.swept_y_low * f, 4)} {unit} at {fmt(r.swept_low * fp, 3)} {up} to "
                        f"{fmt(r.swept_y_high * f, 4)} {unit} at {fmt(r.swept_high * fp, 3)} {up} "
                        f"({fmt(r.swept_effect * f, 3)} {unit}).".replace("  ", " ").replace(" )", ")")
                    )
    return out


# ------------------------------------------------------------------------------------------------ tables
def _table(rows, header, raw_header: bool = False, cls: str = "") -> str:
    """An HTML table in a horizontally scrolling box; cells are HTML already, headers are escaped unless
    ``raw_header`` (for line breaks between a name and its unit); ``cls`` a CSS class of the table."""
    e = html.escape if not raw_header else (lambda t: t)
    head = "".join(f"<th>{e(h)}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td>{c}</td>" for c in r) + "</tr>" for r in rows)
    attr = f" class='{cls}'" if cls else ""
    return f"<div class='scroll'><table{attr}><tr style='background:#eee'>{head}</tr>{body}</table></div>"


def _settings_table(spec) -> str:
    """The resolved inputs the spec's model uses (:func:`pdm.analysis.sensitivity.model_uses`: another model's
    settings section is left out), in the paper's units."""
    e = html.escape
    inputs = resolved_inputs(spec.base)
    swept = {p.path: p for p in spec.parameters}
    rows = []
    for k, v in inputs.items():
        if not model_uses(k, spec.model):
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
        meaning = field_info(k).get("meaning")  # e.g. penalty.stiffness: N, as the force at 1 mm (not N/mm^e)
        rows.append((f"<b style='float:left'>{e(k)}</b>", val, e(f"{unit} ({meaning})" if meaning else unit)))
    return _table(rows, ["parameter", "value", "unit"])


def _base_table(base) -> str:
    e = html.escape
    ends = _has_ends(base)
    rows = []
    for r in base.itertuples():
        up, fp = _pdisp(r.parameter)
        uo, fo = _odisp(r.output)
        row = [
            e(r.output),
            e(r.parameter),
            f"{fmt(r.value * fp)} {e(up)}".strip(),
            fmt(r.grad * fo / fp),
            e(ratio_unit(uo, up)),
            fmt(r.elasticity, 3),
            _range_text(r),
        ]
        if ends:
            note = _note(r.range_note)
            row += [
                f"{fmt(r.y_low * fo)} / {fmt(r.y_high * fo)} {e(uo)}".strip(),
                f"{fmt(r.range_effect * fo, 3)} {e(uo)}".strip() if not note else e(note),
                f"{fmt(r.linear_effect * fo, 3)} {e(uo)}".strip(),
            ]
        else:
            row.append(f"{fmt(r.range_effect * fo, 3)} {e(uo)}".strip())
        rows.append(row)
    header = ["output", "parameter", "base", "derivative", "unit", "elasticity", "range"]
    header += ["output at low / high end", "change", "derivative x range"] if ends else ["derivative x range"]
    return _table(rows, header)


def _sobol_table(sob, method) -> str:
    keys = ("S1", "S1_conf", "ST", "ST_conf") if method == "sobol" else ("mu_star", "mu_star_conf", "sigma")
    frac = _imputed(sob)
    rows = []
    for _, r in sob.iterrows():
        f = frac[r["output"]]
        cells = [fmt(r[k], 3) for k in keys]
        if f > MAX_IMPUTED_FRACTION:
            cells = [f"not reported (imputed &gt; {MAX_IMPUTED_FRACTION * 100:g} %)"] + [""] * (len(keys) - 1)
        rows.append(
            (
                html.escape(r["output"]),
                html.escape(r["parameter"]),
                *cells,
                f"{int(r.get('n_replaced', 0)):,d} ({f * 100:.1f} %)",
            )
        )
    return _table(rows, ["output", "parameter", *keys, "runs imputed"])


SUMMARY_ROWS = 100  # rows of the summary table shown on the page (all of them are in summary.csv)
SUMMARY_FLAGS = ("status", "reason", "window_limited", "slips")
SUMMARY_DIGITS = 4  # significant figures in the summary table: 16 columns fit 1,200 px (6 need 1,298 px)


def summary_sample(df, k: int = SUMMARY_ROWS) -> np.ndarray:
    """Row positions of a representative sample of ``k`` rows of a summary: every class of (status,
    window_limited) gets rows in proportion to its size (at least one), spread evenly over the sample order, so
    that a grid's table is not its first corner. Sorted; all rows when there are at most ``k``."""
    n = len(df)
    if n <= k:
        return np.arange(n)
    keys = [c for c in ("status", "window_limited") if c in df]
    groups = df.groupby(keys, sort=False).indices if keys else {"all": np.arange(n)}
    sizes = {g: len(ix) for g, ix in groups.items()}
    take = {g: max(1, round(k * m / n)) for g, m in sizes.items()}
    while sum(take.values()) > k:  # rounding and the minimum of one can overshoot
        g = max(take, key=lambda q: take[q] - k * sizes[q] / n)
        take[g] -= 1
    picks = []
    for g, ix in groups.items():
        ix = np.sort(np.asarray(ix))
        picks.append(ix[np.unique(np.linspace(0, len(ix) - 1, take[g]).round().astype(int))])
    return np.sort(np.concatenate(picks))


def _summary_table(df, spec) -> str:
    rows_at = summary_sample(df)
    head = df.iloc[rows_at]
    flags = [c for c in SUMMARY_FLAGS if c in head]
    cols = flags + [c for c in head.columns if c not in flags and not c.startswith(("grad.", "elasticity."))]
    header, conv = [], []
    for c in cols:
        if c in spec.parameter_columns and c != "object.material":
            unit, f = _pdisp(c)
        elif c in SHOW or c in OUTPUT_DIMENSIONS:
            unit, f = _odisp(c)
        else:
            unit, f = "", 1.0
        name = re.sub(r"([._])", r"\1<wbr>", html.escape(c))  # long names break at their dots and underscores
        header.append(f"{name}<br>[{html.escape(unit)}]" if unit else name)
        conv.append((c, f, SUMMARY_DIGITS))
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
    return _table(rows, header, raw_header=True, cls="summary")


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
    if not main_outputs:  # only boolean outputs (slips): nothing to draw, the summary table shows them
        pass
    elif spec.method == "grid" and len(xs) == 1:
        _fig_1d(figs, df, main_outputs, xs[0], ref)
    elif spec.method == "grid" and len(xs) == 2:
        _fig_maps(figs, df, [o for o in ("t_quarter", "R_max", "slip_margin") if o in df] or outputs, *xs)
    elif xs:
        _fig_scatter(figs, df, main_outputs[:3], xs[:6])
    comparison_html, labels = "", None
    if ref is not None:
        try:
            t = compare_table(spec, ref, respec_from_manifest(man, results), [(man, df)], [], False, 0.02, 0.005)
            labels = list(t.rows)
            parts = [display_table(t).to_html(escape=True, na_rep=""), t.verdicts.to_html(escape=True)]
            parts += [f"<p class='note'>{html.escape(c.text)}</p>" for c in (t.checks + t.findings)]
            comparison_html = "".join(parts)
        except Exception as e:  # the comparison is a section, not the report: say why it is missing
            comparison_html = f"<p class='note'>Paper comparison unavailable: {html.escape(str(e))}</p>"
        if not xs and labels is not None and main_outputs:
            _fig_reference(figs, df, ref, main_outputs, labels)
    if base is not None and len(base):
        _fig_tornado(figs, base, [o for o in ("t_quarter", "R_max", "slip_margin") if o in set(base["output"])])
    if sob is not None and len(sob):
        _fig_sobol(figs, sob, method)
    if paths is not None and len(paths):
        _fig_paths(figs, paths_in_display_units(paths))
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
            "the elasticity is blank where the base value is 0. The output at each end of the comparable range "
            "(+/- 10 % of the base, or the stated typical range where the base is 0) is evaluated, not "
            "extrapolated: the change is their difference, beside the derivative's linear estimate.</p>"
            + _base_table(base)
        )
    parts.append(
        f"<h2>Summary table</h2><p class='note'>{min(n, SUMMARY_ROWS):,d} of {n:,d} rows"
        + (
            ", a representative sample: every status and window class in proportion to its size, spread over the "
            "sample order"
            if n > SUMMARY_ROWS
            else ""
        )
        + ", flags first, in the paper's units (all of them, SI, with the derivative columns, in "
        "<code>summary.csv</code> / <code>summary.parquet</code>).</p>" + _summary_table(df, spec)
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

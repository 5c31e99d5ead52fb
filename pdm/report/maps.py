"""The 2-D sensitivity maps of a grid sweep (:func:`fig_maps`): each output and its exact derivatives over the
grid, one cell per combination, every overlay on the cell edges -- slipping cells hatched whole, invalid cells
grey, window-limited cells dotted, the no-slip boundary along the edges between cells that roll and cells that
slip -- and each panel's colour scale chosen by its data (:func:`colour_scale`)."""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ..analysis.sensitivity import WINDOW_OUTPUTS
from .figures import mpl
from .formatting import fmt, output_display, output_label, param_display, param_label, ratio_unit
from .page import grid

__all__ = [
    "LOG_DECADES",
    "UNIFORM_RTOL",
    "ZERO_CHANGE",
    "ColourScale",
    "cell_boundary",
    "cells",
    "colour_scale",
    "derivative_mask",
    "edges",
    "fig_maps",
]

UNIFORM_RTOL = 1e-3  # a panel whose values differ by less than this fraction of their magnitude is uniform
LOG_DECADES = 2.0  # one-signed data spanning more than this many decades get a log scale, two-signed a symlog one
ZERO_CHANGE = 1e-6  # a derivative worth less than this fraction of the output across its axis is shown as 0


def edges(c: np.ndarray) -> np.ndarray:
    """Cell edges (n + 1,) of cell centres ``c`` (n,): midpoints inside, half a cell beyond the outer centres (what
    ``pcolormesh(shading='auto')`` draws), so that overlays cover exactly the cells the colours fill."""
    c = np.asarray(c, dtype=float)
    if len(c) == 1:
        return np.array([c[0] - 0.5, c[0] + 0.5])
    mid = (c[1:] + c[:-1]) / 2
    return np.concatenate([[2 * c[0] - mid[0]], mid, [2 * c[-1] - mid[-1]]])


def cells(xe, ye, mask, **kw):
    """A PolyCollection of the grid cells where ``mask`` (ny, nx) is true, on the cell edges ``xe``, ``ye``:
    hatching drawn per cell covers every flagged cell whole and no other (a contour of 0/1 values through the
    cell centres cuts cells in half and crosses boundaries drawn elsewhere)."""
    from matplotlib.collections import PolyCollection

    js, is_ = np.nonzero(mask)
    verts = [[(xe[i], ye[j]), (xe[i + 1], ye[j]), (xe[i + 1], ye[j + 1]), (xe[i], ye[j + 1])] for j, i in zip(js, is_)]
    return PolyCollection(verts, **kw)


def cell_boundary(xe, ye, a_mask, b_mask) -> list:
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


class MapGrid(NamedTuple):
    """The cells of a 2-D grid sweep over parameters ``x`` (columns) and ``y`` (rows), in display units: cell
    edges ``xe`` (nx + 1,) and ``ye`` (ny + 1,), the masks (ny, nx) of the cells that slip, are invalid or failed,
    roll, are window-limited, and whose derivatives of window outputs are left out (:func:`derivative_mask`), and
    the no-slip boundary's segments (:func:`cell_boundary`)."""

    df: object
    x: str
    y: str
    xe: np.ndarray
    ye: np.ndarray
    slips: np.ndarray
    invalid: np.ndarray
    rolls: np.ndarray
    limited: np.ndarray
    dmask: np.ndarray
    boundary: list

    def piv(self, col: str):
        """Column ``col`` of the summary as a (ny, nx) table over the grid."""
        return self.df.pivot_table(index=self.y, columns=self.x, values=col, aggfunc="first", dropna=False)


def map_grid(df, x: str, y: str) -> MapGrid:
    """The :class:`MapGrid` of the summary ``df`` of a 2-D grid over ``x`` and ``y``."""
    _, fx = param_display(x)
    _, fy = param_display(y)
    status = df.pivot_table(index=y, columns=x, values="status", aggfunc="first")
    xe = edges(status.columns.to_numpy() * fx)
    ye = edges(status.index.to_numpy() * fy)
    slips = status.values == "slips"
    invalid = np.isin(status.values, ["invalid", "failed"])
    rolls = status.values == "ok"
    g = MapGrid(df, x, y, xe, ye, slips, invalid, rolls, np.zeros_like(slips), np.zeros_like(slips), [])
    limited = g.piv("window_limited").values.astype(bool) if "window_limited" in df else np.zeros_like(slips)
    if {"d_max", "d_max_half_turn"} <= set(df):
        dmask = derivative_mask(limited, g.piv("d_max").values, g.piv("d_max_half_turn").values)
    else:
        dmask = derivative_mask(limited)
    return g._replace(limited=limited, dmask=dmask, boundary=cell_boundary(xe, ye, slips, rolls))


def _overlay(a, g: MapGrid, o: str, window_mask, window_label: str) -> None:
    """Hatching, grey cells, dotted window cells and the no-slip boundary on one panel, with their legend."""
    import matplotlib.patheffects as pe
    from matplotlib.collections import LineCollection
    from matplotlib.patches import Patch

    plt = mpl()
    xe, ye = g.xe, g.ye
    handles = []
    if g.slips.any():
        a.add_collection(cells(xe, ye, g.slips, facecolors="none", edgecolors="k", linewidths=0, hatch="////"))
        handles.append(
            Patch(facecolor="none", hatch="////", edgecolor="k", label="slips (rolling needs more friction)")
        )
    if g.invalid.any():
        a.add_collection(cells(xe, ye, g.invalid, facecolors="0.6", edgecolors="none"))
        handles.append(Patch(facecolor="0.6", label="invalid / failed"))
    if o in WINDOW_OUTPUTS and window_mask.any():
        a.add_collection(cells(xe, ye, window_mask, facecolors="none", edgecolors="k", linewidths=0, hatch="..."))
        handles.append(Patch(facecolor="none", hatch="...", edgecolor="k", label=window_label))
    if g.boundary:
        lc = LineCollection(g.boundary, colors="k", linewidths=1.8)
        lc.set_path_effects([pe.Stroke(linewidth=4, foreground="white"), pe.Normal()])
        a.add_collection(lc)
        handles.append(plt.Line2D([], [], color="k", lw=1.8, label="no-slip boundary (between cells)"))
    a.set_xlim(xe[0], xe[-1])
    a.set_ylim(ye[0], ye[-1])
    if handles:
        a.legend(handles=handles, fontsize=7, loc="upper right", framealpha=0.9)


def _value_panel(fig, a, g: MapGrid, o: str, shown) -> None:
    """The output's own panel: its values ``shown`` (display units, excluded cells NaN) and the overlays."""
    uo, _ = output_display(o)
    _panel(fig, a, g.xe, g.ye, shown, output_label(o), uo)
    _overlay(a, g, o, g.limited, "window < half turn (excluded)")
    a.set_xlabel(param_label(g.x))
    a.set_ylabel(param_label(g.y))
    a.set_title(output_label(o), fontsize=10)


def _derivative_panel(fig, a, g: MapGrid, o: str, wrt: str, shown) -> str:
    """The panel of d ``o`` / d ``wrt`` (the summary's column ``grad.<o>.<wrt>``, ``wrt`` one of the grid's two
    parameters) in display units; returns the kind of its colour scale."""
    uo, fo = output_display(o)
    window = o in WINDOW_OUTPUTS
    uw, fw = param_display(wrt)
    v = g.piv(f"grad.{o}.{wrt}").values * fo / fw  # derivative in display units: (output unit) per (param unit)
    v = np.where(g.invalid | (g.dmask & window) | ~np.isfinite(v), np.nan, v)
    # A derivative that moves the output by less than ZERO_CHANGE of its magnitude across the whole axis
    # is round-off (1e-32 mm/deg, or 1e-6 at a tie of the maximum): shown as 0, not given decades of scale.
    span = float(np.ptp(g.xe if wrt == g.x else g.ye))
    ymag = float(np.nanmax(np.abs(shown))) if np.isfinite(shown).any() else 0.0
    v = np.where(np.abs(v) * span <= ZERO_CHANGE * ymag, 0.0, v)
    du = ratio_unit(uo, uw)
    sc = _panel(fig, a, g.xe, g.ye, v, f"d {o} / d {wrt.split('.')[-1]} [{du or '1'}]", du, cmap="RdBu_r")
    _overlay(a, g, o, g.dmask, "window < half turn, or next to it (excluded)")
    a.set_xlabel(param_label(g.x))
    a.set_ylabel(param_label(g.y))
    a.set_title(f"sensitivity of {o} to {wrt.split('.')[-1]}", fontsize=10)
    return f"{wrt.split('.')[-1]}: {sc.kind}"


def _map_caption(g: MapGrid, o: str, grads: list, scales: list) -> str:
    drawn = (
        f"its value and its exact derivatives (forward-mode AD; colour scales: {', '.join(scales)}; a uniform "
        "panel prints its value)"
        if grads
        else "its value"
    )
    return (
        f"Sensitivity map of {o}: {drawn} over the {g.x} x {g.y} grid, one cell per combination. "
        "Hatched ////: the object slips there; grey: invalid combinations"
        + (
            "; dotted: the window ends before a half turn (values describe the window, not the path; the "
            "derivatives are also left out next to those cells and wherever the window ends inside the half "
            "turn)"
            if o in WINDOW_OUTPUTS
            else ""
        )
        + (
            "; black line: the no-slip boundary, along the edges between cells that roll and cells that slip."
            if g.boundary
            else "."
        )
    )


def fig_maps(figs, df, outputs, x, y):
    """Each output and its derivatives over the 2-D grid, every overlay on the cell edges: slipping cells
    hatched, invalid ones grey, window-limited cells (R_max, d_max) dotted and left out (their derivatives, and
    those of their neighbours and of rows whose window ends inside the half turn, too), the no-slip boundary
    along the cell edges between cells that roll and cells that slip. One figure per output into ``figs``."""
    g = map_grid(df, x, y)
    for o in outputs:
        _, fo = output_display(o)
        grads = [p for p in (x, y) if f"grad.{o}.{p}" in df]  # the parameters the folder has derivatives for
        fig, axs = grid(1 + len(grads), ncol=3, h=3.9)
        vals = g.piv(o).values * fo
        shown = np.where(g.invalid | (g.limited & (o in WINDOW_OUTPUTS)) | ~np.isfinite(vals), np.nan, vals)
        _value_panel(fig, axs[0], g, o, shown)
        scales = [_derivative_panel(fig, a, g, o, p, shown) for a, p in zip(axs[1:], grads)]
        fig.tight_layout()
        figs.add(fig, f"map_{o}", _map_caption(g, o, grads, scales))

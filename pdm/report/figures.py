"""Figures of one run, after the paper's: the path on the surface with the predicted circle and its centre P
(Fig. 8), the distance from P over time (Fig. 9), theta(t) (Fig. 12) and V(theta) against eq. (54) (Fig. 14);
and six snapshots of the object on the incline (Figs. 8 and 11).

Matplotlib with the Agg backend (no display needed); every function returns PNG bytes (the caller writes them).
"""

from __future__ import annotations

import io
import math

import numpy as np

from ..core.geometry import path_radius
from ..core.params import replace
from ..core.units import display
from ..models.batch import simulate
from ..models.paper import quantities

__all__ = ["design_figure", "draw_object", "mpl", "png_bytes", "run_figure", "snapshots_figure"]


PNG_METADATA = {"Software": "pdm-sim"}  # marks the PNGs as the tool's own (see pdm.io.outputs)


def mpl():
    """matplotlib.pyplot on the Agg backend (no display needed)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def png_bytes(fig, dpi: int = 110, tight: bool = True) -> bytes:
    """The figure as PNG bytes (closed afterwards), tagged as written by pdm-sim. ``tight=False`` keeps the
    figure's own size (width in inches x ``dpi`` pixels), so that the figures of one page share one width; lay the
    figure out first (``tight_layout``)."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi, bbox_inches="tight" if tight else None, metadata=PNG_METADATA)
    mpl().close(fig)
    return buf.getvalue()


def run_figure(params, model: str, traj, result) -> bytes:
    """Four panels: path (Fig. 8), distance from P (Fig. 9), theta(t) (Fig. 12), V(theta) vs (54) (Fig. 14); PNG.
    ``result``: the run's :class:`pdm.runner.RunResult`."""
    plt = mpl()
    R = float(result.metrics.R)
    t_q, R_max, mu = (result.value(k) for k in ("t_quarter", "R_max", "mu_required_max"))
    t = np.asarray(traj.t)
    th = np.asarray(traj.theta)
    xy = np.asarray(traj.small_center)[:, :2]
    big = np.asarray(traj.big_center)[:, :2]
    fig, ax = plt.subplots(2, 2, figsize=(11, 9))
    a = ax[0, 0]
    phi = np.linspace(-0.1, np.pi + 0.1, 400)
    a.plot(
        display(-R + R * np.cos(phi), "length"),
        display(R * np.sin(phi), "length"),
        "k-",
        lw=2.2,
        label="predicted circle, eq. (7)",
    )
    a.plot(
        display(xy[:, 0], "length"), display(xy[:, 1], "length"), color="tab:gray", lw=1.6, label="small wheel centre"
    )
    a.plot(
        display(big[:, 0], "length"), display(big[:, 1], "length"), color="tab:orange", lw=1.0, label="big wheel centre"
    )
    a.plot([display(-R, "length")], [0], "ko")
    a.annotate("P", (display(-R, "length"), 0), textcoords="offset points", xytext=(6, 6))
    a.set_aspect("equal")
    a.invert_yaxis()
    a.set_xlabel("x [mm] (initial axle direction)")
    a.set_ylabel("y [mm] (down the slope)")
    a.set_title(f"Path on the surface ({model} model), Fig. 8")
    a.legend(loc="lower left", fontsize=8)
    a = ax[0, 1]
    d = np.hypot(xy[:, 0] + R, xy[:, 1])
    a.plot(t, display(d, "length"), label="distance of small wheel from P")
    a.axhline(display(R, "length"), color="k", ls="--", lw=1, label=f"R = {display(R, 'length'):.1f} mm")
    a.set_xlabel("t [s]")
    a.set_ylabel("distance [mm]")
    a.set_title("Distance from the centre P, Fig. 9")
    a.legend(fontsize=8)
    a = ax[1, 0]
    a.plot(t, display(th, "angle"))
    if t_q:
        a.axvline(t_q, color="tab:red", ls=":", label=f"t_quarter = {t_q:.3f} s")
        a.legend(fontsize=8)
    a.axhline(90, color="k", lw=0.6)
    a.set_xlabel("t [s]")
    a.set_ylabel("heading theta [deg]")
    a.set_title("Angle of the object, Fig. 12")
    a = ax[1, 1]
    first = np.arange(len(th)) <= (np.argmax(th) if np.any(np.diff(th) < 0) else len(th) - 1)
    v_model = np.asarray(traj.theta_dot) * R  # V = R theta' (ds = R dtheta, the paper's convention)
    a.plot(display(th[first], "angle"), v_model[first], color="tab:red", label=f"{model} model: R theta'")
    th54 = np.linspace(0, min(np.pi, th.max()), 200)
    v54 = np.asarray(quantities(params, th54).V)
    a.plot(display(th54, "angle"), v54, color="tab:blue", lw=1.2, ls="--", label="eq. (54)")
    a.set_xlabel("heading theta [deg]")
    a.set_ylabel("V [m/s]")
    a.set_title("Velocity against angle, Fig. 14")
    a.legend(fontsize=8)
    fig.suptitle(
        f"R = {display(R, 'length'):.1f} mm, R_max = {display(R_max or float('nan'), 'length'):.1f} mm, "
        f"t_quarter = {t_q or float('nan'):.3f} s, mu_required_max = "
        f"{mu or float('nan'):.3f} ({result.status.text})"
    )
    fig.tight_layout()
    return png_bytes(fig)


def _cylinder(ax, center, axis, radius, width, color, n=24):
    """Draw a cylinder (3-D axes) of the given centre, unit axis, radius and width."""
    axis = np.asarray(axis) / np.linalg.norm(axis)
    tmp = np.array([0.0, 0.0, 1.0]) if abs(axis[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    e1 = np.cross(axis, tmp)
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(axis, e1)
    ang = np.linspace(0, 2 * np.pi, n)
    ring = radius * (np.outer(np.cos(ang), e1) + np.outer(np.sin(ang), e2))
    for s in (-0.5, 0.5):
        pts = center + s * width * axis + ring
        ax.plot(pts[:, 0], pts[:, 1], pts[:, 2], color=color, lw=0.8)
    for k in range(0, n, 3):
        seg = np.stack([center - 0.5 * width * axis + ring[k], center + 0.5 * width * axis + ring[k]])
        ax.plot(seg[:, 0], seg[:, 1], seg[:, 2], color=color, lw=0.5)


def draw_object(ax, params, small_center, big_center):
    """The object (two wheels + axle) at given wheel centres (surface frame, m)."""
    o = params.object
    sc, bc = np.asarray(small_center), np.asarray(big_center)
    axis = (bc - sc) / np.linalg.norm(bc - sc)
    b = float(o.wheel_width)
    _cylinder(ax, sc, axis, float(o.r_small), b, "tab:blue")
    _cylinder(ax, bc, axis, float(o.r_big), b, "tab:red")
    seg = np.stack([sc + 0.5 * b * axis, bc - 0.5 * b * axis])
    ax.plot(seg[:, 0], seg[:, 1], seg[:, 2], color="k", lw=2)


def snapshots_figure(params, model: str, traj, n: int = 6) -> bytes:
    """Six snapshots of the object on the incline along its path (matplotlib 3-D; surface frame); PNG."""
    plt = mpl()
    R = float(path_radius(params.object))
    t = np.asarray(traj.t)
    idx = np.linspace(0, len(t) - 1, n).round().astype(int)
    sc_all = np.asarray(traj.small_center)
    bc_all = np.asarray(traj.big_center)
    fig = plt.figure(figsize=(15, 8.5))
    lo = np.minimum(sc_all.min(0), bc_all.min(0)) - 0.1
    hi = np.maximum(sc_all.max(0), bc_all.max(0)) + 0.1
    phi = np.linspace(0, np.pi, 200)
    for k, i in enumerate(idx):
        ax = fig.add_subplot(2, 3, k + 1, projection="3d")
        xx, yy = np.meshgrid(np.linspace(lo[0], hi[0], 2), np.linspace(lo[1], hi[1], 2))
        ax.plot_surface(xx, yy, np.zeros_like(xx), color="0.9", alpha=0.5)
        ax.plot(-R + R * np.cos(phi), R * np.sin(phi), 0 * phi, "k-", lw=1.5)
        ax.plot(sc_all[: i + 1, 0], sc_all[: i + 1, 1], 0 * sc_all[: i + 1, 1], color="tab:gray", lw=1.2)
        draw_object(ax, params, sc_all[i], bc_all[i])
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(hi[1], lo[1])
        ax.set_zlim(0, 0.25)
        ax.set_box_aspect((hi[0] - lo[0], hi[1] - lo[1], 0.25))
        ax.view_init(elev=55, azim=-60)
        ax.set_title(f"t = {t[i]:.2f} s, heading {display(np.asarray(traj.theta)[i], 'angle'):.0f} deg", fontsize=9)
        ax.set_xticks([])
        ax.set_yticks([])
        ax.set_zticks([])
    fig.suptitle(f"Six snapshots ({model} model); black: predicted circle (7), gray: small wheel's path")
    fig.tight_layout()
    return png_bytes(fig)


# ------------------------------------------------------------------------------------------- output & plot
def design_figure(d) -> bytes:
    """The design's path on the surface (model, and twin when checked) with the targets marked; theta(t); PNG."""

    plt = mpl()
    times = [t.time for t in d.problem.targets if t.time is not None]
    p = replace(
        d.params,
        {
            "simulation.duration": max(
                [*times, float(d.metrics["t_quarter"]) if math.isfinite(d.metrics["t_quarter"]) else 6.0]
            )
            * 1.2
        },
    )
    tr = simulate(p, d.model)
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(11, 4.8))
    xy = display(np.asarray(tr.small_center), "length")
    ax.plot(xy[:, 0], xy[:, 1], "-", label=f"{d.model} model")
    R = display(d.metrics["R"], "length")
    ph = np.linspace(0, np.pi, 200)
    ax.plot(-R + R * np.cos(ph), R * np.sin(ph), "k--", lw=0.7, label="circle of radius R about P")
    ax.plot([-R], [0], "k+", ms=10)
    ax.annotate("P", (-R, 0))
    if d.twin_check.get("available"):
        try:
            tt = simulate(p, "twin")
            xt = display(np.asarray(tt.small_center), "length")
            ax.plot(xt[:, 0], xt[:, 1], ":", label="twin")
        except Exception:  # pragma: no cover - the plot never fails a design
            pass
    for t in d.problem.targets:
        if t.name == "point":
            ax.plot(
                display(t.value[0], "length"),
                display(t.value[1], "length"),
                "r*",
                ms=12,
                label=f"target at {t.time:g} s",
            )
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm] (down the slope)")
    ax.invert_yaxis()
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(fontsize=8)
    ax.set_title("designed path of the small wheel centre")
    ax2.plot(np.asarray(tr.t), display(np.asarray(tr.theta), "angle"))
    for t in d.problem.targets:
        if t.name == "heading":
            ax2.plot(t.time, display(t.value, "angle"), "r*", ms=12)
    if math.isfinite(d.metrics["t_quarter"]):
        ax2.axvline(d.metrics["t_quarter"], color="k", lw=0.5)
        ax2.axhline(90, color="k", lw=0.5)
    ax2.set_xlabel("t [s]")
    ax2.set_ylabel("heading [deg]")
    ax2.set_title("heading (t_quarter at 90 deg)")
    return png_bytes(fig)

"""The hand-over of a plan (``pdm-sim plan --out DIR``): what a workshop and a lab need, as files by name.

* ``plan.json`` -- the plan (SI): free values, parameters, stop, end configuration, constraints, starts, twin check;
* ``report.md`` with ``plan.png`` -- the planned path on the platform (rigid model and twin), the start, the goal and
  its tolerance, the end configuration, the stop and the footprint; the heading over time;
* ``small_wheel.stl``, ``big_wheel.stl``, ``axle.stl`` -- one mesh per part (trimesh, in mm, each in its own frame:
  axis along z, centred), watertight, their volumes within 0.5 % of the model's parts (128 sides: the polygon's
  area is (128 / 2 pi) sin(2 pi / 128) = 0.9996 of the circle's; :func:`part_meshes`);
* ``drawing.pdf`` -- the dimensioned drawing: the assembly, every dimension with its tolerance, the material and the
  platform's settings (:func:`drawing_pdf`);
* ``scene.xml`` -- the MuJoCo scene (MJCF) of the planned run, the stop as geometry (:mod:`pdm.models.twin.scene`):
  frame = the trajectory frame (origin at the start, x along the contour line, y down the slope; gravity tilted by
  the slope), keyframe ``release`` the initial pose. Replay: ``m = mujoco.MjModel.from_xml_path("scene.xml");
  d = mujoco.MjData(m); mujoco.mj_resetDataKeyframe(m, d, 0)`` then ``mujoco.mj_step``.
"""

from __future__ import annotations

import io
import json
import math

import numpy as np

from ..core.ending import part_cylinders
from ..core.geometry import tilted_geometry
from ..core.jsonsafe import json_safe
from ..core.params import Params, replace
from ..core.units import display_unit
from ..inverse.plan import SPEED_MARGIN
from ..models.batch import simulate
from .figures import mpl, png_bytes

__all__ = ["MESH_SECTIONS", "handover", "part_meshes", "part_volumes", "plan_figure", "report_md"]

MESH_SECTIONS = 128


def part_volumes(p: Params) -> dict[str, float]:
    """The model's parts' volumes [m^3]: the wheels pi r^2 b, the axle pi r_a^2 (L - b) (the rod between the
    wheels' inner faces, L = L0 / cos(alpha) the centre distance; :func:`pdm.core.geometry.tilted_geometry`)."""
    o = p.object
    geo = tilted_geometry(o)
    L = float(o.axle_length) / math.cos(float(geo.alpha))
    b = float(o.wheel_width)
    return {
        "small_wheel": math.pi * float(o.r_small) ** 2 * b,
        "big_wheel": math.pi * float(o.r_big) ** 2 * b,
        "axle": math.pi * float(o.axle_radius) ** 2 * (L - b),
    }


def part_meshes(p: Params) -> dict:
    """``trimesh.Trimesh`` per part, in mm, axis along z and centred (see the module docstring)."""
    import trimesh

    o = p.object
    geo = tilted_geometry(o)
    L = float(o.axle_length) / math.cos(float(geo.alpha))
    b = float(o.wheel_width)
    dims = {
        "small_wheel": (float(o.r_small), b),
        "big_wheel": (float(o.r_big), b),
        "axle": (float(o.axle_radius), L - b),
    }
    return {
        name: trimesh.creation.cylinder(radius=r * 1e3, height=h * 1e3, sections=MESH_SECTIONS)
        for name, (r, h) in dims.items()
    }


def _path(pl):
    """The rigid model's small-wheel path (t, x, y, heading) over the planned run, platform frame [SI]."""
    end = pl.end["t_stop"] if math.isfinite(pl.end["t_stop"]) and pl.end["t_stop"] <= 300 else 60.0
    n = int(min(max(end / 0.005, 50), 20000)) + 1
    p = replace(pl.params, {"simulation.duration": max(end, 1e-3), "simulation.n_frames": n, "simulation.substeps": 2})
    tr = simulate(p, "rolling")
    sx, sy = pl.problem.start
    xy = np.asarray(tr.small_center)[:, :2] + [sx, sy]
    return np.asarray(tr.t), xy, np.asarray(tr.theta)


def _outline(ax, p: Params, theta, start, k, **kw):
    """The object's footprint at heading theta: each part's projection (a rectangle per cylinder)."""
    for c in part_cylinders(p, theta):
        cc, a, half, r = (np.asarray(v, dtype=float) for v in c)
        e1 = a[:2] / max(np.hypot(*a[:2]), 1e-12)
        e2 = np.array([-e1[1], e1[0]])
        hx = half * np.hypot(*a[:2]) + r * abs(a[2])
        corners = [cc[:2] + sx * hx * e1 + sy * r * e2 for sx, sy in ((1, 1), (-1, 1), (-1, -1), (1, -1), (1, 1))]
        pts = (np.array(corners) + start) * k
        ax.plot(pts[:, 0], pts[:, 1], **kw)


def plan_figure(pl) -> bytes:
    """The planned path on the platform and the heading over time (rigid model and twin); PNG."""
    plt = mpl()
    mm, k = display_unit("length")
    deg, kd = display_unit("angle")
    pr = pl.problem
    t, xy, th = _path(pl)
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(12, 5.2), gridspec_kw={"width_ratios": [1.3, 1]})
    ax.plot(xy[:, 0] * k, xy[:, 1] * k, "-", color="C0", label="planned path (rigid rolling)")
    tc = pl.twin_check
    if tc.get("available") and tc.get("path"):
        tp = tc["path"]
        ax.plot(np.asarray(tp["x"]) * k, np.asarray(tp["y"]) * k, ":", color="C1", lw=1.6, label="twin (MuJoCo)")
        ax2.plot(tp["t"], np.asarray(tp["heading"]) * kd, ":", color="C1", label="twin")
    sx, sy = pr.start
    ax.plot([sx * k], [sy * k], "ko", label="start")
    g = pr.goal
    ax.add_patch(plt.Circle((g.x * k, g.y * k), g.tol_pos * k, color="C3", fill=False, lw=1))
    ax.plot([g.x * k], [g.y * k], "r*", ms=12, label=f"goal (+-{g.tol_pos * k:g} {mm}, +-{g.tol_heading * kd:g} {deg})")
    ax.plot([pl.end["x"] * k], [pl.end["y"] * k], "C0x", ms=10, label="end (rigid)")
    _outline(
        ax,
        pl.params,
        pl.end["heading"],
        np.array([sx, sy]),
        k,
        color="C0",
        lw=0.8,
    )
    _outline(ax, pl.params, float(pl.params.release.heading), np.array([sx, sy]), k, color="0.5", lw=0.8)
    if pl.stop is not None:
        s = pl.stop
        if s.kind == "edge":
            d = np.array([math.cos(s.angle), math.sin(s.angle)])
            a, b = np.array([s.x, s.y]) - 0.4 * d, np.array([s.x, s.y]) + 0.4 * d
            ax.plot([a[0] * k, b[0] * k], [a[1] * k, b[1] * k], "-", color="brown", lw=3, label="stop (edge)")
        else:
            ax.add_patch(plt.Circle((s.x * k, s.y * k), s.radius * k, color="brown", label="stop (post)"))
    if pr.footprint is not None:
        f = np.asarray(pr.footprint) * k
        ax.plot([f[0], f[1], f[1], f[0], f[0]], [f[2], f[2], f[3], f[3], f[2]], "k-", lw=0.6, label="platform")
    ax.set_aspect("equal")
    ax.invert_yaxis()
    ax.set_xlabel(f"x [{mm}] (along the contour line)")
    ax.set_ylabel(f"y [{mm}] (down the slope)")
    ax.set_title("the move on the platform" + ("" if pl.feasible else " (infeasible: closest plan)"))
    ax.legend(fontsize=7, loc="best")
    ax2.plot(t, th * kd, "-", color="C0", label="rigid rolling")
    ax2.axhline(g.heading * kd, color="C3", lw=0.8, ls="--", label="goal heading")
    ax2.set_xlabel("t [s]")
    ax2.set_ylabel(f"heading [{deg}]")
    ax2.legend(fontsize=8)
    fig.tight_layout()
    return png_bytes(fig)


def report_md(pl, tol: dict[str, float] | None = None) -> str:
    """The plan's report (markdown, the paper's units), with ``plan.png``."""
    from .fit import fmt

    mm, k = display_unit("length")
    deg, kd = display_unit("angle")
    pr = pl.problem
    g = pr.goal
    e = pl.end
    lines = [
        "# Plan",
        "",
        f"**{pl.message}**",
        "",
        f"Task: from ({pr.start[0] * k:g}, {pr.start[1] * k:g}) {mm} to ({g.x * k:g}, {g.y * k:g}) {mm} at heading "
        f"{g.heading * kd:g} {deg} (tolerances {g.tol_pos * k:g} {mm}, {g.tol_heading * kd:g} {deg}), arriving "
        f"{'at rest' if pr.arrive == 'rest' else 'at the stop'}.",
        "",
        "![the planned path](plan.png)",
        "",
        "## Design",
        "",
        "| parameter | value |",
        "|---|---|",
    ]
    if pl.material:
        lines.append(f"| material | {pl.material} |")
    for n, v in pl.values.items():
        dim = "angle" if n in ("stop.angle", "platform.slope", "release.heading") else "length"
        if n.startswith("contact."):
            dim = "dimensionless"
        lines.append(f"| {n} | {fmt(n, dim, v, 6)} |")
    o = pl.params.object
    for n in ("r_small", "r_big", "wheel_width", "axle_length", "axle_radius"):
        lines.append(f"| object.{n} | {float(getattr(o, n)) * k:.3f} {mm} |")
    lines += [
        f"| platform.slope | {float(pl.params.platform.slope) * kd:.4f} {deg} |",
        f"| release.heading | {float(pl.params.release.heading) * kd:.3f} {deg} |",
        f"| mass | {pl.mass:.4g} kg |",
    ]
    if pl.stop is not None:
        s = pl.stop
        extra = f", angle {s.angle * kd:.3f} {deg}" if s.kind == "edge" else f", radius {s.radius * k:g} {mm}"
        lines.append(f"| stop | {s.kind} at ({s.x * k:.2f}, {s.y * k:.2f}) {mm}{extra} |")
    how = "at rest" if e["at_rest"] else ("at the stop" if e["hit"] else "not arrived")
    lines += [
        "",
        "## End of the run",
        "",
        "| | x | y | heading | time | speed |",
        "|---|---|---|---|---|---|",
        f"| rigid rolling ({how}) | {e['x'] * k:.2f} {mm} | {e['y'] * k:.2f} {mm} | {e['heading'] * kd:.3f} {deg} | "
        f"{e['time']:.3f} s | {e['speed'] * k:.1f} {mm}/s |",
    ]
    tc = pl.twin_check
    if tc.get("available"):
        te = tc["end"]
        lines.append(
            f"| twin, native MuJoCo ({'at rest' if te['at_rest'] else ('at the stop' if te['hit'] else 'not arrived')}) | "
            f"{te['x'] * k:.2f} {mm} | {te['y'] * k:.2f} {mm} | {te['heading'] * kd:.3f} {deg} | {te['time']:.3f} s | "
            f"{te['speed'] * k:.1f} {mm}/s |"
        )
        ev, er = tc["errors_vs_goal"], tc["errors_vs_rigid"]
        lines += [
            "",
            f"Twin check: **{'ok' if tc['ok'] else 'off'}** -- {ev['position'] * k:.3g} {mm} and {ev['heading'] * kd:.3g} "
            f"{deg} from the goal; {er['position'] * k:.3g} {mm} and {er['heading'] * kd:.3g} {deg} from the rigid model.",
        ]
        sc = tc.get("speed_correction")
        if sc:
            lines += [
                "",
                f"Speed at the stop: the first plan met the stop at {sc['first_twin_speed'] * k:.1f} {mm}/s in the twin "
                f"({sc['first_rigid_speed'] * k:.1f} {mm}/s rigid), over the limit; planned again with the rigid limit "
                f"{sc['planned_limit'] * k:.2f} {mm}/s (the two models' speed ratio, less "
                f"{100 * SPEED_MARGIN:.1f} %): the twin now meets it at {te['speed'] * k:.1f} {mm}/s "
                f"({'within' if tc['speed_within_limit'] else 'still over'} the limit).",
            ]
    else:
        lines += ["", f"Twin check: skipped ({tc.get('reason')})."]
    lines += ["", "## Constraints", "", "| constraint | value | limit | ok |", "|---|---|---|---|"]
    for c in pl.constraints:
        val = c["value"] if not isinstance(c["value"], float) else f"{c['value']:.5g}"
        lim = c["limit"] if not isinstance(c["limit"], float) else f"{c['limit']:.5g}"
        lines.append(
            f"| {c['name']} | {val} | {lim} | {'yes' if c['ok'] else 'NO'}{' (active)' if c['active'] and c['ok'] else ''} |"
        )
    lines += [
        "",
        "## Starts",
        "",
        "| material | start | feasible | misfit | violation | iterations |",
        "|---|---|---|---|---|---|",
    ]
    for r in pl.starts:
        lines.append(
            f"| {r['material'] or '-'} | {r['start']} | {'yes' if r['feasible'] else 'no'} | {r['misfit']:.3g} | "
            f"{r['violation']:.3g} | {r['iterations']} |"
        )
    if tol:
        lines += [
            "",
            "## Tolerances (drawing.pdf)",
            "",
            "Worst case, first order (forward-mode AD of the end configuration): every part whose dimensions all lie "
            "within these still meets the goal; each dimension takes an equal share of the goal's tolerance.",
            "",
            "| dimension | tolerance |",
            "|---|---|",
        ]
        for n, v in tol.items():
            lines.append(
                f"| {n} | ±{v * kd:.4f} {deg} |" if n == "platform.slope" else f"| {n} | ±{v * k * 1e3:.1f} um |"
            )
    lines += [
        "",
        "## Files",
        "",
        "* `plan.json` -- the plan in SI units;",
        "* `small_wheel.stl`, `big_wheel.stl`, `axle.stl` -- one mesh per part, in mm, axis along z, centred;",
        "* `scene.xml` -- the MuJoCo scene of the planned run (origin at the start; keyframe `release`);",
        "* `drawing.pdf` -- the dimensioned drawing with tolerances and material.",
        "",
    ]
    return "\n".join(lines)


def drawing_pdf(pl, tol: dict[str, float]) -> bytes:
    """The dimensioned drawing (one A4 page, PDF): the assembly seen across the axle -- both wheels, the axle --
    with every dimension, its tolerance (:func:`pdm.inverse.plan.dimension_tolerances`: worst-case, first-order,
    equal shares of the goal's tolerance) and the material; the platform's settings beside it."""
    from matplotlib.backends.backend_pdf import PdfPages

    plt = mpl()
    o = pl.params.object
    geo = tilted_geometry(o)
    ca = math.cos(float(geo.alpha))
    rs, rb, b, L0, ra = (
        float(getattr(o, n)) * 1e3 for n in ("r_small", "r_big", "wheel_width", "axle_length", "axle_radius")
    )
    L = L0 / ca  # centre distance along the axle, mm
    t = {k: v * 1e3 for k, v in tol.items() if not k.startswith("platform")}
    fig = plt.figure(figsize=(11.69, 8.27))
    ax = fig.add_axes([0.05, 0.3, 0.9, 0.62])
    ax.set_aspect("equal")
    ax.axis("off")

    def box(x0, w, h, **kw):
        ax.add_patch(plt.Rectangle((x0, -h), w, 2 * h, fill=False, lw=1.4, **kw))

    box(-b / 2, b, rs)
    box(L - b / 2, b, rb)
    box(b / 2, L - b, ra, ls="-")
    ax.plot([-b, L + b], [0, 0], "k-.", lw=0.5)

    def dim_h(x0, x1, y, text):
        ax.annotate("", (x0, y), (x1, y), arrowprops={"arrowstyle": "<->", "lw": 0.8})
        ax.text(0.5 * (x0 + x1), y + 1.5, text, ha="center", va="bottom", fontsize=9)

    def dim_v(x, y0, y1, text):
        ax.annotate("", (x, y0), (x, y1), arrowprops={"arrowstyle": "<->", "lw": 0.8})
        ax.text(x + 2, 0.5 * (y0 + y1), text, ha="left", va="center", fontsize=9, rotation=90)

    fmt2 = "{:.3f}".format

    def pm(v):  # a tolerance, or none where the dimension does not move the end (first order)
        if not pl.feasible:
            return "(no tolerance: goal not met)"
        return f"±{v:.3f}" if math.isfinite(v) else "(free)"

    dim_v(-b / 2 - 8, -rs, rs, f"Ø{fmt2(2 * rs)} {pm(2 * t['object.r_small'])}")
    dim_v(L + b / 2 + 4, -rb, rb, f"Ø{fmt2(2 * rb)} {pm(2 * t['object.r_big'])}")
    dim_h(-b / 2, b / 2, rs + 6, f"{fmt2(b)} {pm(t['object.wheel_width'])}")
    dim_h(L - b / 2, L + b / 2, rb + 6, f"{fmt2(b)} {pm(t['object.wheel_width'])}")
    dim_h(
        0,
        L,
        -rb - 12,
        f"centre distance {fmt2(L)} {pm(t['object.axle_length'] / ca)} (L0 = {fmt2(L0)} on the surface)",
    )
    dim_h(b / 2, L - b / 2, -ra - 5, f"axle Ø{fmt2(2 * ra)}, {fmt2(L - b)} between the wheels")
    ax.set_xlim(-b - 20, L + b + 25)
    ax.set_ylim(-rb - 25, rb + 20)
    title = "two-wheel object: assembly (dimensions in mm)"
    if not pl.feasible:
        title += "\nINFEASIBLE TASK: the closest plan, which does not meet the goal"
    ax.set_title(title, fontsize=12, color="black" if pl.feasible else "darkred")
    mat = pl.material or f"as the base config (density {float(o.density):.0f} kg/m^3)"
    deg = 180 / math.pi
    slope = float(pl.params.platform.slope) * deg
    st = tol["platform.slope"] * deg
    slope_tol = f"±{st:.4f}" if math.isfinite(st) else "(free)"
    if not pl.feasible:
        slope_tol = "(no tolerance: goal not met)"
    lines = [
        f"material: {mat}; density {float(o.density):.1f} kg/m^3; mass {pl.mass:.4g} kg",
        "tolerances: worst case, first order: every part inside all of them still meets the goal "
        f"({pl.problem.goal.tol_pos * 1e3:g} mm, {pl.problem.goal.tol_heading * deg:g} deg); equal shares per dimension",
        f"platform: slope {slope:.4f} {slope_tol} deg; release heading "
        f"{float(pl.params.release.heading) * deg:.3f} deg (axle to the contour line)",
        f"release: the small wheel centre at ({pl.problem.start[0] * 1e3:g}, {pl.problem.start[1] * 1e3:g}) mm",
    ]
    if pl.stop is not None:
        s = pl.stop
        what = (
            f"edge through ({s.x * 1e3:.2f}, {s.y * 1e3:.2f}) mm at {s.angle * deg:.3f} deg"
            if s.kind == "edge"
            else (f"post Ø{2 * s.radius * 1e3:g} mm at ({s.x * 1e3:.2f}, {s.y * 1e3:.2f}) mm")
        )
        lines.append(f"stop: {what} (platform frame: x along the contour line, y down the slope)")
    fig.text(0.05, 0.22, "\n".join(lines), fontsize=9, va="top", family="monospace")
    fig.text(0.95, 0.03, "pdm-sim plan: drawing", ha="right", fontsize=8)
    buf = io.BytesIO()
    with PdfPages(buf, metadata={"Creator": "pdm-sim"}) as pdf:
        pdf.savefig(fig)
    plt.close(fig)
    return buf.getvalue()


def handover(pl) -> dict[str, bytes | str]:
    """Every file of ``pdm-sim plan --out`` by name (the caller writes them atomically)."""
    from ..inverse.plan import dimension_tolerances
    from ..models.twin.scene import scene_xml

    tol = dimension_tolerances(pl)
    doc = {"producer": "pdm-sim", **pl.to_json(), "tolerances": json_safe(tol)}
    out: dict[str, bytes | str] = {
        "plan.json": json.dumps(doc, indent=2, allow_nan=False) + "\n",
        "plan.png": plan_figure(pl),
        "report.md": report_md(pl, tol),
        "drawing.pdf": drawing_pdf(pl, tol),
    }
    for name, mesh in part_meshes(pl.params).items():
        out[f"{name}.stl"] = mesh.export(file_type="stl")
    stop = pl.stop.core(pl.problem.start) if pl.stop is not None else None
    out["scene.xml"] = scene_xml(replace(pl.params, {"twin.backend": "mujoco"}), stop)
    return out

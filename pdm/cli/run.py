"""``pdm-sim run``: one object, any model; its metrics, and optionally its path, figures and snapshots."""

from __future__ import annotations

import json
import sys

from ..core import registry as _registry
from ..core.errors import UsageError
from ..core.registry import names as model_names
from .common import check_output_path, start_jax

# The heavy modules (JAX, MuJoCo, matplotlib behind them) are imported inside cmd_run: `pdm-sim run --help` and
# an argument error answer without loading them.

__all__ = ["register"]


def register(sub):
    p = sub.add_parser("run", help="simulate one object (paper model, rolling model, twin or penalty model)")
    p.add_argument("config", help="YAML config (e.g. configs/paper_basic.yaml)")
    p.add_argument("--model", default="rolling", help=" | ".join(model_names()) + " (default rolling)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="PATH=VALUE")
    p.add_argument("--json", action="store_true", help="print one JSON object (SI units)")
    p.add_argument("--plot", metavar="FILE.png", help="path on the surface, theta(t), V(theta) vs (54)")
    p.add_argument("--trajectory", metavar="FILE.csv", help="t, x, y [mm] of the small wheel centre, heading")
    p.add_argument("--snapshots", metavar="FILE.png", help="six snapshots of the object on the incline")
    p.add_argument("--video", metavar="FILE.mp4", help="render the run (MuJoCo offscreen, the rig's markers)")
    p.add_argument("--rig", metavar="RIG.yaml", help="--video: rig and camera (default: the shipped rigs/basic.yaml)")
    p.add_argument("--overwrite", action="store_true", help="replace output files that pdm-sim did not write")
    p.set_defaults(func=cmd_run)


def _print_human(res):
    """The text of ``pdm-sim run`` (a :class:`pdm.runner.RunResult`) in the paper's units: the object's run, or a
    vehicle's (``vehicle:`` config: its parts, the turning point and the tipping margin besides)."""
    from ..core.units import display_unit

    p, v = res.params, res.vehicle
    mm, mm_k = display_unit("length")
    deg, deg_k = display_unit("angle")

    def f(name_or_value, dim=None, fmt=".4g", scale=1.0, unit=""):
        x = res.value(name_or_value) if isinstance(name_or_value, str) else name_or_value
        if dim is not None:
            unit, scale = display_unit(dim)
        return "n/a" if x is None else f"{x * scale:{fmt}} {unit}".rstrip()

    def q(path):
        return f"{p[path] * mm_k:g} {mm}"

    print(f"model            {res.model}")
    if v is None:
        print(
            f"object           r_small {q('object.r_small')}, r_big {q('object.r_big')}, b {q('object.wheel_width')}, "
            f"L0 {q('object.axle_length')}, mass {f(res.mass, 'mass')}"
        )
    else:
        n = {k: len(res.parts[k]) for k in ("axles", "wheels", "collars", "payloads")}
        print(
            f"vehicle          {n['axles']} axles, {n['wheels']} wheels, {n['collars']} collars, "
            f"{n['payloads']} payloads, mass {f(res.mass, 'mass')}; path of wheel {res.parts['reference_wheel']}"
        )
    print(f"slope            {p['platform.slope'] * deg_k:g} {deg}, mu_static {p['contact.mu_static']:g}")
    print(f"R (eq. 7)        {f('R', 'length', '.1f')}")
    win = " (window ends before a half turn)" if bool(res.metrics.window_limited) else ""
    print(f"R_max            {f('R_max', 'length', '.1f')}   (over {f(p['simulation.duration'], 'time', 'g')}){win}")
    # d_rel is a fraction, shown as a percentage (not a unit conversion)
    print(f"d_max            {f('d_max', 'length', '.1f')}   d_rel {f('d_rel', None, '.3f', 100, '%')}")
    print(f"t_quarter        {f('t_quarter', 'time', '.4f')}")
    if v is not None:
        print(f"theta_max        {f(float(v.theta_max), 'angle', '.2f')}   at t {f(float(v.t_turn), 'time', '.4f')}")
    print(f"a0               {f('a0', 'acceleration', '.4f')}")
    # a vehicle's friction need is the whole body's (pdm.models.vehicle), not one wheel's
    label = "mu_required_max " if v is None else "mu (whole body) "
    print(f"{label} {f('mu_required_max', None, '.4f')}   margin {f('slip_margin', None, '.4f')}")
    if v is not None:
        tips = "tips" if v.tip_margin <= 0 else "does not tip"
        print(f"tipping margin   {f(float(v.tip_margin), 'length', '.1f')}   ({tips})")
    print(f"status           {res.status.text}" + (f" ({res.reason})" if res.reason else ""))


def cmd_run(args) -> int:
    from ..core.registry import names
    from ..io.config import load_config
    from ..io.examples import examples_root
    from ..io.files import atomic_write
    from ..io.outputs import check_distinct_targets, trajectory_csv
    from ..models.batch import simulate
    from ..runner import Phases, run_one

    # the rig (OpenCV), the figures and snapshots (matplotlib) are imported only when asked for: a plain run is a
    # first answer (issue 30: <= 1 s warm), and these were 0.05-0.5 s of it

    if args.model not in names():
        raise UsageError(f"--model: {args.model!r}: must be one of {', '.join(names())}")
    check_distinct_targets(
        [
            ("--plot", args.plot),
            ("--snapshots", args.snapshots),
            ("--trajectory", args.trajectory),
            ("--video", args.video),
        ]
    )
    check_output_path(args.plot, (".png",), "--plot", args.overwrite)
    check_output_path(args.snapshots, (".png",), "--snapshots", args.overwrite)
    check_output_path(args.trajectory, (".csv",), "--trajectory", args.overwrite)
    check_output_path(args.video, (".mp4",), "--video", args.overwrite)
    if args.rig and not args.video:
        raise UsageError("--rig: only with --video")
    rig = None
    if args.video:
        from ..io.rig import config_camera, load_rig

        rig = load_rig(args.rig or examples_root() / "rigs" / "basic.yaml")
        rig = config_camera(args.config, rig)  # the config's camera: section, if any, over the rig's
    if args.video:
        from ..report.rendering import render_run
    if rig is not None and (rig.camera is None or rig.pose is None):
        raise UsageError(
            f"--rig: {rig.source}: --video needs the rig's camera with width, height, fovy, position, look_at"
        )
    params = load_config(args.config, args.overrides)
    if params.vehicle is not None:
        for flag, value in (("--plot", args.plot), ("--snapshots", args.snapshots), ("--video", args.video)):
            if value:
                raise UsageError(f"{flag}: not drawn for a vehicle yet (vehicle:); --json and --trajectory are")
    if rig is not None:
        from ..report.rendering import check_render

        work = check_render(rig, rig.camera, rig.pose, params, float(params.simulation.duration))
        if work.seconds > 30:
            print(
                f"pdm-sim run: rendering {work.frames} frames of {rig.camera.width}x{rig.camera.height} will take "
                f"about {work.seconds / 60:.0f} min",
                file=sys.stderr,
            )
    start_jax()
    with Phases() as phase:  # a line on stderr only for a phase over ~2 s (a compile without a warm cache)
        phase(f"compiling and evaluating the {args.model} model for 1 row")
        res = run_one(params, args.model)
        if args.plot or args.trajectory or args.snapshots or args.video:
            phase(f"the {args.model} model's trajectory")
            traj = simulate(params, args.model)
            if args.trajectory:
                atomic_write(args.trajectory, trajectory_csv(traj))
            if args.plot:
                from ..report.figures import run_figure

                phase("drawing the figures")
                atomic_write(args.plot, run_figure(params, args.model, traj, res))
            if args.snapshots:
                from ..report.snapshots import render_snapshots

                phase("drawing the snapshots")
                render_snapshots(params, traj, args.snapshots, model=args.model)
            if args.video:
                phase("rendering the video (MuJoCo offscreen)")
                qpos = None
                if _registry.get(args.model).has(
                    _registry.Capability.BATCHED
                ):  # the twin's own state: its wheels' spin (and slip) as simulated
                    from ..models.batch import twin_record_one

                    qpos = twin_record_one(params).qpos
                render_run(params, traj, rig, args.video, rig.camera, rig.pose, qpos=qpos)
    if args.json:
        print(json.dumps(res.to_json(), indent=2, allow_nan=False))
    else:
        _print_human(res)
        for path in (args.plot, args.trajectory, args.snapshots, args.video):
            if path:
                print(f"wrote {path}")
    return 0

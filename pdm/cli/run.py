"""``pdm-sim run``: one object, any model; its metrics, and optionally its path, figures and snapshots."""

from __future__ import annotations

import json
import math

from ..core.errors import UsageError
from ..io.config import load_config
from ..io.files import atomic_write
from ..io.outputs import trajectory_csv
from ..models.batch import MODELS, simulate
from ..report.figures import run_figure
from ..report.snapshots import render_snapshots
from ..runner import run_one
from .common import check_output_path, start_jax

__all__ = ["register"]


def register(sub):
    p = sub.add_parser("run", help="simulate one object (paper model, rolling model or twin)")
    p.add_argument("config", help="YAML config (e.g. configs/paper_basic.yaml)")
    p.add_argument("--model", default="rolling", help="paper | rolling | twin (default rolling)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="PATH=VALUE")
    p.add_argument("--json", action="store_true", help="print one JSON object (SI units)")
    p.add_argument("--plot", metavar="FILE.png", help="path on the surface, theta(t), V(theta) vs (54)")
    p.add_argument("--trajectory", metavar="FILE.csv", help="t, x, y [mm] of the small wheel centre, heading")
    p.add_argument("--snapshots", metavar="FILE.png", help="six snapshots of the object on the incline")
    p.add_argument("--overwrite", action="store_true", help="replace output files that pdm-sim did not write")
    p.set_defaults(func=cmd_run)


def _print_human(res: dict):
    mm = 1e3
    p = res["params"]

    def f(x, scale=1.0, unit="", fmt=".4g"):
        return "n/a" if x is None else f"{x * scale:{fmt}} {unit}".rstrip()

    print(f"model            {res['model']}")
    print(
        f"object           r_small {p['object.r_small'] * mm:g} mm, r_big {p['object.r_big'] * mm:g} mm, "
        f"b {p['object.wheel_width'] * mm:g} mm, L0 {p['object.axle_length'] * mm:g} mm, mass {res['mass']:.4g} kg"
    )
    print(f"slope            {math.degrees(p['platform.slope']):g} deg, mu_static {p['contact.mu_static']:g}")
    print(f"R (eq. 7)        {f(res['R'], mm, 'mm', '.1f')}")
    win = " (window ends before a half turn)" if res.get("window_limited") else ""
    print(f"R_max            {f(res['R_max'], mm, 'mm', '.1f')}   (over {p['simulation.duration']:g} s){win}")
    print(f"d_max            {f(res['d_max'], mm, 'mm', '.1f')}   d_rel {f(res['d_rel'], 100, '%', '.3f')}")
    print(f"t_quarter        {f(res['t_quarter'], 1, 's', '.4f')}")
    print(f"a0               {f(res['a0'], 1, 'm/s^2', '.4f')}")
    print(f"mu_required_max  {f(res['mu_required_max'], 1, '', '.4f')}   margin {f(res['slip_margin'], 1, '', '.4f')}")
    print(f"status           {res['status']}" + (f" ({res['reason']})" if res["reason"] else ""))


def cmd_run(args) -> int:
    if args.model not in MODELS:
        raise UsageError(f"--model: {args.model!r}: must be one of {', '.join(MODELS)}")
    check_output_path(args.plot, (".png",), "--plot", args.overwrite)
    check_output_path(args.snapshots, (".png",), "--snapshots", args.overwrite)
    check_output_path(args.trajectory, (".csv",), "--trajectory", args.overwrite)
    params = load_config(args.config, args.overrides)
    start_jax()
    res = run_one(params, args.model)
    if args.plot or args.trajectory or args.snapshots:
        traj = simulate(params, args.model)
        if args.trajectory:
            atomic_write(args.trajectory, trajectory_csv(traj))
        if args.plot:
            atomic_write(args.plot, run_figure(params, args.model, traj, res))
        if args.snapshots:
            render_snapshots(params, traj, args.snapshots)
    if args.json:
        print(json.dumps(res, indent=2, allow_nan=False))
    else:
        _print_human(res)
        for path in (args.plot, args.trajectory, args.snapshots):
            if path:
                print(f"wrote {path}")
    return 0

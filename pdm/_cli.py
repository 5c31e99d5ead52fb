"""``pdm-sim``: the command line, a thin layer over the Python API.

Subcommands: ``run`` (here), and those registered by their own modules through ``register_cli(subparsers)``:
``sweep``/``compare`` (:mod:`pdm._sweep`), ``sensitivity``/``report`` (:mod:`pdm._report`), ``fit``
(:mod:`pdm._fit`), ``design`` (:mod:`pdm._design`). Bad input -> one line on stderr, exit code 2, nothing written.
"""

from __future__ import annotations

import argparse
import importlib
import json
import math
import os
import sys
from pathlib import Path

__all__ = ["main"]

_SUBCOMMAND_MODULES = ("pdm._sweep", "pdm._report", "pdm._fit", "pdm._design")


class UsageError(Exception):
    """A bad argument found after parsing (exit 2)."""


def setup_jax():
    """float64 everywhere and the persistent compilation cache (reused by later processes and Dask workers)."""
    cache = os.environ.get("PDM_JAX_CACHE", str(Path.home() / ".cache" / "pdm-sim" / "jax"))
    import jax

    jax.config.update("jax_enable_x64", True)
    if cache:
        jax.config.update("jax_compilation_cache_dir", cache)
        jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.5)
    return jax


def atomic_write(path: str | Path, data: bytes | str):
    """Write via a temporary file in the same folder and rename: readers never see half a file."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    mode = "wb" if isinstance(data, bytes) else "w"
    with open(tmp, mode) as fh:
        fh.write(data)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


def check_output_path(path: str | None, suffixes: tuple[str, ...], flag: str):
    if path is None:
        return
    if not path.lower().endswith(suffixes):
        raise UsageError(f"{flag}: {path!r}: must end with {' or '.join(suffixes)}")
    parent = Path(path).resolve().parent
    if not parent.is_dir():
        raise UsageError(f"{flag}: {path!r}: folder {str(parent)!r} does not exist")


# ----------------------------------------------------------------------------------------------------------- run
def _add_run(sub):
    p = sub.add_parser("run", help="simulate one object (paper model, rolling model or twin)")
    p.add_argument("config", help="YAML config (e.g. configs/paper_basic.yaml)")
    p.add_argument("--model", default="rolling", help="paper | rolling | twin (default rolling)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="PATH=VALUE")
    p.add_argument("--json", action="store_true", help="print one JSON object (SI units)")
    p.add_argument("--plot", metavar="FILE.png", help="path on the surface, theta(t), V(theta) vs (54)")
    p.add_argument("--trajectory", metavar="FILE.csv", help="t, x, y [mm] of the small wheel centre, heading")
    p.add_argument("--snapshots", metavar="FILE.png", help="six snapshots of the object on the incline")
    p.set_defaults(func=cmd_run)


def run_result(params, model: str) -> dict:
    """Everything ``pdm-sim run --json`` prints, for one parameter set (SI units)."""
    import numpy as np

    from . import _models
    from ._config import resolved_inputs
    from ._geometry import paper_geometry, tilted_geometry
    from ._metrics import STATUS, describe_flags
    from ._params import batch

    if model == "twin":
        b, axes = batch(params, {"platform.slope": [float(params.platform.slope)]})
        m = _models.evaluate(b, axes, model="twin")
        m = type(m)(*(np.asarray(x)[0] for x in m))
    else:
        m = _models.metrics(params, model)
    if model == "paper":
        g = paper_geometry(params.object)
        mass, inertia = float(g.M), np.asarray(g.inertia_matrix())
    else:
        g = tilted_geometry(params.object)
        mass, inertia = float(g.M), np.asarray(g.inertia_about_cog())

    def num(x):
        x = float(x)
        return x if math.isfinite(x) else None

    out = {"model": model}
    for k in ("R", "R_max", "d_max", "d_rel", "t_quarter", "a0", "mu_required_max", "slip_margin"):
        out[k] = num(getattr(m, k))
    out["slips"] = bool(m.slips)
    out["status"] = STATUS[int(m.status)]
    out["reason"] = describe_flags(int(m.flags))
    out["mass"] = mass
    out["inertia"] = inertia.tolist()
    out["params"] = resolved_inputs(params)
    return out


def _print_human(res: dict):
    mm, deg = 1e3, 180 / math.pi
    p = res["params"]

    def f(x, scale=1.0, unit="", fmt=".4g"):
        return "n/a" if x is None else f"{x * scale:{fmt}} {unit}".rstrip()

    print(f"model            {res['model']}")
    print(
        f"object           r_small {p['object.r_small'] * mm:g} mm, r_big {p['object.r_big'] * mm:g} mm, "
        f"b {p['object.wheel_width'] * mm:g} mm, L0 {p['object.axle_length'] * mm:g} mm, mass {res['mass']:.4g} kg"
    )
    print(f"slope            {p['platform.slope'] * deg:g} deg, mu_static {p['contact.mu_static']:g}")
    print(f"R (eq. 7)        {f(res['R'], mm, 'mm', '.1f')}")
    print(f"R_max            {f(res['R_max'], mm, 'mm', '.1f')}   (over {p['simulation.duration']:g} s)")
    print(f"d_max            {f(res['d_max'], mm, 'mm', '.1f')}   d_rel {f(res['d_rel'], 100, '%', '.3f')}")
    print(f"t_quarter        {f(res['t_quarter'], 1, 's', '.4f')}")
    print(f"a0               {f(res['a0'], 1, 'm/s^2', '.4f')}")
    print(f"mu_required_max  {f(res['mu_required_max'], 1, '', '.4f')}   margin {f(res['slip_margin'], 1, '', '.4f')}")
    print(f"status           {res['status']}" + (f" ({res['reason']})" if res["reason"] else ""))


def write_trajectory_csv(path, traj):
    """t [s], x, y [mm] of the small wheel centre on the surface (origin at its start, x along the initial axle
    towards the big wheel, y down the slope), heading [deg]."""
    import numpy as np

    t = np.asarray(traj.t)
    xy = np.asarray(traj.small_center)[:, :2] * 1e3
    heading = np.degrees(np.asarray(traj.theta))
    lines = ["t [s],x [mm],y [mm],heading [deg]"]
    lines += [f"{a:.6f},{b:.6f},{c:.6f},{d:.6f}" for a, b, c, d in zip(t, xy[:, 0], xy[:, 1], heading)]
    atomic_write(path, "\n".join(lines) + "\n")


def cmd_run(args) -> int:
    from ._config import load_config
    from ._models import MODELS

    if args.model not in MODELS:
        raise UsageError(f"--model: {args.model!r}: must be one of {', '.join(MODELS)}")
    check_output_path(args.plot, (".png",), "--plot")
    check_output_path(args.snapshots, (".png",), "--snapshots")
    check_output_path(args.trajectory, (".csv",), "--trajectory")
    params = load_config(args.config, args.overrides)
    setup_jax()
    res = run_result(params, args.model)
    if args.plot or args.trajectory or args.snapshots:
        from ._models import simulate

        traj = simulate(params, args.model)
        if args.trajectory:
            write_trajectory_csv(args.trajectory, traj)
        if args.plot:
            from ._plots import run_figure

            run_figure(params, args.model, traj, res, args.plot)
        if args.snapshots:
            from ._twin import render_snapshots  # MuJoCo's offscreen renderer, matplotlib 3-D where none works

            render_snapshots(params, traj, args.snapshots)
    if args.json:
        print(json.dumps(res, indent=2, allow_nan=False))
    else:
        _print_human(res)
        for _flag, path in (("plot", args.plot), ("trajectory", args.trajectory), ("snapshots", args.snapshots)):
            if path:
                print(f"wrote {path}")
    return 0


# ---------------------------------------------------------------------------------------------------------- main
def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="pdm-sim", description="Passive dynamic manipulation of a two-wheel object on an incline, simulated."
    )
    parser.add_argument("--version", action="version", version="pdm-sim 0.1.0")
    sub = parser.add_subparsers(dest="command", required=True)
    _add_run(sub)
    for name in _SUBCOMMAND_MODULES:
        try:
            mod = importlib.import_module(name)
        except ModuleNotFoundError as e:
            if e.name == name:
                continue
            raise
        mod.register_cli(sub)
    return parser


def main(argv=None) -> int:
    from ._units import ConfigError

    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except (ConfigError, UsageError) as e:
        print(f"pdm-sim: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("pdm-sim: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())

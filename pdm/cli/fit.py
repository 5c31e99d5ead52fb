"""``pdm-sim fit``: calibrate model parameters to tracked trajectories or summary tables (optax)."""

from __future__ import annotations

import dataclasses
import json
import sys
from pathlib import Path
from typing import Any

from ..core.errors import ConfigError, UsageError
from .common import check_output_path, free_from_flags, start_jax

__all__ = ["register"]


def register(sub):
    p = sub.add_parser("fit", help="fit model parameters to tracked trajectories or summary tables")
    p.add_argument("spec", nargs="?", help="fit spec YAML (configs/fit_*.yaml); or use --data/--base/--free")
    p.add_argument("--data", action="append", default=[], metavar="FILE.csv", help="tracked run or summary CSV")
    p.add_argument("--video", metavar="VIDEO", help="track this clip first (pdm-sim track) and fit its run; with --rig")
    p.add_argument("--rig", metavar="RIG.yaml", help="--video: the rig file")
    p.add_argument(
        "--overlay", metavar="FILE.png|mp4", help="--video: the clip with the tracked and the fitted paths drawn on"
    )
    p.add_argument("--base", metavar="CONFIG", help="base config with the fixed parameters")
    p.add_argument("--model", default=None, help="rolling | twin | paper (default rolling)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="PATH=VALUE")
    p.add_argument("--free", action="append", default=[], metavar="PATH[=INITIAL]", help="a free parameter")
    p.add_argument("--bounds", action="append", default=[], metavar="PATH=LO,HI", help="bounds of a free parameter")
    p.add_argument("--noise", metavar="VALUE", help="tracked runs: position noise (e.g. '0.5 mm'); summaries: '1%%'")
    p.add_argument(
        "--heading-noise", metavar="ANGLE", help="tracked runs: heading noise (e.g. '0.5 deg'; default 1 deg)"
    )
    p.add_argument("--no-time-offset", action="store_true", help="do not fit the release time of tracked runs")
    p.add_argument("--max-iter", type=int, default=None, help="L-BFGS iteration limit")
    p.add_argument(
        "--derivatives",
        choices=("auto", "forward", "central"),
        default=None,
        help="twin fits: central = native MuJoCo + central differences (auto, tracked runs), forward = MJX jacfwd",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object (SI units)")
    p.add_argument("--out", metavar="DIR", help="write result.json, report.md and plots here")
    p.add_argument("--overwrite", action="store_true", help="write --out into a non-empty folder not pdm-sim's")
    p.set_defaults(func=cmd_fit)


def _problem_from_flags(args):
    from ..io.config import load_config
    from ..io.measurements import read_data, sniff_kind
    from ..io.specs import build_fit_problem

    if not args.data:
        raise UsageError("fit: give a SPEC.yaml or --data FILE.csv (with --base and --free)")
    if not args.free:
        raise UsageError("fit: name at least one --free PATH[=INITIAL]")
    base = load_config(args.base, args.overrides)
    free = free_from_flags(args.free, args.bounds)
    data = []
    for f in args.data:
        entry: dict[str, Any] = {"file": f}
        if not Path(f).is_file():
            raise ConfigError("--data", f, "file does not exist")
        kind = sniff_kind(f)
        if args.heading_noise and kind != "trajectory":
            raise UsageError(f"--heading-noise: {f}: is a summary table (the heading noise is for tracked runs)")
        if args.noise or args.heading_noise:
            if kind == "trajectory":
                entry["noise"] = {"xy": args.noise} if args.noise else {}
                if args.heading_noise:
                    entry["noise"]["heading"] = args.heading_noise
            else:
                tab = read_data(f, "summary")
                entry["noise"] = {m: args.noise for m in tab.measured}
        if args.no_time_offset and kind == "trajectory":
            entry["time_offset"] = False
        data.append(entry)
    opt = {"max_iter": args.max_iter} if args.max_iter else None
    return build_fit_problem(
        base, data, free, model=args.model or "rolling", optimizer=opt, derivatives=args.derivatives or "auto"
    )


def _tracked_video(args, tmp: str):
    """--video/--rig: track the clip into a CSV in ``tmp`` and add it to --data (docs/tracking.md)."""
    from ..io.tracking import track_file, tracked_csv

    if not args.rig:
        raise UsageError("--video: give the rig file with --rig RIG.yaml")
    if args.spec:
        raise UsageError("--video: use --data/--base/--free, not a SPEC.yaml")
    tr = track_file(args.video, args.rig, progress=not args.json)
    csv = Path(tmp) / (Path(args.video).stem + "_tracked.csv")
    csv.write_text(tracked_csv(tr, args.video, args.rig))
    for f in tr.findings:  # the tracker's checks (pdm.vision.checks): flags within the accuracy
        print(f"pdm-sim fit: tracking flag: {f.message}", file=sys.stderr)
    args.data = [*args.data, str(csv)]
    args.tracked_clip = (args.video, args.rig, len(args.data) - 1)  # --overlay: the clip, rig and dataset index


def _write_overlay(args, result):
    """--overlay: the tracked clip with the fitted model's path (PNG: the last tracked frame; MP4: every frame)."""
    from ..io.files import atomic_write
    from ..io.rig import load_rig
    from ..io.tracking import track_file
    from ..io.video import probe, write_video
    from ..report.overlay import fitted_path, overlay_frames, overlay_png

    video, rig_file, i = args.tracked_clip
    tr = track_file(video, rig_file, progress=False)  # kept from the tracking above: not tracked again
    rig, path = load_rig(rig_file), fitted_path(result, i, tr)
    if args.overlay.lower().endswith(".png"):
        atomic_write(args.overlay, overlay_png(video, tr, rig, int(tr.frame[-1]), path))
    else:
        write_video(args.overlay, overlay_frames(video, tr, rig, fitted=path), probe(video).fps or 30.0)


def cmd_fit(args) -> int:
    from ..inverse.fit import fit
    from ..io.files import atomic_write
    from ..io.outputs import claim_folder, stamp_folder
    from ..io.specs import load_fit_spec
    from ..report.fit import print_human, render
    from ..runner import Phases

    if args.max_iter is not None and not 1 <= args.max_iter <= 100_000:
        raise UsageError(f"--max-iter: {args.max_iter}: must be from 1 to 100000")
    if args.rig and not args.video:
        raise UsageError("--rig: only with --video")
    if args.overlay and not (args.video or getattr(args, "tracked_clip", None)):
        raise UsageError("--overlay: only with --video")
    if args.video:
        check_output_path(args.overlay, (".png", ".mp4"), "--overlay", args.overwrite)
        import tempfile

        with tempfile.TemporaryDirectory() as tmp:
            _tracked_video(args, tmp)
            args.video = args.rig = None
            return cmd_fit(args)
    start_jax()
    if args.spec:
        if (
            args.data
            or args.free
            or args.base
            or args.bounds
            or args.noise
            or args.heading_noise
            or args.no_time_offset
        ):
            raise UsageError(
                "fit: give either SPEC.yaml or --data/--base/--free/--bounds/--noise/--heading-noise, not both"
            )
        problem = load_fit_spec(args.spec, args.overrides)
        if args.model:
            problem = dataclasses.replace(problem, model=args.model)
        if args.max_iter:
            problem.optimizer = dataclasses.replace(problem.optimizer, max_iter=args.max_iter)
        if args.derivatives:
            problem = dataclasses.replace(problem, derivatives=args.derivatives)
    else:
        problem = _problem_from_flags(args)
    if args.out:  # before the work: a folder that is not ours, or holds another fit, is refused now
        claim_folder(args.out, "fit", args.overwrite, problem.fingerprint())
    with Phases() as phase:
        phase(f"fit: {len(problem.free)} free parameters, {problem.model} model (compiling, then L-BFGS)")
        result = fit(problem)
    if args.out:
        for name, data in render(result).items():
            atomic_write(Path(args.out) / name, data)
        stamp_folder(args.out, "fit", problem.fingerprint())
    if args.overlay:
        _write_overlay(args, result)
    if args.json:
        print(json.dumps(result.to_json(), indent=2, allow_nan=False))
    else:
        print_human(result)
        if args.out:
            print(f"wrote {args.out}/report.md, result.json and plots")
        if args.overlay:
            print(f"wrote {args.overlay}")
    if not result.converged:
        print(f"pdm-sim fit: warning: {result.message}", file=sys.stderr)
        return 1
    return 0

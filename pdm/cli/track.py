"""``pdm-sim track``: a clip (or a folder of photos with times.csv) of a run -> the tracked-run CSV that
``pdm-sim fit`` reads (docs/tracking.md)."""

from __future__ import annotations

import json
import sys

from ..core.errors import UsageError
from .common import check_output_path

__all__ = ["register"]


def register(sub):
    p = sub.add_parser("track", help="track a video of a run (ArUco rig) into a tracked-run CSV for pdm-sim fit")
    p.add_argument("video", nargs="?", help="video file (mp4, ...) or a folder of photos with times.csv")
    p.add_argument("--rig", metavar="RIG.yaml", help="rig file (markers, targets, camera)")
    p.add_argument("--out", required=True, metavar="RUN.csv", help="tracked-run CSV (t, x, y, heading, sigma)")
    p.add_argument("--calibrate", metavar="BOARD.mp4", help="calibrate the camera from a ChArUco board clip instead")
    p.add_argument("--board", default="7x5", metavar="COLSxROWS", help="--calibrate: squares (default 7x5)")
    p.add_argument("--square", default="30 mm", help="--calibrate: square side (default '30 mm')")
    p.add_argument("--marker", default="22 mm", help="--calibrate: marker side (default '22 mm')")
    p.add_argument("--dictionary", default="DICT_4X4_50", help="--calibrate: ArUco dictionary (default DICT_4X4_50)")
    p.add_argument("--per-frame", action="store_true", help="a moving camera: solve its pose in every frame")
    p.add_argument(
        "--refine-intrinsics",
        action="store_true",
        help="estimate the focal length and k1 from the platform markers instead of the rig's (stated as a flag)",
    )
    p.add_argument("--overlay", metavar="FILE.png|mp4", help="the tracking drawn on the clip (PNG: the middle frame)")
    p.add_argument("--json", action="store_true", help="print one JSON summary object")
    p.add_argument("--overwrite", action="store_true", help="replace an output file pdm-sim did not write")
    p.set_defaults(func=cmd_track)


def cmd_calibrate(args) -> int:
    from ..core.errors import ConfigError
    from ..core.units import parse_quantity
    from ..io.files import atomic_write
    from ..io.rig import camera_yaml
    from ..io.video import read_frames
    from ..vision.calibrate import Board, calibrate
    from ..vision.detect import aruco_dictionary

    check_output_path(args.out, (".yaml", ".yml"), "--out", args.overwrite)
    cols, sep, rows = args.board.partition("x")
    if not (sep and cols.isdigit() and rows.isdigit() and 3 <= int(cols) <= 50 and 3 <= int(rows) <= 50):
        raise UsageError(f"--board: {args.board!r}: must be COLSxROWS, 3 to 50 each (e.g. 7x5)")
    square = parse_quantity(args.square, "length", "--square")
    marker = parse_quantity(args.marker, "length", "--marker")
    if not 0 < marker < square:
        raise ConfigError("--marker", args.marker, f"must be positive and smaller than --square ({args.square})")
    try:
        aruco_dictionary(args.dictionary)
    except KeyError:
        raise ConfigError("--dictionary", args.dictionary, "is not a cv2.aruco dictionary (e.g. DICT_4X4_50)") from None
    board = Board((int(cols), int(rows)), square, marker, args.dictionary)
    cal = calibrate((g for _t, g in read_frames(args.calibrate, timed=False)), board, args.calibrate)
    atomic_write(args.out, camera_yaml(cal.camera, cal.rms))
    K = cal.camera.K
    print(
        f"calibrated from {cal.views} views: fx {K[0, 0]:.1f} px, fy {K[1, 1]:.1f} px, centre ({K[0, 2]:.1f}, "
        f"{K[1, 2]:.1f}), reprojection error {cal.rms:.3f} px\nwrote {args.out} (use it as camera: calibration:)"
    )
    return 0


def cmd_track(args) -> int:
    import numpy as np

    from ..io.files import atomic_write
    from ..io.tracking import track_file, tracked_csv

    if args.calibrate:
        if args.video or args.rig or args.overlay:
            raise UsageError("--calibrate: give only the board clip and --out camera.yaml")
        return cmd_calibrate(args)
    if not args.video or not args.rig:
        raise UsageError("track: give VIDEO and --rig RIG.yaml (or --calibrate BOARD.mp4)")
    check_output_path(args.out, (".csv",), "--out", args.overwrite)
    check_output_path(args.overlay, (".png", ".mp4"), "--overlay", args.overwrite)
    from pathlib import Path

    clip = Path(args.video).resolve()
    for name, out in (("--out", args.out), ("--overlay", args.overlay)):
        # never the input clip, --overwrite or not (it would be replaced by what is drawn from it)
        if out and (Path(out).resolve() == clip or (Path(out).exists() and Path(out).samefile(args.video))):
            raise UsageError(f"{name}: {out}: is the input clip; give another file")
    tr = track_file(
        args.video, args.rig, args.per_frame, progress=not args.json, refine_intrinsics=args.refine_intrinsics
    )
    if len(tr.t) < 10:
        raise UsageError(f"track: {args.video}: only {len(tr.t)} frames tracked; the fit needs at least 10")
    atomic_write(args.out, tracked_csv(tr, args.video, args.rig))
    for f in tr.findings:
        print(f"pdm-sim track: flag: {f.message}", file=sys.stderr)
    after = tr.frames - int(tr.frame.min())  # frames from the release on
    if len(tr.t) < 0.5 * after:
        print(
            f"pdm-sim track: warning: only {len(tr.t)} of {after} frames after the release were tracked: the wheels' "
            "which targets a camera sees from where: docs/tracking.md, Limits",
            file=sys.stderr,
        )
    if args.overlay:
        from ..io.rig import load_rig
        from ..io.video import probe, write_video
        from ..report.overlay import overlay_frames, overlay_png

        rig = load_rig(args.rig)
        if args.overlay.lower().endswith(".png"):
            atomic_write(args.overlay, overlay_png(args.video, tr, rig, int(tr.frame[len(tr.frame) // 2])))
        else:
            write_video(args.overlay, overlay_frames(args.video, tr, rig), probe(args.video).fps or 30.0)
    summary = {
        "frames": tr.frames,
        "written": len(tr.t),
        "gaps": tr.gaps,
        "both_targets": int(np.sum(tr.both)),
        "t_release": tr.t_release,
        "camera_rms_px": float(np.nanmedian(tr.camera.rms)),
        "sigma_xy_median": float(np.median(tr.sigma_xy)),
        "out": args.out,
        "flags": [f.message for f in tr.findings],
    }
    if args.json:
        print(json.dumps(summary, allow_nan=False))
    else:
        print(
            f"tracked {len(tr.t)} of {tr.frames} frames after the release at {tr.t_release:.3f} s; {tr.gaps} gaps "
            f"(not filled); camera reprojection {summary['camera_rms_px']:.2f} px; median sigma "
            f"{summary['sigma_xy_median'] * 1e3:.2f} mm\nwrote {args.out}"
        )
        if args.overlay:
            print(f"wrote {args.overlay}")
    return 0

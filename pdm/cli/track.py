"""``pdm-sim track``: a clip (or a folder of photos with times.csv) of a run -> the tracked-run CSV that
``pdm-sim fit`` reads (docs/tracking.md)."""

from __future__ import annotations

import json

import numpy as np

from ..core.errors import UsageError
from ..io.files import atomic_write
from ..io.tracking import track_file, tracked_csv
from .common import check_output_path

__all__ = ["register"]


def register(sub):
    p = sub.add_parser("track", help="track a video of a run (ArUco rig) into a tracked-run CSV for pdm-sim fit")
    p.add_argument("video", help="video file (mp4, ...) or a folder of photos with times.csv")
    p.add_argument("--rig", required=True, metavar="RIG.yaml", help="rig file (markers, targets, camera)")
    p.add_argument("--out", required=True, metavar="RUN.csv", help="tracked-run CSV (t, x, y, heading, sigma)")
    p.add_argument("--per-frame", action="store_true", help="a moving camera: solve its pose in every frame")
    p.add_argument("--overlay", metavar="FILE.png|mp4", help="the tracking drawn on the clip (PNG: the middle frame)")
    p.add_argument("--json", action="store_true", help="print one JSON summary object")
    p.add_argument("--overwrite", action="store_true", help="replace an output file pdm-sim did not write")
    p.set_defaults(func=cmd_track)


def cmd_track(args) -> int:
    check_output_path(args.out, (".csv",), "--out", args.overwrite)
    check_output_path(args.overlay, (".png", ".mp4"), "--overlay", args.overwrite)
    tr = track_file(args.video, args.rig, args.per_frame, progress=not args.json)
    if len(tr.t) < 10:
        raise UsageError(f"track: {args.video}: only {len(tr.t)} frames tracked; the fit needs at least 10")
    atomic_write(args.out, tracked_csv(tr, args.video))
    if args.overlay:
        from ..io.rig import load_rig
        from ..io.video import probe, write_video
        from ..report.overlay import overlay_frames

        rig = load_rig(args.rig)
        if args.overlay.lower().endswith(".png"):
            import cv2

            frame = next(overlay_frames(args.video, tr, rig, only=int(tr.frame[len(tr.frame) // 2])))
            _ok, png = cv2.imencode(".png", frame[:, :, ::-1])
            atomic_write(args.overlay, png.tobytes())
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

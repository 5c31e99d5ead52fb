"""A clip and a rig file in, a tracked run out: decoding (:mod:`pdm.io.video`), ArUco detection and the tracking
numerics (:mod:`pdm.vision`), and the tracked-run CSV that :mod:`pdm.io.measurements` reads (docs/tracking.md)."""

from __future__ import annotations

import sys

import numpy as np

from ..core.errors import ConfigError
from ..vision.detect import detect, make_detector
from ..vision.track import Track, track
from .rig import load_rig
from .video import probe, read_frames

__all__ = ["LONG_CLIP", "track_file", "tracked_csv"]

LONG_CLIP = 300  # frames: a progress bar from here on (a short clip tracks in a few seconds)


def tracked_csv(tr: Track, source: str) -> str:
    """The tracked-run CSV (pdm.io.measurements): t [s], x, y [mm], heading [deg], sigma_xy [mm],
    sigma_heading [deg]; a comment header names the source, the release and the gaps."""
    lines = [
        f"# tracked by pdm-sim track from {source}: {tr.frames} frames, release at {tr.t_release:.4f} s of the clip,",
        f"# {len(tr.t)} frames written after the release, {tr.gaps} gaps (frames without a target; not filled)",
        "t [s],x [mm],y [mm],heading [deg],sigma_xy [mm],sigma_heading [deg]",
    ]
    for t, (x, y), h, s, sh in zip(
        tr.t, tr.xy * 1e3, np.degrees(tr.heading), tr.sigma_xy * 1e3, np.degrees(tr.sigma_heading)
    ):
        lines.append(f"{t:.6f},{x:.4f},{y:.4f},{h:.4f},{s:.4f},{sh:.4f}")
    return "\n".join(lines) + "\n"


def track_file(video: str, rig_path: str, per_frame: bool = False, progress: bool = True) -> Track:
    """Decode, detect and track one clip (every check before the work where possible)."""
    from tqdm import tqdm

    rig = load_rig(rig_path)
    info = probe(video)
    if rig.camera is None:
        raise ConfigError(f"{rig_path} camera", "", "the rig needs the camera's intrinsics (or calibration: FILE)")
    if (rig.camera.width, rig.camera.height) != (info.width, info.height):
        raise ConfigError(
            f"{rig_path} camera",
            f"{rig.camera.width}x{rig.camera.height}",
            f"intrinsics are for another resolution than the video's {info.width}x{info.height}",
        )
    det = make_detector(rig.dictionary)
    dets = []
    long_clip = not info.frames or info.frames >= LONG_CLIP
    bar_off = not (progress and long_clip)
    with tqdm(total=info.frames or None, desc="track", unit="frame", file=sys.stderr, disable=bar_off) as bar:
        for t, gray in read_frames(video):
            dets.append(detect(det, gray, t))
            bar.update(1)
    return track(dets, rig, rig.camera, str(video), per_frame)

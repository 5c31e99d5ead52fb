"""A clip and a rig file in, a tracked run out: decoding (:mod:`pdm.io.video`), ArUco detection and the tracking
numerics (:mod:`pdm.vision`), and the tracked-run CSV that :mod:`pdm.io.measurements` reads (docs/tracking.md)."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import NamedTuple

import numpy as np

from ..core.errors import ConfigError
from ..core.units import display
from ..vision.checks import check, refine_intrinsics
from ..vision.detect import detect, detect_near, make_detector, merge
from ..vision.track import Track, track
from .rig import load_rig
from .video import probe, read_frames

__all__ = ["LONG_CLIP", "TrackedSource", "detect_clip", "track_file", "tracked_csv", "tracked_flags", "tracked_source"]

LONG_CLIP = 300  # frames: a progress bar from here on (a short clip tracks in a few seconds)
ROI_HALF, ROI_SCALE = 160, 3  # px, x: the second look for the wheels' targets, around where they were last seen
ROI_SCALE_GAP = 4  # x: the third look, in a frame where neither look found a target


def _project_origin(d, rig, origin):
    """Image position of the rig's origin (where the object rests at the release) from this frame's platform
    markers, or None with fewer than four."""
    import cv2

    obj = [m.corners() for m in rig.markers if d.find(m.id) is not None]
    if len(obj) < 4:
        return None
    img = np.concatenate([d.find(m.id) for m in rig.markers if d.find(m.id) is not None])
    ok, rvec, tvec = cv2.solvePnP(np.concatenate(obj), img, rig.camera.K, rig.camera.dist, flags=cv2.SOLVEPNP_SQPNP)
    if not ok:
        return None
    uv, _ = cv2.projectPoints(origin, rvec, tvec, rig.camera.K, rig.camera.dist)
    return uv.reshape(2)


class TrackedSource(NamedTuple):
    """Where a tracked-run CSV came from (its header): the ``video`` and the ``rig`` file, absolute paths."""

    video: Path
    rig: Path


SOURCE_PREFIX = "# clip: "  # the header line naming the clip and the rig (read back by tracked_source)
FLAG_PREFIX = "# flag: "  # a check's finding within the accuracy (pdm.vision.checks), one line each


def tracked_csv(tr: Track, source: str, rig: str | None = None) -> str:
    """The tracked-run CSV (pdm.io.measurements): t [s], x, y [mm], heading [deg], sigma_xy [mm],
    sigma_heading [deg]; a comment header names the source, the release and the gaps, (with ``rig``) the clip
    and rig files as absolute paths, so that a fit's report can draw its fitted path on the clip, and the checks'
    flags (``# flag: ...``, :mod:`pdm.vision.checks`)."""
    lines = [
        f"# tracked by pdm-sim track from {source}: {tr.frames} frames, release at {tr.t_release:.4f} s of the clip,",
        f"# {len(tr.t)} frames written after the release, {tr.gaps} gaps (frames without a target; not filled)",
    ]
    if rig is not None:
        lines.append(f"{SOURCE_PREFIX}{Path(source).resolve()} | rig: {Path(rig).resolve()}")
    lines += [f"{FLAG_PREFIX}{f.message}" for f in tr.findings]
    lines += [
        "t [s],x [mm],y [mm],heading [deg],sigma_xy [mm],sigma_heading [deg]",
    ]
    for t, (x, y), h, s, sh in zip(
        tr.t,
        display(tr.xy, "length"),
        display(tr.heading, "angle"),
        display(tr.sigma_xy, "length"),
        display(tr.sigma_heading, "angle"),
    ):
        lines.append(f"{t:.6f},{x:.4f},{y:.4f},{h:.4f},{s:.4f},{sh:.4f}")
    return "\n".join(lines) + "\n"


def tracked_source(csv_path: str | Path) -> TrackedSource | None:
    """The clip and rig a tracked-run CSV names in its header (:func:`tracked_csv`), or None (another CSV, or
    files that are gone)."""
    try:
        with open(csv_path, encoding="utf-8") as f:
            for line in f:
                if not line.startswith("#"):
                    return None
                if line.startswith(SOURCE_PREFIX):
                    video, sep, rig = line[len(SOURCE_PREFIX) :].rstrip("\n").partition(" | rig: ")
                    src = TrackedSource(Path(video), Path(rig))
                    return src if sep and src.video.exists() and src.rig.is_file() else None
    except (OSError, UnicodeDecodeError):
        return None
    return None


def tracked_flags(csv_path: str | Path) -> list[str]:
    """The checks' flags (``# flag: ...`` lines) in a tracked-run CSV's header (:func:`tracked_csv`); none for
    another CSV or an unreadable file."""
    out = []
    try:
        with open(csv_path, encoding="utf-8") as f:
            for line in f:
                if not line.startswith("#"):
                    break
                if line.startswith(FLAG_PREFIX):
                    out.append(line[len(FLAG_PREFIX) :].rstrip("\n"))
    except (OSError, UnicodeDecodeError):
        return []
    return out


_CACHE: dict[tuple, Track] = {}  # the last clip tracked in this process (a fit's report draws it again)


def track_file(
    video: str, rig_path: str, per_frame: bool = False, progress: bool = True, refine_intrinsics: bool = False
) -> Track:
    """Decode, detect and track one clip (every check before the work where possible; ``refine_intrinsics``: the
    focal length and k1 from the platform instead of the rig's, :func:`pdm.vision.checks.refine_intrinsics`, stated
    as a flag). The last result is kept
    for the same files (paths, sizes and modification times) in this process: ``fit --video`` tracks, fits and
    then draws the clip with the fitted path without tracking it twice."""

    def stamp(f):
        st = Path(f).stat()
        return (str(Path(f).resolve()), st.st_size, st.st_mtime_ns)

    try:
        key = (stamp(video), stamp(rig_path), per_frame, refine_intrinsics)
    except OSError:
        key = None  # a missing file: the checks below say so
    if key is not None and key in _CACHE:
        return _CACHE[key]
    tr = _track_file(video, rig_path, per_frame, progress, refine_intrinsics)
    if key is not None:
        _CACHE.clear()
        _CACHE[key] = tr
    return tr


def _track_file(video: str, rig_path: str, per_frame: bool, progress: bool, refine: bool = False) -> Track:
    rig = load_rig(rig_path)
    dets, diffs = detect_clip(video, rig, rig_path, progress)
    refined = ()
    if refine:
        cam, flag = refine_intrinsics(dets, rig, rig.camera, str(video))
        rig, refined = rig._replace(camera=cam), (flag,)
    tr = track(dets, rig, rig.camera, str(video), per_frame)
    found = refined + check(dets, tr, rig, rig.camera, diffs, str(video))
    refused = next((f for f in found if f.refuse), None)
    if refused is not None:
        raise ConfigError(str(video), f"{len(dets)} frames", refused.message)
    return tr._replace(findings=found)


DIFF_STEP = 4  # px: the image difference between frames (the repeated-frame check) on every 4th pixel


def detect_clip(video: str, rig, rig_path: str = "", progress: bool = False):
    """(per-frame Detections, per-frame image differences (F,): the mean absolute grey difference to the frame
    before on a 1-in-``DIFF_STEP`` grid, NaN for the first) of a clip: the whole frame, then the looks around the
    targets' last place (docs/tracking.md)."""
    from tqdm import tqdm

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
    dets, diffs, prev = [], [], None
    target_ids = [t.id for t in rig.targets]
    last = None  # image position of the last target seen: the object moves a few pixels a frame
    origin = np.array([[0.0, 0.0, np.mean([t.height for t in rig.targets])]])
    long_clip = not info.frames or info.frames >= LONG_CLIP
    bar_off = not (progress and long_clip)
    with tqdm(total=info.frames or None, desc="track", unit="frame", file=sys.stderr, disable=bar_off) as bar:
        for t, gray in read_frames(video):
            d = detect(det, gray, t)
            if not all(i in d.ids for i in target_ids):
                centre = last if last is not None else _project_origin(d, rig, origin)
                if centre is not None:
                    d = merge(d, detect_near(det, gray, centre, ROI_HALF, ROI_SCALE, t))
                    if last is not None and not any(i in d.ids for i in target_ids):
                        # still a gap: a third look, magnified more (found about half of the sporadic misses
                        # of a 20-30 px target in rendered clips; only in frames that would be gaps)
                        d = merge(d, detect_near(det, gray, centre, ROI_HALF, ROI_SCALE_GAP, t))
            seen = [d.find(i) for i in target_ids if d.find(i) is not None]
            if seen:
                last = np.mean([c.mean(axis=0) for c in seen], axis=0)
            dets.append(d)
            small = gray[::DIFF_STEP, ::DIFF_STEP].astype(np.int16)
            diffs.append(np.nan if prev is None else float(np.mean(np.abs(small - prev))))
            prev = small
            bar.update(1)
    return dets, np.array(diffs)

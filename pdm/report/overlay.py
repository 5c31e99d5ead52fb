"""What the tracker saw, drawn on the clip (``pdm-sim track --overlay``): the surface frame (x red, y green, 100 mm
each, from the rig's origin), the platform markers it used, the small wheel's tracked path so far (projected at its
height above the surface) and the current point with its 3-sigma circle."""

from __future__ import annotations

from collections.abc import Iterator

import cv2
import numpy as np

from ..io.video import read_frames
from ..vision.camera import project
from ..vision.rig import Rig
from ..vision.track import Track

__all__ = ["overlay_frames"]


def overlay_frames(video: str, tr: Track, rig: Rig, only: int | None = None) -> Iterator[np.ndarray]:
    """RGB frames (h, w, 3) of ``video`` with the tracking drawn on; ``only``: just that frame index."""
    cam = rig.camera
    small = rig.target("small")
    height = small.height if small is not None else 0.0
    path3 = np.concatenate([tr.xy_surface, np.full((len(tr.t), 1), height)], axis=1)
    by_frame = {int(f): k for k, f in enumerate(tr.frame)}
    axes = np.array([[0, 0, 0], [0.1, 0, 0], [0, 0.1, 0]], float)
    for i, (_t, gray) in enumerate(read_frames(video)):
        if only is not None and i != only:
            continue
        img = cv2.cvtColor(gray, cv2.COLOR_GRAY2RGB)
        R, t = tr.camera.R[i], tr.camera.t[i]
        if np.all(np.isfinite(R)):
            o, x, y = project(axes, cam, R, t).round().astype(int)
            cv2.arrowedLine(img, tuple(o), tuple(x), (230, 40, 40), 2, cv2.LINE_AA, tipLength=0.15)
            cv2.arrowedLine(img, tuple(o), tuple(y), (40, 180, 40), 2, cv2.LINE_AA, tipLength=0.15)
            for m in rig.markers:
                c = project(m.corners(), cam, R, t).round().astype(np.int32)
                cv2.polylines(img, [c], True, (40, 120, 230), 1, cv2.LINE_AA)
            done = tr.frame <= i
            if done.any():
                pts = project(path3[done], cam, R, t).round().astype(np.int32)
                cv2.polylines(img, [pts], False, (250, 200, 0), 2, cv2.LINE_AA)
            if i in by_frame:
                k = by_frame[i]
                uv = project(path3[k : k + 1], cam, R, t)[0]
                r_px = 3 * tr.sigma_xy[k] * cam.K[0, 0] / np.linalg.norm(path3[k] + R.T @ t)
                cv2.circle(img, tuple(uv.round().astype(int)), max(2, int(r_px)), (255, 0, 255), 1, cv2.LINE_AA)
        cv2.putText(img, f"frame {i}", (10, 24), cv2.FONT_HERSHEY_SIMPLEX, 0.7, (255, 255, 255), 2, cv2.LINE_AA)
        yield img
        if only is not None:
            return

"""What the tracker saw, drawn on the clip (``pdm-sim track --overlay``, ``pdm-sim fit --video --overlay``, the
fit report): the surface frame (x red, y green, 100 mm each, from the rig's origin), the platform markers it used,
the small wheel's tracked path so far (yellow, projected at its height above the surface), the current point with
its 3-sigma circle and, after a fit, the fitted model's path of the small wheel's centre (cyan, up to the frame's
time)."""

from __future__ import annotations

from collections.abc import Iterator
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

if TYPE_CHECKING:  # the fit report imports this module: OpenCV and PyAV load only when a clip is drawn
    from ..vision.rig import Rig
    from ..vision.track import Track

__all__ = ["FittedPath", "fit_overlay_png", "fitted_path", "overlay_frames", "overlay_png", "with_fit_overlays"]

FIT_COLOUR = (0, 230, 255)  # RGB: the fitted model's path (cyan), apart from the tracked path's yellow


class FittedPath(NamedTuple):
    """The fitted model's small-wheel centre in the rig's surface frame: ``t`` (n,) [s] in the clip's time,
    ``xy`` (n, 2) [m]; ``label`` names the model in the picture."""

    t: np.ndarray
    xy: np.ndarray
    label: str


def overlay_frames(
    video: str, tr: Track, rig: Rig, only: int | None = None, fitted: FittedPath | None = None
) -> Iterator[np.ndarray]:
    """RGB frames (h, w, 3) of ``video`` with the tracking (and the ``fitted`` path) drawn on; ``only``: just that
    frame index."""
    import cv2

    from ..io.video import read_frames
    from ..vision.camera import project

    cam = rig.camera
    height = rig.axle_line()[0]  # the small wheel's centre's height: where the axle line meets it
    path3 = np.concatenate([tr.xy_surface, np.full((len(tr.t), 1), height)], axis=1)
    fit3 = None
    if fitted is not None:
        fit3 = np.concatenate([fitted.xy, np.full((len(fitted.t), 1), height)], axis=1)
    by_frame = {int(f): k for k, f in enumerate(tr.frame)}
    axes = np.array([[0, 0, 0], [0.1, 0, 0], [0, 0.1, 0]], float)
    for i, (t_clip, gray) in enumerate(read_frames(video)):
        if only is not None and i != only:
            continue
        img = cv2.cvtColor(gray, cv2.COLOR_GRAY2RGB)
        R, t = tr.camera.R[i], tr.camera.t[i]
        if np.all(np.isfinite(R)):
            o, x, y = project(axes, cam, R, t).round().astype(int)
            cv2.arrowedLine(img, tuple(o), tuple(x), (230, 40, 40), 2, cv2.LINE_AA, tipLength=0.15)
            cv2.arrowedLine(img, tuple(o), tuple(y), (40, 180, 40), 2, cv2.LINE_AA, tipLength=0.15)
            for tip, name, colour in ((x, "x", (230, 40, 40)), (y, "y", (40, 180, 40))):  # the surface frame's axes
                cv2.putText(
                    img,
                    name,
                    tuple((tip + 0.25 * (tip - o) - [5, -5]).astype(int)),
                    cv2.FONT_HERSHEY_SIMPLEX,
                    0.6,
                    colour,
                    2,
                    cv2.LINE_AA,
                )
            for m in rig.markers:
                c = project(m.corners(), cam, R, t).round().astype(np.int32)
                cv2.polylines(img, [c], True, (40, 120, 230), 1, cv2.LINE_AA)
            if fit3 is not None:
                upto = fitted.t <= t_clip + 1e-9
                if upto.sum() >= 2:
                    pts = project(fit3[upto], cam, R, t).round().astype(np.int32)
                    cv2.polylines(img, [pts], False, FIT_COLOUR, 2, cv2.LINE_AA)
                cv2.putText(
                    img, f"fitted ({fitted.label})", (10, 52), cv2.FONT_HERSHEY_SIMPLEX, 0.7, FIT_COLOUR, 2, cv2.LINE_AA
                )
            cv2.putText(
                img, "tracked (circle: 3 sigma)", (10, 80 if fit3 is not None else 52),
                cv2.FONT_HERSHEY_SIMPLEX, 0.7, (250, 200, 0), 2, cv2.LINE_AA,
            )  # fmt: skip
            done = tr.frame <= i
            if done.any():
                pts = project(path3[done], cam, R, t).round().astype(np.int32)
                cv2.polylines(img, [pts], False, (250, 200, 0), 1 if fit3 is not None else 2, cv2.LINE_AA)
            if i in by_frame:
                k = by_frame[i]
                uv = project(path3[k : k + 1], cam, R, t)[0]
                r_px = 3 * tr.sigma_xy[k] * cam.K[0, 0] / np.linalg.norm(path3[k] + R.T @ t)
                cv2.circle(img, tuple(uv.round().astype(int)), max(2, int(r_px)), (255, 0, 255), 1, cv2.LINE_AA)
        cv2.putText(img, f"frame {i}", (10, 24), cv2.FONT_HERSHEY_SIMPLEX, 0.7, (255, 255, 255), 2, cv2.LINE_AA)
        yield img
        if only is not None:
            return


def overlay_png(video: str, tr: Track, rig: Rig, frame: int, fitted: FittedPath | None = None) -> bytes:
    """One overlay frame (:func:`overlay_frames`) as PNG bytes."""
    import cv2

    img = next(overlay_frames(video, tr, rig, only=frame, fitted=fitted))
    _ok, png = cv2.imencode(".png", img[:, :, ::-1])
    return png.tobytes()


def fitted_path(result, i: int, tr: Track, n: int = 300) -> FittedPath:
    """The fitted model's small-wheel centre for tracked dataset ``i`` of a fit ``result`` (``problem.
    track_prediction``: the data's frame, t = 0 at the release), moved back to the rig's surface frame and the
    clip's time by the track ``tr`` it came from (the rest position and the release time it found)."""
    run = result.problem.datasets[i].data
    tt = np.linspace(float(run.t[0]), float(run.t[-1]), n)
    _, xy = result.problem.track_prediction(result.x, i, tt)
    shift = tr.xy_surface[0] - tr.xy[0]  # the output frame is the surface frame moved to the rest position
    return FittedPath(tt + tr.t_release, np.asarray(xy)[:, :2] + shift, result.model)


def fit_overlay_png(result, i: int) -> bytes | None:
    """The last tracked frame of the clip behind tracked dataset ``i`` with the tracked and the fitted paths, as
    PNG bytes; None when the data file does not name a clip and rig that are still there (a CSV not made by
    ``pdm-sim track``, or moved files)."""
    from ..io.rig import load_rig
    from ..io.tracking import track_file, tracked_source

    d = result.problem.datasets[i]
    src = tracked_source(d.data.source) if d.kind == "trajectory" and d.data.source else None
    if src is None:
        return None
    tr = track_file(str(src.video), str(src.rig), progress=False)  # the same process's track: kept, not redone
    return overlay_png(str(src.video), tr, load_rig(src.rig), int(tr.frame[-1]), fitted_path(result, i, tr))


def with_fit_overlays(result, figs: dict[str, bytes]) -> dict[str, bytes]:
    """The fit report's figures with ``overlay_<label>.png`` (:func:`fit_overlay_png`) placed right after each
    tracked dataset's ``residuals_<label>.png``, for the datasets tracked from a clip."""
    extra = {}
    for i, d in enumerate(result.problem.datasets):
        png = fit_overlay_png(result, i)
        if png is not None:
            extra["".join(c if c.isalnum() or c in "-_" else "_" for c in d.label)] = png
    if not extra:
        return figs
    out = {}
    for name, data in figs.items():
        out[name] = data
        safe = name.removeprefix("residuals_").removesuffix(".png")
        if name.startswith("residuals_") and safe in extra:
            out[f"overlay_{safe}.png"] = extra.pop(safe)
    out.update({f"overlay_{k}.png": v for k, v in extra.items()})
    return out

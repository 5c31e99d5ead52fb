"""The tracker's checks of its rig and its clip (issue 29; docs/tracking.md, "Checks"): numerics on a clip's
detections and its track, never files.

Every check compares what the rig file says with what the clip itself measures and, where they disagree by more
than the measurement's noise, states the disagreement in one line (:class:`Finding`) together with how far the
tracked path would move if the clip's reading were used instead of the rig's (``shift``): a disagreement that
moves the path by more than the tracking's stated accuracy (``ACCURACY``, 1 mm) is a refusal, a smaller one a flag
(the tracked CSV's header, stderr). The checks:

* :func:`check_markers` -- each platform marker's centre against the camera pose the others give (a marker
  measured wrongly, two markers' centres swapped);
* :func:`check_intrinsics` -- the focal length and k1 against the platform's residual pattern (a wrong fovy, a
  distortion the lens does not have);
* :func:`check_geometry` -- the targets' places along the axle (axle_length, offsets) and their heights against
  the spacing of the tracked cards;
* :func:`check_times` -- the time stamps against the motion (time going backwards, a clip played backwards,
  repeated or swapped frames, an acceleration at the release no incline gives, a run longer than a run can be,
  gaps);
* :func:`distortion_problem` -- a distortion that is no lens (used when the rig is read).

:func:`check` runs them all on a tracked clip and returns the findings; the caller refuses on the first refusal.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import cv2
import numpy as np

from ..core.geometry import G0
from .camera import camera_center, project, rays_to_plane, undistort
from .detect import Detections, square_center
from .rig import CameraModel, Rig
from .track import Track, _axle_line, _axle_tilt, _frame_row, camera_pose

__all__ = [
    "ACCURACY",
    "Finding",
    "check",
    "check_geometry",
    "check_intrinsics",
    "check_markers",
    "check_times",
    "distortion_problem",
    "path_shift",
    "refine_intrinsics",
]

ACCURACY = 1e-3  # m: the tracking's stated accuracy; a check whose finding moves the path more than this refuses
FLAG_SHIFT = 0.3e-3  # m: a significant disagreement that moves the path less than this is not worth a flag
SAMPLE_FRAMES = 12  # frames on which a finding's path shift is measured (rest frame + frames over the run)
MARKER_OFF = 3e-3  # m: a marker whose centre the others place further off is named (clean clip: <= 1.2 mm)
MARKER_DROP = 0.5  # a marker whose removal cuts the pose's rms by this factor is left out of the pose
GREEDY_MAX = 12  # up to this many markers every one is tried out of the pose; beyond, the worst under the pose
GEOM_OFF = 3e-3  # m: a target's place along the axle off by more than this is named (shipped clip: 1.5 mm)
HEIGHT_SCALE = 0.004  # the cards' spacing along the axle scaled by more than this: heights (clean: < 0.1 %)
ACC_MAX = G0  # m/s^2: no incline accelerates an object from rest faster than g
ACC_MIN = 0.005  # m/s^2: a rolling object on a 0.05 deg incline (2/3 g sin); slower: the time stamps are wrong
RUN_MAX = 600.0  # s: the longest run the simulator integrates (pdm.core limits)
GAP_RATIO = 3.0  # a frame interval this many times the median is a gap (flagged)
REPEAT_DIFF = 0.25  # a frame differing from the one before by less than this fraction of the moving frames' median
REPEAT_STEP = 0.3  # ... and moving less than this fraction of its neighbours' steps is a repeated frame
STEP_MIN = 1e-3  # m: only frames whose neighbours move at least this far per frame are checked for repeats
BACK_STEP = 1e-3  # m: a step this far back along the path (and 3 sigma of a step) is two frames out of order
SLOWING = 0.5  # the last quarter's speed under this fraction of the first quarter's (after the release): backwards


class Finding(NamedTuple):
    """One check's result: ``check`` ('markers', 'intrinsics', 'geometry', 'times'), the one-line ``message``
    (what is off and by how much), ``refuse`` (the tracked path would be off by more than ``ACCURACY``) and
    ``shift`` [m], how far the path moves when the clip's reading replaces the rig's (NaN where the check does
    not move the path but invalidates the times)."""

    check: str
    message: str
    refuse: bool
    shift: float = float("nan")


def _mm(v) -> str:
    return f"{float(v) * 1e3:.1f} mm"


# --- the path under another rig or camera -------------------------------------------------------------------


def _sample(dets: Sequence[Detections], tr: Track, rig: Rig) -> np.ndarray:
    """Frame indices for the path shift: the last rest frame with a target, then frames spread over the run."""
    ids = [t.id for t in rig.targets]
    first = int(tr.frame.min())
    rest = [i for i in range(first) if any(i_ in dets[i].ids for i_ in ids)]
    run = tr.frame[np.linspace(0, len(tr.frame) - 1, min(SAMPLE_FRAMES - 1, len(tr.frame))).round().astype(int)]
    return np.array(([rest[-1]] if rest else []) + [int(i) for i in run if not rest or i != rest[-1]])


def _path(dets, idx, rig: Rig, cam: CameraModel, source: str, per_frame: bool = False) -> np.ndarray:
    """The small wheel's centre (k, 2) [m] at frames ``idx`` tracked with ``rig`` and ``cam`` (the pose pooled
    over the whole clip, or per frame), counted from the first of them; NaN rows where a frame gives none."""
    from ..core.errors import ConfigError

    try:
        fit = camera_pose(dets, rig, cam, source, per_frame=per_frame)
    except ConfigError:
        return np.full((len(idx), 2), np.nan)
    alpha = _axle_tilt(rig)
    p_rms = float(np.nanmedian(fit.rms))
    out = np.full((len(idx), 2), np.nan)
    for k, i in enumerate(idx):
        row = _frame_row(int(i), dets[int(i)], rig, cam, fit.R[i], fit.t[i], p_rms, alpha)
        if row is not None:
            out[k] = row[2:4]
    return out - out[0]


def path_shift(
    dets, idx, a: tuple[Rig, CameraModel], b: tuple[Rig, CameraModel], source: str = "", per_frame: bool = False
) -> float:
    """The largest difference [m] between the paths (counted from the first frame of ``idx``) tracked with rig and
    camera ``a`` and with ``b`` over frames ``idx``: how far a finding moves the result (NaN: no frame to compare,
    no finding)."""
    d = np.linalg.norm(_path(dets, idx, *a, source, per_frame) - _path(dets, idx, *b, source, per_frame), axis=1)
    d = d[np.isfinite(d)]
    return float(d.max()) if d.size else float("nan")


def _finding(check: str, message: str, shift: float) -> Finding | None:
    if not shift > FLAG_SHIFT:
        return None
    refuse = bool(shift > ACCURACY)
    tail = f"tracked with the rig as it is, the path would be {_mm(shift)} off"
    return Finding(check, f"{message}; {tail}" + ("" if refuse else " (within the 1 mm accuracy)"), refuse, shift)


# --- platform markers --------------------------------------------------------------------------------------


def _median_corners(dets: Sequence[Detections], rig: Rig) -> dict[int, np.ndarray]:
    """Each platform marker's corners (4, 2), the median over the frames that show four markers or more (a fixed
    camera: one view, its noise averaged)."""
    ok = [d for d in dets if np.isin(d.ids, rig.marker_ids).sum() >= 4]
    out = {}
    for m in rig.markers:
        cs = [c for c in (d.find(m.id) for d in ok) if c is not None]
        if cs:
            out[m.id] = np.median(np.array(cs), axis=0)
    return out


def _pose(markers, corners, cam):
    """(R, t, rms px) of the camera from the markers' median corners."""
    obj = np.concatenate([m.corners() for m in markers])
    img = np.concatenate([corners[m.id] for m in markers])
    _ok, rvec, tvec = cv2.solvePnP(obj, img, cam.K, cam.dist, flags=cv2.SOLVEPNP_SQPNP)
    rvec, tvec = cv2.solvePnPRefineLM(obj, img, cam.K, cam.dist, rvec, tvec)
    R, t = cv2.Rodrigues(rvec)[0], tvec.reshape(3)
    return R, t, float(np.sqrt(np.mean(np.sum((project(obj, cam, R, t) - img) ** 2, axis=1))))


def _consistent(markers, corners, cam):
    """The markers that agree with one another: the pose of all of them, then, while leaving one out cuts the
    rms by ``MARKER_DROP`` or more (and three stay: twelve corners give a pose), the worst left out (the one whose
    removal helps most; over ``GREEDY_MAX`` markers, the one worst under the current pose)."""
    keep = list(markers)
    R, t, rms = _pose(keep, corners, cam)
    while len(keep) > 3:
        if len(keep) <= GREEDY_MAX:
            trials = [(_pose([o for o in keep if o.id != m.id], corners, cam)[2], k) for k, m in enumerate(keep)]
            best, k = min(trials)
        else:  # many markers: the one worst under the pose of all, one solve a step (886 markers: not 886^2)
            err = [
                float(np.sqrt(np.mean(np.sum((project(m.corners(), cam, R, t) - corners[m.id]) ** 2, 1)))) for m in keep
            ]
            k = int(np.argmax(err))
            best = _pose([o for i, o in enumerate(keep) if i != k], corners, cam)[2]
        if best > MARKER_DROP * rms:
            break
        keep.pop(k)
        R, t, rms = _pose(keep, corners, cam)
    return keep


def check_markers(dets, tr: Track, rig: Rig, cam: CameraModel, source: str = "") -> tuple[list[Finding], Rig]:
    """Each platform marker's centre as the camera pose of the markers that agree with one another places it
    (its median square's centre, undistorted, met with the surface) against the rig's: a marker further off than
    ``MARKER_OFF`` is named with the offset implied (and, where it sits where another marker should, the swap).
    Returns the findings and the rig with the clip's centres (for the other checks). Needs five markers in view
    (four give the pose and nothing to check it by)."""
    corners = _median_corners(dets, rig)
    ms = [m for m in rig.markers if m.id in corners]
    if len(ms) < 5 or tr.camera.moving:
        return [], rig
    keep = _consistent(ms, corners, cam)
    R, t, _ = _pose(keep, corners, cam)
    found = {}
    for m in ms:
        c = rays_to_plane(square_center(undistort(corners[m.id], cam))[None], cam, R, t, 0.0)[0, :2]
        if np.all(np.isfinite(c)) and np.linalg.norm(c - m.center) > MARKER_OFF:
            found[m.id] = c
    if not found:
        return [], rig
    fixed = rig._replace(markers=tuple(m._replace(center=tuple(found.get(m.id, m.center))) for m in rig.markers))
    parts = []
    for m in (m for m in ms if m.id in found):
        c = found[m.id]
        swap = next(
            (o.id for o in ms if o.id != m.id and np.linalg.norm(c - o.center) < max(MARKER_OFF, 0.1 * o.size)), None
        )
        parts.append(
            f"marker {m.id} is at ({c[0] * 1e3:.1f}, {c[1] * 1e3:.1f}) mm by the others, "
            f"{_mm(np.linalg.norm(c - m.center))} from its stated centre ({m.center[0] * 1e3:.1f}, "
            f"{m.center[1] * 1e3:.1f}) mm" + (f" (where marker {swap} should be: swapped?)" if swap is not None else "")
        )
    shift = path_shift(dets, _sample(dets, tr, rig), (rig, cam), (fixed, cam), source)
    f = _finding("markers", "platform: " + "; ".join(parts), shift)
    return ([f] if f else []), fixed


# --- intrinsics --------------------------------------------------------------------------------------------


def _scaled(cam: CameraModel, s: float, k1: float) -> CameraModel:
    K = cam.K.copy()
    K[0, 0] *= s
    K[1, 1] *= s
    d = cam.dist.copy()
    d[0] = k1
    return cam._replace(K=K, dist=d)


def _refit(markers, corners, cam: CameraModel, fix_k1: bool = False):
    """(focal scale s, k1, their sigmas, rms px) from the platform's median corners: the pose, a common scale on
    fx and fy and k1 free (``fix_k1``: the rig's, sigma 0; the principal point and the other distortion terms the
    rig's: one view of a plane fixes no more), by least squares from k1 = the rig's and from 0, the better kept."""
    from scipy.optimize import least_squares

    obj = np.concatenate([m.corners() for m in markers])
    img = np.concatenate([corners[m.id] for m in markers])
    k1_rig = float(cam.dist[0])

    def resid(x):
        c = _scaled(cam, np.exp(x[6]), k1_rig if fix_k1 else x[7])
        uv, _ = cv2.projectPoints(obj.reshape(-1, 1, 3), x[:3], x[3:6], c.K, c.dist)
        return (uv.reshape(-1, 2) - img).ravel()

    best = None
    for k1 in {k1_rig} if fix_k1 else {k1_rig, 0.0}:
        R, t, _ = _pose(markers, corners, _scaled(cam, 1.0, k1))
        x0 = np.concatenate([cv2.Rodrigues(R)[0].ravel(), t, [0.0] if fix_k1 else [0.0, k1]])
        sol = least_squares(resid, x0, method="lm", x_scale="jac")
        if best is None or sol.cost < best.cost:
            best = sol
    J = best.jac
    s2 = 2 * best.cost / max(J.shape[0] - J.shape[1], 1)
    try:
        sd = np.sqrt(np.abs(np.diag(np.linalg.inv(J.T @ J) * s2)))
    except np.linalg.LinAlgError:
        sd = np.full(J.shape[1], np.inf)
    k1 = k1_rig if fix_k1 else float(best.x[7])
    sd_k1 = 0.0 if fix_k1 else float(sd[7])
    return float(np.exp(best.x[6])), k1, float(sd[6]), sd_k1, float(np.sqrt(s2 / 2))


def check_intrinsics(dets, tr: Track, rig: Rig, cam: CameraModel, source: str = "") -> list[Finding]:
    """The rig's focal length and k1 against those the platform's corners give (:func:`_refit`): where they
    differ by more than 3 sigma, the path tracked with the clip's camera is compared with the rig's. Needs five
    markers in view and a fixed camera."""
    corners = _median_corners(dets, rig)
    ms = [m for m in rig.markers if m.id in corners]
    if len(ms) < 5 or tr.camera.moving:
        return []
    ms = _consistent(ms, corners, cam)
    s, k1, sd_s, sd_k1, _rms = _refit(ms, corners, cam)
    k1_rig = float(cam.dist[0])
    if not (abs(np.log(s)) > 3 * sd_s or abs(k1 - k1_rig) > 3 * sd_k1):
        return []
    est = _scaled(cam, s, k1)
    shift = path_shift(dets, _sample(dets, tr, rig), (rig, cam), (rig, est), source)
    fy_rig = float(cam.K[1, 1])
    msg = (
        f"camera: the platform's corners give fx {s * float(cam.K[0, 0]):.0f}, fy {s * fy_rig:.0f} px (fovy "
        f"{np.degrees(est.fovy):.2f} deg, +/- {100 * sd_s:.1f} %) and k1 {k1:+.3f} (+/- {sd_k1:.3f}); the rig says "
        f"fx {float(cam.K[0, 0]):.0f}, fy {fy_rig:.0f} px (fovy {np.degrees(cam.fovy):.2f} deg) and k1 {k1_rig:+.3f}"
        " (calibrate the camera: pdm-sim track --calibrate)"
    )
    f = _finding("intrinsics", msg, shift)
    return [f] if f else []


REFINE_MAX_SD = 0.01  # the refined focal length's sigma / f above this: the platform does not determine it


def refine_intrinsics(dets, rig: Rig, cam: CameraModel, source: str = "") -> tuple[CameraModel, Finding]:
    """``--refine-intrinsics``: the camera with the focal scale and k1 the platform's corners give
    (:func:`_refit`, from the markers that agree with one another; k1 only where it differs from the rig's by
    more than 3 sigma, else the rig's, the scale alone), and the flag stating them and how well they are
    determined. Raises ConfigError (one line) with fewer than four markers in view or a focal length
    determined worse than ``REFINE_MAX_SD``."""
    from ..core.errors import ConfigError

    corners = _median_corners(dets, rig)
    ms = [m for m in rig.markers if m.id in corners]
    if len(ms) < 4:
        raise ConfigError(source, f"{len(ms)} markers", "--refine-intrinsics needs four platform markers in view")
    if len(ms) >= 5:
        ms = _consistent(ms, corners, cam)
    s, k1, sd_s, sd_k1, rms = _refit(ms, corners, cam)
    if not abs(k1 - float(cam.dist[0])) > 3 * sd_k1:  # k1 not told apart from the rig's: keep it, the scale alone
        s, k1, sd_s, sd_k1, rms = _refit(ms, corners, cam, fix_k1=True)
    if not sd_s <= REFINE_MAX_SD:
        raise ConfigError(
            source,
            f"{len(ms)} markers",
            f"--refine-intrinsics: the platform does not determine the focal length (+/- {100 * sd_s:.1f} %, more "
            f"than {100 * REFINE_MAX_SD:g} %): calibrate the camera (pdm-sim track --calibrate)",
        )
    est = _scaled(cam, s, k1)
    msg = (
        f"intrinsics refined from the platform ({len(ms)} markers, {rms:.2f} px rms): fx {est.K[0, 0]:.1f}, fy "
        f"{est.K[1, 1]:.1f} px (+/- {100 * sd_s:.2f} %; the rig's {cam.K[0, 0]:.1f}, {cam.K[1, 1]:.1f}), "
        + (
            f"k1 the rig's {k1:+.4f} (the platform does not tell it apart)"
            if sd_k1 == 0.0
            else f"k1 {k1:+.4f} (+/- {sd_k1:.4f}; the rig's {float(cam.dist[0]):+.4f})"
        )
        + "; the principal point and the other terms the rig's"
    )
    return est, Finding("intrinsics", msg, False)


def distortion_problem(cam: CameraModel) -> str | None:
    """Why ``cam``'s distortion is no lens, or None: within the circle the image's edges inscribe about the
    principal point, the radial mapping must be monotone and change that circle's radius by less than a factor of
    two (k1 = 100 puts a 40 deg lens's view into a 15 deg cone). Outside it a calibration's k2, k3 often turn the
    mapping back where the board never was (a 12-view calibration's k3 -4.8 folds at the image's corner), so the
    corners are not asked."""
    if not np.any(cam.dist):
        return None
    K = cam.K
    c = K[:2, 2]
    edges = np.array(
        [c[0] / K[0, 0], (cam.width - 1 - c[0]) / K[0, 0], c[1] / K[1, 1], (cam.height - 1 - c[1]) / K[1, 1]]
    )
    r_in = float(edges.min())
    if not r_in > 0:
        return None
    r = np.linspace(0.0, 3.0 * r_in, 901)[1:]
    pts = np.stack([r, np.zeros_like(r), np.ones_like(r)], axis=1)  # radial terms: any direction (tangential small)
    uv, _ = cv2.projectPoints(pts.reshape(-1, 1, 3), np.zeros(3), np.zeros(3), np.eye(3), cam.dist)
    rd = np.linalg.norm(uv.reshape(-1, 2), axis=1)
    reach = np.flatnonzero(rd >= r_in)
    end = int(reach[0]) + 1 if reach.size else len(r)
    if not np.all(np.isfinite(rd[:end])) or np.any(np.diff(rd[:end]) <= 0):
        return "folds the image (its radial mapping turns back inside the picture)"
    ratio = float(r[reach[0]] / r_in) if reach.size else 3.0
    if not 0.5 <= ratio <= 2.0:
        return (
            f"puts the edge of the picture at {ratio:.2f} x its undistorted distance from the centre (k1 "
            f"{cam.dist[0]:+.3g}): no lens does"
        )
    return None


# --- targets along the axle --------------------------------------------------------------------------------


def _along(tr: Track, rig: Rig) -> np.ndarray:
    """(rows, targets) each seen target's place along the axle as tracked (``tr.targets_xy``) less the rig's, with
    the row's common part removed (the line's origin is free) [m]; NaN where not seen or the row's targets span
    less than 20 mm of the axle."""
    pos_all = np.array([rig.axle_position(t) for t in rig.targets])
    out = np.full((len(tr.t), len(rig.targets)), np.nan)
    if tr.targets_xy is None:
        return out
    for k, pts_all in enumerate(tr.targets_xy):
        js = np.flatnonzero(np.all(np.isfinite(pts_all), axis=1))
        if len(js) < 2 or np.ptp(pos_all[js]) < 0.02:
            continue
        pos, pts = pos_all[js], pts_all[js]
        _c, e, _s, _h = _axle_line(pos, pts, np.ones(len(js)))
        u = (pts - pts.mean(0)) @ e  # places along the axle, as tracked
        out[k, js] = u - (pos - pos.mean())
    return out


def check_geometry(dets, tr: Track, rig: Rig, cam: CameraModel, source: str = "") -> list[Finding]:
    """The targets' places along the axle as the clip gives them (the median over the tracked frames, each frame's
    common shift free) against the rig's, explained by one of: ``axle_length`` (the big wheel's targets off
    together), one target's ``offset``, or the targets' heights (the spacings scaled: a target plane too high
    meets the viewing rays nearer the camera, so every spacing shrinks by (c_z - h') / (c_z - h)). The candidate
    that leaves the least residual is reported, with the value the clip implies; a path shift decides."""
    if len(rig.targets) < 2:
        return []
    d = _along(tr, rig)
    seen = np.isfinite(d).sum(0) >= 3
    if seen.sum() < 2:
        return []
    js = np.flatnonzero(seen)
    med = np.nanmedian(d[:, js], axis=0)
    pos = np.array([rig.axle_position(rig.targets[j]) for j in js])
    cands = {"heights": pos - pos.mean()}
    big = np.array([rig.targets[j].wheel == "big" for j in js], float)
    if 0 < big.sum() < len(js):
        cands["axle_length"] = big
    for n, j in enumerate(js):
        b = np.zeros(len(js))
        b[n] = 1.0
        cands[f"offset{j}"] = b
    best = None
    for name, b in cands.items():
        A = np.stack([np.ones(len(js)), b], 1)
        coef, *_ = np.linalg.lstsq(A, med, rcond=None)
        res = float(np.sum((med - A @ coef) ** 2))
        if best is None or res < best[1] - 1e-12:
            best = (name, res, float(coef[1]))
    name, _res, amount = best
    spread = float(np.ptp(med))
    if name == "heights":
        if abs(amount) < HEIGHT_SCALE:
            return []
    elif spread < GEOM_OFF and abs(amount) < GEOM_OFF:
        return []
    ambiguous = len(js) == 2
    if name == "axle_length":
        new = rig.axle_length + amount
        fixed = rig._replace(axle_length=new)
        msg = (
            f"axle_length: the two wheels' targets are {_mm(new)} apart along the axle by the clip, the rig says "
            f"{_mm(rig.axle_length)}"
        )
    elif name == "heights":
        cz = float(camera_center(tr.camera.R[0], tr.camera.t[0])[2])
        h = float(np.mean([t.height for t in rig.targets]))
        excess = -amount * (cz - h)  # stated less true: the spacings scale by 1 + amount = (cz - h') / (cz - h)
        fixed = rig._replace(targets=tuple(t._replace(height=t.height - excess) for t in rig.targets))
        msg = (
            f"target heights: the targets' spacing along the axle is {100 * (1 + amount):.2f} % of the rig's, as "
            f"if every height were {_mm(abs(excess))} {'too high' if excess > 0 else 'too low'}"
        )
    else:
        j = int(name[6:])
        tgt = rig.targets[j]
        off = tgt.offset + tgt.normal_sign * amount
        fixed = rig._replace(targets=tuple(t._replace(offset=off) if k == j else t for k, t in enumerate(rig.targets)))
        msg = f"target {tgt.id} offset: the clip puts it {_mm(off)} from its wheel's centre, the rig says {_mm(tgt.offset)}"
    if ambiguous:
        msg += " (two targets only: axle_length, an offset or the heights could be the cause)"
    shift = path_shift(dets, _sample(dets, tr, rig), (rig, cam), (fixed, cam), source, tr.camera.per_frame)
    f = _finding("geometry", msg, shift)
    return [f] if f else []


# --- time stamps -------------------------------------------------------------------------------------------


def check_times(t_clip: np.ndarray, tr: Track, diffs: np.ndarray | None = None) -> list[Finding]:
    """The clip's time stamps (F,) [s] against the tracked motion (``tr``) and, where given, the frames' image
    differences ``diffs`` (F,): the mean absolute grey-level difference of each frame to the one before (NaN
    for the first). Refusals: times that do not increase; a clip played backwards (the object slows down to rest
    after the "release"); repeated frames while the object moves (the image unchanged, the time going on: the
    path is off by the frame's step, >= ``STEP_MIN``); two frames out of order (a step back along the path); an
    acceleration at the release above g or below ``ACC_MIN``; a run longer than ``RUN_MAX``. Flags: gaps."""
    out: list[Finding] = []
    t_clip = np.asarray(t_clip, float)
    dt = np.diff(t_clip)
    if np.any(dt <= 0):
        k = int(np.flatnonzero(dt <= 0)[0]) + 1
        msg = f"times: frame {k} is at {t_clip[k]:.6g} s, not after frame {k - 1} ({t_clip[k - 1]:.6g} s)"
        return [Finding("times", msg, True)]
    t, xy, fr = tr.t, tr.xy, tr.frame
    step = np.linalg.norm(np.diff(xy, axis=0), axis=1)
    dtr = np.diff(t)
    # backwards: after the release the speed must grow (a run from rest down an incline)
    n = len(step)
    if n >= 8:
        q = max(n // 4, 2)
        v0 = float(np.median(step[1 : q + 1] / dtr[1 : q + 1]))
        v1 = float(np.median(step[-q:] / dtr[-q:]))
        if v1 < SLOWING * v0 and v0 * float(np.median(dtr)) > STEP_MIN:
            msg = (
                f"times: after the release the object slows down from {v0 * 1e3:.0f} to {v1 * 1e3:.0f} mm/s and "
                "comes to rest: a run from rest speeds up (is the clip played backwards?)"
            )
            return [Finding("times", msg, True)]
    # repeated frames: the image unchanged and the object not moving while its neighbours do
    rep = []
    for k in range(1, n - 1):
        expect = 0.5 * (step[k - 1] + step[k + 1])
        if expect < STEP_MIN or step[k] > REPEAT_STEP * expect:
            continue
        if diffs is not None:
            moving = diffs[fr[1:]][step > STEP_MIN]
            ref = float(np.nanmedian(moving)) if moving.size else np.nan
            if np.isfinite(ref) and diffs[fr[k + 1]] > REPEAT_DIFF * ref:
                continue
        rep.append(int(fr[k + 1]))
    if rep:
        shown = ", ".join(str(k) for k in rep[:5]) + (", ..." if len(rep) > 5 else "")
        msg = (
            f"times: {len(rep)} frame(s) repeat the frame before them while the object moves (frames {shown}; "
            "the image unchanged, the time going on): the clip stutters and its times are not its frames' times"
        )
        return [Finding("times", msg, True)]
    # two frames out of order: a step back along the path, beyond the path's own noise (sigma_xy is a bound, 2 mm
    # on the shipped clip against its 0.21 mm error: the noise from the second differences, robustly, instead)
    d2 = np.linalg.norm(xy[2:] - 2 * xy[1:-1] + xy[:-2], axis=1)
    sigma = 1.4826 * float(np.median(d2)) / np.sqrt(6.0) if d2.size else 0.0
    for k in range(1, len(xy) - 2):
        u = xy[min(k + 2, len(xy) - 1)] - xy[max(k - 2, 0)]
        if np.linalg.norm(u) < STEP_MIN:
            continue
        back = float(-(xy[k + 1] - xy[k]) @ (u / np.linalg.norm(u)))
        noise = 3.0 * np.sqrt(2.0) * sigma
        if back > max(BACK_STEP, noise):
            msg = (
                f"times: frames {fr[k]} and {fr[k + 1]} are out of order (the object moves {_mm(back)} back "
                "between them): swapped frames"
            )
            return [Finding("times", msg, True, 2 * back)]
    if np.isfinite(tr.accel) and not ACC_MIN <= tr.accel <= ACC_MAX:
        fps = 1.0 / float(np.median(dt))
        how = "more than g: no incline does that" if tr.accel > ACC_MAX else f"less than {ACC_MIN} m/s^2"
        msg = (
            f"times: the object accelerates from rest at {tr.accel:.3g} m/s^2 ({tr.accel / G0:.3g} g) at "
            f"{fps:.4g} frames/s, {how}: the time stamps are off (a wrong frame rate or time unit?)"
        )
        return [Finding("times", msg, True)]
    if float(t[-1]) > RUN_MAX:
        msg = f"times: the run lasts {t[-1]:.3g} s after the release, more than a run can ({RUN_MAX:.0f} s)"
        return [Finding("times", msg, True)]
    med = float(np.median(dt))
    big = np.flatnonzero(dt > GAP_RATIO * med)
    if big.size:
        k = int(big[np.argmax(dt[big])])
        msg = (
            f"times: {big.size} gap(s) in the time stamps, the longest {dt[k]:.3g} s between frames {k} and {k + 1} "
            f"({dt[k] / med:.0f} x the median interval {med:.3g} s)"
        )
        out.append(Finding("times", msg, False))
    return out


def check(
    dets: Sequence[Detections], tr: Track, rig: Rig, cam: CameraModel, diffs=None, source: str = ""
) -> tuple[Finding, ...]:
    """All the checks on a tracked clip, in the order in which one mistake spoils the next check: the intrinsics
    first (from the markers that agree with one another: a wrong focal length moves every marker's implied centre,
    a misplaced marker only its own), then the markers, the targets, the times."""
    found = check_intrinsics(dets, tr, rig, cam, source)
    if not any(f.refuse for f in found):
        found += check_markers(dets, tr, rig, cam, source)[0]
    if not any(f.refuse for f in found):
        found += check_geometry(dets, tr, rig, cam, source)
    found += check_times(np.array([d.t for d in dets]), tr, diffs)
    return tuple(found)

"""A clip's detections -> the camera's pose and the small wheel's centre and the axle's heading per frame.

1. Camera pose from the platform markers: ``cv2.solvePnP`` on every corner of up to ``POSE_FRAMES`` frames at
   once (a fixed camera), refined by Levenberg-Marquardt (``solvePnPRefineLM``); a frame whose markers reproject
   worse than ``MOVE_PX`` (and 5x the median) under that pose shows a camera that moved: refused, or with
   ``per_frame`` a pose solved for every frame.
2. Each object target's centre: the diagonals' intersection of its undistorted corners, its viewing ray
   intersected with the plane at the target's height (+ a rider card's lift; not a floor homography, which is off
   by the height's parallax), then a least-squares fit of the square over its 8 corner coordinates: a rider
   card's axle point, heading and roll about the axle (:func:`_rider`), a face's centre, heading and spin with
   its normal along the axle (start: the square's own pose, ``SOLVEPNP_IPPE_SQUARE``).
3. Every target's centre lies on the axle line at a known place along it (:meth:`Rig.axle_position`): where the
   seen ones span at least ``BASE_MIN`` of the axle, a weighted straight line through them gives the small wheel's
   centre and the heading (:func:`_axle_line`); a single one gives its wheel's point and the heading from its
   own square. A frame where no target is seen is a gap (counted, never filled). The shipped rig's four rider
   cards (two beyond the outer faces, two between the wheels) give any camera, from any yaw, two points on the
   axle of different wheels.
4. sigma: the reprojection residual of the target's and the platform's points [px] at the point's distance.
5. Release: the start of motion (displacement over max(1 mm, 6 x the rest noise)), refined by a least-squares
   fit of uniform acceleration from rest, d = a/2 (t - t0)^2, over the first 50 mm.

Output frame (docs/fit_design.md, ``pdm-sim fit``): origin at the small wheel's centre at rest, x along the
rig's x-axis (the initial axle, by the rig's convention), y down the slope, t = 0 at the release; the heading
counted from its value at rest.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import cv2
import numpy as np

from ..core.errors import ConfigError
from .camera import camera_center, project, rays_to_plane, undistort
from .detect import Detections, square_center
from .rig import CameraModel, Rig

__all__ = ["CameraFit", "Track", "camera_pose", "track"]

POSE_FRAMES = 60  # frames pooled for a fixed camera's pose (evenly spread over the clip)
MOVE_PX = 1.0  # a frame's platform rms under the fixed pose above this (and 4x its own pose's) = a moving camera
START_RATIO = 10.0  # a quarter-turn start this much worse than the best start is not solved from (_target)
CORNER_PX = 0.1  # floor on the corner noise [px] (corner refinement's accuracy on sharp images)


class CameraFit(NamedTuple):
    """The camera's pose: ``R`` (F, 3, 3), ``t`` (F, 3) per frame (all equal for a fixed camera), the platform
    points' reprojection rms per frame ``rms`` (F,) px (NaN: too few markers), ``moving``: the camera moved."""

    R: np.ndarray
    t: np.ndarray
    rms: np.ndarray
    moving: bool
    per_frame: bool


class Track(NamedTuple):
    """One tracked clip. Per written frame (n,): ``t`` [s] after the release, ``xy`` (n, 2) [m] of the small wheel
    centre and ``heading`` [rad] in the output frame, ``sigma_xy`` [m], ``sigma_heading`` [rad], ``both`` (both
    targets seen), ``from_big`` (only the big wheel's target seen: the small centre is L0 along the axle from
    it), ``frame`` (index in the clip), ``xy_surface`` (n, 2) [m] and ``heading_surface`` [rad] in the
    rig's surface frame. Totals: ``frames`` scanned, ``gaps`` (frames without a target, after the release),
    ``t_release`` [s] in the clip's time, ``camera``; ``accel`` [m/s^2] the release fit's acceleration (d = a/2
    (t - t0)^2 over the first 50 mm; NaN when too few frames); ``findings``: the checks' flags
    (:class:`pdm.vision.checks.Finding`, filled by :func:`pdm.vision.checks.check`); ``targets_xy`` (n, targets,
    2) [m] each rig target's axle point per written frame, surface frame (NaN: not seen)."""

    t: np.ndarray
    xy: np.ndarray
    heading: np.ndarray
    sigma_xy: np.ndarray
    sigma_heading: np.ndarray
    both: np.ndarray
    from_big: np.ndarray
    frame: np.ndarray
    xy_surface: np.ndarray
    heading_surface: np.ndarray
    frames: int
    gaps: int
    t_release: float
    camera: CameraFit
    accel: float = float("nan")
    findings: tuple = ()
    targets_xy: np.ndarray | None = None


def _platform_points(det: Detections, rig: Rig):
    obj, img = [], []
    for m in rig.markers:
        c = det.find(m.id)
        if c is not None:
            obj.append(m.corners())
            img.append(c)
    if not obj:
        return np.zeros((0, 3)), np.zeros((0, 2)), 0
    return np.concatenate(obj), np.concatenate(img), len(obj)


def _rms(obj, img, cam, R, t) -> float:
    return float(np.sqrt(np.mean(np.sum((project(obj, cam, R, t) - img) ** 2, axis=1))))


def _pose(rt):
    return cv2.Rodrigues(rt[0])[0], rt[1].reshape(3)


def _solve(obj, img, cam, guess=None):
    if guess is None:
        _ok, rvec, tvec = cv2.solvePnP(obj, img, cam.K, cam.dist, flags=cv2.SOLVEPNP_SQPNP)
    else:
        _ok, rvec, tvec = cv2.solvePnP(obj, img, cam.K, cam.dist, *guess, useExtrinsicGuess=True)
    rvec, tvec = cv2.solvePnPRefineLM(obj, img, cam.K, cam.dist, rvec, tvec)
    return rvec, tvec


def camera_pose(dets: Sequence[Detections], rig: Rig, cam: CameraModel, source: str, per_frame: bool = False):
    """The camera's pose over the clip (see the module docstring). Raises ConfigError (one line naming ``source``)
    when no platform marker is found or four are never seen together, or when the camera moves and not
    ``per_frame``."""
    pts = [_platform_points(d, rig) for d in dets]
    counts = np.array([p[2] for p in pts])
    ids = ", ".join(str(i) for i in rig.marker_ids)
    if counts.size == 0 or counts.max() == 0:
        raise ConfigError(source, f"{len(dets)} frames", f"no platform markers found (expected ArUco IDs {ids})")
    if counts.max() < 4:
        raise ConfigError(
            source,
            f"{len(dets)} frames",
            f"fewer than four platform markers ever visible together (at most {counts.max()} of IDs {ids})",
        )
    good = np.flatnonzero(counts >= 4)
    pick = good[np.linspace(0, len(good) - 1, min(POSE_FRAMES, len(good))).round().astype(int)]
    guess = _solve(pts[good[0]][0], pts[good[0]][1], cam)
    obj = np.concatenate([pts[i][0] for i in pick])
    img = np.concatenate([pts[i][1] for i in pick])
    rvec, tvec = _solve(obj, img, cam, guess)
    R0, t0 = cv2.Rodrigues(rvec)[0], tvec.reshape(3)
    n = len(dets)
    rms = np.full(n, np.nan)
    for i in good:
        rms[i] = _rms(pts[i][0], pts[i][1], cam, R0, t0)
    # a frame's own pose fits its corners as well as the noise allows: the fixed pose fitting a frame much worse
    # than that means the camera moved
    own = [_rms(pts[i][0], pts[i][1], cam, *_pose(_solve(pts[i][0], pts[i][1], cam, (rvec, tvec)))) for i in pick]
    med = float(np.median(own))
    moving = bool(np.nanmax(rms) > max(MOVE_PX, 4.0 * med))
    Rs, ts = np.repeat(R0[None], n, 0), np.repeat(t0[None], n, 0)
    if moving and not per_frame:
        worst = int(np.nanargmax(rms))
        raise ConfigError(
            source,
            f"frame {worst}",
            f"the camera moves during the clip (platform markers reproject {rms[worst]:.1f} px off the fixed pose, "
            f"{med:.2f} px off their own); fix the camera or track with --per-frame",
        )
    if per_frame:
        for i in range(n):
            if counts[i] >= 4:
                rv, tv = _solve(pts[i][0], pts[i][1], cam, (rvec, tvec))
                Rs[i], ts[i] = cv2.Rodrigues(rv)[0], tv.reshape(3)
                rms[i] = _rms(pts[i][0], pts[i][1], cam, Rs[i], ts[i])
            else:
                Rs[i], ts[i] = np.nan, np.nan
    return CameraFit(Rs, ts, rms, moving, per_frame)


def _face_corners(centre, psi, spin, alpha, outward, half):
    """World corners (4, 3) of a face square: axle heading ``psi``, tilt ``alpha`` (rising towards the big wheel),
    outward normal ``outward`` * e (e the axle's direction; -1 small face, +1 big face), rotated by ``spin``."""
    e = np.array([np.cos(alpha) * np.cos(psi), np.cos(alpha) * np.sin(psi), np.sin(alpha)])
    n = outward * e
    u0 = np.array([-np.sin(psi), np.cos(psi), 0.0])  # horizontal, across the axle
    v0 = np.cross(n, u0)
    u = np.cos(spin) * u0 + np.sin(spin) * v0
    v = np.cross(n, u)  # ArUco's frame: x = u, y = v, z = u x v = n, the face's outward normal
    return centre + half * np.array([-u + v, u + v, u - v, -u - v])


def _square_poses(corners, size: float, cam: CameraModel):
    """A square target's own poses from its 4 corners (``SOLVEPNP_IPPE_SQUARE``: a flat square has two mirror
    solutions): (count, rvecs, reprojection errors or None), in ArUco's object frame (x right, y up, z out)."""
    h = 0.5 * size
    sq = np.array([[-h, h, 0.0], [h, h, 0.0], [h, -h, 0.0], [-h, -h, 0.0]])
    n_out, rvecs, _tvecs, errs = cv2.solvePnPGeneric(
        sq, corners.reshape(4, 1, 2), cam.K, cam.dist, flags=cv2.SOLVEPNP_IPPE_SQUARE
    )
    return n_out, rvecs, errs


def _rider_corners(centre, psi, roll, alpha, half, lift=0.0):
    """World corners (4, 3) of a rider card whose axle point is ``centre``: the card lies ``lift`` above the axle
    (heading ``psi``, tilt ``alpha``) along its normal, the level one (perpendicular to the axle, nearest the
    surface normal) rolled by ``roll`` about the axle; printed with its right edge along the axle towards the big
    wheel (u = e), top edge v = n x e."""
    e = np.array([np.cos(alpha) * np.cos(psi), np.cos(alpha) * np.sin(psi), np.sin(alpha)])
    n0 = np.array([-np.sin(alpha) * np.cos(psi), -np.sin(alpha) * np.sin(psi), np.cos(alpha)])  # z less z.e e
    w = np.cross(e, n0)
    n = np.cos(roll) * n0 - np.sin(roll) * w
    v = np.cross(n, e)
    return centre + lift * n + half * np.array([-e + v, e + v, e - v, -e - v])


def _rider(corners, tgt, cam, R, t, alpha, centre):
    """A rider card's least squares: its axle point (x, y) on the plane z = height, heading and roll about the
    axle, over its 8 corner coordinates; the start from the card's own pose (IPPE: the solution nearer level; its
    x-axis is the axle). Returns (axle point (3,), axle direction (2,), residual px per corner)."""
    from scipy.optimize import least_squares

    h = 0.5 * tgt.size
    n_out, rvecs, _errs = _square_poses(corners, tgt.size, cam)
    axes = [R.T @ cv2.Rodrigues(rvecs[k])[0] for k in range(n_out)]
    best = max(axes, key=lambda a: a[2, 2])  # its z-axis (the card's normal) nearest up
    psi0 = float(np.arctan2(best[1, 0], best[0, 0]))
    rvec = cv2.Rodrigues(R)[0]

    def resid(x):
        pts = _rider_corners(np.array([x[0], x[1], tgt.height]), x[2], x[3], alpha, h, tgt.lift)
        uv, _ = cv2.projectPoints(pts.reshape(-1, 1, 3), rvec, t, cam.K, cam.dist)
        return (uv.reshape(-1, 2) - corners).ravel()

    # the start's centre: the card centre's ray met at its own height, less the lift (level start)
    start = np.array([centre[0], centre[1], psi0, 0.0])
    sol = least_squares(resid, start, method="lm")
    rms = float(np.sqrt(np.mean(sol.fun.reshape(-1, 2) ** 2 * 2)))
    return np.array([sol.x[0], sol.x[1], tgt.height]), np.array([np.cos(sol.x[2]), np.sin(sol.x[2])]), rms


def _target(corners, tgt, cam, R, t, alpha):
    """(centre on the axle (3,), axle direction (2,) on the surface, residual px, distance m) of one target in
    one frame; a rider card: :func:`_rider`.

    A face: start from the centre from the viewing ray of the diagonals' intersection meeting the plane z =
    height, the normal from the square's own pose (IPPE, the flatter of its two mirror solutions). Then a
    4-parameter least squares over the 8 corner coordinates -- centre (x, y) on that plane, the axle's heading and
    the spin -- with the face's normal along the axle (tilt ``alpha`` known from the rig's heights): far better
    conditioned than the free 6-DOF pose of a 20-30 px square.
    """
    from scipy.optimize import least_squares

    ideal = undistort(corners, cam)
    centre = rays_to_plane(square_center(ideal)[None], cam, R, t, tgt.height + tgt.lift)[0]
    if not np.all(np.isfinite(centre)):
        return None
    if tgt.rider:
        centre, e, rms = _rider(corners, tgt, cam, R, t, alpha, centre)
        return centre, e, max(rms, CORNER_PX), float(np.linalg.norm(centre - camera_center(R, t)))
    h = 0.5 * tgt.size
    n_out, rvecs, errs = _square_poses(corners, tgt.size, cam)
    best = None
    for k in range(n_out):
        Rm = cv2.Rodrigues(rvecs[k])[0]
        normal, xaxis = R.T @ Rm[:, 2], R.T @ Rm[:, 0]  # ArUco's z-axis leaves the face towards the viewer
        err = float(np.ravel(errs)[k]) if errs is not None else 0.0
        score = abs(normal[2]) + (1.0 if best is not None and err > 2.0 * best[2] + 0.5 else 0.0)
        if best is None or score < best[0]:
            best = (score, normal, err, xaxis)
    outward = float(tgt.normal_sign)
    e0 = outward * best[1]
    psi0 = float(np.arctan2(e0[1], e0[0]))
    u0 = np.array([-np.sin(psi0), np.cos(psi0), 0.0])
    n0 = outward * np.array([np.cos(psi0), np.sin(psi0), 0.0])
    spin0 = float(np.arctan2(best[3] @ np.cross(n0, u0), best[3] @ u0))
    rvec = cv2.Rodrigues(R)[0]

    def resid(x):
        pts = _face_corners(np.array([x[0], x[1], tgt.height]), x[2], x[3], alpha, outward, h)
        uv, _ = cv2.projectPoints(pts.reshape(-1, 1, 3), rvec, t, cam.K, cam.dist)
        return (uv.reshape(-1, 2) - corners).ravel()

    # start from IPPE's spin; where that fit is poor (> 0.5 px rms: a wrong mirror solution), also from the other
    # three quarter turns (a square's spin is ambiguous by 90 deg) and keep the best -- but only from a quarter turn
    # that starts within START_RATIO of the best start's cost: one far worse at the start (the usual case: the
    # fit is poor from H.264 noise on a 20-30 px square, not from a wrong spin) ends in the same or a worse
    # minimum, and those solves were half of the tracking time (benchmarks/README.md, issue 18)
    starts = [np.array([centre[0], centre[1], psi0, spin0 + k * np.pi / 2]) for k in range(4)]
    cost0 = np.array([np.sum(resid(x0) ** 2) for x0 in starts])
    sol = least_squares(resid, starts[0], method="lm")
    if np.sqrt(2 * sol.cost / 4) > 0.5:
        for k in (1, 2, 3):
            if cost0[k] > START_RATIO * cost0.min():
                continue
            alt = least_squares(resid, starts[k], method="lm")
            sol = alt if alt.cost < sol.cost else sol
    centre = np.array([sol.x[0], sol.x[1], tgt.height])
    rms = float(np.sqrt(np.mean(sol.fun.reshape(-1, 2) ** 2 * 2)))  # per corner, px
    dist = float(np.linalg.norm(centre - camera_center(R, t)))
    return centre, np.array([np.cos(sol.x[2]), np.sin(sol.x[2])]), max(rms, CORNER_PX), dist


def _unit_xy(v):
    v = np.asarray(v, float)[:2]
    n = np.linalg.norm(v)
    return v / n if n > 0 else np.full(2, np.nan)


def _pooled(s) -> float:
    """The sigma of the mean of independent estimates of sigmas ``s``."""
    return float(np.sqrt(np.sum(np.square(s))) / len(s))


def _axle_tilt(rig: Rig) -> float:
    """The axle's tilt [rad]: the slope of the line through the targets' (axle position, height)
    (:meth:`Rig.axle_line`); 0 with all targets at one place on the axle."""
    return rig.axle_line()[1]


BASE_MIN = 0.02  # m: targets at least this far apart along the axle give the heading by a line through them


def _axle_line(pos, pts, sig):
    """Points ``pts`` (k, 2) [m] at known axle positions ``pos`` (k,) [m] (at least two places), sigmas ``sig``
    (k,) [m] -> (small wheel's centre c (2,), axle direction e (2,), sigma of c [m], of the heading [rad]).

    The direction: the weighted least-squares line p = c + s g (the slope g of the points against their
    positions); then, the positions being known, c = the weighted mean of p_k - s_k e with e = g / |g| (not the
    line's own intercept, whose free scale |g| would stretch an extrapolation to the small wheel by the error of
    |g|). Sigmas: of the slope, sqrt(1 / sum w (s - s_w)^2) / |g| for the heading; of c, the weighted mean's plus
    the lever |s_w| times the heading's (s_w the weighted mean position).
    """
    w = 1.0 / np.square(sig)
    s_w = float(np.sum(w * pos) / np.sum(w))
    S = float(np.sum(w * (pos - s_w) ** 2))
    p_w = np.sum(w[:, None] * pts, axis=0) / np.sum(w)
    g = np.sum((w * (pos - s_w))[:, None] * (pts - p_w), axis=0) / S
    n = float(np.linalg.norm(g))
    e = g / n
    c = np.sum(w[:, None] * (pts - pos[:, None] * e), axis=0) / np.sum(w)
    s_h = float(np.sqrt(1.0 / S) / n)
    return c, e, float(np.hypot(np.sqrt(1.0 / np.sum(w)), abs(s_w) * s_h)), s_h


def _frame_row(i: int, d: Detections, rig: Rig, cam: CameraModel, R, t, p_rms: float, alpha: float, points=None):
    """One frame's row (frame, t, x, y, heading, sigma_xy, sigma_heading, both wheels seen, big wheel only), or
    None when no object target is found in it; ``points`` (targets, 2), if given, receives each seen target's
    axle point [m] (the geometry check's input).

    Every target's centre (a rider card's axle point) lies on the axle line at its known axle position: where
    they span at least ``BASE_MIN`` along the axle (two faces or cards, of one wheel or both) a weighted line
    through them gives the small wheel's centre and the heading; a single one gives its wheel's point and the
    heading from its own square (a card's in-plane direction, a face's tilt)."""
    f = float(cam.K[1, 1])
    seen = []  # (target, centre on the axle (3,), axle direction (2,), residual px, distance m)
    for tgt in rig.targets:
        c = d.find(tgt.id)
        if c is not None:
            got = _target(c, tgt, cam, R, t, alpha)
            if got is not None:
                seen.append((tgt, *got))
    if not seen:
        return None
    if points is not None:
        for v in seen:
            points[rig.targets.index(v[0])] = v[1][:2]
    sig = []
    for _tgt, centre, _n, res, dist in seen:
        ray = centre - camera_center(R, t)
        grazing = max(abs(ray[2]) / np.linalg.norm(ray), 0.1)  # the ray's elevation stretches the error
        sig.append(float(np.hypot(res, p_rms) * dist / f / grazing))
    pos = np.array([rig.axle_position(v[0]) for v in seen])
    pts = np.array([v[1][:2] for v in seen])
    sm = any(v[0].wheel == "small" for v in seen)
    both = sm and any(v[0].wheel == "big" for v in seen)
    if np.ptp(pos) >= BASE_MIN:
        xy, e, s_xy, s_h = _axle_line(pos, pts, np.array(sig))
        if not (np.all(np.isfinite(xy)) and np.all(np.isfinite(e))):
            return None
    else:  # one place on the axle: the heading from the square's own direction
        e = _unit_xy(np.sum([v[2] for v in seen], axis=0))
        if not np.all(np.isfinite(e)):
            return None
        xy = np.mean(pts - pos[:, None] * e, axis=0)
        tgt, _c, _n, res, dist = seen[0]
        s_h = float(np.hypot(res, p_rms) / (tgt.size * f / dist) * 2.0)  # from a square ~size px wide
        s_xy = float(np.hypot(_pooled(sig), abs(float(np.mean(pos))) * s_h))
    return (i, d.t, xy[0], xy[1], np.arctan2(e[1], e[0]), s_xy, s_h, bool(both), not sm)


def track(dets: Sequence[Detections], rig: Rig, cam: CameraModel, source: str, per_frame: bool = False) -> Track:
    """Track a clip (module docstring). ``dets``: per frame, in time order. Raises ConfigError (one line naming
    ``source``) on missing platform markers, a moving camera, object targets never found, no motion, or too few
    tracked frames after the release."""
    camfit = camera_pose(dets, rig, cam, source, per_frame)
    alpha = _axle_tilt(rig)
    rows, points = [], []
    for i, d in enumerate(dets):
        R, t = camfit.R[i], camfit.t[i]
        if not np.all(np.isfinite(R)):
            continue
        p_rms = camfit.rms[i] if np.isfinite(camfit.rms[i]) else float(np.nanmedian(camfit.rms))
        pts = np.full((len(rig.targets), 2), np.nan)
        row = _frame_row(i, d, rig, cam, R, t, p_rms, alpha, pts)
        if row is not None:
            rows.append(row)
            points.append(pts)
    if not rows:
        ids = ", ".join(str(t.id) for t in rig.targets)
        raise ConfigError(source, f"{len(dets)} frames", f"object targets never found (expected ArUco IDs {ids})")
    a = np.array(rows, dtype=float)
    frame, tt, xy, head = a[:, 0].astype(int), a[:, 1], a[:, 2:4], np.unwrap(a[:, 4])
    t_rel, p0, h0, first, accel = _release(tt, xy, head, source)
    keep = tt >= first
    gaps = int(np.sum([1 for i in range(len(dets)) if dets[i].t >= first]) - np.sum(keep))
    # The rig's x-axis is the initial axle by convention (the object is laid along it): positions are shifted to the
    # rest position but not turned by the measured rest heading, which with one target in view carries its square's
    # direction error (a 1 deg turn moves a point 150 mm away by 2.6 mm). The heading column is counted from rest.
    out_xy = xy[keep] - p0
    return Track(
        t=tt[keep] - t_rel,
        xy=out_xy,
        heading=head[keep] - h0,
        sigma_xy=a[keep, 5],
        sigma_heading=a[keep, 6],
        both=a[keep, 7] > 0,
        from_big=a[keep, 8] > 0,
        frame=frame[keep],
        xy_surface=xy[keep],
        heading_surface=head[keep],
        frames=len(dets),
        gaps=gaps,
        t_release=float(t_rel),
        camera=camfit,
        accel=float(accel),
        targets_xy=np.array(points)[keep],
    )


def _release(t, xy, head, source):
    """(t_release, rest position (2,), rest heading, first kept time, acceleration [m/s^2]) from the start of
    motion.

    The onset: the first frame displaced by more than max(1 mm, 6 x the rest noise) from the first frames' median.
    The release time: least squares of d(t) = a/2 (t - t0)^2 (uniform acceleration from rest, d = 0 before t0)
    over the frames up to 50 mm of displacement, t0 on a grid of 1/20 frame between the clip's start and the onset.
    """
    n0 = min(5, len(t))
    p0 = np.median(xy[:n0], axis=0)
    noise = max(float(np.std(np.linalg.norm(xy[:n0] - p0, axis=1))), 5e-5)
    disp = np.linalg.norm(xy - p0, axis=1)
    moving = np.flatnonzero(disp > max(1e-3, 6.0 * noise))
    if len(moving) == 0:
        raise ConfigError(source, f"{len(t)} tracked frames", "the object never moves (no release found)")
    k = int(moving[0])
    rest = slice(0, max(k, 1))
    p0 = np.median(xy[rest], axis=0)
    h0 = float(np.median(head[rest]))
    disp = np.linalg.norm(xy - p0, axis=1)
    sel = np.flatnonzero((disp < 0.05) & (np.arange(len(t)) <= k + 90))
    t_rel = float(t[max(k - 1, 0)])
    acc = float("nan")
    if len(sel) >= 4 and k > 0:
        ts, ds = t[sel], disp[sel]
        dt = float(np.median(np.diff(t))) if len(t) > 1 else 1.0
        grid = np.arange(float(t[0]), float(t[k]) + 1e-12, dt / 20.0)
        q = 0.5 * np.maximum(ts[None, :] - grid[:, None], 0.0) ** 2  # (G, S)
        a = np.sum(q * ds, axis=1) / np.maximum(np.sum(q * q, axis=1), 1e-30)
        cost = np.sum((a[:, None] * q - ds) ** 2, axis=1)
        t_rel = float(grid[int(np.argmin(cost))])
        acc = float(a[int(np.argmin(cost))])
    first = t_rel
    after = t >= first
    if int(np.sum(after)) < 10:
        raise ConfigError(
            source,
            f"{int(np.sum(after))} frames",
            "the clip is shorter than the fit needs (10 tracked frames after the release)",
        )
    return t_rel, p0, h0, first, acc

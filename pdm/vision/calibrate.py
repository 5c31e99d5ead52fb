"""Camera intrinsics and lens distortion from views of a ChArUco board (OpenCV's ``CharucoDetector`` and
``calibrateCamera``): ``pdm-sim track --calibrate board.mp4 --out camera.yaml``."""

from __future__ import annotations

from collections.abc import Iterable
from typing import NamedTuple

import cv2
import numpy as np

from ..core.errors import ConfigError
from .detect import aruco_dictionary
from .rig import CameraModel

__all__ = ["Board", "Calibration", "calibrate", "make_board"]

MIN_CORNERS = 8  # ChArUco corners a view needs to count
MIN_VIEWS = 5
MAX_VIEWS = 60  # evenly spread over the clip: calibrateCamera's cost grows with the views
MIN_DISTINCT = 3  # board orientations at least DISTINCT_DEG apart (Zhang: one view of a plane fixes 2 of 4 intrinsics)
DISTINCT_DEG = 5.0
MAX_F_SIGMA = 0.05  # the focal length's standard deviation / fx above this: the views do not determine it (a good 12-view clip: 3 %)


def _distinct_views(rvecs) -> int:
    """How many of the board's orientations (Rodrigues vectors) differ from each other by ``DISTINCT_DEG``: 40
    identical views are one view, and calibrated fx 826 for a 1000 px camera (issue 29)."""
    kept: list[np.ndarray] = []
    for r in rvecs:
        R = cv2.Rodrigues(np.asarray(r, float))[0]
        ang = [np.degrees(np.arccos(np.clip((np.trace(R @ K.T) - 1) / 2, -1, 1))) for K in kept]
        if all(a >= DISTINCT_DEG for a in ang):
            kept.append(R)
    return len(kept)


class Board(NamedTuple):
    """A ChArUco board: ``squares`` (columns, rows), ``square`` and ``marker`` sides [m], ArUco ``dictionary``."""

    squares: tuple[int, int]
    square: float
    marker: float
    dictionary: str = "DICT_4X4_50"


class Calibration(NamedTuple):
    """The camera found, the reprojection rms [px] and the number of views used."""

    camera: CameraModel
    rms: float
    views: int


def make_board(b: Board):
    return cv2.aruco.CharucoBoard(b.squares, b.square, b.marker, aruco_dictionary(b.dictionary))


def calibrate(frames: Iterable[np.ndarray], board: Board, source: str) -> Calibration:
    """Calibrate from grey frames (h, w) of ``board``; raises ConfigError (naming ``source``) with fewer than
    ``MIN_VIEWS`` usable views."""
    cb = make_board(board)
    det = cv2.aruco.CharucoDetector(cb)
    views, size, n = [], None, 0
    for gray in frames:
        n += 1
        size = gray.shape[::-1]
        corners, ids, _mc, _mi = det.detectBoard(gray)
        if ids is not None and len(ids) >= MIN_CORNERS:
            obj, img = cb.matchImagePoints(corners, ids)
            if obj is not None and len(obj) >= MIN_CORNERS:
                views.append((obj.astype(np.float32), img.astype(np.float32)))
    if len(views) < MIN_VIEWS:
        raise ConfigError(
            source,
            f"{n} frames",
            f"the ChArUco board ({board.squares[0]}x{board.squares[1]} squares, {board.dictionary}) was found in "
            f"{len(views)} frames; calibration needs {MIN_VIEWS} views from different angles",
        )
    pick = np.linspace(0, len(views) - 1, min(MAX_VIEWS, len(views))).round().astype(int)
    obj = [views[i][0] for i in pick]
    img = [views[i][1] for i in pick]
    rms, K, dist, rvecs, _t, sd, _se, _pe = cv2.calibrateCameraExtended(obj, img, size, None, None)
    distinct = _distinct_views(rvecs)
    if distinct < MIN_DISTINCT:
        raise ConfigError(
            source,
            f"{len(pick)} views",
            f"the board is seen from {distinct} distinct angle(s) (views differing by {DISTINCT_DEG:g} deg or more); "
            f"the intrinsics need {MIN_DISTINCT}: film the board tilted several ways",
        )
    rel = float(max(sd.ravel()[0] / K[0, 0], sd.ravel()[1] / K[1, 1]))
    if not rel <= MAX_F_SIGMA:
        raise ConfigError(
            source,
            f"{len(pick)} views",
            f"the views do not determine the focal length (fx {K[0, 0]:.0f} +/- {100 * rel:.1f} %, more than "
            f"{100 * MAX_F_SIGMA:g} %): film the board tilted several ways, filling the picture",
        )
    d = np.zeros(5)
    d[: min(5, dist.size)] = dist.ravel()[:5]
    return Calibration(CameraModel(int(size[0]), int(size[1]), K, d), float(rms), len(pick))

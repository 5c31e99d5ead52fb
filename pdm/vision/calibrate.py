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
    rms, K, dist, _r, _t = cv2.calibrateCamera(obj, img, size, None, None)
    d = np.zeros(5)
    d[: min(5, dist.size)] = dist.ravel()[:5]
    return Calibration(CameraModel(int(size[0]), int(size[1]), K, d), float(rms), len(pick))

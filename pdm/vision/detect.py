"""ArUco detection on grey images (OpenCV's ``cv2.aruco.ArucoDetector``, contour corner refinement)."""

from __future__ import annotations

from typing import NamedTuple

import cv2
import numpy as np

__all__ = [
    "Detections",
    "aruco_dictionary",
    "detect",
    "detect_near",
    "make_detector",
    "marker_image",
    "merge",
    "square_center",
]


class Detections(NamedTuple):
    """One frame's markers: ``t`` [s] (the container's time stamp), ``ids`` (k,) int, ``corners`` (k, 4, 2) pixels
    in ArUco's order (top-left, top-right, bottom-right, bottom-left of the marker's image)."""

    t: float
    ids: np.ndarray
    corners: np.ndarray

    def find(self, marker_id: int) -> np.ndarray | None:
        k = np.flatnonzero(self.ids == marker_id)
        return self.corners[k[0]] if len(k) else None


def aruco_dictionary(name: str):
    """``cv2.aruco`` predefined dictionary by name ('DICT_4X4_50', ...). Raises KeyError for an unknown name."""
    if not name.startswith("DICT_") or not hasattr(cv2.aruco, name):
        raise KeyError(name)
    return cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, name))


def marker_image(dictionary: str, marker_id: int, pixels: int, margin: float = 0.0) -> np.ndarray:
    """uint8 (n, n) image of one marker (black square ``pixels`` wide) with a white ``margin`` (fraction of the
    side) on each side: what is printed (rig sheet) and textured (renderer)."""
    img = cv2.aruco.generateImageMarker(aruco_dictionary(dictionary), int(marker_id), int(pixels), borderBits=1)
    pad = round(margin * pixels)
    return cv2.copyMakeBorder(img, pad, pad, pad, pad, cv2.BORDER_CONSTANT, value=255) if pad else img


def make_detector(dictionary: str):
    """An ArucoDetector with contour corner refinement: each corner the intersection of lines fitted to the
    square's edge pixels. On rendered H.264 clips (benchmarks/README.md, issue 18) it roughly halved the wheel
    centre's error against OpenCV's corner-by-corner subpixel refinement (which a foreshortened, compressed
    20-40 px square biases by a few tenths of a pixel, and with it the camera's pose)."""
    params = cv2.aruco.DetectorParameters()
    params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_CONTOUR
    # correct as many bits as the dictionary allows (its maxCorrectionBits: 1 for DICT_4X4_50, whose codes are
    # >= 4 bits apart): OpenCV's default rate 0.6 corrects none there, and one wrong cell of a far,
    # foreshortened platform marker lost it (a clip of the issue-18 benchmark kept 3 of 6; benchmarks/README.md)
    params.errorCorrectionRate = 1.0
    return cv2.aruco.ArucoDetector(aruco_dictionary(dictionary), params)


def detect(detector, gray: np.ndarray, t: float) -> Detections:
    """Markers in one grey (h, w) uint8 image."""
    corners, ids, _ = detector.detectMarkers(gray)
    if ids is None or len(ids) == 0:
        return Detections(float(t), np.zeros(0, int), np.zeros((0, 4, 2)))
    return Detections(float(t), ids.reshape(-1).astype(int), np.asarray(corners, float).reshape(-1, 4, 2))


def square_center(corners: np.ndarray) -> np.ndarray:
    """Image of a square's centre from its 4 ideal (undistorted) corners (..., 4, 2): the diagonals' intersection,
    which perspective preserves (the corners' mean does not)."""
    c = np.asarray(corners, float)
    h = np.concatenate([c, np.ones((*c.shape[:-1], 1))], axis=-1)
    l1 = np.cross(h[..., 0, :], h[..., 2, :])
    l2 = np.cross(h[..., 1, :], h[..., 3, :])
    p = np.cross(l1, l2)
    return p[..., :2] / p[..., 2:3]


def detect_near(detector, gray: np.ndarray, centre, half: int, scale: int, t: float) -> Detections:
    """Markers in the square of side 2 ``half`` px about ``centre`` (u, v), searched at ``scale`` x (cubic
    upsampling): the wheels' targets are 15-30 px wide at 1-2 m, where ArUco's full-frame pass misses many; at
    3x their cells are ~10 px. Corners are mapped back to the full image."""
    h, w = gray.shape
    u0, v0 = (int(np.round(c)) - half for c in centre)
    x0, y0, x1, y1 = max(u0, 0), max(v0, 0), min(u0 + 2 * half, w), min(v0 + 2 * half, h)
    if x1 - x0 < 8 or y1 - y0 < 8:
        return Detections(float(t), np.zeros(0, int), np.zeros((0, 4, 2)))
    crop = cv2.resize(gray[y0:y1, x0:x1], None, fx=scale, fy=scale, interpolation=cv2.INTER_CUBIC)
    d = detect(detector, crop, t)
    # pixel centres: full-image coordinate u = (u' + 0.5) / scale - 0.5 + x0
    corners = (d.corners + 0.5) / scale - 0.5 + np.array([x0, y0])
    return Detections(d.t, d.ids, corners)


def merge(a: Detections, b: Detections) -> Detections:
    """``a`` with the markers of ``b`` that ``a`` lacks."""
    new = ~np.isin(b.ids, a.ids)
    if not new.any():
        return a
    return Detections(a.t, np.concatenate([a.ids, b.ids[new]]), np.concatenate([a.corners, b.corners[new]]))

"""The pinhole camera in OpenCV's conventions: world -> camera X_c = R X_w + t; camera x right, y down, z forward.
Points are in the surface frame of :mod:`pdm.vision.rig` [m]."""

from __future__ import annotations

import cv2
import numpy as np

from .rig import CameraModel

__all__ = ["camera_center", "look_at", "project", "rays_to_plane", "undistort"]


def look_at(position, target, up=(0.0, 0.0, 1.0)) -> tuple[np.ndarray, np.ndarray]:
    """(R (3, 3), t (3,)) of a camera at ``position`` looking at ``target``, image up towards ``up``."""
    c = np.asarray(position, float)
    f = np.asarray(target, float) - c
    f /= np.linalg.norm(f)
    right = np.cross(f, np.asarray(up, float))
    if np.linalg.norm(right) < 1e-9:  # looking straight along up: any right-hand side will do
        right = np.cross(f, [0.0, 1.0, 0.0])
    right /= np.linalg.norm(right)
    down = np.cross(f, right)
    R = np.stack([right, down, f])
    return R, -R @ c


def camera_center(R: np.ndarray, t: np.ndarray) -> np.ndarray:
    """The camera's centre (3,) in the world frame."""
    return -R.T @ t


def project(points: np.ndarray, cam: CameraModel, R: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Pixel coordinates (n, 2) of world points (n, 3), with the lens distortion."""
    rvec, _ = cv2.Rodrigues(R)
    uv, _ = cv2.projectPoints(np.asarray(points, float).reshape(-1, 1, 3), rvec, t, cam.K, cam.dist)
    return uv.reshape(-1, 2)


def undistort(uv: np.ndarray, cam: CameraModel) -> np.ndarray:
    """Distorted pixels (n, 2) -> ideal pixels (n, 2) of the same K."""
    uv = np.asarray(uv, float).reshape(-1, 1, 2)
    if not np.any(cam.dist):
        return uv.reshape(-1, 2)
    return cv2.undistortPoints(uv, cam.K, cam.dist, P=cam.K).reshape(-1, 2)


def rays_to_plane(uv_ideal: np.ndarray, cam: CameraModel, R: np.ndarray, t: np.ndarray, height) -> np.ndarray:
    """World points (n, 3) where the viewing rays of ideal pixels (n, 2) meet the plane z = ``height`` [m] (scalar
    or (n,)): the wheel centre lies at a known height above the surface, so this is exact where a floor homography
    would be off by the height's parallax. NaN where a ray is parallel to the plane or the point lies behind."""
    uv = np.asarray(uv_ideal, float).reshape(-1, 2)
    d_c = np.linalg.solve(cam.K, np.concatenate([uv, np.ones((len(uv), 1))], axis=1).T)  # (3, n) camera frame
    d_w = R.T @ d_c
    c = camera_center(R, t)
    with np.errstate(divide="ignore", invalid="ignore"):
        lam = (np.asarray(height, float) - c[2]) / d_w[2]
    lam = np.where(lam > 0, lam, np.nan)
    return (c[:, None] + d_w * lam).T

"""The rig (docs/tracking.md): fiducial markers flat on the platform and targets on the object's axle line (rider
cards, or squares on the wheels' faces), plus the camera. Types only, SI units; ``pdm.io.rig`` reads and validates the YAML file.

Surface frame (the frame of ``--trajectory`` and of tracked-run CSVs): x along the initial axle (from the small
towards the big wheel), y down the slope, z the surface normal, origin under the small wheel's centre at the
release. A platform marker lies flat (z = 0) and is printed upright: seen from above, its image's top edge faces
+y (down the slope) and its right edge +x.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

__all__ = ["CameraModel", "CameraPose", "Marker", "RenderSettings", "Rig", "Target", "intrinsics_from_fov"]


class Marker(NamedTuple):
    """A platform marker: ArUco ``id``, black-square side ``size`` [m], centre (x, y) [m] on the surface."""

    id: int
    size: float
    center: tuple[float, float]

    def corners(self) -> np.ndarray:
        """(4, 3) [m] in ArUco's corner order (top-left, top-right, bottom-right, bottom-left of the image)."""
        h = 0.5 * self.size
        x, y = self.center
        return np.array([[x - h, y + h, 0.0], [x + h, y + h, 0.0], [x + h, y - h, 0.0], [x - h, y - h, 0.0]])


class Target(NamedTuple):
    """An object target: ArUco ``id`` of side ``size`` [m], centred on the axle line of ``wheel`` ('small' |
    'big'), on the side ``face`` ('outer' | 'inner') of that wheel, by its ``mount``:

    * ``'face'``: printed on the wheel's face (it spins with the wheel);
    * ``'rider'``: a level card on a bearing, so it does not spin, facing up -- seen from above and from any yaw.
      An outer rider sits on the stub axle beyond the outer face, its plane containing the axle line (``lift`` 0:
      its centre stays on the axle whatever it rolls about it); an inner rider sits on the axle between the
      wheels, ``lift`` [m] above the axle line (the bearing's radius), which the tracker fits out with the card's
      roll. One camera looking along the axle from either side sees the near wheel's outer and the far wheel's
      inner rider: two points on the axle, on both wheels.

    ``height`` [m]: the axle line's height above the surface under the target's centre (a face or an outer rider:
    the centre's own height); ``offset`` [m]: the distance, projected on the surface, from the target's centre
    along the axle to the wheel's centre (b/2 cos(alpha) for a face)."""

    id: int
    size: float
    wheel: str
    height: float
    offset: float
    face: str = "outer"
    mount: str = "face"
    lift: float = 0.0

    @property
    def rider(self) -> bool:
        return self.mount == "rider"

    @property
    def normal_sign(self) -> int:
        """Which way from the wheel's centre along the axle direction e (small -> big wheel) the target sits (a
        face's outward normal): -1 for the small wheel's outer and the big wheel's inner side (they face the
        same way, L0 apart), +1 for the other two."""
        return -1 if (self.wheel == "small") == (self.face == "outer") else 1

    @property
    def axle_position(self) -> float:
        """Where the target's centre sits along the axle [m], surface-projected, from the small wheel's centre
        towards the big one's (add L0 for the big wheel's: :meth:`Rig.axle_position`)."""
        return self.normal_sign * self.offset

    @property
    def margin(self) -> float:
        """White border printed around the black square, a fraction of its side (the detector needs a quiet zone;
        a face is only a little larger than its marker, a rider card has room)."""
        return 0.2 if self.rider else 0.1


class CameraModel(NamedTuple):
    """Pinhole camera with OpenCV's distortion (k1, k2, p1, p2, k3): ``K`` (3, 3) in pixels for ``width`` x
    ``height`` images (pixel centres at integer coordinates)."""

    width: int
    height: int
    K: np.ndarray
    dist: np.ndarray

    @property
    def fovy(self) -> float:
        """Vertical field of view [rad] (the renderer's camera; exact without distortion)."""
        return float(2.0 * np.arctan(0.5 * self.height / self.K[1, 1]))


class CameraPose(NamedTuple):
    """A camera placed by position and look-at point [m], surface frame (up in the image: towards +z)."""

    position: tuple[float, float, float]
    look_at: tuple[float, float, float]


class RenderSettings(NamedTuple):
    """How a run is rendered for people and tests (all optional realism; ``pdm.report.rendering``).

    ``fps`` frames per second; ``lead_in`` [s] of rest before the release; ``noise`` sensor noise (std, 8-bit
    levels); ``blur`` sub-frames averaged per frame (motion blur, 1 = none); ``light`` diffuse light intensity
    (0-1); ``crf`` H.264 quality (0 best, 51 worst)."""

    fps: float = 30.0
    lead_in: float = 0.3
    noise: float = 0.0
    blur: int = 1
    light: float = 0.7
    crf: int = 18


class Rig(NamedTuple):
    """A whole rig: ArUco ``dictionary`` name (cv2.aruco, e.g. 'DICT_4X4_50'), platform ``markers`` (>= 4),
    object ``targets`` (up to one per wheel, side and mount), ``axle_length`` [m] (L0: the wheel centres' distance projected on the
    surface), the ``camera`` (None: unknown), its optional ``pose`` and the render settings."""

    dictionary: str
    markers: tuple[Marker, ...]
    targets: tuple[Target, ...]
    axle_length: float
    camera: CameraModel | None = None
    pose: CameraPose | None = None
    render: RenderSettings = RenderSettings()
    source: str = ""

    def target(self, wheel: str, face: str = "outer", mount: str = "face") -> Target | None:
        return next((t for t in self.targets if (t.wheel, t.face, t.mount) == (wheel, face, mount)), None)

    def axle_position(self, t: Target) -> float:
        """Target ``t``'s centre along the axle [m] (surface-projected) from the small wheel's centre."""
        return t.axle_position + (self.axle_length if t.wheel == "big" else 0.0)

    def axle_line(self) -> tuple[float, float]:
        """(height [m] of the axle line above the small wheel's centre's foot, tilt [rad]) at rest: the straight
        line through the targets' (axle position, height) by least squares; with all targets at one place on the
        axle, that height and tilt 0."""
        pos = np.array([self.axle_position(t) for t in self.targets])
        h = np.array([t.height for t in self.targets])
        if np.ptp(pos) < 1e-6:
            return float(np.mean(h)), 0.0
        slope, h0 = np.polyfit(pos, h, 1)
        return float(h0), float(np.arctan(slope))

    @property
    def marker_ids(self) -> tuple[int, ...]:
        return tuple(m.id for m in self.markers)


def intrinsics_from_fov(width: int, height: int, fovy: float) -> CameraModel:
    """An ideal camera (no distortion, square pixels, centred principal point) of vertical field of view ``fovy``
    [rad]: what MuJoCo's renderer draws."""
    f = 0.5 * height / np.tan(0.5 * fovy)
    K = np.array([[f, 0.0, (width - 1) / 2.0], [0.0, f, (height - 1) / 2.0], [0.0, 0.0, 1.0]])
    return CameraModel(int(width), int(height), K, np.zeros(5))

"""A simulated run rendered as a video for people and for tests (MuJoCo's own offscreen ``mujoco.Renderer``),
with the rig's ArUco markers textured on the platform, on the wheels' faces and on the rider cards (level cards on
bearings: on the stub axles beyond the outer faces and on the axle between the wheels), seen from the rig's camera.

``MUJOCO_GL`` picks the OpenGL backend: ``egl`` (the default: Mesa's software rasteriser on machines without a
GPU, Debian ``libegl1 libgl1-mesa-dri``) or ``osmesa`` (``libosmesa6``), tried in that order. The GL context is made
here (:class:`_Offscreen`), so it does not matter whether ``mujoco`` was imported before.

The object's pose per frame comes from the twin's own free-joint state (``qpos``: its wheels' spin, slip and
tilt as simulated) or, for the rigid models, from the :class:`~pdm.Trajectory` (the wheel centres give the axle;
the spin about the axle, which no trajectory records, is the rolling spin -arc length / r_small). :func:`render_run` returns the ground truth (small wheel centre, heading per frame)
that the tracking tests and benchmarks compare with, and on request (``visible=True``: a second, segmentation
render per frame) how much of each target's square the camera sees.
"""

from __future__ import annotations

import os
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import NamedTuple

import numpy as np

from ..core.params import Params
from ..io.video import write_video
from ..models.twin.mjcf import model_fields, object_layout
from ..vision.camera import look_at
from ..vision.detect import marker_image
from ..vision.rig import CameraModel, CameraPose, Rig, Target

__all__ = [
    "GroundTruth",
    "RenderWork",
    "axle_height",
    "check_render",
    "default_pose",
    "render_frames",
    "render_run",
    "render_work",
    "target_geometry",
    "target_rig",
]

MARGIN = 0.25  # white paper around each platform marker, a fraction of its side (the detector needs a quiet zone)
CARD_THICKNESS = 0.0015  # m: a rider card (printed card on a stiff backing)
STUB_RADIUS = 0.0015  # m: the stub axle that carries a rider card's bearing


class GroundTruth(NamedTuple):
    """Per rendered frame (F,): ``t`` [s] after the release (the lead-in is t < 0), the small wheel centre ``xy``
    (F, 2) [m] and the ``heading`` [rad] in the surface frame; ``seconds`` of rendering; ``visible`` (F, targets)
    the fraction of each rig target's black square inside the image and not hidden (NaN: not asked for; filled
    while the frames are drawn)."""

    t: np.ndarray
    xy: np.ndarray
    heading: np.ndarray
    seconds: float
    visible: np.ndarray | None = None


S_PER_MEGAPIXEL_FRAME = (
    0.17  # s: software GL, one sub-frame of 1280 x 720 (0.92 MP) took 0.157 s (benchmarks/README.md)
)
MAX_RENDER_SECONDS = 3600.0  # an estimate beyond an hour is refused: shorten the run, the lead-in or the image
MAX_RENDER_PIXELS = 4096 * 4096  # MuJoCo's offscreen buffer; a 8192 x 8192 frame is 200 MB of RGB per frame
MAX_RENDER_MARKERS = 100  # textures: 100 markers of 240 px is 6 MB; a rig of 886 markers is a sheet, not a platform


class RenderWork(NamedTuple):
    """What a render will cost: ``frames`` (lead-in and run at the rig's fps), ``subframes`` (x blur),
    ``megapixels`` per frame and ``seconds`` estimated (``S_PER_MEGAPIXEL_FRAME`` per sub-frame megapixel)."""

    frames: int
    subframes: int
    megapixels: float
    seconds: float


def render_work(rig: Rig, cam: CameraModel, duration: float) -> RenderWork:
    """The render's size for a run of ``duration`` [s] (:class:`RenderWork`), before any work."""
    rs = rig.render
    frames = round(rs.lead_in * rs.fps) + int(np.floor(duration * rs.fps + 1e-9)) + 1
    mp = cam.width * cam.height / 1e6
    sub = frames * rs.blur
    return RenderWork(frames, sub, mp, sub * mp * S_PER_MEGAPIXEL_FRAME)


def _drawable(cam: CameraModel) -> str | None:
    """Why MuJoCo's camera (a vertical field of view, square pixels, the principal point at the image's centre,
    no distortion) cannot draw ``cam``, or None."""
    K = cam.K
    if np.any(cam.dist):
        return f"has lens distortion {[float(x) for x in cam.dist]}, which the renderer cannot draw"
    if abs(K[0, 0] - K[1, 1]) > 1e-6 * K[1, 1]:
        return f"has fx {K[0, 0]:.6g} != fy {K[1, 1]:.6g} px, which the renderer cannot draw (square pixels only)"
    c = ((cam.width - 1) / 2.0, (cam.height - 1) / 2.0)
    if abs(K[0, 2] - c[0]) > 1e-3 or abs(K[1, 2] - c[1]) > 1e-3:
        return (
            f"has its principal point at ({K[0, 2]:.6g}, {K[1, 2]:.6g}) px, not the image's centre ({c[0]:g}, "
            f"{c[1]:g}), which the renderer cannot draw"
        )
    return None


def check_render(rig: Rig, cam: CameraModel, pose: CameraPose, p: Params, duration: float) -> RenderWork:
    """Refuse (ConfigError, one line naming the rig) what the renderer cannot draw or would draw uselessly, before
    any work: a camera it cannot draw (:func:`_drawable`), an odd width or height (H.264), a camera under the
    platform, inside the object's wheels, or seeing no platform marker or not the object at the release; a
    render over ``MAX_RENDER_PIXELS`` a frame, ``MAX_RENDER_MARKERS`` markers or ``MAX_RENDER_SECONDS`` estimated.
    Returns the work estimate."""
    from ..core.errors import ConfigError
    from ..vision.camera import project

    env = os.environ.get("MUJOCO_GL", "").lower()
    if env and env not in ("egl", "osmesa"):
        # mujoco itself refuses any other value with a traceback when it is first imported
        raise ConfigError("MUJOCO_GL", env, "the offscreen renderer needs egl or osmesa (or leave it unset)")
    where = f"{Path(rig.source).name or 'rig'} camera"
    why = _drawable(cam)
    if why:
        raise ConfigError(where, f"{cam.width}x{cam.height}", why + "; give fovy for rendering")
    for k, v in (("width", cam.width), ("height", cam.height)):
        if v % 2:
            raise ConfigError(f"{where}.{k}", v, "must be even to render (H.264 video)")
    if cam.width * cam.height > MAX_RENDER_PIXELS:
        raise ConfigError(where, f"{cam.width}x{cam.height}", "is more than 4096 x 4096 pixels to render")
    if len(rig.markers) + len(rig.targets) > MAX_RENDER_MARKERS:
        raise ConfigError(
            f"{Path(rig.source).name or 'rig'} platform",
            f"{len(rig.markers)} markers",
            f"the renderer draws at most {MAX_RENDER_MARKERS} markers and targets",
        )
    pos = np.asarray(pose.position, float)
    if pos[2] <= 0:
        raise ConfigError(f"{where}.position", f"z {pos[2] * 1e3:.4g} mm", "is under the platform (z must be > 0)")
    lay = object_layout(p)
    r_big = max(float(p.object.r_small), float(p.object.r_big))
    xs, xb = float(lay["x_small"]), float(lay["x_big"])
    # the object at rest: its axle from the small wheel's centre (the origin, r_small up) along +x for L0
    axle0 = np.array([0.0, 0.0, float(p.object.r_small)])
    seg = np.array([xb - xs, 0.0, 0.0])
    s = np.clip((pos - axle0) @ seg / (seg @ seg), -0.2, 1.2)
    if np.linalg.norm(pos - (axle0 + s * seg)) < r_big:
        raise ConfigError(f"{where}.position", list(pos), "is inside the object (within a wheel's radius of its axle)")
    R, t = look_at(pose.position, pose.look_at)

    def inside(pts):
        pts = np.asarray(pts, float).reshape(-1, 3)
        front = (R @ pts.T + t[:, None])[2] > 0
        uv = project(pts, cam, R, t)
        ok = (uv[:, 0] >= 0) & (uv[:, 0] <= cam.width - 1) & (uv[:, 1] >= 0) & (uv[:, 1] <= cam.height - 1)
        return front & ok

    seen = inside([[*m.center, 0.0] for m in rig.markers])
    if not seen.any():
        raise ConfigError(
            where, f"looking at {list(pose.look_at)}", "sees none of the platform markers: fix position/look_at"
        )
    obj = [axle0 + f * seg for f in np.linspace(0, 1, 5)]
    if not inside(obj).any():
        raise ConfigError(where, f"looking at {list(pose.look_at)}", "does not see the object at the release")
    work = render_work(rig, cam, duration)
    if work.seconds > MAX_RENDER_SECONDS:
        raise ConfigError(
            f"{Path(rig.source).name or 'rig'} render",
            f"{work.frames} frames of {cam.width}x{cam.height}",
            f"would take about {work.seconds / 3600:.1f} h to render (at most {MAX_RENDER_SECONDS / 3600:g} h): "
            "shorten the run, the lead-in or the image",
        )
    return work


def target_geometry(p: Params, traj) -> dict:
    """Height above the surface and offset (surface-projected, to the wheel centre) of the face centres [m] at the
    release, for a rig file: ``{("small", "outer"): (height, offset), ...`` for both wheels and faces,
    ``"axle_length": L0}``; a rider card: :func:`axle_height`."""
    hb = 0.5 * float(p.object.wheel_width)
    _sc, _e, L0, flat = _axle(traj)
    out: dict = {"axle_length": L0}
    for wheel in ("small", "big"):
        for face in ("outer", "inner"):
            t = Target(0, 0.0, wheel, 0.0, 0.0, face)
            out[(wheel, face)] = (axle_height(traj, t, hb), hb * flat)
    return out


def _axle(traj):
    """(small centre (3,), axle direction e (3,), L0, cos(alpha)) at the release."""
    sc, bc = np.asarray(traj.small_center)[0], np.asarray(traj.big_center)[0]
    e = (bc - sc) / np.linalg.norm(bc - sc)
    return sc, e, float(np.hypot(*(bc - sc)[:2])), float(np.hypot(e[0], e[1]))


def axle_height(traj, t: Target, along: float | None = None) -> float:
    """The axle line's height [m] at the release under target ``t``'s centre, ``along`` [m] along the axle from
    its wheel's centre (default: the target's surface-projected ``offset``) on its side."""
    sc, e, L0, flat = _axle(traj)
    d = t.offset / flat if along is None else along
    base = sc[2] + (L0 / flat * e[2] if t.wheel == "big" else 0.0)
    return float(base + t.normal_sign * d * e[2])


def default_pose(traj, elevation: float = 0.785, yaw: float = -0.524, distance=None) -> CameraPose:
    """An oblique camera looking at the middle of the run's path: from ``elevation`` above the surface, ``yaw``
    from the up-slope direction (-y) towards -x (both rad; defaults 45 and -30 deg), at ``distance`` [m] (default:
    the path's extent)."""
    pts = np.concatenate([np.asarray(traj.small_center)[:, :2], np.asarray(traj.big_center)[:, :2]])
    lo, hi = pts.min(0), pts.max(0)
    c = np.array([(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, 0.0])
    d = float(distance if distance is not None else 1.2 * max(hi - lo) + 0.4)
    direction = np.array([-np.sin(yaw) * np.cos(elevation), -np.cos(yaw) * np.cos(elevation), np.sin(elevation)])
    return CameraPose(tuple(c + d * direction), tuple(c))


def _quat(R):
    import mujoco

    q = np.empty(4)
    mujoco.mju_mat2Quat(q, np.asarray(R, float).ravel())
    return q


def _f(x) -> str:
    return repr(float(x))


def _xml(p: Params, rig: Rig, cam: CameraModel, pose: CameraPose, tex: Path) -> str:
    fl = {k: np.asarray(v, float) for k, v in model_fields(p).items()}
    sz, pos = fl["geom_size"], fl["geom_pos"]
    lay = object_layout(p)
    xs, xb = float(lay["x_small"]), float(lay["x_big"])
    hb = 0.5 * float(p.object.wheel_width)
    R, _ = look_at(pose.position, pose.look_at)
    right, up = R[0], -R[1]
    L = rig.render.light
    assets, geoms = [], []
    for m in rig.markers:
        f = tex / f"m{m.id}.png"
        assets.append(f'<texture name="t{m.id}" type="2d" file="{f}"/><material name="m{m.id}" texture="t{m.id}"/>')
        h = 0.5 * m.size * (1 + 2 * MARGIN)
        geoms.append(
            f'<geom type="plane" size="{_f(h)} {_f(h)} 0.01" pos="{_f(m.center[0])} {_f(m.center[1])} 0.0002" '
            f'material="m{m.id}"/>'
        )
    faces, cards = [], []
    alpha = float(lay["alpha"])
    for t in rig.targets:
        sign = t.normal_sign
        f = tex / f"m{t.id}.png"
        assets.append(f'<texture name="t{t.id}" type="2d" file="{f}"/><material name="m{t.id}" texture="t{t.id}"/>')
        h = 0.5 * t.size * (1 + 2 * t.margin)
        if t.rider:  # in the rider body: origin at the small wheel's centre, x along the axle, z level (up)
            x = (0.0 if t.wheel == "small" else xb - xs) + sign * t.offset / np.cos(alpha)
            z = t.lift
            cards.append(
                f'<geom type="box" size="{_f(h)} {_f(h)} {_f(CARD_THICKNESS / 2)}" pos="{_f(x)} 0 {_f(z - CARD_THICKNESS / 2 - 3e-4)}" '
                f'rgba="0.95 0.95 0.93 1" contype="0" conaffinity="0"/>'
            )
            cards.append(
                f'<geom name="target{t.id}" type="plane" size="{_f(h)} {_f(h)} 0.01" pos="{_f(x)} 0 {_f(z)}" '
                f'material="m{t.id}" contype="0" conaffinity="0"/>'
            )
            if t.face == "inner":  # the bearing on the axle that carries the card, under its middle
                cards.append(
                    f'<geom type="cylinder" size="{_f(max(z - CARD_THICKNESS, STUB_RADIUS))} {_f(0.3 * h)}" '
                    f'pos="{_f(x)} 0 0" zaxis="1 0 0" rgba="0.35 0.35 0.38 1" contype="0" conaffinity="0"/>'
                )
                continue
            # the stub axle ends in the bearing at the card's inner edge: the card reaches out from there, its
            # centre on the axle line produced (a counterweight under it keeps it level)
            stub = 0.5 * max(t.offset / np.cos(alpha) - h - hb, 1e-4)
            xw = (xs if t.wheel == "small" else xb) + sign * (hb + stub)
            faces.append(
                f'<geom type="cylinder" size="{_f(STUB_RADIUS)} {_f(stub)}" pos="{_f(xw)} 0 0" zaxis="1 0 0" '
                f'rgba="0.3 0.3 0.3 1" contype="0" conaffinity="0"/>'
            )
            continue
        x = (xs if t.wheel == "small" else xb) + sign * hb
        faces.append(
            f'<geom name="target{t.id}" type="plane" size="{_f(h)} {_f(h)} 0.01" pos="{_f(x + sign * 3e-4)} 0 0" '
            f'zaxis="{sign} 0 0" material="m{t.id}" contype="0" conaffinity="0"/>'
        )
    nl = "\n    "
    return f"""<mujoco model="pdm_render">
  <visual>
    <global offwidth="{cam.width}" offheight="{cam.height}"/>
    <headlight ambient="0.3 0.3 0.3" diffuse="{_f(0.6 * L)} {_f(0.6 * L)} {_f(0.6 * L)}" specular="0 0 0"/>
    <quality shadowsize="0"/>
  </visual>
  <asset>
    {nl.join(assets)}
  </asset>
  <worldbody>
    <light directional="true" pos="0.3 -0.5 3" dir="0.3 0.4 -1" diffuse="{_f(0.6 * L)} {_f(0.6 * L)} {_f(0.6 * L)}" specular="0 0 0"/>
    <geom name="platform" type="plane" size="4 4 0.1" rgba="0.78 0.78 0.75 1"/>
    {nl.join(geoms)}
    <body name="object" mocap="true">
      <geom type="cylinder" size="{_f(sz[1, 0])} {_f(sz[1, 1])}" pos="{_f(pos[1, 0])} 0 0" zaxis="1 0 0" rgba="0.92 0.92 0.9 1" contype="0" conaffinity="0"/>
      <geom type="cylinder" size="{_f(sz[2, 0])} {_f(sz[2, 1])}" pos="{_f(pos[2, 0])} 0 0" zaxis="1 0 0" rgba="0.92 0.92 0.9 1" contype="0" conaffinity="0"/>
      <geom type="capsule" size="{_f(sz[3, 0])} {_f(sz[3, 1])}" pos="{_f(pos[3, 0])} 0 0" zaxis="1 0 0" rgba="0.3 0.3 0.3 1" contype="0" conaffinity="0"/>
      {nl.join(faces)}
    </body>
    <body name="riders" mocap="true">
      {nl.join(cards)}
    </body>
    <camera name="cam" pos="{" ".join(repr(float(v)) for v in pose.position)}"
            xyaxes="{" ".join(repr(float(v)) for v in right)} {" ".join(repr(float(v)) for v in up)}"
            fovy="{_f(np.degrees(cam.fovy))}"/>
  </worldbody>
</mujoco>
"""


def _poses(p: Params, traj, times, qpos=None):
    """Body (mocap) position and quaternion per time [s] (clamped to the run), small centre xy, heading.

    ``qpos`` (F, 7) on ``traj.t``: the twin's own free-joint state (CoG position [m], quaternion w, x, y, z; the
    render body's frame is the twin's: origin at the CoG, x along the axle), interpolated linearly and by slerp
    (scipy); without it the pose is rebuilt from the wheel centres and the rolling spin."""
    t = np.asarray(traj.t)
    sc, bc = np.asarray(traj.small_center), np.asarray(traj.big_center)
    tc = np.clip(times, t[0], t[-1])
    s = np.stack([np.interp(tc, t, sc[:, k]) for k in range(3)], 1)
    b = np.stack([np.interp(tc, t, bc[:, k]) for k in range(3)], 1)
    heading = np.arctan2(b[:, 1] - s[:, 1], b[:, 0] - s[:, 0])
    if qpos is not None:
        from scipy.spatial.transform import Rotation, Slerp

        q = np.asarray(qpos, float)
        pos = np.stack([np.interp(tc, t, q[:, k]) for k in range(3)], 1)
        rot = Slerp(t, Rotation.from_quat(q[:, 3:7], scalar_first=True))(tc)
        return pos, rot.as_quat(scalar_first=True), s[:, :2], np.unwrap(heading)
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(sc, axis=0), axis=1))])
    spin = -np.interp(tc, t, arc) / float(p.object.r_small)
    x_s = float(object_layout(p)["x_small"])
    pos, quat = [], []
    for i in range(len(times)):
        e = (b[i] - s[i]) / np.linalg.norm(b[i] - s[i])
        y = np.cross([0.0, 0.0, 1.0], e)
        y /= np.linalg.norm(y)
        z = np.cross(e, y)
        c, sn = np.cos(spin[i]), np.sin(spin[i])
        R = np.stack([e, y, z], axis=1) @ np.array([[1, 0, 0], [0, c, -sn], [0, sn, c]])
        pos.append(s[i] - x_s * e)
        quat.append(_quat(R))
    return np.array(pos), np.array(quat), s[:, :2], np.unwrap(heading)


def _rider_poses(p: Params, traj, times):
    """The rider body's position (the small wheel's centre) and quaternion per time [s]: x along the axle (from
    the wheel centres), z the level normal -- the world's up (tilted by the slope towards -y in the surface
    frame) less its component along the axle: a card hanging on a bearing stays level under gravity."""
    t = np.asarray(traj.t)
    tc = np.clip(times, t[0], t[-1])
    sc, bc = np.asarray(traj.small_center), np.asarray(traj.big_center)
    s = np.stack([np.interp(tc, t, sc[:, k]) for k in range(3)], 1)
    b = np.stack([np.interp(tc, t, bc[:, k]) for k in range(3)], 1)
    slope = float(p.platform.slope)
    up = np.array([0.0, -np.sin(slope), np.cos(slope)])
    quat = []
    for i in range(len(tc)):
        e = (b[i] - s[i]) / np.linalg.norm(b[i] - s[i])
        z = up - (up @ e) * e
        z /= np.linalg.norm(z)
        quat.append(_quat(np.stack([e, np.cross(z, e), z], axis=1)))
    return s, np.array(quat)


class _Offscreen:
    """MuJoCo's offscreen rendering with a headless GL context made here (EGL, else OSMesa; ``MUJOCO_GL`` first
    when it names one of them), not through ``mujoco.Renderer``, whose backend is fixed when ``mujoco`` is first
    imported: a process that imported mujoco before (the twin, a test run) still renders."""

    def __init__(self, model, width: int, height: int):
        import mujoco

        env = os.environ.get("MUJOCO_GL", "").lower()
        if env and env not in ("egl", "osmesa"):
            from ..core.errors import ConfigError

            raise ConfigError("MUJOCO_GL", env, "the offscreen renderer needs egl or osmesa (or leave it unset)")
        order = [env] if env in ("egl", "osmesa") else []
        order += [b for b in ("egl", "osmesa") if b not in order]
        self.ctx, errors = None, []
        for backend in order:
            try:
                mod = __import__(f"mujoco.{backend}", fromlist=["GLContext"])
                self.ctx = mod.GLContext(width, height)
                self.ctx.make_current()
                break
            except Exception as e:  # a missing library: try the next backend
                errors.append(f"{backend}: {type(e).__name__}")
                self.ctx = None
        if self.ctx is None:
            raise RuntimeError(f"no headless OpenGL for MuJoCo ({'; '.join(errors)}): install libegl1 or libosmesa6")
        self.model, self.w, self.h = model, width, height
        self.scene = mujoco.MjvScene(model, maxgeom=1000)
        self.opt, self.pert, self.cam = mujoco.MjvOption(), mujoco.MjvPerturb(), mujoco.MjvCamera()
        self.cam.type = mujoco.mjtCamera.mjCAMERA_FIXED
        self.cam.fixedcamid = model.camera("cam").id
        self.con = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_100)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self.con)
        self.rect = mujoco.MjrRect(0, 0, width, height)
        self.buf = np.empty((height, width, 3), np.uint8)

    def render(self, data) -> np.ndarray:
        import mujoco

        mujoco.mjv_updateScene(self.model, data, self.opt, self.pert, self.cam, mujoco.mjtCatBit.mjCAT_ALL, self.scene)
        mujoco.mjr_render(self.rect, self.scene, self.con)
        mujoco.mjr_readPixels(self.buf, None, self.rect, self.con)
        return np.flipud(self.buf)  # OpenGL's rows run bottom-up

    def segment(self, data) -> np.ndarray:
        """(h, w) int: the geom id seen at each pixel (-1: none), from MuJoCo's segmentation render (decoded as
        ``mujoco.Renderer`` does: colour = scene geom index + 1, mapped to the geom's object id)."""
        import mujoco

        flags = (mujoco.mjtRndFlag.mjRND_SEGMENT, mujoco.mjtRndFlag.mjRND_IDCOLOR)
        saved = self.scene.flags.copy()
        for f in flags:
            self.scene.flags[f] = 1
        try:
            img = self.render(data).astype(np.uint32)
        finally:
            self.scene.flags[:] = saved
        seg = img[..., 0] + img[..., 1] * 256 + img[..., 2] * 65536
        n = self.scene.ngeom
        seg[seg >= n + 1] = 0
        lut = np.full(n + 1, -1, np.int64)
        geoms = self.scene.geoms[:n]
        is_geom = np.array([g.objtype == mujoco.mjtObj.mjOBJ_GEOM and g.segid != -1 for g in geoms], bool)
        lut[np.array([g.segid for g in geoms], int)[is_geom] + 1] = np.array([g.objid for g in geoms], int)[is_geom]
        return lut[seg]

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.con.free()
        self.ctx.free()


def _square_seen(data, gid: int, side: float, ids: np.ndarray, cam: CameraModel, R, t) -> float:
    """The fraction of geom ``gid``'s centred square of ``side`` [m] (a marker's black square) that the camera
    sees: its pixels inside the image where the segmentation ``ids`` (h, w) shows that geom, over all its pixels
    (the polygon rasterised on its own canvas, so a part outside the image counts as unseen; 0 behind the camera)."""
    import cv2

    from ..vision.camera import project

    h = 0.5 * side
    local = np.array([[-h, h, 0.0], [h, h, 0.0], [h, -h, 0.0], [-h, -h, 0.0]])
    world = data.geom_xpos[gid] + local @ data.geom_xmat[gid].reshape(3, 3).T
    if not np.all((R @ world.T + t[:, None])[2] > 0):
        return 0.0
    uv = project(world, cam, R, t)
    if not np.all(np.isfinite(uv)):
        return 0.0
    lo = np.floor(uv.min(axis=0)).astype(int) - 1
    hi = np.ceil(uv.max(axis=0)).astype(int) + 2
    if np.any(hi - lo > 4 * max(cam.width, cam.height)):  # a square seen edge-on from very near: not in view
        return 0.0
    mask = np.zeros((hi[1] - lo[1], hi[0] - lo[0]), np.uint8)
    cv2.fillConvexPoly(mask, np.round((uv - lo) * 16).astype(np.int32), 1, lineType=cv2.LINE_8, shift=4)
    full = int(mask.sum())
    x0, y0 = max(lo[0], 0), max(lo[1], 0)
    x1, y1 = min(hi[0], cam.width), min(hi[1], cam.height)
    if full == 0 or x1 <= x0 or y1 <= y0:
        return 0.0
    part = mask[y0 - lo[1] : y1 - lo[1], x0 - lo[0] : x1 - lo[0]].astype(bool)
    return float(np.sum(part & (ids[y0:y1, x0:x1] == gid))) / full


def render_frames(
    p: Params, traj, rig: Rig, cam: CameraModel, pose: CameraPose, seed: int = 0, qpos=None, visible: bool = False
):
    """(iterator of RGB uint8 (h, w, 3) frames, GroundTruth without ``seconds``) of a run: ``rig.render.lead_in`` s
    at rest, then the run at ``rig.render.fps``; realism from ``rig.render`` (noise, motion blur, light).
    ``qpos`` (F, 7): the twin's own state on ``traj.t`` (see :func:`_poses`), else the rolling spin.
    ``visible``: also fill ``GroundTruth.visible`` as the frames are drawn (a segmentation render per frame, of
    the frame's middle sub-frame: the fraction of each target's square that is in the image and not hidden)."""
    import mujoco

    rs = rig.render
    dur = float(np.asarray(traj.t)[-1])
    n_lead = round(rs.lead_in * rs.fps)
    times = (np.arange(n_lead + int(np.floor(dur * rs.fps + 1e-9)) + 1) - n_lead) / rs.fps
    sub = (np.arange(rs.blur) / rs.blur - 0.5 * (rs.blur - 1) / rs.blur) * (0.5 / rs.fps)  # shutter: half a frame
    _, _, xy, heading = _poses(p, traj, np.maximum(times, 0.0))
    seen = np.full((len(times), len(rig.targets)), np.nan)
    truth = GroundTruth(times, xy, heading, 0.0, seen)

    def frames():
        import cv2

        with tempfile.TemporaryDirectory() as tmp:
            tex = Path(tmp)
            for m in rig.markers:
                cv2.imwrite(str(tex / f"m{m.id}.png"), marker_image(rig.dictionary, m.id, 240, MARGIN))
            for t in rig.targets:
                cv2.imwrite(str(tex / f"m{t.id}.png"), marker_image(rig.dictionary, t.id, 240, t.margin))
            model = mujoco.MjModel.from_xml_string(_xml(p, rig, cam, pose, tex))
            data = mujoco.MjData(model)
            gids = [model.geom(f"target{t.id}").id for t in rig.targets]
            Rc, tc = look_at(pose.position, pose.look_at)
            rng = np.random.default_rng(seed)
            with _Offscreen(model, cam.width, cam.height) as r:
                for i, t0 in enumerate(times):
                    ts = np.maximum(t0 + sub, 0.0)
                    pos, quat, _, _ = _poses(p, traj, ts, qpos)
                    rpos, rquat = _rider_poses(p, traj, ts)
                    acc = np.zeros((cam.height, cam.width, 3))
                    for k in range(len(ts)):
                        data.mocap_pos[0], data.mocap_quat[0] = pos[k], quat[k]
                        data.mocap_pos[1], data.mocap_quat[1] = rpos[k], rquat[k]
                        mujoco.mj_kinematics(model, data)
                        mujoco.mj_camlight(model, data)  # cameras and lights: not part of mj_kinematics
                        acc += r.render(data)
                        if visible and k == len(ts) // 2:
                            ids = r.segment(data)
                            for j, (g, tg) in enumerate(zip(gids, rig.targets)):
                                seen[i, j] = _square_seen(data, g, tg.size, ids, cam, Rc, tc)
                    img = acc / len(ts)
                    if rs.noise > 0:
                        img = img + rng.normal(0.0, rs.noise, img.shape)
                    yield np.clip(img + 0.5, 0, 255).astype(np.uint8)

    return frames(), truth


def render_run(
    p: Params,
    traj,
    rig: Rig,
    out: str | Path,
    cam: CameraModel,
    pose: CameraPose,
    seed: int = 0,
    progress: Callable[[int], None] | None = None,
    qpos=None,
    visible: bool = False,
) -> GroundTruth:
    """Render a run to an H.264 MP4 at ``out`` (written atomically) and return its ground truth; ``qpos``: the
    twin's own state, ``visible``: the targets' visible fractions too (:func:`render_frames`)."""
    start = time.perf_counter()
    frames, truth = render_frames(p, traj, rig, cam, pose, seed, qpos, visible)

    def counted():
        for i, f in enumerate(frames):
            if progress is not None:
                progress(i)
            yield f

    write_video(out, counted(), rig.render.fps, rig.render.crf)
    return truth._replace(seconds=time.perf_counter() - start)


def target_rig(rig: Rig, p: Params, traj) -> Rig:
    """``rig`` with its object targets' heights, offsets and L0 set from the object of ``p`` (what a user measures
    on the real object; used where a run is rendered and tracked at known parameters). A rider card keeps the
    rig's offset (where it sits on the axle) and gets the axle's height there."""
    g = target_geometry(p, traj)
    targets = tuple(
        t._replace(height=axle_height(traj, t))
        if t.rider
        else t._replace(height=g[(t.wheel, t.face)][0], offset=g[(t.wheel, t.face)][1])
        for t in rig.targets
    )
    return rig._replace(targets=targets, axle_length=g["axle_length"])

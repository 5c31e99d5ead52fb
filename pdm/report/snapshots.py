"""Six snapshots of the object on the incline (like the paper's Figs. 8 and 11), drawn by MuJoCo's offscreen
renderer in a subprocess when an OpenGL backend works, else by matplotlib."""

from __future__ import annotations

import os

import numpy as np

from ..core.geometry import path_radius
from ..core.params import Params
from ..core.units import display
from ..io.files import atomic_write
from ..models.twin.mjcf import build_mjcf, object_layout
from .figures import snapshots_figure

__all__ = ["render_snapshots"]

_RENDER_SCRIPT = r"""
import json, sys
import numpy as np
import mujoco
import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt

job = json.load(open(sys.argv[1]))
m = mujoco.MjModel.from_xml_string(job["xml"])
d = mujoco.MjData(m)
w, h = job["size"]
r = mujoco.Renderer(m, height=h, width=w)
cam = mujoco.MjvCamera()
cam.type = mujoco.mjtCamera.mjCAMERA_FREE
cam.lookat[:] = job["lookat"]
cam.distance = job["distance"]
cam.elevation = -62.0
cam.azimuth = 90.0
path = np.asarray(job["path"])
circle = np.asarray(job["circle"])


def line(scene, a, b, rgba, width):
    if scene.ngeom >= scene.maxgeom:
        return
    g = scene.geoms[scene.ngeom]
    mujoco.mjv_initGeom(g, mujoco.mjtGeom.mjGEOM_CAPSULE, np.zeros(3), np.zeros(3), np.eye(3).ravel(), np.asarray(rgba, np.float32))
    mujoco.mjv_connector(g, mujoco.mjtGeom.mjGEOM_CAPSULE, width, np.asarray(a, float), np.asarray(b, float))
    scene.ngeom += 1


fig, axes = plt.subplots(2, 3, figsize=(3 * w / 100, 2 * h / 100), dpi=100)
for ax, frame in zip(axes.ravel(), job["frames"]):
    d.qpos[:] = frame["qpos"]
    mujoco.mj_forward(m, d)
    r.update_scene(d, camera=cam)
    for a, b in zip(circle[:-1], circle[1:]):
        line(r.scene, a, b, (0, 0, 0, 1), 0.003)
    k = frame["k"]
    for a, b in zip(path[: k][:-1], path[1: k]):
        line(r.scene, a, b, (0.5, 0.5, 0.5, 1), 0.006)
    line(r.scene, job["P"], np.asarray(job["P"]) + [0, 0, 0.03], (0.8, 0, 0, 1), 0.008)
    ax.imshow(r.render())
    ax.set_title(frame["title"], fontsize=9)
    ax.axis("off")
fig.suptitle(job["suptitle"], fontsize=10)
fig.tight_layout()
fig.savefig(job["out"])
print("ok")
"""


def _poses_from_trajectory(p: Params, traj, idx):
    """Free-joint qpos for the frames ``idx`` from the wheel centres (the spin about the axle is not recorded and
    does not show on plain cylinders): x-axis along the axle, y-axis horizontal."""
    import mujoco

    x_s = float(object_layout(p)["x_small"])
    sc, bc = np.asarray(traj.small_center), np.asarray(traj.big_center)
    out = []
    for i in idx:
        e = bc[i] - sc[i]
        e = e / np.linalg.norm(e)
        y = np.cross([0.0, 0.0, 1.0], e)
        y /= np.linalg.norm(y)
        z = np.cross(e, y)
        rot = np.stack([e, y, z], axis=1)
        quat = np.empty(4)
        mujoco.mju_mat2Quat(quat, rot.ravel())
        cog = sc[i] - x_s * e  # the CoG is the body origin; the small centre sits at x_small on the axle
        out.append(np.concatenate([cog, quat]))
    return out


def render_snapshots(
    p: Params, traj, path_png: str, n: int = 6, size=(480, 360), timeout: float = 120.0, model: str = "twin"
) -> str:
    """Six snapshots of the object on the incline along its path (like the paper's Figs. 8 and 11), as a PNG.

    Draws with MuJoCo's offscreen renderer when an OpenGL backend works (tried in a subprocess, so that a missing
    or crashing GL cannot take this process down: ``MUJOCO_GL`` if set, else EGL, then OSMesa); otherwise with
    the matplotlib 3-D drawing of :func:`pdm.report.figures.snapshots_figure`. Works for any model's
    :class:`~pdm.core.trajectory.Trajectory` (the pose is rebuilt from the wheel centres; the trajectory frame is the
    twin's world frame). The view looks down on the surface; gray: the small wheel centre's path so far, black:
    the circle of eq. (7) about P (red mark). Returns the method used: ``"mujoco-egl"``, ``"mujoco-osmesa"``,
    ``"mujoco-glfw"`` or ``"matplotlib"``. ``model``: the model that made ``traj`` (named in the title).
    """
    import json
    import subprocess
    import sys
    import tempfile

    t = np.asarray(traj.t)
    idx = np.linspace(0, len(t) - 1, n).round().astype(int)
    poses = _poses_from_trajectory(p, traj, idx)
    sc = np.asarray(traj.small_center)
    R = float(path_radius(p.object))
    phi = np.linspace(0.0, np.pi, 90)
    circle = np.stack([-R + R * np.cos(phi), R * np.sin(phi), np.full_like(phi, 0.002)], axis=1)
    pts = np.concatenate([sc[:, :2], np.asarray(traj.big_center)[:, :2], circle[:, :2]])
    lo, hi = pts.min(0), pts.max(0)
    lookat = [float((lo[0] + hi[0]) / 2), float((lo[1] + hi[1]) / 2), 0.0]
    span = float(max(hi[0] - lo[0], (hi[1] - lo[1]) * size[0] / size[1]))
    path = np.concatenate([sc[:, :2], np.full((len(sc), 1), 0.002)], axis=1)
    job = {
        "xml": build_mjcf(p, sensors=False),
        "size": list(size),
        "lookat": lookat,
        "distance": 1.25 * span + 0.3,
        "path": path.tolist(),
        "circle": circle.tolist(),
        "P": [-R, 0.0, 0.0],
        "frames": [
            {
                "qpos": q.tolist(),
                "k": int(i) + 1,
                "title": f"t = {t[i]:.2f} s, heading {display(np.asarray(traj.theta)[i], 'angle'):.0f} deg",
            }
            for q, i in zip(poses, idx)
        ],
        "suptitle": f"Six snapshots ({model} model; seen from above the surface; down the slope is up in the picture); "
        "black: circle (7) about P (red), gray: small wheel's path",
        "out": str(path_png),
    }
    backends = [os.environ["MUJOCO_GL"]] if os.environ.get("MUJOCO_GL") else ["egl", "osmesa"]
    with tempfile.TemporaryDirectory() as tmp:
        job_path = os.path.join(tmp, "job.json")
        with open(job_path, "w") as fh:
            json.dump(job, fh)
        for gl in backends:
            env = dict(os.environ, MUJOCO_GL=gl, PYOPENGL_PLATFORM=gl if gl != "glfw" else "")
            try:
                res = subprocess.run(
                    [sys.executable, "-c", _RENDER_SCRIPT, job_path],
                    env=env,
                    capture_output=True,
                    text=True,
                    timeout=timeout,
                    cwd=tmp,  # MuJoCo writes MUJOCO_LOG.TXT into the working folder on a warning: not the user's
                )
            except (OSError, subprocess.TimeoutExpired):
                continue
            if res.returncode == 0 and os.path.isfile(path_png):
                return f"mujoco-{gl}"

    atomic_write(path_png, snapshots_figure(p, model, traj, n=n))
    return "matplotlib"

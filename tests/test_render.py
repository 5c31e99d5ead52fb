"""The renderer (pdm-sim run --video, MuJoCo offscreen) and the tracker together: a short clip of the basic test
rendered through the CLI, tracked through the CLI, against the same run's --trajectory."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from pdm.cli import main
from pdm.io.measurements import read_trajectory

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.slow
def test_rendered_run_is_tracked_back(tmp_path, capsys):
    video, truth, out = tmp_path / "v.mp4", tmp_path / "truth.csv", tmp_path / "run.csv"
    cfg = str(ROOT / "configs" / "paper_basic.yaml")
    args = ["run", cfg, "--set", "simulation.duration=0.8 s", "--video", str(video), "--trajectory", str(truth)]
    assert main(args) == 0
    capsys.readouterr()
    import av

    with av.open(str(video)) as c:
        s = c.streams.video[0]
        assert (s.codec_context.width, s.codec_context.height) == (1280, 720) and s.codec_context.name == "h264"
    assert main(["track", str(video), "--rig", str(ROOT / "rigs" / "basic.yaml"), "--out", str(out), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert abs(summary["t_release"] - 0.3) < 1 / 30  # the shipped rig's lead-in: 0.3 s at rest
    run, ref = read_trajectory(out), read_trajectory(truth)
    t = run.t + summary["t_release"] - 0.3  # the clip's own times after the true release
    x = np.interp(t, ref.t, ref.xy[:, 0])
    y = np.interp(t, ref.t, ref.xy[:, 1])
    err = np.hypot(run.xy[:, 0] - x, run.xy[:, 1] - y)
    assert len(run.t) >= 0.9 * 0.8 * 30
    assert np.sqrt(np.mean(err**2)) < 2e-3  # measured 2026-12-16: see benchmarks/README.md (tracking)


def _config_with_camera(tmp_path, camera: str) -> Path:
    cfg = tmp_path / "cfg.yaml"
    cfg.write_text((ROOT / "configs" / "paper_basic.yaml").read_text() + camera)
    return cfg


def test_config_camera_section_replaces_the_rigs_camera(tmp_path):
    from pdm.io.config import load_config
    from pdm.io.rig import config_camera, load_rig

    rig = load_rig(ROOT / "rigs" / "basic.yaml")
    plain = config_camera(ROOT / "configs" / "paper_basic.yaml", rig)
    assert plain == rig  # no camera: section -> the shipped rig's oblique camera
    cfg = _config_with_camera(
        tmp_path,
        "camera: {width: 320, height: 240, fovy: 50 deg, position: [0 m, -1 m, 1 m], look_at: [0 m, 0.3 m, 0 m], fps: 10}\n",
    )
    got = config_camera(cfg, rig)
    assert (got.camera.width, got.camera.height) == (320, 240)
    assert np.degrees(got.camera.fovy) == pytest.approx(50.0)
    assert got.pose.position == pytest.approx((0.0, -1.0, 1.0)) and got.render.fps == 10
    assert got.markers == rig.markers and got.render.noise == rig.render.noise
    # a section that gives only the pose keeps the rig's intrinsics
    cfg2 = _config_with_camera(tmp_path, "camera: {position: [0 m, -1 m, 1 m], look_at: [0 m, 0 m, 0 m]}\n")
    only_pose = config_camera(cfg2, rig)
    assert only_pose.camera.width == 1280 and np.allclose(only_pose.camera.K, rig.camera.K)
    # the parameters are unchanged by the section (it is the renderer's, not the model's)
    assert load_config(cfg) == load_config(ROOT / "configs" / "paper_basic.yaml")


@pytest.mark.parametrize(
    "camera,needle",
    [
        ("camera: {fovy: 40}\n", "cfg.yaml camera.fovy"),
        ("camera: {width: 321}\n", "must be even"),
        ("camera: {position: [0 m, 0 m, 1 m]}\n", "give both position and look_at"),
        ("camera: {zoom: 2}\n", "unknown key"),
        ("camera: {fps: 0}\n", "cfg.yaml camera.fps"),
    ],
)
def test_config_camera_bad_input(tmp_path, capsys, camera, needle):
    cfg = _config_with_camera(tmp_path, camera)
    out = tmp_path / "v.mp4"
    assert main(["run", str(cfg), "--model", "paper", "--video", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and needle in err, err
    assert not out.exists()


@pytest.mark.slow
def test_twin_renders_its_own_state(tmp_path, capsys):
    """run --model twin --video: the body's pose is the twin's qpos (its wheels' spin as simulated), seen from the
    config's camera: section (a small, short clip)."""
    import av

    import pdm
    from pdm.models.batch import twin_record_one
    from pdm.report.rendering import _poses

    p = pdm.replace(pdm.load_config(ROOT / "configs" / "paper_basic.yaml"), {"simulation.duration": 0.4})
    p = pdm.replace(p, {"simulation.n_frames": 41, "twin.backend": "mujoco"})
    traj, rec = pdm.simulate(p, "twin"), twin_record_one(p)
    t = np.asarray(traj.t)
    pos, quat, _xy, _h = _poses(p, traj, t, rec.qpos)
    q = np.asarray(rec.qpos)
    np.testing.assert_allclose(pos, q[:, :3], atol=1e-12)
    np.testing.assert_allclose(np.abs(np.sum(quat * q[:, 3:], axis=1)), 1.0, atol=1e-9)  # the same rotation
    # the rolling reconstruction agrees on the axle's direction (the spin is the twin's own)
    _, quat_r, _, _ = _poses(p, traj, t)
    from scipy.spatial.transform import Rotation

    ax_twin = Rotation.from_quat(quat, scalar_first=True).as_matrix()[:, :, 0]
    ax_roll = Rotation.from_quat(quat_r, scalar_first=True).as_matrix()[:, :, 0]
    assert np.degrees(np.arccos(np.clip(np.sum(ax_twin * ax_roll, 1), -1, 1))).max() < 0.5

    cfg = _config_with_camera(
        tmp_path,
        "camera: {width: 320, height: 240, fovy: 45 deg, position: [-0.8 m, -0.5 m, 0.8 m], "
        "look_at: [0 m, 0.1 m, 0 m], fps: 10}\n",
    )
    video = tmp_path / "twin.mp4"
    args = ["run", str(cfg), "--model", "twin", "--set", "simulation.duration=0.4 s", "--video", str(video)]
    assert main(args) == 0
    with av.open(str(video)) as c:
        s = c.streams.video[0]
        n = sum(1 for _ in c.decode(s))
        assert (s.codec_context.width, s.codec_context.height) == (320, 240)
    assert n == 3 + 4 + 1  # 0.3 s lead-in and 0.4 s of the run at the config's 10 fps


@pytest.mark.parametrize("side", [1.0, -1.0])
def test_a_low_camera_along_the_axle_sees_a_rider_card_of_each_wheel(side):
    """The shipped rig's claim (docs/tracking.md, rider cards): from 25 deg elevation looking along the axle, from
    either side, the far wheel hides its outer card but its inner card shows over the near wheel, and the near
    wheel's outer card is in full view -- by MuJoCo's segmentation render of the first frame."""
    import math

    import pdm
    from pdm.io.rig import load_rig
    from pdm.report.rendering import render_frames, target_rig
    from pdm.vision.rig import CameraPose, intrinsics_from_fov

    p = pdm.replace(pdm.load_config(ROOT / "configs" / "paper_basic.yaml"), {"simulation.duration": "0.05 s"})
    traj = pdm.simulate(p, "rolling")
    rig = target_rig(load_rig(ROOT / "rigs" / "basic.yaml"), p, traj)
    mid = np.array([0.1065, 0.0, 0.03])  # the axle's middle
    el = math.radians(25.0)
    pos = mid + 0.7 * np.array([side * math.cos(el), 0.0, math.sin(el)])
    cam = intrinsics_from_fov(640, 360, math.radians(35.0))
    frames, truth = render_frames(p, traj, rig, cam, CameraPose(tuple(pos), tuple(mid)), visible=True)
    next(frames)
    frames.close()
    seen = {(t.wheel, t.face): float(v) for t, v in zip(rig.targets, truth.visible[0])}
    near, far = ("big", "small") if side > 0 else ("small", "big")
    assert seen[(near, "outer")] > 0.95 and seen[(far, "inner")] > 0.95, seen
    assert seen[(far, "outer")] < 0.5, seen  # behind its own wheel


def test_the_shipped_rigs_cards_sit_where_the_geometry_puts_them():
    """rigs/basic.yaml and docs/tracking.md quote the rider cards' axle heights (and the faces' centres) for the
    paper's object: they are what the rolling model's release pose gives (to the 0.01 mm they are written to)."""
    import re

    import pdm
    from pdm.io.rig import load_rig
    from pdm.report.rendering import target_geometry, target_rig

    p = pdm.load_config(ROOT / "configs" / "paper_basic.yaml")
    traj = pdm.simulate(p, "rolling")
    rig = load_rig(ROOT / "rigs" / "basic.yaml")
    made = target_rig(rig, p, traj)
    doc = re.sub(r"\s+", " ", (ROOT / "docs" / "tracking.md").read_text())
    for t, m in zip(rig.targets, made.targets):
        assert abs(t.height - m.height) < 0.006e-3, (t, m.height)
        assert f"{m.height * 1e3:.2f}" in doc
    from pdm.models.twin.mjcf import object_layout

    assert f"axle tilt {np.degrees(float(object_layout(p)['alpha'])):.3f} deg" in doc
    g = target_geometry(p, traj)
    faces = [g[(w, f)][0] * 1e3 for f in ("outer", "inner") for w in ("small", "big")]
    assert (
        "outer faces' centres are at {:.2f} mm and {:.2f} mm, the inner faces' at {:.2f} and {:.2f} mm".format(*faces)
        in doc
    )

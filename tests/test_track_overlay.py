"""After a fit: the fitted model's path drawn on the tracked clip (pdm-sim fit --video --overlay, the fit report's
overlay picture beside the residual plots) and the tracked CSV's header that names its clip and rig."""

from __future__ import annotations

import types
from pathlib import Path

import numpy as np
import pytest

from pdm.cli import main

ROOT = Path(__file__).resolve().parents[1]
CLIP, RIG, BASE = ROOT / "videos" / "basic.mp4", ROOT / "rigs" / "basic.yaml", ROOT / "configs" / "paper_basic.yaml"


def _fake_track(n=20):
    from pdm.vision.track import CameraFit, Track

    t = np.arange(n) / 30.0
    xy = np.stack([np.zeros(n), 0.5 * 0.3 * t**2], 1)
    cam = CameraFit(np.repeat(np.eye(3)[None], n, 0), np.zeros((n, 3)), np.zeros(n), False, False)
    z = np.zeros(n)
    return Track(
        t, xy, z, z + 1e-4, z + 0.01, z > 0, z > 0, np.arange(n), xy + np.array([0.01, 0.02]), z, n, 0, 0.3, cam
    )


def test_tracked_csv_names_its_clip_and_rig(tmp_path):
    from pdm.io.measurements import read_trajectory
    from pdm.io.tracking import tracked_csv, tracked_source

    tr = _fake_track()
    with_rig, without = tmp_path / "a.csv", tmp_path / "b.csv"
    with_rig.write_text(tracked_csv(tr, str(CLIP), str(RIG)))
    without.write_text(tracked_csv(tr, str(CLIP)))
    src = tracked_source(with_rig)
    assert src is not None and src.video == CLIP.resolve() and src.rig == RIG.resolve()
    assert tracked_source(without) is None
    np.testing.assert_allclose(read_trajectory(with_rig).xy, read_trajectory(without).xy)  # still a plain CSV
    gone = tmp_path / "c.csv"
    gone.write_text(tracked_csv(tr, str(tmp_path / "moved.mp4"), str(RIG)))
    assert tracked_source(gone) is None  # the clip is not there any more: no overlay, no error


def test_fitted_path_is_moved_to_the_rig_frame_and_the_clip_time():
    from pdm.report.overlay import fitted_path

    tr = _fake_track()
    run = types.SimpleNamespace(t=tr.t)

    def track_prediction(x, i, tt):
        return tt * 0, np.stack([tt * 0, 0.5 * 0.3 * tt**2], 1)

    problem = types.SimpleNamespace(datasets=[types.SimpleNamespace(data=run)], track_prediction=track_prediction)
    path = fitted_path(types.SimpleNamespace(problem=problem, x=None, model="rolling"), 0, tr, n=tr.t.size)
    np.testing.assert_allclose(path.xy, tr.xy_surface, atol=1e-12)  # the model is the data here
    np.testing.assert_allclose(path.t, tr.t + 0.3)


def test_fit_overlay_needs_video(tmp_path, capsys):
    args = ["fit", "--data", "x.csv", "--base", str(BASE), "--free", "platform.slope", "--overlay", "o.png"]
    assert main(args) == 2
    assert "--overlay: only with --video" in capsys.readouterr().err


@pytest.mark.slow
def test_fit_video_draws_the_fitted_path(tmp_path, capsys):
    """fit --video --overlay: the PNG shows the fitted path (cyan); the fit folder's report shows the same picture
    right after the residual plot."""
    import cv2

    from pdm.report.overlay import FIT_COLOUR

    out, png = tmp_path / "fit", tmp_path / "ov.png"
    args = ["fit", "--video", str(CLIP), "--rig", str(RIG), "--base", str(BASE), "--free", "platform.slope",
            "--free", "object.r_small", "--out", str(out), "--overlay", str(png)]  # fmt: skip
    assert main(args) == 0
    capsys.readouterr()
    img = cv2.imread(str(png))[:, :, ::-1]
    assert img.shape == (720, 1280, 3)
    cyan = np.all(np.abs(img.astype(int) - FIT_COLOUR) < 40, axis=2)
    assert cyan.sum() > 500  # a ~500 px long path, 2 px wide, and its label
    report = (out / "report.md").read_text()
    images = [line for line in report.splitlines() if line.startswith("![")]
    names = [line[2:].split("]")[0] for line in images]
    assert "overlay_basic_tracked.png" in names
    assert names.index("overlay_basic_tracked.png") == names.index("residuals_basic_tracked.png") + 1
    assert (out / "overlay_basic_tracked.png").read_bytes() == png.read_bytes()

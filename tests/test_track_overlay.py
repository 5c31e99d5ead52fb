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


def test_benchmark_readme_quotes_the_incremental_tracking_run():
    """benchmarks/README.md's "closed loop over more clips" table is the summary of its per-clip records
    (benchmarks/records/tracking_i18_30.jsonl, written one line per clip by benchmarks/tracking.py --records)."""
    import json
    import sys

    sys.path.insert(0, str(ROOT / "benchmarks"))
    from tracking import summarise

    lines = (ROOT / "benchmarks" / "records" / "tracking_i18_30.jsonl").read_text().splitlines()
    recs = [json.loads(line) for line in lines if line.strip()]
    s = summarise(recs)
    text = (ROOT / "benchmarks" / "README.md").read_text()
    section = text[text.index("## Issue 18, continued") :]
    ok = [r for r in recs if "rms_mm" in r]
    fits = [r for r in ok if "fit" in r]
    assert f"after **{len(recs)} of the 30 clips**" in section
    assert f"({len(recs)} clips, {len(ok)} tracked, {len(fits)} fitted)" in section
    assert f"median {s['rms_mm_median']:.2f} mm" in section
    assert f"median {s['rms_heading_deg_median']:.2f} deg" in section
    assert f"median {s['tracked_fraction_median'] * 100:.1f} %" in section
    assert f"median {s['track_fps_median']:.1f} frames/s wall" in section
    hw = {k: s[f"half_width_rel_{k}"] * 100 for k in ("platform.slope", "object.r_small")}
    assert f"slope {hw['platform.slope']:.2f} %, r_small {hw['object.r_small']:.2f} %" in section
    for k in ("platform.slope", "object.r_small"):
        covered = sum(f["fit"][k]["ci95"][0] <= f["fit"][k]["truth"] <= f["fit"][k]["ci95"][1] for f in fits)
        assert covered == round(s[f"coverage_{k}"] * len(fits))
    cov = f"{round(s['coverage_platform.slope'] * len(fits))}/{len(fits)} and "
    assert cov + f"{round(s['coverage_object.r_small'] * len(fits))}/{len(fits)}" in section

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

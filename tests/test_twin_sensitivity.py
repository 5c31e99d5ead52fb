"""The twin's local sensitivities through the one batch engine: a sweep with ``model: twin`` and
``sensitivity: {local: true}`` writes grad.* columns (MJX forward mode) that agree with central finite differences
(1 % relative step) of ``pdm-sim run --model twin`` (native MuJoCo)."""

import json

import numpy as np
import pandas as pd
import pytest
from conftest import CONFIGS

import pdm
from pdm.cli import main

SPEC = CONFIGS.parent / "sweeps" / "twin_sensitivity.yaml"
FD_REL = 0.01  # the step: large against the twin's contact jitter, small against the curvature
# Tolerance of forward mode vs central differences: a0 and t_quarter within 2 % (the bound); R_max within
# 25 % -- a small sensitivity (< 1 mm per degree) that contact events (a wheel's soft contact switching off for a
# step, which AD does not see) shift by up to ~10 % (docs/twin.md measured 9 % at the basic test).
RTOL = {"a0": 0.02, "t_quarter": 0.02, "R_max": 0.25}


def _run_twin(overrides):
    p = pdm.load_config(
        CONFIGS / "paper_basic.yaml", {"simulation.duration": "3 s", "simulation.n_frames": 301, **overrides}
    )
    return pdm.runner.run_one(p, "twin")


@pytest.mark.slow
def test_twin_sweep_local_sensitivity_matches_central_differences(tmp_path, capsys):
    out = tmp_path / "twin_sens"
    assert main(["sweep", str(SPEC), "--out", str(out), "--no-progress"]) == 0
    capsys.readouterr()
    df = pd.read_parquet(out / "summary.parquet")
    grid = [(np.radians(s), r * 1e-3) for s in (3.5, 4.5) for r in (29, 31)]  # the spec's 2 x 2 grid, C order
    np.testing.assert_allclose(df[["platform.slope", "object.r_small"]].to_numpy(), grid)  # every row, none dropped
    assert (df["status"] == "ok").all()
    for w in ("platform.slope", "object.r_small"):
        for o in RTOL:
            assert f"grad.{o}.{w}" in df
    for _, row in df.iloc[[0, 3]].iterrows():
        slope, rs = float(row["platform.slope"]), float(row["object.r_small"])
        base = {"platform.slope": f"{slope} rad", "object.r_small": f"{rs} m"}
        for w, x in (("platform.slope", slope), ("object.r_small", rs)):
            unit = "rad" if w == "platform.slope" else "m"
            hi = _run_twin({**base, w: f"{x * (1 + FD_REL)} {unit}"})
            lo = _run_twin({**base, w: f"{x * (1 - FD_REL)} {unit}"})
            for o, tol in RTOL.items():
                fd = (hi.value(o) - lo.value(o)) / (2 * FD_REL * x)
                ad = float(row[f"grad.{o}.{w}"])
                assert ad == pytest.approx(fd, rel=tol), (o, w, ad, fd)
    man = json.loads((out / "manifest.json").read_text())
    assert man["extra"]["columns"][0].startswith("grad.")
    # The same sweep with twin.derivatives=central (native MuJoCo, 1 % central differences; what the 20 x 20 map of
    # sweeps/twin_sensitivity_map.yaml uses because it is faster on a CPU) agrees with MJX's forward mode.
    out2 = tmp_path / "twin_sens_central"
    args = ["sweep", str(SPEC), "--out", str(out2), "--no-progress", "--set", "twin.derivatives=central"]
    assert main(args) == 0
    capsys.readouterr()
    dc = pd.read_parquet(out2 / "summary.parquet")
    for w in ("platform.slope", "object.r_small"):
        for o, tol in RTOL.items():
            np.testing.assert_allclose(dc[f"grad.{o}.{w}"], df[f"grad.{o}.{w}"], rtol=tol)

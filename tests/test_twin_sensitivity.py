"""The twin's local sensitivities through the one batch engine: a sweep with ``model: twin`` and
``sensitivity: {local: true}`` writes grad.* columns that are the central finite differences (1 % relative step)
of ``pdm-sim run --model twin`` (native MuJoCo) at each row."""

import json

import numpy as np
import pandas as pd
import pytest
from conftest import CONFIGS

import pdm
from pdm.cli import main

SPEC = CONFIGS.parent / "sweeps" / "twin_sensitivity.yaml"
FD_REL = 0.01  # the step: large against the twin's contact jitter, small against the curvature
RTOL = ("a0", "t_quarter", "R_max")  # the spec's sensitivity outputs


def _run_twin(overrides):
    p = pdm.load_config(
        CONFIGS / "paper_basic.yaml", {"simulation.duration": "3 s", "simulation.n_frames": 301, **overrides}
    )
    return pdm.runner.run_one(p, "twin")


@pytest.mark.slow
def test_twin_sweep_local_sensitivity_matches_central_differences(tmp_path, capsys):
    """The sweep's twin sensitivity columns with ``twin.derivatives=central`` (native MuJoCo, 1 % central
    differences; what the 20 x 20 map of sweeps/twin_sensitivity_map.yaml uses) are, row by row, the central
    differences of ``pdm-sim run --model twin`` at that row: the right parameter, the right row, the right scale
    (to 1e-6: the same native runs). MJX forward mode -- the sweep's default for the twin, the same engine call
    -- is checked against these central differences in tests/test_twin.py (the ``jac`` fixture; t_quarter and a0
    within 2 %), which is why this test no longer compiles its own forward-mode program (~100 s on 2 cores)."""
    out = tmp_path / "twin_sens_central"
    args = ["sweep", str(SPEC), "--out", str(out), "--no-progress", "--set", "twin.derivatives=central"]
    assert main(args) == 0
    capsys.readouterr()
    df = pd.read_parquet(out / "summary.parquet")
    grid = [(np.radians(s), r * 1e-3) for s in (3.5, 4.5) for r in (29, 31)]  # the spec's 2 x 2 grid, C order
    np.testing.assert_allclose(df[["platform.slope", "object.r_small"]].to_numpy(), grid)  # every row, none dropped
    assert (df["status"] == "ok").all()
    for _, row in df.iloc[[0, 3]].iterrows():
        slope, rs = float(row["platform.slope"]), float(row["object.r_small"])
        base = {"platform.slope": f"{slope!r} rad", "object.r_small": f"{rs!r} m"}
        for w, x in (("platform.slope", slope), ("object.r_small", rs)):
            unit = "rad" if w == "platform.slope" else "m"
            hi = _run_twin({**base, w: f"{x * (1 + FD_REL)!r} {unit}"})
            lo = _run_twin({**base, w: f"{x * (1 - FD_REL)!r} {unit}"})
            for o in RTOL:
                fd = (hi.value(o) - lo.value(o)) / (2 * FD_REL * x)
                assert float(row[f"grad.{o}.{w}"]) == pytest.approx(fd, rel=1e-6, abs=1e-9), (o, w, row, fd)
    man = json.loads((out / "manifest.json").read_text())
    assert man["extra"]["columns"][0].startswith("grad.")

"""The command line as a user runs it: output keys, files, and one-line errors with exit code 2."""

import json
import subprocess
import sys

import numpy as np
import pytest
from conftest import CONFIGS

from pdm.cli import main

BASIC = str(CONFIGS / "paper_basic.yaml")
SLOW = pytest.mark.slow


def run_cli(*args):
    return subprocess.run([sys.executable, "-m", "pdm.cli", *args], capture_output=True, text=True)


@pytest.mark.parametrize("model", ["rolling", "paper"])
def test_run_json_keys(capsys, model):
    assert main(["run", BASIC, "--model", model, "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    for k in ("model", "R", "R_max", "d_max", "d_rel", "t_quarter", "a0", "mu_required_max", "slips", "mass"):
        assert k in out
    assert out["model"] == model
    assert out["R"] == pytest.approx(0.852) and out["mass"] == pytest.approx(1.618, abs=5e-4)
    assert np.asarray(out["inertia"]).shape == (3, 3) and out["inertia"][0][2] < 0
    assert out["params"]["platform.slope"] == pytest.approx(np.radians(2.7))


def test_run_set_units(capsys):
    assert main(["run", BASIC, "--json", "--set", "platform.slope=1.8 deg"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["t_quarter"] == pytest.approx(4.08669177, rel=1e-8)


def test_run_files(tmp_path, capsys):
    png, csv = tmp_path / "path.png", tmp_path / "traj.csv"
    assert main(["run", BASIC, "--plot", str(png), "--trajectory", str(csv)]) == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    lines = csv.read_text().splitlines()
    assert lines[0] == "t [s],x [mm],y [mm],heading [deg]"
    rows = np.array([[float(v) for v in line.split(",")] for line in lines[1:]])
    assert rows.shape == (601, 4) and np.all(rows[0] == 0)
    assert np.all(np.diff(rows[:, 0]) > 0) and rows[-1, 2] > 0  # y grows: the object rolls down the slope
    assert "R (eq. 7)" in capsys.readouterr().out


@pytest.mark.parametrize(
    "args,message",
    [
        (["--set", "object.r_big=25 mm"], "object.r_big: '25 mm': must be larger than object.r_small (0.03 m)"),
        # one real process in the fast subset; the other messages are also checked in-process (test_bad_input)
        pytest.param(["--set", "platform.slop=2 deg"], "platform.slop: '2 deg': is not a known parameter", marks=SLOW),
        pytest.param(["--model", "adams"], "--model: 'adams': must be one of paper, rolling, twin", marks=SLOW),
        pytest.param(["--plot", "out.jpg"], "--plot: 'out.jpg': must end with .png", marks=SLOW),
        pytest.param(["--set", "nonsense"], "--set: 'nonsense': must be PATH=VALUE", marks=SLOW),
    ],
)
def test_bad_input_one_line_exit_2(tmp_path, args, message):
    png = tmp_path / "never.png"
    r = run_cli("run", BASIC, *args, "--trajectory", str(tmp_path / "t.csv"))
    assert r.returncode == 2
    assert r.stderr.count("\n") == 1 and message in r.stderr and "Traceback" not in r.stderr
    assert not png.exists() and not (tmp_path / "t.csv").exists()


def test_rig_sheet_writes_a_pdf(tmp_path, capsys):
    """`pdm-sim rig sheet` (the one command no other test ran): a PDF, and a second run refuses to replace a file
    pdm-sim did not write."""
    out = tmp_path / "targets.pdf"
    assert main(["rig", "sheet", str(CONFIGS.parent / "rigs" / "basic.yaml"), "--out", str(out)]) == 0
    assert out.read_bytes()[:5] == b"%PDF-"
    user = tmp_path / "mine.pdf"
    user.write_bytes(b"%PDF-1.4 a user's file")
    assert main(["rig", "sheet", str(CONFIGS.parent / "rigs" / "basic.yaml"), "--out", str(user)]) == 2
    assert user.read_bytes() == b"%PDF-1.4 a user's file" and "--overwrite" in capsys.readouterr().err

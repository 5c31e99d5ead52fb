"""pdm-sim plan: the task file's refusals, the hand-over's meshes and scene, and plans checked in the twin."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import pdm

pdm.setup_jax()

from pdm.core.errors import ConfigError  # noqa: E402
from pdm.core.params import Params, replace  # noqa: E402
from pdm.inverse.plan_spec import build_plan  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
MATERIALS = {"steel": {"density": "7975 kg/m^3", "mu_static": 0.6, "mu_dynamic": 0.4}}
TASK = {
    "start": {"x": "0 mm", "y": "0 mm"},
    "goal": {"x": "-800 mm", "y": "5 mm", "heading": "120 deg"},
    "tolerance": {"position": "3 mm", "heading": "1 deg"},
    "arrive": "stop",
    "stop": {"type": "edge", "at": ["-800 mm", "-40 mm"], "angle": "120 deg"},
    "max_speed": "50 mm/s",
    "platform": {"x": ["-1300 mm", "300 mm"], "y": ["-300 mm", "700 mm"]},
    "free": {
        "object.r_big": {"initial": "38 mm", "bounds": ["36 mm", "45 mm"]},
        "release.heading": {"initial": "55 deg", "bounds": ["30 deg", "75 deg"]},
        "stop.y": {"initial": "-40 mm", "bounds": ["-200 mm", "200 mm"]},
    },
    "starts": 1,
}


def _with(**changes):
    doc = json.loads(json.dumps(TASK))
    for k, v in changes.items():
        if v is None:
            doc.pop(k, None)
        else:
            doc[k] = v
    return doc


def test_task_builds():
    pr = build_plan(TASK, Params(), MATERIALS)
    assert pr.arrive == "stop" and pr.stop.kind == "edge"
    assert pr.goal.heading == pytest.approx(math.radians(120))
    assert pr.max_speed == pytest.approx(0.05)
    assert [f.name for f in pr.free] == ["object.r_big", "release.heading", "stop.y"]


@pytest.mark.parametrize(
    "changes, match",
    [
        ({"goal": {"x": "-2000 mm", "y": "5 mm", "heading": "120 deg"}}, r"^goal: .*is outside the platform"),
        ({"tolerance": {"position": "0 mm"}}, r"^tolerance.position: .*must be positive"),
        ({"tolerance": {"heading": "-1 deg"}}, r"^tolerance.heading: .*must be positive"),
        (
            {"stop": {"type": "edge", "at": ["0 mm", "10 mm"], "angle": "0 deg"}, "free": {"platform.slope": "3 deg"}},
            r"^stop: .*intersects the object at the start",
        ),
        (
            {"stop": {"type": "post", "at": ["5 mm", "0 mm"], "radius": "10 mm"}, "free": {"platform.slope": "3 deg"}},
            r"^stop: .*intersects the object at the start",
        ),
        (
            {"materials": ["steel", "unobtainium"]},
            r"^materials\[1\]: 'unobtainium': is not a material of materials.yaml",
        ),
        ({"time": ["30 s", "10 s"]}, r"^time: .*is empty: min must be below max"),
        ({"time": ["10 s", "10 s"]}, r"^time: .*is empty"),
        ({"arrive": "somewhere"}, r"^arrive: .*must be rest or stop"),
        ({"max_speed": "50 mm"}, r"^max_speed: .*dimension"),
        ({"goal": {"x": "-800 mm", "y": "5 mm"}}, r"^goal.heading: .*goal needs 'heading'"),
        ({"stop": None}, r"^stop: .*arrive: stop needs a stop"),
        ({"starts": 0}, r"^starts: .*from 1 to 64"),
        ({"goal": {"x": -800, "y": "5 mm", "heading": "120 deg"}}, r"^goal.x: .*needs a unit"),
        ({"free": {"stop.x": {"initial": "-800 mm"}}}, r"^free.stop.x.bounds: .*needs bounds"),
    ],
)
def test_bad_task_is_one_line(changes, match):
    with pytest.raises(ConfigError, match=match) as err:
        build_plan(_with(**changes), Params(), MATERIALS)
    assert "\n" not in str(err.value)


def test_bad_task_from_the_command_line_writes_nothing(tmp_path):
    task = tmp_path / "task.yaml"
    doc = _with(tolerance={"position": "0 mm"})
    task.write_text(json.dumps(doc))  # JSON is YAML
    out = tmp_path / "out"
    r = subprocess.run(
        [sys.executable, "-m", "pdm.cli", "plan", str(task), "--out", str(out)],
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    assert r.returncode == 2
    assert r.stderr.strip().count("\n") == 0 and "tolerance.position" in r.stderr
    assert "Traceback" not in r.stderr and r.stdout == ""
    assert not out.exists()


def test_meshes_are_watertight_with_the_parts_volumes():
    """trimesh's meshes (128 sides) close and hold the model's part volumes to 0.5 % (the polygon: 0.04 % less)."""
    from pdm.report.plan import part_meshes, part_volumes

    for p in (Params(), replace(Params(), {"object.r_big": 0.05, "object.axle_radius": 0.004})):
        meshes, vols = part_meshes(p), part_volumes(p)
        assert set(meshes) == {"small_wheel", "big_wheel", "axle"}
        for name, mesh in meshes.items():
            assert mesh.is_watertight and mesh.is_volume
            v = mesh.volume * 1e-9  # mm^3 -> m^3
            assert abs(v / vols[name] - 1) < 0.005
            assert abs(v / vols[name] - 1) > 1e-5  # a polygon, not the circle: the check can fail


def test_mesh_stl_round_trip(tmp_path):
    import trimesh

    from pdm.report.plan import part_meshes

    mesh = part_meshes(Params())["big_wheel"]
    f = tmp_path / "big.stl"
    f.write_bytes(mesh.export(file_type="stl"))
    back = trimesh.load(f)
    assert back.is_watertight
    assert back.volume == pytest.approx(mesh.volume, rel=1e-5)  # STL stores float32
    assert back.extents[0] == pytest.approx(75.0, rel=1e-3)  # the big wheel's diameter in mm


@pytest.mark.slow
def test_stop_plan_meets_the_goal_in_the_twin_and_its_scene_replays(tmp_path):
    """A stop task planned in the rigid model: feasible, and the native MuJoCo twin (the stop as geometry) ends
    within the issue's 3 mm / 1 deg of the goal, at <= 50 mm/s; the exported scene.xml, loaded on its own in
    MuJoCo and stepped from its keyframe, meets the stop where the plan says."""
    import mujoco

    from pdm.inverse.plan import plan
    from pdm.report.plan import handover

    pr = build_plan(TASK, Params(), MATERIALS)
    pl = plan(pr)
    assert pl.feasible, pl.message
    # the numbers README.md and docs/plan.md quote (configs/plan_stop_120.yaml's feasible start is its first)
    assert math.degrees(pl.values["release.heading"]) == pytest.approx(59.332, abs=0.01)
    assert pl.values["object.r_big"] * 1e3 == pytest.approx(38.213, abs=0.005)
    assert pl.errors["position"] <= 0.003 and pl.errors["heading"] <= math.radians(1)
    assert pl.end["hit"] and pl.end["speed"] <= 0.05 * (1 + 1e-6)
    tc = pl.twin_check
    assert tc["available"] and tc["arrived"]
    assert tc["errors_vs_goal"]["position"] <= 0.003
    assert tc["errors_vs_goal"]["heading"] <= math.radians(1)
    assert tc["errors_vs_goal"]["position"] == pytest.approx(0.20e-3, abs=0.05e-3)  # quoted: 0.20 mm, 0.010 deg
    assert math.degrees(tc["errors_vs_goal"]["heading"]) == pytest.approx(0.010, abs=0.002)
    # the twin in the loop: the first plan met the stop at 50.4 mm/s in the twin, the second within the limit
    assert tc["speed_within_limit"] and tc["end"]["speed"] <= 0.05
    assert tc["speed_correction"]["first_twin_speed"] > 0.05 > tc["speed_correction"]["planned_limit"]
    files = handover(pl)
    assert {"plan.json", "report.md", "plan.png", "scene.xml", "small_wheel.stl", "big_wheel.stl", "axle.stl"} <= set(
        files
    )
    (tmp_path / "scene.xml").write_text(files["scene.xml"])
    m = mujoco.MjModel.from_xml_path(str(tmp_path / "scene.xml"))
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, 0)
    stop = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "stop")
    hit_t = None
    while d.time < 1.5 * pl.end["time"] + 1:
        mujoco.mj_step(m, d)
        con = d.contact[: d.ncon]
        if d.ncon and np.any(((con.geom1 == stop) | (con.geom2 == stop)) & (con.dist <= 0)):
            hit_t = d.time
            break
    assert hit_t is not None
    assert hit_t == pytest.approx(pl.end["time"], abs=0.01)
    e = d.xmat[1].reshape(3, 3)[:, 0]
    assert math.degrees(math.atan2(e[1], e[0])) % 360 == pytest.approx(math.degrees(pl.end["heading"]), abs=0.2)


@pytest.mark.parametrize("feasible", [True, False])
def test_drawing_is_one_pdf_page(feasible, tmp_path):
    """The drawing of a plan (here a hand-made one: the basic object, a post): one page, a PDF; an infeasible plan's
    drawing says so instead of drawing zero tolerances."""
    from pdm.inverse.plan import DRAWN, Goal, Plan, PlanProblem, PlanStop
    from pdm.report.plan import drawing_pdf

    pr = PlanProblem(Params(), (0.0, 0.0), Goal(-0.8, 0.0, 2.0, 0.003, 0.017), "stop", [])
    pl = Plan(
        feasible,
        "",
        None,
        {},
        Params(),
        PlanStop("post", -0.8, 0.05, 0.0, 0.01),
        {},
        {},
        [],
        [],
        [],
        0,
        1.6,
        problem=pr,
    )
    pdf = drawing_pdf(pl, dict.fromkeys(DRAWN, 1e-5) | {"platform.slope": math.inf})
    assert pdf.startswith(b"%PDF") and pdf.count(b"/Type /Page\n") + pdf.count(b"/Type /Page ") <= 2
    (tmp_path / "d.pdf").write_bytes(pdf)


def test_quoted_benchmark_numbers_are_the_record():
    """docs/plan.md and benchmarks/README.md quote benchmarks/records/plan.json (python benchmarks/plan.py --json)."""
    rec = json.loads((ROOT / "benchmarks" / "records" / "plan.json").read_text())
    st, rs = rec["median_stop"], rec["median_rest"]
    assert st["n"] == 20 and rs["n"] == 10
    docs = (ROOT / "docs" / "plan.md").read_text() + (ROOT / "benchmarks" / "README.md").read_text()
    for text in (
        f"{st['position_mm']:.2f} mm and {st['heading_deg']:.3f} deg",
        f"{st['max_position_mm']:.2f} mm, {st['max_heading_deg']:.3f} deg",
        f"{rs['position_mm']:.1f} mm and {rs['heading_deg']:.2f} deg",
        f"**{st['position_mm']:.2f} mm, {st['heading_deg']:.3f} deg**",
        f"**{rs['position_mm']:.1f} mm, {rs['heading_deg']:.2f} deg**",
    ):
        assert text in " ".join(docs.split()), text
    assert st["position_mm"] <= 2 and st["heading_deg"] <= 0.5  # the median target, met for stops
    assert rs["position_mm"] <= 2 and rs["heading_deg"] <= 0.5  # and for rests (RK4, CONE_MU: docs/plan.md)


@pytest.mark.slow
def test_infeasible_example_is_reported_with_its_limits(capsys, monkeypatch):
    """configs/plan_infeasible.yaml (rest within 20 s): infeasible, the closest plan shown, the time window named;
    and the command prints one JSON object and exits 1."""
    from pdm.inverse.plan import plan
    from pdm.io.specs import load_plan_spec

    pr = load_plan_spec(ROOT / "configs" / "plan_infeasible.yaml")
    pr.starts, pr.twin_check = 1, False
    pl = plan(pr)
    assert not pl.feasible
    assert pl.message.startswith("infeasible: closest plan shown") and "time_max" in pl.message
    assert pl.end["at_rest"] and pl.end["time"] > 20
    # the command, in this process (its compiled programs are the ones just used: c_rr is a value, not a shape)
    from pdm.cli import main

    capsys.readouterr()
    monkeypatch.chdir(ROOT)
    args = ["plan", "configs/plan_infeasible.yaml", "--no-twin", "--json", "--set", "contact.rolling_resistance=0.003"]
    assert main(args) == 1
    doc = json.loads(capsys.readouterr().out)
    assert doc["feasible"] is False and doc["end"]["at_rest"] is True

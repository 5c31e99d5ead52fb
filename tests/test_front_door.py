"""Issue 21 items 2-4: first answers without loading the numerics, no silent waits, what a new user hit."""

from __future__ import annotations

import json
import math
import subprocess
import sys
import time
import types
from pathlib import Path

import pytest
from conftest import CONFIGS

from pdm.cli import COMMANDS, build_parser, main

ROOT = CONFIGS.parent
BASIC = str(CONFIGS / "paper_basic.yaml")
HEAVY = ("jax", "jaxlib", "mujoco", "pandas", "matplotlib", "scipy", "pint", "numpy", "pyarrow", "optax")


def test_help_and_argument_errors_load_no_numerics():
    """`pdm-sim --help`, every subcommand's --help, `import pdm` and argparse errors: none of JAX, MuJoCo, pandas,
    matplotlib, SciPy, pint, NumPy is imported (they cost seconds on 2 cores); one fresh interpreter."""
    code = (
        "import sys, pdm\n"
        "from pdm.cli import main\n"
        "cases = [['--help'], ['run'], ['run', 'x.yaml', '--bogus'], ['nope'], ['sweep'], ['--version']]\n"
        "cases += [[c, '--help'] for c in sys.argv[1:]]\n"
        "codes = []\n"
        "for argv in cases:\n"
        "    try:\n"
        "        main(argv)\n"
        "    except SystemExit as e:\n"
        "        codes.append(e.code)\n"
        f"print(codes, sorted(m for m in {HEAVY!r} if m in sys.modules))\n"
    )
    own = ["run", "sweep", "sensitivity", "report", "compare", "fit", "design", "examples"]
    r = subprocess.run([sys.executable, "-c", code, *own], capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert r.returncode == 0, r.stderr[-2000:]
    last = r.stdout.strip().splitlines()[-1]
    assert last == f"{[0, 2, 2, 2, 2, 0] + [0] * len(own)} []", last


def test_every_command_is_registered_once_with_its_help_line():
    """The lazy table (COMMANDS) and the modules agree: each module registers the subcommand named in the table."""
    full = build_parser()  # every module imported and registered
    sub = next(a for a in full._actions if a.dest == "command")
    assert list(sub.choices) == list(COMMANDS)
    registered = {a.dest: a.help for a in sub._choices_actions}  # the help each module gives its subcommand
    assert registered == {name: help_line for name, (_, help_line) in COMMANDS.items()}
    lazy = build_parser(["--help"])  # nothing imported: the table's lines
    assert list(next(a for a in lazy._actions if a.dest == "command").choices) == list(COMMANDS)


def test_dry_run_says_one_chunk_and_shows_display_units(capsys):
    assert main(["sweep", str(ROOT / "sweeps" / "table1_slope.yaml"), "--dry-run"]) == 0
    out = capsys.readouterr().out
    assert "5 combinations in 1 chunk of 5" in out
    assert "platform.slope: 5 values (0.9 deg, 1.8 deg, 2.7 deg, 3.6 deg, 4.5 deg)" in out
    assert main(["sweep", str(ROOT / "sweeps" / "design_space.yaml"), "--dry-run"]) == 0
    out = capsys.readouterr().out
    assert "131,072 combinations in 8 chunks of 16,384" in out
    assert "object.r_small: uniform [20 mm, 35 mm]" in out and "platform.slope: uniform [0.5 deg, 6 deg]" in out


def test_design_prints_constraints_in_display_units(capsys):
    from pdm.cli.design import print_human

    d = types.SimpleNamespace(
        model="rolling",
        message="converged",
        values={"object.r_small": 0.03},
        targets=[],
        constraints=[
            {"name": "mass_max", "value": 1.7126, "limit": 2.0, "kind": "max", "ok": True},
            {"name": "r_big - r_small", "value": 0.0053285, "limit": 0.0005, "kind": "min", "ok": True},
            {"name": "mu_required_max", "value": 0.1, "limit": 0.4, "kind": "max", "ok": True},
        ],
        twin_check={"available": False, "reason": "--no-twin"},
    )
    print_human(d)
    out = capsys.readouterr().out
    assert "constraint   mass_max: 1.7126 kg (max 2 kg) ok" in out
    assert "constraint   r_big - r_small: 5.3285 mm (min 0.5 mm) ok" in out
    assert "constraint   mu_required_max: 0.1 (max 0.4) ok" in out


def test_fit_heading_noise_flag():
    from pdm.cli.fit import _problem_from_flags

    data = str(CONFIGS / "data" / "tracked_basic.csv")
    base = ["fit", "--data", data, "--base", BASIC, "--free", "platform.slope"]
    args = build_parser(["fit"]).parse_args([*base, "--noise", "0.5 mm", "--heading-noise", "0.25 deg"])
    d = _problem_from_flags(args).datasets[0]
    assert d.sigma_xy == pytest.approx(5e-4) and d.sigma_heading == pytest.approx(math.radians(0.25))
    args = build_parser(["fit"]).parse_args([*base, "--heading-noise", "2 deg"])
    d = _problem_from_flags(args).datasets[0]
    assert d.sigma_xy == pytest.approx(1e-3) and d.sigma_heading == pytest.approx(math.radians(2))


def test_fit_heading_noise_refused_for_a_summary_and_with_a_spec(capsys):
    summary = str(CONFIGS / "data" / "paper_table1_adams.csv")
    args = ["fit", "--data", summary, "--base", BASIC, "--free", "platform.slope", "--heading-noise", "1 deg"]
    assert main(args) == 2
    assert "--heading-noise" in capsys.readouterr().err
    assert main(["fit", str(CONFIGS / "fit_tracked_basic.yaml"), "--heading-noise", "1 deg"]) == 2
    assert "not both" in capsys.readouterr().err


def test_phases_are_quiet_when_fast_and_say_so_when_slow(capsys):
    from pdm.runner import Phases

    with Phases(after=0.3) as phase:
        phase("fast")
    assert capsys.readouterr().err == ""
    with Phases(after=0.05) as phase:
        phase("compiling the rolling model for 16,384 rows")
        time.sleep(0.4)
        phase("next")
    err = capsys.readouterr().err.splitlines()
    assert err[0] == "pdm-sim: compiling the rolling model for 16,384 rows ..."
    assert err[1].startswith("pdm-sim: compiling the rolling model for 16,384 rows: done in ")
    with Phases(enabled=False, after=0.0) as phase:
        phase("silent")
        time.sleep(0.1)
    assert capsys.readouterr().err == ""


def test_snapshots_are_titled_by_the_model(tmp_path, monkeypatch, basic):
    """The MuJoCo job's title and the matplotlib fallback's both name the model that made the trajectory."""
    import pdm
    from pdm.report import snapshots

    titles = []

    def no_gl(cmd, **kw):  # the GL subprocess: record the job's title, then fail (-> the matplotlib fallback)
        titles.append(json.loads(Path(cmd[-1]).read_text())["suptitle"])
        return subprocess.CompletedProcess(cmd, 1, "", "no GL")

    seen = []
    monkeypatch.setattr(subprocess, "run", no_gl)
    monkeypatch.setattr(snapshots, "snapshots_figure", lambda p, model, traj, n: seen.append(model) or b"png")
    monkeypatch.setenv("MUJOCO_GL", "egl")
    traj = pdm.simulate(basic, "paper")
    assert snapshots.render_snapshots(basic, traj, str(tmp_path / "s.png"), model="paper") == "matplotlib"
    assert titles and titles[0].startswith("Six snapshots (paper model;") and seen == ["paper"]


def test_sensitivity_rerun_of_a_finished_folder_says_complete(tmp_path, capsys):
    spec = tmp_path / "s.yaml"
    spec.write_text(
        f"base: {BASIC}\nmodel: paper\nmethod: grid\n"
        "parameters:\n  platform.slope: {values: ['1.8 deg', '2.7 deg']}\noutputs: [R, t_quarter]\n"
    )
    out = tmp_path / "out"
    assert main(["sensitivity", str(spec), "--out", str(out), "--no-progress"]) == 0
    assert "already complete" not in capsys.readouterr().out
    assert main(["sensitivity", str(spec), "--out", str(out), "--no-progress"]) == 0
    assert "(already complete: nothing recomputed)" in capsys.readouterr().out


def test_readme_twin_map_time_is_the_benchmarks():
    """The README's time for the twin's 20 x 20 map is the one benchmarks/records/twin.md measured (and says where)."""
    readme = (ROOT / "README.md").read_text()
    line = next(ln for ln in readme.splitlines() if "twin_sensitivity_map.yaml" in ln and "pdm-sim sensitivity" in ln)
    assert "1 min 47 s, 2 cores: benchmarks/records/twin.md" in line
    assert "| **1 min 47 s** |" in (ROOT / "benchmarks" / "records" / "twin.md").read_text()


@pytest.mark.slow
def test_latency_benchmark_prints_one_json_record():
    """benchmarks/latency.py runs a command as a user would and ends with one JSON object (smallest case)."""
    r = subprocess.run(
        [sys.executable, str(ROOT / "benchmarks" / "latency.py"), "--only", "help", "--cache", "cold", "--json"],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=300,
    )
    assert r.returncode == 0, r.stderr[-2000:]
    rec = json.loads(r.stdout.strip().splitlines()[-1])
    (res,) = rec["results"]
    assert res["name"] == "help" and res["cache"] == "cold" and res["rc"] == 0 and res["cpu_s"] > 0
    assert rec["goals_s"] == {"help": 0.5}


def test_latency_table_quotes_the_recorded_runs():
    """Every before/after number in benchmarks/README.md's issue-21 table is a recorded run of latency.py."""
    rec = json.loads((ROOT / "benchmarks" / "records" / "latency_runs.json").read_text())
    readme = (ROOT / "benchmarks" / "README.md").read_text()
    table = readme[readme.index("## Issue 21: first answers") : readme.index("**Where the time went")]
    # every command, before and after, cold and warm where the table has both (not a count: a new run is welcome)
    startup, work = ("help", "argerror", "run_paper", "run_rolling"), ("fit", "design", "compare", "python_example")
    sides = ("before (9a63e96)", "after (branch i21a)")
    runs = {(r["repo"], r["name"], r["cache"]) for r in rec["results"]}
    quieter = {(r["repo"], r["name"], r["cache"]) for r in rec["quieter"]["results"]}
    assert {(s, n, c) for s in sides for n in startup for c in ("cold", "warm")} <= runs
    assert {(s, n, "warm") for s in sides for n in work} <= runs
    assert {(s, n, "warm") for s in sides for n in startup + work} <= quieter
    for r in rec["results"] + rec["quieter"]["results"]:
        wall = f"{r['wall_s']:.2f}" if r["wall_s"] < 10 else f"{r['wall_s']:.1f}"
        assert f"{wall} s / {r['cpu_s']:.2f} s" in table, r

"""Issue 10, retried as a careful and a hostile user would: bad input, data safety and pure ``--json`` stdout.

1. :data:`CASES` -- named bad inputs driven through the real CLI in-process (``pdm.cli.main``). Each must end with
   exit code 2, exactly one non-empty line on stderr naming the field or the file, no traceback, nothing on
   stdout and nothing written (the working folder is listed before and after; the command runs in it, so a
   ``MUJOCO_LOG.TXT`` would show).
2. Data safety: foreign ``--out`` folders, the lock, verified chunks on ``--resume``, the report's spec copy,
   unfinished folders, reruns, single output files.
3. Every ``--json`` command's stdout goes through ``json.loads`` (subprocesses: import-time prints count).
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import tracemalloc
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
import yaml

from pdm.cli import main
from pdm.core.errors import ConfigError

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = ROOT / "configs"
SWEEPS = ROOT / "sweeps"
BASIC = str(CONFIGS / "paper_basic.yaml")
TABLE1 = str(SWEEPS / "table1_slope.yaml")
DESIGN_SPACE = str(SWEEPS / "design_space.yaml")
DESIGN_POINT = str(CONFIGS / "design_point.yaml")

# A 342-byte "billion laughs": 9 levels of 9 aliases each, 9^9 = 387,420,489 strings once expanded.
ALIAS_BOMB = "a: &a [lol,lol,lol,lol,lol,lol,lol,lol,lol]\n" + "".join(
    f"{n}: &{n} [{','.join([f'*{p}'] * 9)}]\n" for p, n in zip("abcdefgh", "bcdefghi")
)


def _listing(root: Path) -> dict[str, tuple[int, int]]:
    """Every file and folder under ``root`` with its size and modification time (of a link itself: lstat)."""
    return {str(p.relative_to(root)): (p.lstat().st_size, p.lstat().st_mtime_ns) for p in sorted(root.rglob("*"))}


def _write(path: Path, data: str | bytes) -> str:
    path.parent.mkdir(parents=True, exist_ok=True)
    (path.write_bytes if isinstance(data, bytes) else path.write_text)(data)
    return str(path)


def _spec(d: Path, name: str = "spec.yaml", **kw) -> str:
    doc = {
        "name": "t",
        "base": BASIC,
        "model": "paper",
        "method": "grid",
        "parameters": {"platform.slope": {"values": ["1 deg", "2 deg"]}},
        "outputs": ["R", "t_quarter"],
    }
    doc.update(kw)
    return _write(d / name, yaml.safe_dump(doc, sort_keys=False))


@dataclass(frozen=True)
class Case:
    """One bad input: ``argv(d)`` writes what it needs under ``d`` and returns the command line; ``names`` must
    appear in the error line (the field or the file)."""

    name: str
    argv: Callable[[Path], list[str]]
    names: str | Callable[[Path], str]
    env: dict = field(default_factory=dict)


def _alias_bomb_config(d):
    return ["run", _write(d / "bomb.yaml", ALIAS_BOMB)]


def _deep(d, name, opener, closer, prefix=""):
    return _write(d / name, prefix + opener * 100_000 + "1" + closer * 100_000 + "\n")


def _materials_with_tag(d):
    _write(d / "m" / "materials.yaml", 'steel: !!python/object/apply:os.system ["echo owned"]\n')
    return ["run", _write(d / "m" / "cfg.yaml", "object:\n  material: steel\n")]


def _manifest_folder(d, text: str | bytes):
    _write(d / "res" / "manifest.json", text)
    return ["sweep", TABLE1, "--out", str(d / "res"), "--no-progress"]


def _big_sensitivity_spec(d):
    # 2^25 Sobol' points with derivative columns of 11 outputs w.r.t. 8 parameters: ~150 GiB of table
    doc = yaml.safe_load(Path(DESIGN_SPACE).read_text())
    doc["base"] = BASIC
    doc["n_samples"] = 1 << 25
    doc["sensitivity"] = {"local": True}
    return ["sweep", _write(d / "huge.yaml", yaml.safe_dump(doc)), "--no-progress"]


def _huge_grid(d):
    params = {
        "platform.slope": {"min": "1 deg", "max": "4 deg", "num": 1000},
        "object.r_small": {"min": "25 mm", "max": "35 mm", "num": 1000},
        "object.wheel_width": {"min": "20 mm", "max": "30 mm", "num": 1000},
    }
    return ["sweep", _spec(d, "grid.yaml", parameters=params), "--no-progress"]


def _folder(path: Path) -> Path:
    path.mkdir(parents=True)
    return path


def _user_file(d, name, data=b"precious user data\n"):
    return _write(d / name, data)


# ------------------------------------------------------------------------------------- issue 21, item 5 inputs
def _sens_spec(d, name="sens.yaml", **kw):
    doc = {
        "parameters": {"platform.slope": {"min": "1 deg", "max": "4 deg", "num": 3}},
        "sensitivity": {"local": True},
    }
    doc.update(kw)
    return _spec(d, name, **doc)


def _materials(d, text):
    _write(d / "m" / "materials.yaml", text)
    return ["run", _write(d / "m" / "cfg.yaml", "object:\n  material: steel\n"), "--model", "paper"]


def _fifo(path: Path) -> str:
    import os

    path.parent.mkdir(parents=True, exist_ok=True)
    os.mkfifo(path)
    return str(path)


def _symlink(path: Path, target: Path) -> str:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.symlink_to(target)
    return str(path)


def _fit_spec(d, **entry):
    doc = yaml.safe_load((CONFIGS / "fit_tracked_basic.yaml").read_text())
    doc["base"] = BASIC
    doc["data"][0]["file"] = str(CONFIGS / "data" / "tracked_basic.csv")
    doc["data"][0].update(entry)
    return ["fit", _write(d / "fit.yaml", yaml.safe_dump(doc))]


def _design_spec(d, **kw):
    doc = yaml.safe_load(Path(DESIGN_POINT).read_text())
    doc["base"] = BASIC
    doc.update(kw)
    return ["design", _write(d / "design.yaml", yaml.safe_dump(doc))]


def _examples_over(d, rel: str, make):
    make(d / "ex" / rel)
    return ["examples", str(d / "ex")]


def _reference_spec(d, csv_text: str):
    doc = yaml.safe_load(Path(TABLE1).read_text())
    doc.update(base=BASIC, model="paper", reference=_write(d / "ref.csv", csv_text))
    return ["compare", "--no-fit", "--models", "paper", _write(d / "t1.yaml", yaml.safe_dump(doc))]


TRACKED = str(CONFIGS / "data" / "tracked_basic.csv")


def _fit_data(d, text: str):
    return ["fit", "--data", _write(d / "run.csv", text), "--base", BASIC, "--free", "platform.slope=2.5 deg"]


MENTIONS = b"# measured by hand; compared later with pdm-sim (written by pdm-sim? no: by me)\nt,x\n0,1\n"
PNG_MENTIONING = b"\x89PNG\r\n\x1a\n\x00\x00\x00\x12tEXtSoftware\x00pdm-sim" + bytes(40)

RUN_SET = [
    # (case name, --set value, model, field named)
    ("axle_length_1e300_m_json", "object.axle_length=1e300 m", "rolling", "object.axle_length"),
    ("twin_timestep_1e-300_s", "twin.timestep=1e-300 s", "twin", "twin.timestep"),
    ("n_frames_unbounded", "simulation.n_frames=10000000000", "rolling", "simulation.n_frames"),
    ("n_frames_nan", "simulation.n_frames=.nan", "rolling", "simulation.n_frames"),
    ("substeps_unbounded", "simulation.substeps=10000000000", "rolling", "simulation.substeps"),
    ("density_1e-300", "object.density=1e-300 kg/m^3", "rolling", "object.density"),
    ("mu_static_plus_1.7e308", "contact.mu_static=1.7e308", "rolling", "contact.mu_static"),
    ("mu_static_minus_1.7e308", "contact.mu_static=-1.7e308", "rolling", "contact.mu_static"),
    ("solref_timeconst_zero", "twin.solref_timeconst=0 s", "twin", "twin.solref_timeconst"),
    ("solref_timeconst_negative", "twin.solref_timeconst=-0.004 s", "twin", "twin.solref_timeconst"),
    ("impratio_negative", "twin.impratio=-1", "twin", "twin.impratio"),
    ("slip_ratio_negative", "twin.slip_ratio=-0.01", "twin", "twin.slip_ratio"),
    ("slope_5_percent", "platform.slope=5 %", "rolling", "2.86 deg"),  # the grade hint names the angle
    ("mu_dynamic_above_mu_static", "contact.mu_dynamic=0.7", "rolling", "contact.mu_dynamic"),
    ("wheel_width_above_axle_length", "object.wheel_width=300 mm", "rolling", "object.wheel_width"),
]

CASES = [
    *(
        Case(name, lambda d, s=s, m=m: ["run", BASIC, "--model", m, "--json", "--set", s], f)
        for name, s, m, f in RUN_SET
    ),
    # issue item 4: runaway resources
    Case("alias_bomb_config", _alias_bomb_config, "bomb.yaml"),
    Case(
        "alias_bomb_sweep_spec",
        lambda d: ["sweep", _write(d / "bomb.yaml", f"base: {BASIC}\n" + ALIAS_BOMB), "--out", str(d / "o")],
        "bomb.yaml",
    ),
    Case(
        "list_3M_elements_config",
        lambda d: ["run", _write(d / "big.yaml", "object:\n  r_small: [" + ",".join(["1"] * 3_000_000) + "]\n")],
        "big.yaml",
    ),
    Case(
        "list_250k_elements_under_size_cap",
        lambda d: ["run", _write(d / "big.yaml", "object:\n  r_small: [" + ",".join(["1"] * 250_000) + "]\n")],
        "big.yaml",
    ),
    Case(
        "csv_row_of_3M_cells",
        lambda d: [
            "fit",
            "--data",
            _write(d / "run.csv", "t,x,y\n" + ",".join(["1"] * 3_000_000) + "\n"),
            "--base",
            BASIC,
            "--free",
            "platform.slope",
        ],
        "run.csv",
    ),
    # issue item 5: tracebacks
    Case("set_n_samples_nan_sweep", lambda d: ["sweep", DESIGN_SPACE, "--set", "n_samples=.nan"], "n_samples"),
    Case("set_n_samples_inf_sweep", lambda d: ["sweep", DESIGN_SPACE, "--set", "n_samples=.inf"], "n_samples"),
    Case("set_n_samples_2_36_sweep", lambda d: ["sweep", DESIGN_SPACE, "--set", "n_samples=68719476736"], "n_samples"),
    Case("set_seed_nan_sweep", lambda d: ["sweep", DESIGN_SPACE, "--set", "seed=.nan"], "seed"),
    Case("samples_need_150_GiB", _big_sensitivity_spec, "spec", env={"PDM_MAX_MEMORY_GB": "100"}),
    Case("grid_of_1e9_combinations", _huge_grid, "object.wheel_width"),
    Case("binary_yaml_config", lambda d: ["run", _write(d / "b.yaml", bytes(range(256)) * 4)], "b.yaml"),
    Case("latin1_yaml_config", lambda d: ["run", _write(d / "b.yaml", b"object:\n  r_small: \xe930 mm\n")], "b.yaml"),
    Case(
        "binary_sweep_spec",
        lambda d: ["sweep", _write(d / "s.yaml", b"\x89PNG\r\n\x1a\n" + bytes(200)), "--out", str(d / "o")],
        "s.yaml",
    ),
    Case("yaml_tag_in_materials_next_to_config", _materials_with_tag, "materials.yaml"),
    Case("yaml_tag_in_config", lambda d: ["run", _write(d / "t.yaml", "object: !custom {a: 1}\n")], "t.yaml"),
    Case("nesting_100k_flow_lists_config", lambda d: ["run", _deep(d, "deep.yaml", "[", "]", "a: ")], "deep.yaml"),
    Case("nesting_100k_flow_maps_config", lambda d: ["run", _deep(d, "deep.yaml", "{a: ", "}")], "deep.yaml"),
    Case(
        "nesting_100k_sweep_spec",
        lambda d: ["sweep", _deep(d, "deep.yaml", "[", "]", f"base: {BASIC}\nparameters: "), "--out", str(d / "o")],
        "deep.yaml",
    ),
    Case("manifest_not_json", lambda d: _manifest_folder(d, "{not json"), "res"),
    Case("manifest_binary", lambda d: _manifest_folder(d, bytes(range(256))), "res"),
    Case("manifest_a_list", lambda d: _manifest_folder(d, "[1, 2, 3]\n"), "res"),
    Case("manifest_other_format", lambda d: _manifest_folder(d, '{"format": "other/9"}\n'), "res"),
    Case(
        "manifest_malformed_fields",
        lambda d: _manifest_folder(d, '{"format": "pdm-sweep/1", "n_rows": "x", "chunks": []}\n'),
        "res",
    ),
    Case(
        "manifest_nan_and_huge_ints",
        lambda d: _manifest_folder(
            d,
            '{"format": "pdm-sweep/1", "n_rows": 1e999, "n_chunks": NaN, "chunk_size": -1, "chunks": {}, '
            '"spec_hash": "x"}',
        ),
        "res",
    ),
    Case("report_on_malformed_manifest", lambda d: ["report", _manifest_folder(d, "{")[3]], "res"),
    Case(
        "sweep_out_is_a_file",
        lambda d: ["sweep", TABLE1, "--out", _user_file(d, "results"), "--no-progress"],
        "results",
    ),
    Case(
        "sensitivity_out_is_a_file",
        lambda d: ["sensitivity", TABLE1, "--out", _user_file(d, "results"), "--no-progress"],
        "results",
    ),
    Case(
        "fit_out_is_a_file",
        lambda d: ["fit", str(CONFIGS / "fit_tracked_basic.yaml"), "--out", _user_file(d, "fitres")],
        "fitres",
    ),
    Case(
        "trajectory_is_a_folder",
        lambda d: ["run", BASIC, "--trajectory", str(_folder(d / "traj.csv"))],
        "traj.csv",
    ),
    Case("report_on_missing_folder", lambda d: ["report", str(d / "nothing")], "nothing"),
    Case("report_on_foreign_folder", lambda d: ["report", str(Path(_user_file(d / "f", "a.txt")).parent)], "f"),
    # issue item 6: silently wrong inputs
    Case(
        "duplicate_yaml_keys_config",
        lambda d: ["run", _write(d / "dup.yaml", "object:\n  r_small: 30 mm\n  r_small: 31 mm\n")],
        "dup.yaml",
    ),
    Case(
        "duplicate_yaml_keys_sweep_spec",
        lambda d: ["sweep", _write(d / "dup.yaml", f"base: {BASIC}\nmodel: paper\nmodel: rolling\n"), "--out", "o"],
        "dup.yaml",
    ),
    Case(
        "mu_dynamic_above_mu_static_config",
        lambda d: ["run", _write(d / "c.yaml", "contact:\n  mu_static: 0.3\n  mu_dynamic: 0.5\n")],
        "contact.mu_dynamic",
    ),
    Case("empty_config", lambda d: ["run", _write(d / "empty.yaml", "")], "empty.yaml"),
    Case("comment_only_config", lambda d: ["run", _write(d / "empty.yaml", "# nothing\n")], "empty.yaml"),
    Case("empty_sweep_spec", lambda d: ["sweep", _write(d / "empty.yaml", ""), "--out", str(d / "o")], "empty.yaml"),
    Case(
        "wheel_width_above_axle_length_config",
        lambda d: ["run", _write(d / "c.yaml", "object:\n  wheel_width: 250 mm\n  axle_length: 213 mm\n")],
        "object.wheel_width",
    ),
    Case("slope_5_percent_config", lambda d: ["run", _write(d / "c.yaml", "platform:\n  slope: 5 %\n")], "slope"),
    Case("slope_without_unit", lambda d: ["run", BASIC, "--set", "platform.slope=5"], "platform.slope"),
    Case("design_spec_with_tolerance", lambda d: ["design", DESIGN_POINT, "--tolerance", "1%"], "--tolerance"),
    Case("design_spec_with_mass", lambda d: ["design", DESIGN_POINT, "--mass", "1 kg,2 kg"], "--mass"),
    Case(
        "design_spec_with_bounds",
        lambda d: ["design", DESIGN_POINT, "--bounds", "platform.slope=1 deg,2 deg"],
        "--bounds",
    ),
    Case(
        "newline_in_a_config_key",
        lambda d: ["run", _write(d / "c.yaml", 'object:\n  "r_\\nsmall": 30 mm\n')],
        "object.r_\\nsmall",
    ),
    Case("newline_in_a_set_path", lambda d: ["run", BASIC, "--set", "object.r_small\nx=3 mm"], "object.r_small"),
    Case("newline_in_an_unknown_flag", lambda d: ["run", BASIC, "--colour\n=red"], "--colour"),
    Case(
        "newline_in_a_results_folder_name",
        lambda d: ["report", str(Path(_write(d / "a\nb" / "manifest.json", "{")).parent)],
        "manifest.json",
    ),
    # "What to build": single output files are never replaced unless the tool wrote them
    Case("run_plot_over_user_file", lambda d: ["run", BASIC, "--plot", _user_file(d, "mine.png")], "mine.png"),
    Case(
        "run_trajectory_over_user_file",
        lambda d: ["run", BASIC, "--trajectory", _user_file(d, "mine.csv")],
        "mine.csv",
    ),
    Case(
        "run_snapshots_over_user_file",
        lambda d: ["run", BASIC, "--snapshots", _user_file(d, "snap.png")],
        "snap.png",
    ),
    Case("run_plot_in_missing_folder", lambda d: ["run", BASIC, "--plot", str(d / "no" / "p.png")], "p.png"),
    Case(
        "compare_out_over_user_file",
        lambda d: ["compare", "--no-fit", "--out", _user_file(d, "cmp.md")],
        "cmp.md",
    ),
    Case("compare_out_is_a_folder", lambda d: ["compare", "--out", str(d)], "--out"),
    Case(
        "design_plot_over_user_file",
        lambda d: ["design", DESIGN_POINT, "--plot", _user_file(d, "d.png")],
        "d.png",
    ),
    Case(
        "design_out_foreign_folder",
        lambda d: ["design", DESIGN_POINT, "--no-twin", "--out", str(Path(_user_file(d / "mine", "x.txt")).parent)],
        "x.txt",
    ),
    Case(
        "sweep_out_foreign_folder",
        lambda d: ["sweep", TABLE1, "--no-progress", "--out", str(Path(_user_file(d / "mine", "summary.csv")).parent)],
        "summary.csv",
    ),
    # issue 21, item 5: ownership from a signature, never from words in the content
    Case(
        "trajectory_over_csv_mentioning_pdm_sim",
        lambda d: ["run", BASIC, "--model", "paper", "--trajectory", _user_file(d, "meas.csv", MENTIONS)],
        "meas.csv",
    ),
    Case(
        "plot_over_png_with_pdm_sim_text_chunk",
        lambda d: ["run", BASIC, "--model", "paper", "--plot", _user_file(d, "photo.png", PNG_MENTIONING)],
        "photo.png",
    ),
    Case(
        "compare_out_over_notes_mentioning_pdm_sim",
        lambda d: ["compare", "--no-fit", "--out", _user_file(d, "notes.md", b"notes on pdm-sim, by me\n")],
        "notes.md",
    ),
    Case(
        "trajectory_into_dangling_symlink",
        lambda d: ["run", BASIC, "--model", "paper", "--trajectory", _symlink(d / "t.csv", d / "elsewhere.csv")],
        "symbolic link",
    ),
    Case(
        "trajectory_into_a_fifo_with_overwrite",
        lambda d: ["run", BASIC, "--model", "paper", "--overwrite", "--trajectory", _fifo(d / "pipe.csv")],
        "pipe.csv",
    ),
    Case(
        "plot_and_snapshots_same_path",
        lambda d: ["run", BASIC, "--model", "paper", "--plot", str(d / "a.png"), "--snapshots", str(d / "a.png")],
        "--snapshots",
    ),
    # spec values
    Case(
        "sobol_n_base_2_30",
        lambda d: ["sensitivity", _sens_spec(d, sensitivity={"global": "sobol", "n_base": 2**30})],
        "sensitivity.n_base",
    ),
    Case(
        "morris_num_levels_1",
        lambda d: ["sensitivity", _sens_spec(d, sensitivity={"global": "morris", "num_levels": 1})],
        "sensitivity.num_levels",
    ),
    Case(
        "morris_n_trajectories_1e9",
        lambda d: ["sensitivity", _sens_spec(d, sensitivity={"global": "morris", "n_trajectories": 10**9})],
        "sensitivity.n_trajectories",
    ),
    Case(
        "sensitivity_without_a_swept_parameter",
        lambda d: ["sweep", _sens_spec(d, parameters={"platform.slope": {"value": "2 deg"}})],
        "sensitivity",
    ),
    Case("sensitivity_of_slips_only", lambda d: ["sensitivity", _sens_spec(d, outputs=["slips"])], "outputs"),
    Case(
        "sensitivity_outputs_slips",
        lambda d: ["sensitivity", _sens_spec(d, sensitivity={"local": True, "outputs": ["slips"]})],
        "sensitivity.outputs",
    ),
    Case(
        "chunk_size_1_on_131072_rows",
        lambda d: ["sweep", DESIGN_SPACE, "--set", "chunk_size=1", "--out", str(d / "o")],
        "chunk_size",
    ),
    Case(
        "penalty_1e9_steps",
        lambda d: [
            "run",
            BASIC,
            "--model",
            "penalty",
            "--set",
            "simulation.n_frames=100000",
            "--set",
            "penalty.substeps=10000",
        ],
        "PDM_MAX_MINUTES",
    ),
    Case("material_named_1", lambda d: _materials(d, "1:\n  density: 7975 kg/m^3\n"), "materials.yaml"),
    Case("material_key_typo", lambda d: _materials(d, "steel:\n  densty: 7975 kg/m^3\n"), "steel.densty"),
    Case("material_bad_density", lambda d: _materials(d, "steel:\n  density: heavy\n"), "materials.yaml"),
    Case("compare_models_empty", lambda d: ["compare", "--models", ""], "--models"),
    Case("examples_empty_name", lambda d: ["examples", ""], "examples"),
    Case("examples_configs_is_a_file", lambda d: _examples_over(d, "configs", lambda p: _write(p, "x")), "configs"),
    Case(
        "examples_overwrite_config_is_a_folder",
        lambda d: [*_examples_over(d, "configs/paper_basic.yaml", _folder), "--overwrite"],
        "paper_basic.yaml",
    ),
    # accepted silently before
    Case("twin_check_quoted_false", lambda d: _design_spec(d, twin_check="false"), "twin_check"),
    Case("use_heading_quoted_false", lambda d: _fit_spec(d, use_heading="false"), "use_heading"),
    Case("set_base_other_yaml", lambda d: ["sweep", TABLE1, "--set", "base=other.yaml"], "--set base"),
    Case(
        "max_memory_negative",
        lambda d: ["sweep", TABLE1, "--dry-run"],
        "PDM_MAX_MEMORY_GB",
        {"PDM_MAX_MEMORY_GB": "-1"},
    ),
    Case("reference_csv_garbage", lambda d: _reference_spec(d, "x\x01garbage;;\n\n"), "ref.csv"),
    Case("reference_csv_unknown_column", lambda d: _reference_spec(d, "a,b\n1,2\n"), "ref.csv"),
    # messages that mislead: what the path is, not "does not exist"
    Case("config_is_dev_null", lambda d: ["run", "/dev/null"], "device"),
    Case("config_is_a_fifo", lambda d: ["run", _fifo(d / "c.yaml")], "pipe"),
    Case("config_is_a_folder", lambda d: ["run", str(_folder(d / "c.yaml"))], "folder"),
    # tracked CSVs and free parameters: the message names what is really wrong
    Case(
        "tracked_csv_tab_separated",
        lambda d: _fit_data(d, "t [s]\tx [mm]\ty [mm]\n" + "".join(f"{i / 10}\t{i}\t{i}\n" for i in range(9))),
        "tab-separated",
    ),
    Case(
        "tracked_csv_ms_under_unitless_t",
        lambda d: _fit_data(d, "t,x [mm],y [mm]\n" + "".join(f"{i * 33},{i},{i}\n" for i in range(200))),
        "t [ms]",
    ),
    Case(
        "tracked_csv_more_frames_than_a_simulation",
        lambda d: _fit_data(d, "t [s],x [mm],y [mm]\n" + "".join(f"{i / 1e4},0,0\n" for i in range(100_001))),
        "100,000 frames",
    ),
    Case(
        "free_without_initial_on_its_bound",
        lambda d: ["fit", "--data", TRACKED, "--base", BASIC, "--free", "contact.rolling_resistance"],
        "base value",
    ),
    Case(
        "free_initial_shown_as_written",
        lambda d: [
            "fit",
            "--data",
            TRACKED,
            "--base",
            BASIC,
            "--free",
            "platform.slope=10 deg",
            "--bounds",
            "platform.slope=1 deg,5 deg",
        ],
        "'10 deg'",
    ),
    Case("set_parameters_block", lambda d: ["sweep", TABLE1, "--set", "parameters=x"], "--set parameters"),
]


# Every case by name with the words its error line must contain: a lost case, or a changed message, fails here;
# a new case needs no edit here (what a new case says is asserted by the test that runs it).
EXPECTED_CASES = {
    "axle_length_1e300_m_json": "object.axle_length",
    "twin_timestep_1e-300_s": "twin.timestep",
    "n_frames_unbounded": "simulation.n_frames",
    "n_frames_nan": "simulation.n_frames",
    "substeps_unbounded": "simulation.substeps",
    "density_1e-300": "object.density",
    "mu_static_plus_1.7e308": "contact.mu_static",
    "mu_static_minus_1.7e308": "contact.mu_static",
    "solref_timeconst_zero": "twin.solref_timeconst",
    "solref_timeconst_negative": "twin.solref_timeconst",
    "impratio_negative": "twin.impratio",
    "slip_ratio_negative": "twin.slip_ratio",
    "slope_5_percent": "2.86 deg",
    "mu_dynamic_above_mu_static": "contact.mu_dynamic",
    "wheel_width_above_axle_length": "object.wheel_width",
    "alias_bomb_config": "bomb.yaml",
    "alias_bomb_sweep_spec": "bomb.yaml",
    "list_3M_elements_config": "big.yaml",
    "list_250k_elements_under_size_cap": "big.yaml",
    "csv_row_of_3M_cells": "run.csv",
    "set_n_samples_nan_sweep": "n_samples",
    "set_n_samples_inf_sweep": "n_samples",
    "set_n_samples_2_36_sweep": "n_samples",
    "set_seed_nan_sweep": "seed",
    "samples_need_150_GiB": "spec",
    "grid_of_1e9_combinations": "object.wheel_width",
    "binary_yaml_config": "b.yaml",
    "latin1_yaml_config": "b.yaml",
    "binary_sweep_spec": "s.yaml",
    "yaml_tag_in_materials_next_to_config": "materials.yaml",
    "yaml_tag_in_config": "t.yaml",
    "nesting_100k_flow_lists_config": "deep.yaml",
    "nesting_100k_flow_maps_config": "deep.yaml",
    "nesting_100k_sweep_spec": "deep.yaml",
    "manifest_not_json": "res",
    "manifest_binary": "res",
    "manifest_a_list": "res",
    "manifest_other_format": "res",
    "manifest_malformed_fields": "res",
    "manifest_nan_and_huge_ints": "res",
    "report_on_malformed_manifest": "res",
    "sweep_out_is_a_file": "results",
    "sensitivity_out_is_a_file": "results",
    "fit_out_is_a_file": "fitres",
    "trajectory_is_a_folder": "traj.csv",
    "report_on_missing_folder": "nothing",
    "report_on_foreign_folder": "f",
    "duplicate_yaml_keys_config": "dup.yaml",
    "duplicate_yaml_keys_sweep_spec": "dup.yaml",
    "mu_dynamic_above_mu_static_config": "contact.mu_dynamic",
    "empty_config": "empty.yaml",
    "comment_only_config": "empty.yaml",
    "empty_sweep_spec": "empty.yaml",
    "wheel_width_above_axle_length_config": "object.wheel_width",
    "slope_5_percent_config": "slope",
    "slope_without_unit": "platform.slope",
    "design_spec_with_tolerance": "--tolerance",
    "design_spec_with_mass": "--mass",
    "design_spec_with_bounds": "--bounds",
    "newline_in_a_config_key": "object.r_\\nsmall",
    "newline_in_a_set_path": "object.r_small",
    "newline_in_an_unknown_flag": "--colour",
    "newline_in_a_results_folder_name": "manifest.json",
    "run_plot_over_user_file": "mine.png",
    "run_trajectory_over_user_file": "mine.csv",
    "run_snapshots_over_user_file": "snap.png",
    "run_plot_in_missing_folder": "p.png",
    "compare_out_over_user_file": "cmp.md",
    "compare_out_is_a_folder": "--out",
    "design_plot_over_user_file": "d.png",
    "design_out_foreign_folder": "x.txt",
    "sweep_out_foreign_folder": "summary.csv",
    "trajectory_over_csv_mentioning_pdm_sim": "meas.csv",
    "plot_over_png_with_pdm_sim_text_chunk": "photo.png",
    "compare_out_over_notes_mentioning_pdm_sim": "notes.md",
    "trajectory_into_dangling_symlink": "symbolic link",
    "trajectory_into_a_fifo_with_overwrite": "pipe.csv",
    "plot_and_snapshots_same_path": "--snapshots",
    "sobol_n_base_2_30": "sensitivity.n_base",
    "morris_num_levels_1": "sensitivity.num_levels",
    "morris_n_trajectories_1e9": "sensitivity.n_trajectories",
    "sensitivity_without_a_swept_parameter": "sensitivity",
    "sensitivity_of_slips_only": "outputs",
    "sensitivity_outputs_slips": "sensitivity.outputs",
    "chunk_size_1_on_131072_rows": "chunk_size",
    "penalty_1e9_steps": "PDM_MAX_MINUTES",
    "material_named_1": "materials.yaml",
    "material_key_typo": "steel.densty",
    "material_bad_density": "materials.yaml",
    "compare_models_empty": "--models",
    "examples_empty_name": "examples",
    "examples_configs_is_a_file": "configs",
    "examples_overwrite_config_is_a_folder": "paper_basic.yaml",
    "twin_check_quoted_false": "twin_check",
    "use_heading_quoted_false": "use_heading",
    "set_base_other_yaml": "--set base",
    "max_memory_negative": "PDM_MAX_MEMORY_GB",
    "reference_csv_garbage": "ref.csv",
    "reference_csv_unknown_column": "ref.csv",
    "config_is_dev_null": "device",
    "config_is_a_fifo": "pipe",
    "config_is_a_folder": "folder",
    "tracked_csv_tab_separated": "tab-separated",
    "tracked_csv_ms_under_unitless_t": "t [ms]",
    "tracked_csv_more_frames_than_a_simulation": "100,000 frames",
    "free_without_initial_on_its_bound": "base value",
    "free_initial_shown_as_written": "'10 deg'",
    "set_parameters_block": "--set parameters",
}


def test_case_names_are_unique_and_none_is_lost():
    names = [c.name for c in CASES]
    assert len(names) == len(set(names)), sorted(n for n in names if names.count(n) > 1)
    got = {c.name: c.names for c in CASES}
    lost = {name: words for name, words in EXPECTED_CASES.items() if got.get(name) != words}
    assert not lost, lost


# the two cases that build very large inputs (a 250k-element list, 100,001 CSV frames) run in the full suite only
_SLOW_CASES = {"list_250k_elements_under_size_cap", "tracked_csv_more_frames_than_a_simulation"}


@pytest.mark.parametrize(
    "case",
    [pytest.param(c, marks=pytest.mark.slow) if c.name in _SLOW_CASES else c for c in CASES],
    ids=lambda c: c.name,
)
def test_bad_input_one_line_exit_2(case, tmp_path, monkeypatch, capsys):
    for k, v in case.env.items():
        monkeypatch.setenv(k, v)
    monkeypatch.chdir(tmp_path)  # MuJoCo would leave MUJOCO_LOG.TXT here; results/<name> defaults land here
    argv = case.argv(tmp_path)
    capsys.readouterr()
    before = _listing(tmp_path)
    try:
        rc = main(argv)
    except SystemExit as e:  # argparse's own errors leave main() this way (the console script exits with it)
        rc = e.code
    out, err = capsys.readouterr()
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert rc == 2, (rc, err[-2000:])
    assert len(lines) == 1 and err.count("\n") == 1, err[-2000:]
    assert "Traceback" not in err and lines[0].startswith("pdm-sim: ")
    # short: 300 characters besides the paths it names (pytest's tmp_path is longer under xdist's workers)
    assert len(lines[0].replace(str(tmp_path), "")) < 300, lines[0][:400]
    names = case.names(tmp_path) if callable(case.names) else case.names
    assert names in lines[0], lines[0]
    assert out == ""
    assert _listing(tmp_path) == before  # nothing written, nothing left behind (no temp file, no MUJOCO_LOG.TXT)


def test_alias_bomb_refused_before_it_expands(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    path = _write(tmp_path / "bomb.yaml", ALIAS_BOMB)
    assert len(ALIAS_BOMB) <= 360
    from pdm.io.config import load_config  # imported first: only the reading is measured

    tracemalloc.start()
    try:
        rc = main(["run", path])
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert rc == 2 and "YAML expands to more than" in capsys.readouterr().err
    assert peak < 200e6, f"peak {peak / 1e6:.1f} MB"
    with pytest.raises(ConfigError, match="expands to more than"):  # the reader's own error, not a catch-all
        load_config(path)


# ----------------------------------------------------------------------------------------------- data safety
def _sweep(spec, out, *flags, capsys=None) -> tuple[int, str]:
    rc = main(["sweep", str(spec), "--out", str(out), "--no-progress", *flags])
    err = capsys.readouterr().err if capsys is not None else ""
    return rc, err


def _small_spec(d: Path, name="small.yaml", seed=1) -> str:
    # 12 random rows of the paper model in 3 chunks of 4: fast, seeded, several chunks to corrupt
    return _spec(
        d,
        name,
        method="random",
        n_samples=12,
        seed=seed,
        chunk_size=4,
        parameters={
            "platform.slope": {"min": "1 deg", "max": "4 deg"},
            "object.r_small": {"min": "28 mm", "max": "31 mm"},
        },
        outputs=["R", "R_max", "t_quarter", "slips"],
    )


def _interrupt(out: Path):
    """Turn a finished folder into the state a ``kill -9`` after its last chunk leaves: manifest 'running', no
    summary files."""
    man = json.loads((out / "manifest.json").read_text())
    man["status"] = "running"
    for k in ("counts", "files"):
        man.pop(k, None)
    (out / "manifest.json").write_text(json.dumps(man))
    for f in ("summary.parquet", "summary.csv", "grid.nc"):
        (out / f).unlink(missing_ok=True)
    return man


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """Uninterrupted runs of the small spec (seed 1 and seed 2) and a finished Table 1 folder (paper model)."""
    d = tmp_path_factory.mktemp("ref")
    spec = _small_spec(d)
    assert main(["sweep", spec, "--out", str(d / "ref"), "--no-progress"]) == 0
    assert main(["sweep", _small_spec(d, "seed2.yaml", seed=2), "--out", str(d / "seed2"), "--no-progress"]) == 0
    doc = yaml.safe_load(Path(TABLE1).read_text())
    doc.update(base=BASIC, model="paper", reference=str(SWEEPS / "table1_slope.csv"))
    t1 = _write(d / "table1.yaml", yaml.safe_dump(doc))
    assert main(["sweep", t1, "--out", str(d / "t1"), "--no-progress"]) == 0
    return {"dir": d, "spec": spec, "ref": d / "ref", "seed2": d / "seed2", "t1_spec": t1, "t1": d / "t1"}


def test_foreign_out_folder_refused_then_overwrite_deletes_nothing_of_the_user(reference, tmp_path, capsys):
    mine = tmp_path / "mine"
    _write(mine / "summary.csv", "data\n")
    _write(mine / "notes.txt", "my notes\n")
    _write(mine / ".foo.tmp-123", "user temp\n")
    before = _listing(tmp_path)
    rc, err = _sweep(reference["spec"], mine, capsys=capsys)
    assert rc == 2 and err.count("\n") == 1 and "not a pdm-sim results folder" in err
    assert all(n in err for n in (".foo.tmp-123", "notes.txt", "summary.csv"))
    assert _listing(tmp_path) == before and (mine / "summary.csv").read_text() == "data\n"
    rc, err = _sweep(reference["spec"], mine, "--overwrite", capsys=capsys)
    assert rc == 0, err
    assert (mine / "notes.txt").read_text() == "my notes\n" and (mine / ".foo.tmp-123").read_text() == "user temp\n"
    assert pq.read_table(mine / "summary.parquet").equals(pq.read_table(reference["ref"] / "summary.parquet"))


def test_leftover_removal_spares_a_user_file_named_like_a_temp_file(reference, tmp_path, capsys):
    """Only temporary files the tool tagged when it created them are removed as leftovers: a user's file named
    exactly like one (``.summary.csv.tmp-5``) survives --resume and --overwrite; a tagged leftover goes."""
    from pdm.io.files import mark_temp

    out = tmp_path / "run"
    shutil.copytree(reference["ref"], out)
    _interrupt(out)
    users = _write(out / ".summary.csv.tmp-5", "a user's file with an unlucky name\n")
    ours = _write(out / "chunks" / ".chunk-000001.parquet.tmp-77", b"half-written chunk")
    mark_temp(Path(ours))
    rc, err = _sweep(reference["spec"], out, "--resume", capsys=capsys)
    assert rc == 0, err
    assert Path(users).read_text() == "a user's file with an unlucky name\n"
    assert not Path(ours).exists()
    rc, err = _sweep(reference["spec"], out, "--overwrite", capsys=capsys)
    assert rc == 0, err
    assert Path(users).read_text() == "a user's file with an unlucky name\n"


def test_second_writer_refused_at_once_while_the_first_holds_the_lock(reference, tmp_path, capsys):
    from filelock import FileLock

    out = tmp_path / "run"
    shutil.copytree(reference["ref"], out)
    _interrupt(out)
    own_tmp = _write(out / ".summary.parquet.tmp-99999", b"the first writer's half-written summary")
    before = _listing(tmp_path)
    lock = FileLock(str(out / ".pdm-sim.lock"))
    with lock:
        for flags in ((), ("--resume",), ("--overwrite",)):
            rc, err = _sweep(reference["spec"], out, *flags, capsys=capsys)
            assert rc == 2 and err.count("\n") == 1 and "another pdm-sim process is writing" in err, err
    assert _listing(tmp_path) == before and Path(own_tmp).exists()  # the first writer's temp files are untouched
    rc, err = _sweep(reference["spec"], out, "--resume", capsys=capsys)  # once it is gone, --resume completes
    assert rc == 0, err


def _corrupt_bytes(path: Path, ref):
    data = bytearray(path.read_bytes())
    data[len(data) // 2 : len(data) // 2 + 64] = b"\xa5" * 64
    path.write_bytes(bytes(data))


def _copy_other_seed(path: Path, ref):
    shutil.copy(ref["seed2"] / "chunks" / path.name, path)


def _edit_value(column):
    def edit(path: Path, ref):
        t = pq.read_table(path)
        i = t.column_names.index(column)
        v = t.column(column).to_pylist()
        v[1] = v[1] * 1.001
        pq.write_table(t.set_column(i, column, __import__("pyarrow").array(v)), path)

    return edit


def _other_schema(path: Path, ref):
    t = pq.read_table(path)
    pq.write_table(t.rename_columns([("R_new" if c == "R" else c) for c in t.column_names]), path)


CORRUPTIONS = {
    "64_bytes_overwritten": _corrupt_bytes,
    "chunk_from_another_seed": _copy_other_seed,
    "one_output_value_edited": _edit_value("t_quarter"),
    "one_parameter_value_edited": _edit_value("platform.slope"),
    "another_schema": _other_schema,
}


@pytest.mark.parametrize(
    "corruption, manifest_has_checksum",
    # Without a recorded checksum (the manifest lags the chunk files by a few seconds) nothing vouches for a chunk's
    # values: it is recomputed whatever was done to it.
    [(c, True) for c in CORRUPTIONS] + [(c, False) for c in CORRUPTIONS],
    ids=lambda v: v if isinstance(v, str) else ("sha_recorded" if v else "manifest_lagging"),
)
def test_resume_recomputes_every_bad_chunk(reference, tmp_path, capsys, corruption, manifest_has_checksum):
    out = tmp_path / "run"
    shutil.copytree(reference["ref"], out)
    man = _interrupt(out)
    if not manifest_has_checksum:  # the manifest lags the chunk files by a few seconds: chunk 1 not yet recorded
        man["chunks"].pop("1")
        (out / "manifest.json").write_text(json.dumps(man))
    CORRUPTIONS[corruption](out / "chunks" / "chunk-000001.parquet", reference)
    rc, err = _sweep(reference["spec"], out, "--resume", capsys=capsys)
    assert rc == 0, err
    assert "recomputing chunk 1" in err and "chunk-000001.parquet" in err and "Traceback" not in err
    assert "recomputing chunk 0" not in err and "recomputing chunk 2" not in err
    ref = reference["ref"]
    assert pq.read_table(out / "summary.parquet").equals(pq.read_table(ref / "summary.parquet"))
    assert (out / "summary.csv").read_bytes() == (ref / "summary.csv").read_bytes()
    assert (out / "chunks" / "chunk-000001.parquet").read_bytes() == (
        ref / "chunks" / "chunk-000001.parquet"
    ).read_bytes()


def _report_bytes(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir()) if p.suffix in (".html", ".png")}


def test_report_reads_the_spec_copy_and_can_run_twice(reference, tmp_path, capsys):
    d = tmp_path
    spec = Path(shutil.copy(reference["t1_spec"], d / "table1.yaml"))
    out = d / "t1"
    shutil.copytree(reference["t1"], out)
    assert main(["report", str(out)]) == 0
    first = _report_bytes(out)
    assert "report.html" in first
    assert main(["report", str(out)]) == 0  # twice: its own report.html is replaced
    assert _report_bytes(out) == first
    doc = yaml.safe_load(spec.read_text())
    doc["parameters"]["platform.slope"]["values"] = ["10 deg"]
    doc["description"] = "edited after the run"
    spec.write_text(yaml.safe_dump(doc))
    assert main(["report", str(out)]) == 0
    assert _report_bytes(out) == first
    spec.unlink()
    assert main(["report", str(out)]) == 0
    assert _report_bytes(out) == first
    capsys.readouterr()


def test_report_on_unfinished_folder_exits_2(reference, tmp_path, capsys):
    out = tmp_path / "run"
    shutil.copytree(reference["ref"], out)
    _interrupt(out)
    before = _listing(tmp_path)
    capsys.readouterr()
    assert main(["report", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "unfinished run" in err and "run'" in err  # the folder (long paths abridged)
    assert _listing(tmp_path) == before


def test_rerun_without_resume(reference, tmp_path, capsys):
    out = tmp_path / "run"
    shutil.copytree(reference["ref"], out)
    before = _listing(tmp_path)
    capsys.readouterr()
    assert main(["sweep", reference["spec"], "--out", str(out), "--no-progress"]) == 0  # finished: reported complete
    assert "already complete" in capsys.readouterr().out
    assert _listing(tmp_path) == before
    _interrupt(out)
    before = _listing(tmp_path)
    rc, err = _sweep(reference["spec"], out, capsys=capsys)  # unfinished: says so and how to go on
    assert rc == 2 and err.count("\n") == 1 and "unfinished run of this spec" in err and "--resume" in err
    assert _listing(tmp_path) == before


@pytest.mark.slow
def test_report_out_over_user_file(reference, tmp_path, capsys):
    out = tmp_path / "t1"
    shutil.copytree(reference["t1"], out)
    user = Path(_user_file(tmp_path, "existing_user_file.html", b"<html>mine</html>\n"))
    before = _listing(tmp_path)
    capsys.readouterr()
    assert main(["report", str(out), "--out", str(user)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "existing_user_file.html" in err and "--overwrite" in err
    assert _listing(tmp_path) == before
    assert main(["report", str(out), "--out", str(user), "--overwrite"]) == 0
    assert b"pdm-sim" in user.read_bytes()
    assert main(["report", str(out), "--out", str(user)]) == 0  # now the tool's own: replaced without --overwrite


# --------------------------------------------------------------------------------------------- --json stdout
def _json_stdout(*args, cwd=None):
    r = subprocess.run([sys.executable, "-m", "pdm.cli", *args], capture_output=True, text=True, cwd=cwd, timeout=600)
    assert r.returncode in (0, 1), r.stderr[-3000:]
    return json.loads(r.stdout), r


SHORT = ["--set", "simulation.duration=0.3 s", "--set", "simulation.n_frames=31"]


@pytest.mark.parametrize(
    "args",
    [
        ["--model", "paper"],
        pytest.param(["--model", "rolling"], marks=pytest.mark.slow),
        pytest.param(["--model", "twin", "--set", "twin.backend=mjx", *SHORT], marks=pytest.mark.slow),
    ],
    ids=["paper", "rolling", "twin-mjx"],
)
def test_run_json_is_json(args):
    out, r = _json_stdout("run", BASIC, "--json", *args)
    assert out["model"] == args[1] and r.returncode == 0


def test_native_writes_to_fd1_go_to_stderr_during_a_command():
    """A native library that writes straight to file descriptor 1 (no Python print to redirect) while a command
    runs lands on stderr; the command's own result stays alone on stdout, and fd 1 is restored afterwards."""
    code = (
        "import os, sys\n"
        "from pdm.cli import _native_writes_to_stderr as guard\n"
        "with guard():\n"
        "    os.write(1, b'native message\\n')\n"
        "    print('result')\n"
        "os.write(1, b'after\\n')\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    assert r.stdout == "result\nafter\n" and "native message" in r.stderr


@pytest.mark.slow
def test_fit_and_design_json_is_json(tmp_path):
    spec = {
        "base": BASIC,
        "model": "rolling",
        # the ADAMS t_quarter table (a metric fit: seconds; stdout's purity does not depend on the data kind)
        "data": [{"file": str(CONFIGS / "data" / "paper_table1_adams.csv"), "metrics": ["t_quarter"]}],
        "free": {"contact.rolling_resistance": {"initial": 0.0005, "bounds": [0, 0.005]}},
        "optimizer": {"max_iter": 20},
    }
    path = _write(tmp_path / "fit.yaml", yaml.safe_dump(spec))
    out, _ = _json_stdout("fit", path, "--json")
    assert "contact.rolling_resistance" in json.dumps(out)
    # design --json and --no-twin beside a spec: test_design.py::test_cli_design_spec_json_and_plot, in process;
    # a subprocess of its own cost 39 s of compiling here for what the fd test above checks for every command


# ------------------------------------------------------------------- issue 21: a finished folder is re-verified
def _edit_summary_csv(out: Path):
    lines = (out / "summary.csv").read_text().splitlines()
    cells = lines[1].split(",")
    cells[-3] = "9.999"  # one value of a finished summary, as a user's spreadsheet would save it
    lines[1] = ",".join(cells)
    (out / "summary.csv").write_text("\n".join(lines) + "\n")


def _manifest_edit(**changes):
    def edit(out: Path):
        man = json.loads((out / "manifest.json").read_text())
        man.update(changes)
        (out / "manifest.json").write_text(json.dumps(man))

    return edit


FINISHED_DAMAGE = {
    "summary_csv_value_edited": (_edit_summary_csv, "summary.csv"),
    "summary_parquet_corrupted": (lambda out: _corrupt_bytes(out / "summary.parquet", None), "summary.parquet"),
    "complete_without_summaries": (
        lambda out: [(out / f).unlink() for f in ("summary.parquet", "summary.csv")],
        "summary.parquet",
    ),
    "n_rows_edited": (_manifest_edit(n_rows=11), "n_rows"),
    "spec_copy_edited": (lambda out: (out / "spec.yaml").write_text("# mine now\n"), "spec.yaml"),
}


@pytest.mark.parametrize("damage", FINISHED_DAMAGE, ids=str)
def test_finished_folder_is_reverified_and_resume_rebuilds_it(reference, tmp_path, capsys, damage):
    """A finished folder whose summaries were edited or damaged (or whose manifest was) is never reported complete:
    a rerun names the file and says --resume; report refuses it the same way; --resume verifies every chunk and
    rebuilds exactly the uninterrupted result."""
    out = tmp_path / "run"
    shutil.copytree(reference["ref"], out)
    edit, named = FINISHED_DAMAGE[damage]
    edit(out)
    before = _listing(tmp_path)
    rc, err = _sweep(reference["spec"], out, capsys=capsys)
    assert rc == 2 and err.count("\n") == 1 and named in err and "--resume" in err, err
    assert _listing(tmp_path) == before
    assert main(["report", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--resume" in err and "Traceback" not in err, err
    assert _listing(tmp_path) == before
    rc, err = _sweep(reference["spec"], out, "--resume", capsys=capsys)
    assert rc == 0, err
    ref = reference["ref"]
    assert pq.read_table(out / "summary.parquet").equals(pq.read_table(ref / "summary.parquet"))
    assert (out / "summary.csv").read_bytes() == (ref / "summary.csv").read_bytes()
    assert (out / "spec.yaml").read_bytes() == (ref / "spec.yaml").read_bytes()  # the tool's copy, rewritten
    assert not (out / "spec.pdm-sim.yaml").exists()
    assert main(["sweep", reference["spec"], "--out", str(out), "--no-progress"]) == 0  # complete again
    assert "already complete" in capsys.readouterr().out


@pytest.mark.parametrize(
    "damage",
    ["chunks_replaced_by_a_file", "n_chunks_1e9", "spec_a_string", "spec_true", "status_unknown"],
)
def test_damaged_manifest_or_layout_one_line(reference, tmp_path, capsys, damage):
    out = tmp_path / "run"
    shutil.copytree(reference["ref"], out)
    if damage == "chunks_replaced_by_a_file":
        shutil.rmtree(out / "chunks")
        (out / "chunks").write_text("not a folder\n")
    else:
        value = {"n_chunks_1e9": ("n_chunks", 10**9), "spec_a_string": ("spec", "0"), "spec_true": ("spec", True),
                 "status_unknown": ("status", "done")}[damage]  # fmt: skip
        _manifest_edit(**dict([value]))(out)
    before = _listing(tmp_path)
    for flags in ((), ("--resume",)):
        rc, err = _sweep(reference["spec"], out, *flags, capsys=capsys)
        assert rc == 2 and err.count("\n") == 1 and "Traceback" not in err, err
        assert "move" in err or "--resume" in err  # a way out
    assert _listing(tmp_path) == before


def test_report_and_compare_of_damaged_products(reference, tmp_path, capsys):
    """An emptied sensitivity table (sobol.csv) or a copied reference.csv replaced by garbage: one line, exit 2."""
    from pdm.io.files import sha256_file

    out = tmp_path / "t1"
    shutil.copytree(reference["t1"], out)
    man = json.loads((out / "manifest.json").read_text())
    assert "reference.csv" in man["checksums"] and "summary.parquet" in man["checksums"]
    (out / "reference.csv").write_bytes(b"\x00garbage;;\n")
    capsys.readouterr()
    for argv in (["report", str(out)], ["compare", "--no-fit", "--models", "paper", str(out)]):
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "reference.csv" in err and "checksum" in err, err
    shutil.copy(reference["t1"] / "reference.csv", out / "reference.csv")
    (out / "sobol.csv").write_text("output,parameter,S1\nR,platform.slope,0.5\n")
    man["checksums"]["sobol.csv"] = sha256_file(out / "sobol.csv")
    (out / "manifest.json").write_text(json.dumps(man))
    (out / "sobol.csv").write_text("")  # emptied
    assert main(["report", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "sobol.csv" in err and "Traceback" not in err, err


def test_report_of_a_sweep_of_slips_only(tmp_path, capsys):
    spec = _spec(tmp_path, outputs=["slips"])
    assert main(["sweep", spec, "--out", str(tmp_path / "o"), "--no-progress"]) == 0
    assert main(["report", str(tmp_path / "o")]) == 0
    assert "slips" in (tmp_path / "o" / "report.html").read_text()
    capsys.readouterr()


# ------------------------------------------------------------------ issue 21: ownership from a signature only
def test_overwrite_keeps_the_users_spec_yaml(tmp_path, capsys):
    mine = tmp_path / "mine"
    spec = Path(_spec(mine, "spec.yaml"))
    text = spec.read_bytes()
    assert main(["sweep", str(spec), "--out", str(mine), "--no-progress"]) == 2  # a foreign folder: refused
    assert main(["sweep", str(spec), "--out", str(mine), "--no-progress", "--overwrite"]) == 0
    err = capsys.readouterr().err
    assert spec.read_bytes() == text and "spec.pdm-sim.yaml" in err
    man = json.loads((mine / "manifest.json").read_text())
    assert man["files"]["spec"] == "spec.pdm-sim.yaml" and (mine / "spec.pdm-sim.yaml").is_file()
    assert main(["sweep", str(spec), "--out", str(mine), "--no-progress"]) == 0  # rerun: complete, yours kept
    assert spec.read_bytes() == text
    capsys.readouterr()


@pytest.mark.parametrize("xattrs", [True, False], ids=["xattr", "signature_file"])
def test_single_output_owned_by_signature_not_by_words(tmp_path, capsys, monkeypatch, xattrs):
    """A file the tool wrote is replaced on the next run; once edited (even to mention pdm-sim) it is the user's.
    Without extended attributes the signature lives in a file beside it."""
    import errno
    import os

    if not xattrs:

        def no_xattr(*a, **k):
            raise OSError(errno.ENOTSUP, "Operation not supported")

        monkeypatch.setattr(os, "setxattr", no_xattr)
    traj = tmp_path / "traj.csv"
    argv = ["run", BASIC, "--model", "paper", "--trajectory", str(traj)]
    assert main(argv) == 0
    assert (tmp_path / ".traj.csv.pdm-sim-sig").is_file() != xattrs
    assert main(argv) == 0  # its own file: replaced without --overwrite
    traj.write_text(traj.read_text() + "# edited by me after pdm-sim wrote it\n")
    capsys.readouterr()
    assert main(argv) == 2
    assert "not written by pdm-sim" in capsys.readouterr().err
    assert traj.read_text().endswith("# edited by me after pdm-sim wrote it\n")


def test_report_out_over_html_mentioning_pdm_sim(reference, tmp_path, capsys):
    out = tmp_path / "t1"
    shutil.copytree(reference["t1"], out)
    notes = Path(_user_file(tmp_path, "notes.html", b"<html><meta name='generator' content='pdm-sim'>mine</html>"))
    before = _listing(tmp_path)
    capsys.readouterr()
    assert main(["report", str(out), "--out", str(notes)]) == 2
    assert "notes.html" in capsys.readouterr().err and _listing(tmp_path) == before


# ----------------------------------------------------------------- issue 21: when the disk says no
class _FullDisk:
    """``open`` for pdm.io.files whose writes fail with ``err`` (ENOSPC: full; EROFS: read-only)."""

    def __init__(self, err):
        self.err = err

    def __call__(self, path, mode="r", *a, **k):
        import builtins
        import os

        if "w" in mode:
            fh = builtins.open(path, mode, *a, **k)
            err = self.err

            class Fails:
                def __enter__(self):
                    return self

                def __exit__(self, *exc):
                    fh.close()

                def write(self, data):
                    raise OSError(err, os.strerror(err), str(path))

                def __getattr__(self, name):
                    return getattr(fh, name)

            return Fails()
        return builtins.open(path, mode, *a, **k)


def _writers(d: Path, results: Path, specs: Path) -> dict[str, list[str]]:
    return {
        "run_plot": ["run", BASIC, "--model", "paper", "--plot", str(d / "p.png")],
        "run_trajectory": ["run", BASIC, "--model", "paper", "--trajectory", str(d / "t.csv")],
        "sweep_out": ["sweep", _small_spec(specs), "--out", str(d / "o"), "--no-progress"],
        "report_out": ["report", str(results), "--out", str(d / "r.html")],
        "examples": ["examples", str(d / "ex")],
        "fit_out": ["fit", _fit_spec(specs)[1], "--out", str(d / "fit"), "--json"],
    }


@pytest.mark.parametrize("errno_name", ["ENOSPC", "EROFS"])
def test_every_writer_on_a_full_or_read_only_disk(reference, tmp_path, capsys, monkeypatch, errno_name):
    """Every writer, its write failing as on a full (ENOSPC) or read-only (EROFS) file system -- simulated at the
    write layer (pdm.io.files), so it runs without root: one line naming the file, exit 2, and no file of this
    call left behind (no temporary file, no half-written output). test_writers_on_a_real_2_mb_tmpfs tries it
    for real where mount works."""
    import errno

    import pdm.io.files as files

    results = tmp_path / "t1"
    shutil.copytree(reference["t1"], results)
    d = tmp_path / "w"
    d.mkdir()
    argv = _writers(d, results, tmp_path / "specs")
    monkeypatch.setattr(files, "open", _FullDisk(getattr(errno, errno_name)), raising=False)
    for name, args in argv.items():
        before = _listing(tmp_path)
        capsys.readouterr()
        rc = main(args)
        err = capsys.readouterr().err
        lines = [ln for ln in err.splitlines() if ln.startswith("pdm-sim: error:")]
        assert rc == 2 and len(lines) == 1 and "Traceback" not in err, (name, err)
        assert "cannot write" in lines[0] or "cannot create" in lines[0], (name, lines[0])
        after = _listing(tmp_path)
        new = sorted(set(after) - set(before))
        # a sweep keeps its (unfinished, resumable) folder and manifest; nothing else of any writer stays
        allowed = {"w/o", "w/o/manifest.json", "w/o/.pdm-sim.lock", "w/o/chunks"} if name == "sweep_out" else set()
        assert not [n for n in new if n not in allowed and not n.startswith(("w/o/spec", "specs"))], (name, new)
        assert not [n for n in new if ".tmp-" in n], (name, new)


def _mount_tmpfs(path: Path, size: str = "2m") -> bool:
    import os

    if os.geteuid() != 0 or shutil.which("mount") is None:
        return False
    path.mkdir(parents=True, exist_ok=True)
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(path)], capture_output=True)
    return r.returncode == 0


@pytest.mark.slow
def test_writers_on_a_real_2_mb_tmpfs(reference, tmp_path, capsys):
    """The same on a real 2 MB tmpfs, filled up, then remounted read-only (with an unfinished folder to --resume
    there). Needs root and mount (a container may refuse: then skipped; the simulated test above still runs)."""
    import os

    mnt = tmp_path / "mnt"
    if not _mount_tmpfs(mnt):
        pytest.skip("cannot mount a tmpfs here (needs root and mount)")
    try:
        results = tmp_path / "t1"
        shutil.copytree(reference["t1"], results)
        unfinished = mnt / "unfinished"
        shutil.copytree(reference["ref"], unfinished)
        _interrupt(unfinished)
        with open(mnt / "fill", "wb") as fh:  # leave ~24 KiB: less than any writer needs
            free = shutil.disk_usage(mnt).free
            fh.write(b"\0" * max(0, free - (24 << 10)))
        for label, remount in (("full", None), ("read-only", "remount,ro")):
            if remount:
                subprocess.run(["mount", "-o", remount, str(mnt)], check=True)
            cases = dict(_writers(mnt, results, tmp_path / "specs"))
            cases.pop("run_trajectory")  # a 25 KB CSV may fit in what is left: not a failure to provoke
            if remount:
                cases["resume_unfinished"] = ["sweep", reference["spec"], "--out", str(unfinished), "--resume"]
            for name, args in cases.items():
                before = _listing(mnt)
                capsys.readouterr()
                rc = main([*args, "--no-progress"] if args[0] == "sweep" and "--no-progress" not in args else args)
                err = capsys.readouterr().err
                lines = [ln for ln in err.splitlines() if ln.startswith("pdm-sim: error:")]
                assert rc == 2 and len(lines) == 1 and "Traceback" not in err, (label, name, err)
                new = sorted(set(_listing(mnt)) - set(before))
                assert not [n for n in new if ".tmp-" in n], (label, name, new)
                if name == "fit_out":  # claimed (marked) before the fit; its products could not be written
                    new = [n for n in new if n not in ("fit", "fit/.pdm-sim-folder.json")]
                if name != "sweep_out":
                    assert not new, (label, name, new)
    finally:
        subprocess.run(["umount", "-l", str(mnt)], capture_output=True)
        os.sync()


# ------------------------------------------------------------------ issue 21: permission denied, without root
_NO_OVERRIDE = ["setpriv", "--bounding-set=-dac_override,-dac_read_search", "--inh-caps=-dac_override,-dac_read_search"]


_IN_ONE_PROCESS = """
import contextlib, io, json, sys
from pdm.cli import main
out = []
for argv in json.loads(sys.argv[1]):
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        try:
            rc = main(argv)
        except SystemExit as e:
            rc = e.code
        except BaseException as e:
            rc, _ = 1, print(f"Traceback: {type(e).__name__}: {e}", file=err)
    out.append([rc, err.getvalue()])
print(json.dumps(out))
"""


def _without_override(cases: list[list[str]], cwd: Path) -> list[tuple[int, str]]:
    """The CLI (one process, every command line in turn) as root without the capabilities that override file
    permissions (CAP_DAC_OVERRIDE, CAP_DAC_READ_SEARCH): mode 000 and read-only folders then refuse it as they
    refuse any user. Returns (exit code, stderr) per command line."""
    cmd = [*_NO_OVERRIDE, sys.executable, "-c", _IN_ONE_PROCESS, json.dumps(cases)]
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    r = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-3000:]
    return [tuple(x) for x in json.loads(r.stdout.strip().splitlines()[-1])]


@pytest.mark.slow
def test_permission_denied_one_line_without_root_override(reference, tmp_path):
    """Inputs of mode 000 and outputs or locks in a read-only folder, tried without root's override capabilities
    (setpriv; as an ordinary user the same holds without it). Skipped where setpriv cannot drop them."""
    if os.geteuid() != 0 or shutil.which("setpriv") is None:
        pytest.skip("needs root and setpriv (to drop the permission-override capabilities)")
    probe = Path(_write(tmp_path / "probe", "x"))
    probe.chmod(0)
    r = subprocess.run([*_NO_OVERRIDE, "cat", str(probe)], capture_output=True)
    if r.returncode == 0:
        pytest.skip("setpriv could not drop CAP_DAC_OVERRIDE here")
    closed = Path(_write(tmp_path / "closed.yaml", Path(BASIC).read_text()))
    closed.chmod(0)
    spec = Path(_small_spec(tmp_path))
    ro = tmp_path / "ro"
    unfinished = ro / "unfinished"
    shutil.copytree(reference["ref"], unfinished)
    _interrupt(unfinished)
    cases = {
        "config_mode_000": (["run", str(closed), "--model", "paper"], "closed.yaml"),
        "spec_mode_000": (["sweep", str(closed), "--out", str(tmp_path / "o")], "closed.yaml"),
        "fit_spec_mode_000": (["fit", str(closed)], "closed.yaml"),
        "sweep_out_in_read_only_folder": (["sweep", str(spec), "--out", str(ro / "o"), "--no-progress"], "ro"),
        "resume_in_read_only_folder": (
            ["sweep", reference["spec"], "--out", str(unfinished), "--no-progress", "--resume"],
            "unfinished",
        ),
        "plot_in_read_only_folder": (["run", BASIC, "--model", "paper", "--plot", str(ro / "p.png")], "ro"),
    }
    unfinished.chmod(0o555)
    ro.chmod(0o555)
    try:
        before = _listing(tmp_path)
        results = _without_override([args for args, _ in cases.values()], tmp_path)
        for (name, (_, named)), (rc, err) in zip(cases.items(), results):
            lines = [ln for ln in err.splitlines() if ln.strip()]
            assert rc == 2 and len(lines) == 1 and "Traceback" not in err, (name, err[-2000:])
            assert named in lines[0] and "permission denied" in lines[0].lower(), (name, lines[0])
        after = _listing(tmp_path)
        assert {k: v for k, v in after.items() if "MUJOCO_LOG" not in k} == before
    finally:
        ro.chmod(0o755)
        unfinished.chmod(0o755)
        closed.chmod(0o644)


def test_excel_sep_line_is_read_as_the_comma_it_names(tmp_path):
    from pdm.io.measurements import read_trajectory

    text = Path(TRACKED).read_text()
    plain = read_trajectory(_write(tmp_path / "a.csv", text))
    excel = read_trajectory(_write(tmp_path / "b.csv", "sep=,\n" + text))
    np.testing.assert_array_equal(plain.xy, excel.xy)
    np.testing.assert_array_equal(plain.t, excel.t)
    with pytest.raises(ConfigError, match="comma-separated"):
        read_trajectory(_write(tmp_path / "c.csv", "sep=;\n" + text.replace(",", ";")))

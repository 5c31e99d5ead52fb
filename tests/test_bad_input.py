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
import shutil
import subprocess
import sys
import tracemalloc
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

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
    """Every file and folder under ``root`` with its size and modification time."""
    return {str(p.relative_to(root)): (p.stat().st_size, p.stat().st_mtime_ns) for p in sorted(root.rglob("*"))}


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
]


def test_case_names_are_unique_and_counted():
    names = [c.name for c in CASES]
    assert len(names) == len(set(names)) == 72


@pytest.mark.parametrize("case", CASES, ids=lambda c: c.name)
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
    assert len(lines[0]) < 300, lines[0][:400]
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
        ["--model", "rolling"],
        ["--model", "twin", "--set", "twin.backend=mjx", *SHORT],
    ],
    ids=["paper", "rolling", "twin-mjx"],
)
def test_run_json_is_json(args):
    out, r = _json_stdout("run", BASIC, "--json", *args)
    assert out["model"] == args[1] and r.returncode == 0


def test_fit_and_design_json_is_json(tmp_path):
    spec = {
        "base": BASIC,
        "model": "rolling",
        "data": [{"file": str(CONFIGS / "data" / "tracked_basic.csv"), "noise": {"xy": "0.5 mm"}}],
        "free": {"platform.slope": {"initial": "2.5 deg", "bounds": ["1 deg", "5 deg"]}},
        "optimizer": {"max_iter": 20},
    }
    path = _write(tmp_path / "fit.yaml", yaml.safe_dump(spec))
    out, _ = _json_stdout("fit", path, "--json")
    assert "platform.slope" in json.dumps(out)
    out, _ = _json_stdout("design", DESIGN_POINT, "--no-twin", "--json")
    assert out["twin_check"]["available"] is False  # --no-twin beside a spec applies

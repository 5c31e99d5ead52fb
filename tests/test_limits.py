"""Work estimates before anything starts (pdm.core.limits, issue 21 "runaways"): each runaway of the issue is
refused with the setting that lifts it, or announced with an estimate; the shipped examples pass."""

from __future__ import annotations

from pathlib import Path

import pytest

from pdm.cli import main
from pdm.core.errors import ConfigError
from pdm.core.limits import MAX_CHUNKS, check_chunks, check_disk, check_work, steps_per_row
from pdm.io.config import load_config
from pdm.io.specs import load_spec
from pdm.runner import estimate_work

ROOT = Path(__file__).resolve().parents[1]
BASIC = ROOT / "configs" / "paper_basic.yaml"


def test_steps_per_row_of_each_model():
    assert steps_per_row("rolling", 601, 6.0, 20, 5e-4) == 601
    assert steps_per_row("penalty", 100_000, 6.0, 10_000, 5e-4) == 99_999 * 10_000
    assert steps_per_row("twin", 601, 6.0, 20, 5e-4) == 600 * 20  # 10 ms frames of 0.5 ms steps
    assert steps_per_row("twin", 601, 6.0, 20, 1e-6) == 600 * 10_000


def test_twin_time_step_of_1_us_is_announced_and_penalty_1e9_steps_refused(monkeypatch):
    twin = estimate_work(load_config(BASIC, ["twin.timestep=1 us"]), "twin", 1)
    assert twin.steps == 6e6 and 60 < twin.seconds < 600  # announced on stderr (> 10 s), below the limit
    p = load_config(BASIC, ["simulation.n_frames=100000", "penalty.substeps=10000"])
    with pytest.raises(ConfigError, match="PDM_MAX_MINUTES=") as e:
        estimate_work(p, "penalty", 1)
    assert e.value.field == "penalty.substeps"
    monkeypatch.setenv("PDM_MAX_MINUTES", "100")  # the setting the message names lifts it
    assert estimate_work(p, "penalty", 1).steps == 99_999 * 10_000
    monkeypatch.setenv("PDM_MAX_MINUTES", "-1")
    with pytest.raises(ConfigError, match="PDM_MAX_MINUTES"):
        estimate_work(p, "penalty", 1)


@pytest.mark.parametrize("spec", sorted((ROOT / "sweeps").glob("*.yaml")), ids=lambda p: p.stem)
def test_shipped_sweeps_pass_the_estimates(spec):
    s = load_spec(spec)
    check_chunks(s.n_rows, min(s.chunk_size, s.n_rows))
    assert estimate_work(s.base, s.model, s.n_rows).seconds < 600


def test_chunk_files_and_disk_bounded():
    assert check_chunks(131_072, 16_384) == 8
    with pytest.raises(ConfigError, match="chunk_size >= 7"):
        check_chunks(131_072, 1)
    assert check_chunks(MAX_CHUNKS, 1) == MAX_CHUNKS
    assert check_disk(40_000_000, 16, None, "x") > 10 * 2**30  # a 40M-row grid: ~17 GiB of results
    with pytest.raises(ConfigError, match="GiB free"):
        check_disk(40_000_000, 16, 2**30, "results/x")
    with pytest.raises(ConfigError, match=r"twin\.timestep"):
        check_work("twin.timestep", "1e-06 s over 600 s", "twin", 1000, 6e8)


def test_sweep_larger_than_the_free_disk_refused_before_writing(tmp_path, monkeypatch, capsys):
    import yaml

    import pdm.runner.sweep as runner  # run_sweep (pdm.runner.sweep) looks free_space up in its own module

    doc = {"name": "big", "base": str(BASIC), "model": "paper", "method": "random", "n_samples": 200_000, "seed": 1,
           "parameters": {"platform.slope": {"min": "1 deg", "max": "4 deg"}}, "outputs": ["R", "t_quarter"]}  # fmt: skip
    spec = tmp_path / "s.yaml"
    spec.write_text(yaml.safe_dump(doc))
    monkeypatch.setattr(runner, "free_space", lambda out: 1 << 20)  # 1 MiB free
    assert main(["sweep", str(spec), "--out", str(tmp_path / "o"), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "GiB free" in err and not (tmp_path / "o").exists()

"""The fit, design and tolerance inputs of the last hostile round (issue 29, "the rest of the round"): each is
refused with one line naming the field, the value and the rule, exit 2, nothing written -- retried here exactly as
the issue describes them -- and the plausibility rule for measured values has no false alarm on runs of the
models themselves."""

from __future__ import annotations

import math
import shutil
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import pdm
from pdm.cli import main
from pdm.core.data import implausible
from pdm.core.geometry import path_radius

ROOT = Path(__file__).resolve().parents[1]
BASIC = str(ROOT / "configs" / "paper_basic.yaml")
TABLE1 = ROOT / "configs" / "data" / "paper_table1_adams.csv"
TRACKED = str(ROOT / "configs" / "data" / "tracked_basic.csv")


def _listing(d: Path):
    return sorted(str(p.relative_to(d)) for p in d.rglob("*"))


def _one_line(capsys, *needles):
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    for n in needles:
        assert n in err, err
    return err


def _table(tmp_path: Path, edit) -> str:
    """The paper's Table 1 with one edit: ``edit(header_cells, first_row_cells)`` changes them in place."""
    lines = TABLE1.read_text().splitlines()
    i = next(k for k, line in enumerate(lines) if line.startswith("run,"))
    head, row = lines[i].split(","), lines[i + 1].split(",")
    edit(head, row)
    lines[i], lines[i + 1] = ",".join(head), ",".join(row)
    out = tmp_path / "table.csv"
    out.write_text("\n".join(lines) + "\n")
    return str(out)


def _neg_t(h, r):
    r[2] = "-" + r[2]


def _pct_no_unit(h, r):
    h[5] = "d_rel"


def _rmax_metres(h, r):
    r[3] = str(float(r[3]) / 1000)


def _slope_90(h, r):
    r[1] = "90"


@pytest.mark.parametrize(
    "edit, needles",
    [
        (_neg_t, ("row adams_0.9deg", "t_quarter -5.8 s must be positive")),
        (_pct_no_unit, ("d_rel 2.729 is not a fraction", "d_rel [%]")),
        (_rmax_metres, ("R_max 0.8753 mm is 0.00103 x the eq. (7) radius", "unit")),
        (_slope_90, ("'90 deg'", "platform.slope must be in (0, 90) deg")),
    ],
    ids=["negative-t_quarter", "percent-without-unit", "metres-under-mm", "slope-90-deg"],
)
def test_absurd_summary_data_is_refused_before_fitting(tmp_path, capsys, edit, needles):
    data = _table(tmp_path, edit)
    out = tmp_path / "fit"
    rc = main(["fit", "--data", data, "--base", BASIC, "--free", "contact.rolling_resistance=0.001", "--out", str(out)])
    assert rc == 2
    _one_line(capsys, *needles)
    assert not out.exists()


def test_fit_bounds_and_material_messages(tmp_path, capsys):
    args = ["fit", "--data", TRACKED, "--base", BASIC]
    assert main([*args, "--free", "platform.slope=2deg", "--bounds", "platform.slope=1deg,50deg"]) == 2
    _one_line(capsys, "['1deg', '50deg']", "valid range [0 deg, 45 deg]")
    assert main([*args, "--free", "object.material"]) == 2
    err = _one_line(capsys, "object.material", "not a continuous parameter")
    assert "did you mean" not in err


@pytest.mark.parametrize("target", ["t_quarter=700s", "heading@700s=60deg", "point@700s=100mm,500mm"])
def test_design_target_beyond_the_longest_run_is_refused(tmp_path, capsys, target):
    rc = main(["design", "--base", BASIC, "--free", "platform.slope", "--target", target, "--no-twin"])
    assert rc == 2
    _one_line(capsys, "'700s'", "at most 600 s")


def _tolerance_spec(tmp_path: Path, extra: str = "") -> str:
    spec = (ROOT / "sweeps" / "tolerance_basic.yaml").read_text()
    spec = spec.replace("base: ../configs/paper_basic.yaml", f"base: {BASIC}").replace(
        "n_samples: 131072", "n_samples: 2048"
    )
    p = tmp_path / "tol.yaml"
    p.write_text(spec + extra)
    return str(p)


def test_tolerance_on_a_static_setting_and_requirement_off_the_outputs(tmp_path, capsys):
    before = _listing(tmp_path)
    out = str(tmp_path / "out")
    spec = _tolerance_spec(tmp_path)
    assert main(["tolerance", spec, "--out", out, "--tolerance", "twin.backend=+/- 1"]) == 2
    _one_line(capsys, "tolerances.twin.backend", "static")
    spec = _tolerance_spec(tmp_path, "outputs: [R_max, slip_margin]\n")
    assert main(["tolerance", spec, "--out", out]) == 2
    _one_line(capsys, "requirements.t_quarter", "not among the spec's outputs")
    assert _listing(tmp_path) == sorted([*before, "tol.yaml"])


@pytest.mark.slow
def test_a_second_fit_never_replaces_the_first_ones_folder(tmp_path, capsys):
    out = tmp_path / "fit"
    a = ["fit", "--data", TRACKED, "--base", BASIC, "--free", "platform.slope", "--max-iter", "20", "--out", str(out)]
    assert main(a) in (0, 1)
    capsys.readouterr()
    first = (out / "result.json").read_bytes()
    assert main(a) in (0, 1)  # the same inputs again: the same files
    capsys.readouterr()
    assert (out / "result.json").read_bytes() == first
    other = str(tmp_path / "other.csv")
    shutil.copy(ROOT / "configs" / "data" / "tracked_twin_4s.csv", other)
    b = [x if x != TRACKED else other for x in a]
    assert main(b) == 2
    _one_line(capsys, "holds a fit's results of other inputs", "--overwrite")
    assert (out / "result.json").read_bytes() == first
    assert main([*b, "--overwrite"]) in (0, 1)
    assert (out / "result.json").read_bytes() != first


# ------------------------------------------------------------------------------ no false alarm on real runs
@settings(max_examples=60, deadline=None)
@given(
    slope=st.floats(0.3, 12.0),
    r_small=st.floats(15.0, 45.0),
    ratio=st.floats(1.05, 1.6),
    axle=st.floats(120.0, 400.0),
)
def test_the_paper_models_runs_are_plausible(slope, r_small, ratio, axle):
    """Every metric the paper's model gives for a valid object passes the plausibility rule (the rolling model's
    R_max and t_quarter differ from the paper's by a few per cent: well inside its factors)."""
    p = pdm.replace(
        pdm.Params(),
        {
            "platform.slope": math.radians(slope),
            "object.r_small": r_small * 1e-3,
            "object.r_big": r_small * ratio * 1e-3,
            "object.axle_length": axle * 1e-3,
        },
    )
    m = pdm.metrics(p, "paper")
    R = float(path_radius(p.object))
    for name in ("t_quarter", "R_max", "R", "a0", "d_max", "d_rel"):
        v = float(getattr(m, name))
        if np.isfinite(v):
            assert implausible(name, v, R, float(p.platform.slope)) is None, (name, v)


@pytest.mark.slow
def test_the_shipped_table_and_the_rolling_model_are_plausible():
    """No false alarm on the paper's own Table 1 (ADAMS) nor on the rolling model at its rows."""
    from pdm.io.measurements import read_summary

    tab = read_summary(TABLE1)
    base = pdm.load_config(BASIC)
    for i in range(len(tab.labels)):
        p = pdm.replace(base, {k: float(v[i]) for k, v in tab.settings.items() if np.isfinite(v[i])})
        R, s = float(path_radius(p.object)), float(p.platform.slope)
        for name, v in tab.measured.items():
            if np.isfinite(v[i]):
                assert implausible(name, float(v[i]), R, s) is None, (tab.labels[i], name)
        m = pdm.metrics(p, "rolling")
        for name in ("t_quarter", "R_max", "a0", "d_rel"):
            assert implausible(name, float(getattr(m, name)), R, s) is None, (tab.labels[i], name)


def test_claim_folder_keeps_another_runs_results(tmp_path):
    """The rule behind fit/design/plan --out: a folder holding one run's results refuses a run of other inputs
    (unless --overwrite), takes the same inputs again, and a folder of an older version without a fingerprint
    is taken as it was; a fingerprint names functions, not their addresses, so it is the same in every process."""
    from pdm.core.errors import UsageError
    from pdm.core.jsonsafe import fingerprint
    from pdm.io.outputs import claim_folder, stamp_folder

    out = tmp_path / "fit"
    claim_folder(out, "fit", fingerprint=fingerprint({"a": 1}))
    (out / "result.json").write_text("{}")
    stamp_folder(out, "fit", fingerprint({"a": 1}))
    claim_folder(out, "fit", fingerprint=fingerprint({"a": 1}))  # the same inputs: taken
    with pytest.raises(UsageError, match="holds a fit's results of other inputs"):
        claim_folder(out, "fit", fingerprint=fingerprint({"a": 2}))
    with pytest.raises(UsageError, match="holds a fit's results"):
        claim_folder(out, "design", fingerprint=fingerprint({"a": 1}))  # another command's folder
    claim_folder(out, "fit", overwrite=True, fingerprint=fingerprint({"a": 2}))
    assert fingerprint(np.arange(3.0)) != fingerprint(np.arange(3.0) + 1e-12)  # arrays by their bytes
    from pdm.core.jsonsafe import _canonical

    assert _canonical(math.sin) == "math.sin" and " at 0x" not in str(_canonical(lambda: 0))


@pytest.mark.parametrize("escape", ["\\U010010000", "\\Ud000512DC", "\\UFFFFFFFF"])
def test_yaml_escape_beyond_unicode_is_one_line(tmp_path, escape):
    """PyYAML's scanner raises ValueError / OverflowError (not a YAMLError) for a \\U escape beyond U+10FFFF:
    found by tests/test_readers_hypothesis.py::test_config_reader; a one-line ConfigError like any bad YAML."""
    from pdm.core.errors import ConfigError
    from pdm.io.config import load_config

    cfg = tmp_path / "cfg.yaml"
    cfg.write_text(f'object:\n  material: "{escape}"\n')
    with pytest.raises(ConfigError, match="not valid YAML") as e:
        load_config(cfg)
    assert "\n" not in str(e.value)

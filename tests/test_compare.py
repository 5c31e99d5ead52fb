"""Paper comparison: reference tables, our models beside them, consistency checks and fits."""

import json
import math
from pathlib import Path

import numpy as np
import pytest

import pdm
from pdm.cli import main
from pdm.io.examples import shipped_table_specs
from pdm.io.tables import compare, read_reference
from pdm.report.compare import comparison_dict, markdown, wide_table
from pdm.runner import run_sweep

ROOT = Path(__file__).resolve().parents[1]
SWEEPS = ROOT / "sweeps"


def texts(findings) -> list[str]:
    """The sentences of a comparison's findings (pdm.analysis.compare.Finding.text)."""
    return [f.text for f in findings]


@pytest.fixture(scope="module")
def comparison():
    return compare(models=("paper", "rolling"))


def test_reference_csvs_parse_to_si():
    t1 = read_reference(SWEEPS / "table1_slope.csv")
    np.testing.assert_allclose(t1["platform.slope"], np.radians([0.9, 1.8, 2.7, 3.6, 4.5]))
    assert t1["R_max"].iloc[2] == pytest.approx(0.8915) and t1["d_rel"].iloc[2] == pytest.approx(0.04636)
    t2 = read_reference(SWEEPS / "table2_material.csv")
    assert list(t2["object.material"]) == ["steel", "wood", "brass", "copper"]
    assert t2["mass"].iloc[1] == pytest.approx(0.089)
    t3 = read_reference(SWEEPS / "table3_small_radius.csv")
    np.testing.assert_allclose(t3["R"], [0.560, 0.640, 0.852, 1.000, 1.200])
    assert [p.name for p in shipped_table_specs()] == [
        "table1_slope.yaml",
        "table2_material.yaml",
        "table3_small_radius.yaml",
    ]


def test_table1_rows_and_values(comparison):
    t = comparison.tables["table1_slope"]
    assert t.sources == ["paper model", "rolling"]
    wide = wide_table(t)
    assert list(wide.index) == ["0.9 deg", "1.8 deg", "2.7 deg", "3.6 deg", "4.5 deg"]
    # The paper's model follows its own circle exactly: R_max = R = 852 mm.
    np.testing.assert_allclose(wide["R_max [mm] paper model"], 852.0, atol=1e-6)
    # The rolling model reproduces the 1.8 deg row, and t_pi/2 of every row but 2.7 deg within 2 %.
    assert t.verdicts.loc["1.8 deg", "rolling"] == "yes"
    assert list(t.verdicts["rolling"]) == ["t only", "yes", "no", "t only", "t only"]
    rel = wide["t_pi/2 rolling Δ%"].to_numpy()
    assert np.all(np.abs(rel) < 3.5)
    assert "consistent" in t.checks[0].text


def test_tables_2_and_3_point_to_1_8_deg(comparison):
    for name, stated in (("table2_material", 2.8), ("table3_small_radius", 2.7)):
        t = comparison.tables[name]
        assert t.common_slope == pytest.approx(1.8)
        slopes = np.degrees(t.fits["slope_for_t"].dropna().to_numpy()) if len(t.fits) else []
        assert all(abs(s - 1.8) < 0.1 for s in slopes)
        assert any("most likely computed at 1.8 deg" in f and f"stated {stated:g} deg" in f for f in texts(t.findings))
        assert "rolling [platform.slope=1.8 deg]" in t.sources
        assert (t.verdicts["rolling"] != "yes").all()  # nothing reproduced at the stated slope
    t3 = comparison.tables["table3_small_radius"]
    assert list(t3.verdicts["rolling [platform.slope=1.8 deg]"]) == ["yes", "yes", "yes", "yes", "t only"]


def test_the_papers_own_inconsistencies_are_found(comparison):
    t2, t3 = texts(comparison.tables["table2_material"].checks), texts(comparison.tables["table3_small_radius"].checks)
    assert any("row steel: R_max - R = 29.546 mm but d_max is printed 29.461 mm" in c for c in t2)
    assert any("row 31.847 mm: R_max - R = 39.987 mm but d_max is printed 29.987 mm" in c for c in t3)
    assert any("row 31.847 mm: d_max / R = 2.499 % but d_rel is printed 2.332 %" in c for c in t3)
    cross = " ".join(texts(comparison.findings))
    assert "table1_slope row 1.8 deg and table2_material row steel print the same d_max 29.461 mm" in cross
    assert "(1.8 vs 2.8 deg)" in cross and "(1.8 vs 2.7 deg)" in cross


def test_fits_reproduce_what_they_claim(comparison, basic):
    """The slope and the rolling resistance fitted to Table 1's 2.7 deg row, put back into the rolling model through
    the public API (an oracle independent of the comparison's own row model), give the ADAMS t_pi/2 of 3.45 s."""
    t = comparison.tables["table1_slope"]
    row = t.fits.set_index("row").loc["2.7 deg"]
    assert math.degrees(float(basic.platform.slope)) == pytest.approx(2.7)  # the row is the basic test itself

    # rows: the fitted slope (no rolling resistance), the fitted c_rr (stated slope); 8 rows, padded with the basic
    # test, are the batch shape the comparison compiled (one batched call; pdm.metrics would run op by op)
    s0, c0 = float(basic.platform.slope), float(basic.contact.rolling_resistance)
    slopes = np.r_[float(row["slope_for_t"]), np.full(7, s0)]
    crr = np.r_[c0, float(row["crr_for_t"]), np.full(6, c0)]
    m = pdm.evaluate(*pdm.batch(basic, {"platform.slope": slopes, "contact.rolling_resistance": crr}), "rolling")
    np.testing.assert_allclose(np.asarray(m.t_quarter)[:2], 3.45, rtol=1e-6)
    # R_max 891.5 mm is beyond what rigid rolling can reach (2 u_s - R ~ 880 mm).
    assert row["R_max_bound"] == pytest.approx(0.87998, abs=1e-4) and math.isnan(row["slope_for_R_max"])


def test_markdown_and_results_dirs_as_sources(tmp_path, capsys):
    out = tmp_path / "results" / "table1_slope-paper"
    run_sweep(SWEEPS / "table1_slope.yaml", out=out, overrides=["model=paper"], progress=False)
    c = compare([tmp_path / "results"], models=("rolling",), fit=False)
    t = c.tables["table1_slope"]
    assert t.sources == ["rolling", "paper model"]  # the paper model's numbers came from the results folder
    text = markdown(c)
    assert "| platform.slope | R_max [mm] ADAMS |" in text and "t_pi/2 [s] ADAMS" in text
    json.dumps(comparison_dict(c), default=str)
    md = tmp_path / "cmp.md"
    assert (
        main(["compare", str(SWEEPS / "table3_small_radius.yaml"), "--models", "rolling", "--no-fit", "--out", str(md)])
        == 0
    )
    assert md.read_text().startswith("## table3_small_radius")
    assert main(["compare", str(tmp_path / "nothing-here")]) == 2
    assert "does not exist" in capsys.readouterr().err


def test_findings_are_typed_and_picked_by_kind(comparison):
    """Issue 20: the comparison's conclusions are Finding records with a FindingKind; the second pass of a table
    re-run at its common slope keeps the first pass's COMMON_SLOPE finding (picked by kind, not by its words)."""
    from pdm.analysis.compare import Finding, FindingKind

    for t in comparison.tables.values():
        assert all(isinstance(f, Finding) and f.kind is FindingKind.CHECK for f in t.checks)
        reproduced = [f for f in t.findings if f.kind is FindingKind.REPRODUCED]
        assert [f.source for f in reproduced] == t.sources  # one per source, in source order
        assert all(f.row in list(t.rows) for f in t.findings if f.kind is FindingKind.UNREPRODUCED_ROW)
    t2 = comparison.tables["table2_material"]
    kinds = [f.kind for f in t2.findings]
    assert kinds[:2] == [FindingKind.COMMON_SLOPE, FindingKind.AT_COMMON_SLOPE]
    assert FindingKind.COMMON_SLOPE not in kinds[2:]
    assert t2.findings[1].source == "rolling [platform.slope=1.8 deg]"
    assert "rolling model reproduces" in t2.findings[1].text
    assert comparison.findings and all(f.kind is FindingKind.SAME_ROWS for f in comparison.findings)
    # the table2 steel row is the table1 1.8 deg row (cross_table names the first table's row)
    assert any(f.row == "1.8 deg" for f in comparison.findings)


def test_display_tables_are_the_long_rows_in_paper_units(comparison):
    """report.compare.wide_table is t.long (SI) in mm / % / s, per source beside the paper's values."""
    t = comparison.tables["table1_slope"]
    wide = wide_table(t)
    long = t.long.set_index(["quantity", "source", "row"])
    for row in t.rows:
        assert wide.loc[row, "R_max [mm] rolling"] == pytest.approx(long.loc[("R_max", "rolling", row), "value"] * 1e3)
        assert wide.loc[row, "d_rel [%] ADAMS"] == pytest.approx(long.loc[("d_rel", "rolling", row), "paper"] * 100)
        rel = long.loc[("t_quarter", "paper model", row), "rel_diff"]
        assert wide.loc[row, "t_pi/2 paper model Δ%"] == pytest.approx(rel * 100)

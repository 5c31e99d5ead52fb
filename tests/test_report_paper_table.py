"""A plain sweep of a paper table: its report draws the paper's ADAMS values beside the model and never an empty
panel (issue 11, item 5)."""

from conftest import CONFIGS

from pdm.cli import main


def test_table1_report_shows_adams_values(tmp_path, capsys):
    out = tmp_path / "t1"
    spec = CONFIGS.parent / "sweeps" / "table1_slope.yaml"
    assert main(["sweep", str(spec), "--out", str(out), "--no-progress"]) == 0
    assert main(["report", str(out)]) == 0
    text = (out / "report.html").read_text()
    assert "orange diamonds: the paper" in text and "ADAMS values" in text
    assert "Comparison with the paper" in text and "Paper comparison unavailable" not in text
    assert "elasticity" not in text.split("<h2>Figures</h2>", 1)[1].split("<h2>", 1)[0]  # no empty panels
    assert (out / "report_1d_platform_slope.png").is_file()

"""The README's numbers come from a command: its basic-test table is what ``pdm-sim compare --readme-table`` prints
(paper model, rolling model and twin evaluated on configs/paper_basic.yaml; ADAMS from the paper's Table 1)."""

import re
from pathlib import Path

import pytest

from pdm.cli import main

ROOT = Path(__file__).resolve().parents[1]


def _readme_table() -> str:
    text = (ROOT / "README.md").read_text()
    m = re.search(r"^\| \| paper model \|.*?\n(?=\n)", text, flags=re.S | re.M)
    assert m, "the README has no basic-test table"
    return m.group(0)


@pytest.mark.slow  # the twin's 6 s run and three models' compilation: ~20 s of CPU, more on a loaded machine
def test_readme_basic_test_table_is_what_the_command_prints(capsys):
    assert main(["compare", "--readme-table"]) == 0
    printed = capsys.readouterr().out
    assert printed == _readme_table()
    # the numbers themselves, against what the models are known to give (docs/models.md, issue 22)
    assert "| R (eq. 7) | 852.0 mm | 852.0 mm | 852.0 mm | 852 mm |" in printed
    assert re.search(r"\| μ required \| 0\.016 \(eq\. 49\) \| 0\.110 \| 0\.1\d\d \(used, not least\) \| — \|", printed)


def test_readme_table_refuses_paths(capsys):
    assert main(["compare", "--readme-table", "results/x"]) == 2
    assert "--readme-table" in capsys.readouterr().err

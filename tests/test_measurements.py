"""Data formats: tracked trajectory CSV and summary CSV readers, units, and one-line errors for bad files."""

import math

import numpy as np
import pytest
from conftest import CONFIGS

import pdm
from pdm.io.measurements import read_data, read_summary, read_trajectory, sniff_kind


def _write(tmp_path, name, text):
    f = tmp_path / name
    f.write_text(text)
    return f


GOOD = "t [s],x [mm],y [mm],heading [deg]\n" + "\n".join(
    f"{i / 30:.5f},{-i * 0.1:.3f},{i * 2.0:.3f},{i:.1f}" for i in range(8)
)


def test_tracked_csv_reads_to_si(tmp_path):
    run = read_trajectory(_write(tmp_path, "run.csv", GOOD))
    assert run.n == 8
    assert run.t[1] == pytest.approx(1 / 30, abs=1e-5)
    assert run.xy[7] == pytest.approx([-0.0007, 0.014])
    assert run.heading[3] == pytest.approx(math.radians(3.0))
    assert np.all(run.weight == 1)


def test_tracked_csv_other_units_defaults_and_extra_columns(tmp_path):
    text = "# a comment\nframe,time (ms),x (in),y,heading [rad],weight\n"
    text += "\n".join(f"{i},{i * 10},{i * 0.1},{i},{0.01 * i},1" for i in range(6))
    run = read_trajectory(_write(tmp_path, "r.csv", text))
    assert run.t[2] == pytest.approx(0.02)  # ms
    assert run.xy[2, 0] == pytest.approx(0.2 * 0.0254)  # inches
    assert run.xy[2, 1] == pytest.approx(0.002)  # no unit: mm
    assert run.heading[2] == pytest.approx(0.02)


def test_cli_trajectory_output_is_a_valid_input(tmp_path, basic):
    from pdm.io.outputs import trajectory_csv

    p = pdm.replace(basic, {"simulation.duration": 1.0, "simulation.n_frames": 51})
    f = tmp_path / "traj.csv"
    f.write_text(trajectory_csv(pdm.simulate(p, "rolling")))
    run = read_trajectory(f)
    assert run.n == 51 and run.heading is not None
    assert sniff_kind(f) == "trajectory"


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("t [s],x [mm]\n0,0\n1,1\n2,2\n3,3\n4,4\n", "missing column 'y' (need t, x, y; found: t [s], x [mm])"),
        ("t [s],x [mm],y [mm]\n0,0,0\n0.1,0,0\n0.1,0,0\n0.3,0,0\n0.4,0,0\n", "time must increase strictly"),
        ("t [s],x [mm],y [mm]\n0,0,0\n0.1,nan,0\n0.2,0,0\n0.3,0,0\n0.4,0,0\n", "must be a finite number"),
        ("t [s],x [mm],y [mm]\n0,0,0\n0.1,abc,0\n0.2,0,0\n0.3,0,0\n0.4,0,0\n", "column 'x [mm]' must be a number"),
        ("t [s],x [mm],y [mm]\n0,0,0\n0.1,0,0\n", "too few points: a tracked run needs at least 5 frames"),
        ("t [s],x [kg],y [mm]\n0,0,0\n0.1,0,0\n0.2,0,0\n0.3,0,0\n0.4,0,0\n", "has the wrong dimension"),
        ("t [mm],x [mm],y [mm]\n0,0,0\n0.1,0,0\n0.2,0,0\n0.3,0,0\n0.4,0,0\n", "has the wrong dimension"),
        ("t [s],x [mm],y [mm],heading [mm]\n0,0,0,0\n1,0,0,0\n2,0,0,0\n3,0,0,0\n4,0,0,0\n", "must be an angle"),
        ("t [s],x [furlongz],y [mm]\n0,0,0\n1,0,0\n2,0,0\n3,0,0\n4,0,0\n", "is not a quantity pint can parse"),
        ("t [s],x [mm],y [mm]\n0,0,0\n1,0\n", "has 2 cells, the header has 3"),
        ("", "is empty"),
    ],
)
def test_bad_tracked_files_give_one_line_errors(tmp_path, text, message):
    f = _write(tmp_path, "bad.csv", text)
    with pytest.raises(pdm.ConfigError) as e:
        read_trajectory(f)
    assert message in str(e.value)
    assert "\n" not in str(e.value)


def test_bad_row_is_named_by_line(tmp_path):
    f = _write(tmp_path, "bad.csv", "t [s],x [mm],y [mm]\n0,0,0\n0.1,0,0\n0.2,inf,0\n0.3,0,0\n0.4,0,0\n")
    with pytest.raises(pdm.ConfigError, match=r"^bad.csv line 4: 'inf': column 'x \[mm\]' must be a finite number"):
        read_trajectory(f)


def test_missing_file():
    with pytest.raises(pdm.ConfigError, match="file does not exist"):
        read_data("/nonexistent/run.csv")


def test_summary_table1_reads_to_si():
    tab = read_summary(CONFIGS / "data" / "paper_table1_adams.csv")
    assert tab.n == 5 and tab.labels[0] == "adams_0.9deg"
    assert tab.settings["platform.slope"] == pytest.approx(np.radians([0.9, 1.8, 2.7, 3.6, 4.5]))
    assert tab.measured["t_quarter"] == pytest.approx([5.8, 4.1, 3.45, 2.932, 2.62])
    assert tab.measured["R_max"][0] == pytest.approx(0.875254)
    assert tab.measured["d_rel"][0] == pytest.approx(0.02729)  # [%]
    assert sniff_kind(CONFIGS / "data" / "paper_table1_adams.csv") == "summary"


def test_summary_cells_with_units_materials_blanks_and_sigma(tmp_path):
    text = (
        "run,platform.slope,object.material,object.r_small [mm],t_quarter [s],sigma_t_quarter [ms],R_max [mm]\n"
        "a,1.8 deg,brass,30,4.08,20,\n"
        "b,2.7 deg,,,3.4,,880\n"
    )
    tab = read_summary(_write(tmp_path, "s.csv", text))
    assert tab.settings["platform.slope"] == pytest.approx(np.radians([1.8, 2.7]))
    assert tab.settings["object.density"][0] == pytest.approx(8601.6) and np.isnan(tab.settings["object.density"][1])
    assert tab.settings["contact.mu_static"][0] == pytest.approx(0.35)
    assert np.isnan(tab.settings["object.r_small"][1])
    assert tab.sigma["t_quarter"][0] == pytest.approx(0.02) and np.isnan(tab.sigma["t_quarter"][1])
    assert np.isnan(tab.measured["R_max"][0]) and tab.measured["R_max"][1] == pytest.approx(0.88)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (
            "platform.slop [deg],t_quarter [s]\n1,2\n",
            "is not a parameter or a measured metric (did you mean 'platform.slope'?)",
        ),
        ("platform.slope [deg],R_max [s]\n1,2\n", "has the wrong dimension"),
        ("platform.slope [deg]\n1\n", "has no measured metric column"),
        ("platform.slope,t_quarter [s]\n1.8,2\n", "needs an angle unit"),
        ("platform.slope [deg],t_quarter [s]\n1.8,nan\n", "must be a finite number"),
        ("twin.backend,t_quarter [s]\nmjx,2\n", "is a static setting"),
        ("platform.slope [deg],t_quarter [s]\n1.8,\n", "has no measured values"),
        ("platform.slope [deg],t_quarter [s]\n", "too few rows"),
    ],
)
def test_bad_summary_files_give_one_line_errors(tmp_path, text, message):
    f = _write(tmp_path, "bad.csv", text)
    with pytest.raises(pdm.ConfigError) as e:
        read_summary(f)
    assert message in str(e.value)
    assert "\n" not in str(e.value)


def test_example_files_are_valid():
    for name in ("tracked_basic.csv", "tracked_short_twin.csv"):
        run = read_trajectory(CONFIGS / "data" / name)
        assert run.n > 40

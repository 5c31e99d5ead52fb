"""Configs, units, parameter rules and the dotted-path helpers."""

import math
from pathlib import Path

import numpy as np
import pytest
from conftest import CONFIGS

import pdm


def test_basic_config_resolves_to_si(basic):
    inp = pdm.resolved_inputs(basic)
    assert inp["object.r_small"] == pytest.approx(0.030)
    assert inp["object.r_big"] == pytest.approx(0.0375)
    assert inp["object.wheel_width"] == pytest.approx(0.028)
    assert inp["object.axle_length"] == pytest.approx(0.213)
    assert inp["object.axle_radius"] == pytest.approx(0.0015)
    assert inp["object.density"] == pytest.approx(7975.0)
    assert inp["platform.slope"] == pytest.approx(math.radians(2.7))
    assert inp["contact.mu_static"] == 0.6 and inp["contact.mu_dynamic"] == 0.4
    assert inp["simulation.duration"] == 6.0


def test_overrides_with_units():
    p = pdm.load_config(CONFIGS / "paper_basic.yaml", ["platform.slope=1.8 deg", "object.r_small=0.028136 m"])
    assert float(p.platform.slope) == pytest.approx(math.radians(1.8))
    assert float(p.object.r_small) == pytest.approx(0.028136)
    p = pdm.load_config(CONFIGS / "paper_basic.yaml", {"contact.mu_static": 0.35, "contact.mu_dynamic": 0.2})
    assert float(p.contact.mu_static) == 0.35


def test_material_supplies_density_and_friction(tmp_path):
    cfg = tmp_path / "brass.yaml"
    cfg.write_text("object:\n  material: brass\nplatform:\n  slope: 1.8 deg\n")
    p = pdm.load_config(cfg)
    assert float(p.object.density) == pytest.approx(8601.6)
    assert float(p.contact.mu_static) == 0.35 and float(p.contact.mu_dynamic) == 0.2
    # an explicit density wins over the material's
    p = pdm.load_config(cfg, ["object.density=8000 kg/m^3"])
    assert float(p.object.density) == 8000.0


def test_materials_match_table2_masses():
    """Table 2's masses M' follow from the shipped densities for the basic geometry (to the table's 3 digits)."""
    import yaml

    mats = yaml.safe_load((CONFIGS / "materials.yaml").read_text())
    for name, mass in {"steel": 1.618, "wood": 0.089, "brass": 1.745, "copper": 1.818}.items():
        p = pdm.load_config(None, {"object.material": name})
        m = float(pdm.paper_geometry(p.object).M)
        assert m == pytest.approx(mass, abs=6e-4), name
        assert name in mats


def test_packaged_materials_are_the_configs_copy():
    packaged = Path(pdm.__file__).parent / "data" / "materials.yaml"
    assert packaged.read_text() == (CONFIGS / "materials.yaml").read_text()


BAD = [
    (["object.r_smal=3 mm"], "object.r_smal: '3 mm': is not a known parameter (did you mean 'object.r_small'?)"),
    (["object.r_big=25 mm"], "object.r_big: '25 mm': must be larger than object.r_small (0.03 m)"),
    (["object.r_big=30 mm"], "object.r_big: '30 mm': must be larger than object.r_small (0.03 m)"),
    (["object.wheel_width=0 mm"], "object.wheel_width: '0 mm': must be positive"),
    (["object.axle_length=-2 mm"], "object.axle_length: '-2 mm': must be positive"),
    (["platform.slope=90 deg"], "platform.slope: '90 deg': must be in (0, 90) deg"),
    (["platform.slope=0 deg"], "platform.slope: '0 deg': must be in (0, 90) deg"),
    (["platform.slope=2.7"], "platform.slope: 2.7: needs a unit string like '2.7 deg' (SI is not assumed)"),
    (["contact.mu_static=-0.1"], "contact.mu_static: -0.1: must be >= 0"),
    (
        ["object.r_small=30 zorks"],
        "object.r_small: '30 zorks': is not a quantity pint can parse (expected e.g. '30 mm')",
    ),
    (
        ["object.r_small=30 kg"],
        "object.r_small: '30 kg': has the wrong dimension [mass]: expected [length] (e.g. '30 mm')",
    ),
    (["platform.slope=3 mm"], "platform.slope: '3 mm': must be an angle (e.g. '2.7 deg'), got [length]"),
    (["object.material=gold"], "object.material: 'gold': is not in materials.yaml (known: brass, copper, steel, wood)"),
    (["twin.backend=gpu"], "twin.backend: 'gpu': must be one of mjx, mujoco"),
    (["simulation.n_frames=2.5"], "simulation.n_frames: 2.5: must be an integer"),
]


@pytest.mark.parametrize("override,message", BAD)
def test_bad_config_exact_message(override, message):
    with pytest.raises(pdm.ConfigError) as e:
        pdm.load_config(CONFIGS / "paper_basic.yaml", override)
    assert str(e.value) == message
    assert "\n" not in str(e.value)


def test_bad_section_and_yaml(tmp_path):
    f = tmp_path / "c.yaml"
    f.write_text("objekt:\n  r_small: 30 mm\n")
    with pytest.raises(pdm.ConfigError, match=r"objekt: .*is not a config section \(did you mean 'object'\?\)"):
        pdm.load_config(f)
    f.write_text("object: [1, 2\n")
    with pytest.raises(pdm.ConfigError, match="is not valid YAML"):
        pdm.load_config(f)
    with pytest.raises(pdm.ConfigError, match="file does not exist"):
        pdm.load_config(tmp_path / "missing.yaml")


def test_replace_and_batch(basic):
    p = pdm.replace(basic, {"platform.slope": 0.05})
    assert float(p.platform.slope) == 0.05 and float(basic.platform.slope) != 0.05
    b, axes = pdm.batch(basic, {"platform.slope": np.linspace(0.01, 0.05, 4), "object.r_small": np.full(4, 0.029)})
    assert axes.platform.slope == 0 and axes.object.r_small == 0 and axes.object.r_big is None
    assert b.platform.slope.shape == (4,)
    with pytest.raises(ValueError, match="one common length"):
        pdm.batch(basic, {"platform.slope": [0.01, 0.02], "object.r_small": [0.03]})


def test_replace_reads_unit_strings_or_refuses_them(basic):
    """A string for a numeric leaf is a quantity (the Python API reads what a person types as the CLI does)."""
    p = pdm.replace(basic, {"simulation.duration": "0.8 s", "platform.slope": "3 deg"})
    assert p.simulation.duration == pytest.approx(0.8) and p.platform.slope == pytest.approx(math.radians(3))
    for path, text in (("platform.slope", "2.7"), ("object.r_small", "30"), ("simulation.duration", "fast")):
        with pytest.raises(pdm.ConfigError, match=path):
            pdm.replace(basic, {path: text})
    assert pdm.replace(basic, {"twin.integrator": "rk4"}).twin.integrator == "rk4"  # a text option stays text
    assert pdm.replace(basic, {"simulation.n_frames": "201"}).simulation.n_frames == 201
    with pytest.raises(pdm.ConfigError, match="whole number"):
        pdm.replace(basic, {"simulation.n_frames": "2e2"})


def test_unknown_path_in_replace(basic):
    with pytest.raises(pdm.ConfigError, match=r"did you mean 'platform\.slope'"):
        pdm.replace(basic, {"platform.slop": 0.1})


def test_material_on_the_command_line_replaces_the_files_density():
    p = pdm.load_config(CONFIGS / "paper_basic.yaml", ["object.material=wood"])
    assert float(p.object.density) == pytest.approx(438.7) and float(p.contact.mu_static) == 0.6
    p = pdm.load_config(CONFIGS / "paper_basic.yaml", ["object.material=brass", "contact.mu_static=0.5"])
    assert float(p.object.density) == pytest.approx(8601.6) and float(p.contact.mu_static) == 0.5

"""The wheel ships every package of the source tree: pyproject.toml lists them by hand (the examples need
package-dir entries), so a new subpackage must be added there -- this test says which one is missing."""

import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_every_source_package_is_in_the_wheel():
    listed = set(tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    found = {".".join(p.parent.relative_to(ROOT).parts) for p in (ROOT / "pdm").rglob("__init__.py")}
    assert found - listed == set(), f"add to [tool.setuptools] packages in pyproject.toml: {sorted(found - listed)}"


def test_the_installed_ml_dtypes_imports_fast():
    """Why pyproject.toml bounds ml_dtypes (a dependency of JAX, not of pdm's code): 0.7.0 took 0.7-0.95 s to
    import on this project's 2-core machine, 0.5.4 / 0.6.0 0.07 s. The bound is checked here by what it is for:
    the import, in a fresh process, well under the 0.7 s of the slow release (best of three)."""
    import subprocess
    import sys

    code = "import time; t = time.perf_counter(); import ml_dtypes; print(time.perf_counter() - t)"
    best = min(
        float(subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout)
        for _ in range(3)
    )
    assert best < 0.35, f"import ml_dtypes took {best:.2f} s: the slow release is installed (see pyproject.toml)"

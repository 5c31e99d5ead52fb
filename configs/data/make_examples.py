"""Write the example data files of ``configs/data/`` (run from anywhere: ``python configs/data/make_examples.py``).

* ``tracked_basic.csv`` -- a synthetic camera track of the paper's basic test (configs/paper_basic.yaml) at a
  "true" slope of 2.7 deg and small-wheel radius 30 mm: the small wheel's centre every 1/30 s for 3.3 s (up to
  a heading of about 85 deg), released 21 ms after the camera's t = 0, with Gaussian noise of 0.5 mm on x and y and
  0.5 deg on the heading (seed 6). Made by the MuJoCo twin (native backend, default settings) when ``pdm._twin``
  imports, otherwise by the rolling model; the file's header says which.
* ``tracked_short_twin.csv`` -- a short (0.8 s, 60 fps) track made by the twin with ``twin.cone: pyramidal`` and
  0.2 mm noise, for fitting with the twin itself (``configs/fit_tracked_twin.yaml``; MJX's forward-mode derivatives
  are finite with the pyramidal cone).
* ``tracked_twin_4s.csv`` -- a 4 s track at 30 fps made by the twin (``twin.cone: pyramidal``, slope 2.7 deg,
  default contact: solref 4 ms), released 15 ms after t = 0, 0.5 mm / 0.5 deg noise (seed 8), for the twin fit of
  ``configs/fit_tracked_twin_4s.yaml`` (slope and contact time constant free).
* ``paper_table1_adams.csv`` -- the paper's Table 1 (MSC.ADAMS, five slopes), transcribed, not generated.

The "truth" of each synthetic file is printed in its ``#`` header, so a fit can be checked against it.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]

TABLE1 = """\
# The paper's Table 1 (Bajelan & Akbarimajd, Sec. 5.2): MSC.ADAMS runs of the basic test (configs/paper_basic.yaml)
# at five slopes. Transcribed, not generated (configs/data/make_examples.py writes the same file).
# R_max is the largest distance of the small wheel centre from P over the 6 s run; t_quarter is t_{pi/2}.
run,platform.slope [deg],t_quarter [s],R_max [mm],d_max [mm],d_rel [%]
adams_0.9deg,0.9,5.8,875.254,23.254,2.729
adams_1.8deg,1.8,4.1,881.461,29.461,3.457
adams_2.7deg,2.7,3.45,891.5,39.5,4.636
adams_3.6deg,3.6,2.932,892.332,40.332,4.733
adams_4.5deg,4.5,2.62,896.907,44.907,5.27
"""


def _simulate(p, prefer_twin: bool = True):
    """(source, Trajectory) of one run: the twin when importable (native backend), else the rolling model."""
    import pdm

    if prefer_twin:
        try:
            from pdm import _twin
        except ImportError:
            pass
        else:
            return "twin (MuJoCo, native backend)", _twin.simulate_one(pdm.replace(p, {"twin.backend": "mujoco"}))
    return "rolling model", pdm.simulate(p, "rolling")


def tracked_csv(p, t, tau, sigma_xy, sigma_heading, seed, with_heading=True, prefer_twin=True):
    """CSV text of a synthetic track: model run of ``p``, sampled at camera times ``t`` [s] with the release at
    t = ``tau`` [s], noise ``sigma_xy`` [m] and ``sigma_heading`` [rad]."""
    import numpy as np

    source, tr = _simulate(p, prefer_twin)
    tt = np.asarray(tr.t)
    tm = np.clip(t - tau, 0.0, None)
    xy = np.stack([np.interp(tm, tt, np.asarray(tr.small_center)[:, i]) for i in range(2)], -1)
    heading = np.interp(tm, tt, np.asarray(tr.theta))
    rng = np.random.default_rng(seed)
    xy = xy + rng.normal(0.0, sigma_xy, xy.shape)
    heading = heading + rng.normal(0.0, sigma_heading, heading.shape)
    lines = [
        f"# synthetic track made by the {source} (configs/data/make_examples.py, seed {seed})",
        f"# truth: platform.slope {math.degrees(float(p.platform.slope)):.6g} deg, object.r_small "
        f"{float(p.object.r_small) * 1e3:.6g} mm, release at t = {tau * 1e3:.4g} ms (time offset), other "
        "parameters as configs/paper_basic.yaml",
        f"# noise: {sigma_xy * 1e3:g} mm on x and y"
        + (f", {math.degrees(sigma_heading):g} deg on the heading" if with_heading else ""),
        "t [s],x [mm],y [mm]" + (",heading [deg]" if with_heading else ""),
    ]
    for i in range(len(t)):
        row = f"{t[i]:.5f},{xy[i, 0] * 1e3:.4f},{xy[i, 1] * 1e3:.4f}"
        if with_heading:
            row += f",{math.degrees(heading[i]):.4f}"
        lines.append(row)
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    sys.path.insert(0, str(ROOT))
    import jax

    jax.config.update("jax_enable_x64", True)
    import numpy as np

    import pdm

    base = pdm.load_config(ROOT / "configs" / "paper_basic.yaml")
    truth = pdm.replace(
        base,
        {
            "platform.slope": math.radians(2.7),
            "object.r_small": 0.030,
            "simulation.duration": 3.5,
            "simulation.n_frames": 701,
        },
    )
    t = np.arange(0.0, 3.3 + 1e-9, 1 / 30)
    (HERE / "tracked_basic.csv").write_text(tracked_csv(truth, t, 0.021, 0.5e-3, math.radians(0.5), seed=6))
    short = pdm.replace(base, {"twin.cone": "pyramidal", "simulation.duration": 1.0, "simulation.n_frames": 201})
    t = np.arange(0.0, 0.8 + 1e-9, 1 / 60)
    (HERE / "tracked_short_twin.csv").write_text(tracked_csv(short, t, 0.0, 0.2e-3, 0.0, seed=7, with_heading=False))
    long = pdm.replace(
        base,
        {
            "platform.slope": math.radians(2.7),
            "twin.cone": "pyramidal",
            "simulation.duration": 4.2,
            "simulation.n_frames": 2101,
        },
    )
    t = np.arange(0.0, 4.0 + 1e-9, 1 / 30)
    (HERE / "tracked_twin_4s.csv").write_text(tracked_csv(long, t, 0.015, 0.5e-3, math.radians(0.5), seed=8))
    (HERE / "paper_table1_adams.csv").write_text(TABLE1)
    for name in ("tracked_basic.csv", "tracked_short_twin.csv", "tracked_twin_4s.csv", "paper_table1_adams.csv"):
        print(f"wrote {HERE / name}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

# The paper's basic object (Sec. 5.1) as a workshop would make it: wheels turned to ISO 286 IT7 (21 um at 30 mm),
# a hand-levelled platform (+/- 0.1 deg) and a hand-set axle length (+/- 0.5 mm). What band do R_max and d_rel fall
# in, how many objects meet the corridor, and which tolerance matters (docs/tolerances.md)?
#   pdm-sim tolerance sweeps/tolerance_basic.yaml --out results/tol && pdm-sim report results/tol
name: tolerance_basic
description: "Basic object (30 / 37.5 mm wheels, L0 213 mm, 2.7 deg) under workshop tolerances"
base: ../configs/paper_basic.yaml
model: rolling
tolerances:
  object.r_small: +/- 0.021 mm          # ISO 286 IT7 at 30 mm
  object.r_big: +/- 0.021 mm
  object.axle_length: +/- 0.5 mm        # set by hand
  platform.slope: +/- 0.1 deg           # levelled by hand
requirements:
  R_max: 880 mm +/- 5 mm
  slip_margin: "> 0.1"
  t_quarter: "< 3.4 s"
n_samples: 131072
seed: 19

# The paper's basic object (Sec. 5.1) as a workshop makes it: wheel radii turned to ISO 286 IT7 (a 21 um zone,
# +/- 10.5 um), a hand-levelled platform (+/- 0.1 deg) and a hand-set axle length (+/- 0.5 mm). What band do R_max
# and d_rel fall in, how many objects meet the corridor, and which tolerance matters? (docs/tolerances.md)
#   pdm-sim tolerance sweeps/tolerance_basic.yaml --out results/tol && pdm-sim report results/tol
# IT9 wheels (a 52 um zone): add --tolerance object.r_small="+/- 0.026 mm" --tolerance object.r_big="+/- 0.026 mm"
name: tolerance_basic
description: "Basic object (30 / 37.5 mm wheels, L0 213 mm, 2.7 deg) under workshop tolerances (IT7 wheels)"
base: ../configs/paper_basic.yaml
model: rolling
tolerances:
  object.r_small: +/- 0.0105 mm         # ISO 286 IT7 (21 um zone), centred
  object.r_big: +/- 0.0105 mm
  object.axle_length: +/- 0.5 mm        # set by hand
  platform.slope: +/- 0.1 deg           # levelled by hand
requirements:
  R_max: 880 mm +/- 3 mm                # the corridor about the nominal object's R_max (879.9 mm)
  slip_margin: "> 0.1"
  t_quarter: "< 3.4 s"
n_samples: 131072                       # >= 10^5 scrambled Sobol' samples
seed: 19

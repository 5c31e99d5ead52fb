# Inverse design: a quarter turn in 3 s on a path of radius 900 mm at once (two targets, two free parameters:
# R depends on the radii only, the timing on the slope too), with the friction safety factor 1.5.
#   pdm-sim design configs/design_timing.yaml --out out/design_timing
base: paper_basic.yaml
model: rolling
free:
  object.r_small: {bounds: [25 mm, 36 mm]}
  platform.slope: {bounds: [0.5 deg, 10 deg]}
targets:
  - {name: t_quarter, value: 3.0 s}
  - {name: R, value: 900 mm}
constraints:
  safety: 1.5

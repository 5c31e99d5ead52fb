# Robust design under fabrication tolerances (issue 19): a path with R_max = 1000 mm +/- 10 mm that the workshop's
# objects (radii +/- 0.05 mm, axle length +/- 0.5 mm, platform +/- 0.1 deg) stay inside.
# First the nominal design (the compact object: axle 100 mm, big wheel 37.5 mm, the small wheel's radius chosen so
# that R_max = 1000 mm exactly), then the robust stage: the smoothed Monte Carlo yield (common random numbers)
# climbed by gradients over both radii and the axle length, and both designs checked on 131,072 fresh samples.
#   pdm-sim design configs/design_robust.yaml --out out/design_robust
base: paper_basic.yaml
model: rolling
set:
  object.axle_length: 100 mm
free:
  object.r_small: {bounds: [25 mm, 37 mm]}
targets:
  - {name: R_max, value: 1000 mm}
constraints:
  safety: 1.5
twin_check: false
robust:
  objective: yield               # or p95: minimise the p95 of |R_max - 1000 mm| instead
  tolerances:
    object.r_small: +/- 0.05 mm
    object.r_big: +/- 0.05 mm
    object.axle_length: +/- 0.5 mm
    platform.slope: +/- 0.1 deg
  requirements:
    R_max: 1000 mm +/- 10 mm
    slip_margin: "> 0.1"
  free:                          # what the robust stage may move
    object.r_small: [25 mm, 36 mm]
    object.r_big: [36 mm, 50 mm]
    object.axle_length: [100 mm, 600 mm]
  n_gradient: 1024               # common random numbers for the gradient (seed + 1)
  n_check: 131072                # the independent check (seed + 1000)
  seed: 7

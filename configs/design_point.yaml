# Inverse design: the small wheel's centre must pass (-100 mm, 500 mm) two seconds after the release, with the
# friction the steel object has (mu_static 0.6) and a safety factor 1.5, and a mass of at most 2 kg.
#   pdm-sim design configs/design_point.yaml --out out/design_point
base: paper_basic.yaml
model: rolling
free:
  object.r_small: {bounds: [25 mm, 36 mm]}
  platform.slope: {bounds: [0.5 deg, 10 deg]}
targets:
  - {name: point, time: 2 s, x: -100 mm, y: 500 mm}
constraints:
  mu_static: 0.6
  safety: 1.5
  mass: [null, 2 kg]
tolerance: 0.1%

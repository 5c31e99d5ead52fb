# Inverse design: a path radius R of 1 m (eq. 7) by choosing the small wheel's radius, keeping the rest of the
# basic test. The slope is free too (within bounds) but R does not depend on it: the design stays near the start.
#   pdm-sim design configs/design_radius.yaml --out out/design_radius
base: paper_basic.yaml
model: rolling
free:
  object.r_small: {bounds: [25 mm, 36 mm]}
  platform.slope: {bounds: [0.5 deg, 10 deg]}
targets:
  - {name: R, value: 1000 mm}
constraints:
  safety: 1.5                      # mu_required_max <= contact.mu_static / 1.5

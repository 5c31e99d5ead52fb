# The contact twin with local sensitivity: every combination's metrics from native MuJoCo and their derivatives by
# MJX forward mode at the same settings (the batch engine differentiates the twin on MJX whatever twin.backend
# says). Small on purpose: it runs in CI against central differences of `pdm-sim run --model twin`.
#   pdm-sim sweep sweeps/twin_sensitivity.yaml --out results/twin_sensitivity
name: twin_sensitivity
description: "Contact twin: metrics and their forward-mode derivatives w.r.t. slope and small-wheel radius"
base: ../configs/paper_basic.yaml
model: twin
method: grid
parameters:
  platform.slope: {values: [3.5 deg, 4.5 deg]}
  object.r_small: {values: [29 mm, 31 mm]}
  simulation.duration: {value: 3 s}
  simulation.n_frames: {value: 301}
outputs: [R, R_max, d_max, t_quarter, a0, mu_required_max, slip_margin, slips, window_limited]
sensitivity:
  local: true
  outputs: [t_quarter, a0, R_max]

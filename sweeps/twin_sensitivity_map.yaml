# Issue 13's twin sensitivity map: a 20 x 20 grid of slope x small-wheel radius over 6 s, the twin's metrics
# (native MuJoCo) and the local derivatives of t_quarter, R_max and a0 (central differences of native runs at a
# 1 % step, twin.derivatives: central; checked against MJX's forward mode in tests/test_twin_sensitivity.py).
#   pdm-sim sensitivity sweeps/twin_sensitivity_map.yaml --out results/twin_sensitivity_map
#   pdm-sim report results/twin_sensitivity_map
# Time on the 2-core development machine: see benchmarks/records/twin.md ("twin sensitivity map").
name: twin_sensitivity_map
description: "Contact twin: 20 x 20 sensitivity map of slope x small-wheel radius (local derivatives)"
base: ../configs/paper_basic.yaml
model: twin
method: grid
parameters:
  platform.slope: {min: 1 deg, max: 5 deg, num: 20}
  object.r_small: {min: 27 mm, max: 33 mm, num: 20}
  simulation.duration: {value: 6 s}
  twin.derivatives: {value: central}   # native MuJoCo, central differences at 1 %: ~5x faster than MJX on 2 cores
outputs: [R, R_max, d_max, d_rel, t_quarter, a0, mu_required_max, slip_margin, slips, d_max_half_turn, window_limited]
sensitivity:
  local: true
  outputs: [t_quarter, R_max, a0]

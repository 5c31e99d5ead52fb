# The main job (README): a sensitivity map of the paper's object over slope x small-wheel radius.
# A 60 x 60 grid with the exact rolling model; at every combination the exact derivatives of every output w.r.t.
# both swept parameters (forward-mode AD), plus Sobol indices over the same ranges (SALib), and the report:
#   pdm-sim sensitivity sweeps/sensitivity_map.yaml --out results/sensitivity_map
#   pdm-sim report results/sensitivity_map
name: sensitivity_map
description: "Which parameters drive t_quarter, R_max and the slip margin: slope x small-wheel radius, rolling model"
base: ../configs/paper_basic.yaml
model: rolling
method: grid
parameters:
  platform.slope: {min: 0.5 deg, max: 12 deg, num: 60}
  object.r_small: {min: 24 mm, max: 35 mm, num: 60}
  contact.mu_static: {value: 0.2}      # a rubber-on-wood-like margin, so that the no-slip boundary shows
  contact.mu_dynamic: {value: 0.15}    # kinetic <= static (a validity rule; no model here uses it)
outputs: [R, R_max, d_max, d_rel, t_quarter, a0, mu_required_max, slip_margin, slips, d_max_half_turn, window_limited]
sensitivity:
  local: true
  global: sobol
  n_base: 4096

# Issue 22's coarse check of the report's overlays: a 5 x 5 grid of axle length x static friction, rolling model.
# On a coarse grid the slip region must be hatched cell by cell (every slipping cell, none that rolls) and the
# no-slip line must bound the hatching.
#   pdm-sim sensitivity sweeps/axle_mu_grid.yaml --out results/axle_mu_grid
#   pdm-sim report results/axle_mu_grid
name: axle_mu_grid
description: "Slip region on a coarse grid: axle length x static friction (5 x 5), rolling model"
base: ../configs/paper_basic.yaml
model: rolling
method: grid
parameters:
  object.axle_length: {min: 150 mm, max: 300 mm, num: 5}
  contact.mu_static: {min: 0.08, max: 0.16, num: 5}
  contact.mu_dynamic: {value: 0.05}    # kinetic <= static (a validity rule; the rolling model does not use it)
outputs: [R, R_max, d_max, d_rel, t_quarter, a0, mu_required_max, slip_margin, slips, d_max_half_turn, window_limited]
sensitivity:
  local: true

# The contact twin (MuJoCo) over 1,024 objects around the paper's basic test: a Latin hypercube over slope,
# small-wheel radius, wheel width and static friction (the low-friction corner slips). Chunks of twin.chunk_size.
#   pdm-sim sweep sweeps/twin_design.yaml
#   pdm-sim sweep sweeps/twin_design.yaml --set twin.backend=mjx
name: twin_design
description: "Contact twin over 1,024 Latin-hypercube objects around the basic test"
base: ../configs/paper_basic.yaml
model: twin
method: lhs
n_samples: 1024
seed: 7
parameters:
  platform.slope: {min: 1 deg, max: 5 deg}
  object.r_small: {min: 27 mm, max: 32 mm}
  object.wheel_width: {min: 20 mm, max: 35 mm}
  contact.mu_static: {min: 0.02, max: 0.8}
  contact.mu_dynamic: {value: 0.02}    # kinetic <= static over the whole range (a validity rule)
  simulation.duration: {value: 6 s}
outputs: [R, R_max, d_max, d_rel, t_quarter, a0, mu_required_max, slip_margin, slips, d_max_half_turn, window_limited]

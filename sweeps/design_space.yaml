# A design-space sweep of the rigid rolling model: 131,072 objects (a scrambled Sobol' design, 2^17 points) over
# slope, both radii, axle length, wheel width, static friction and rolling resistance. Some combinations do not
# start rolling (rolling resistance holds them) or need more friction than mu_static: they are rows with status
# invalid / slips and a reason, not errors.
#   pdm-sim sweep sweeps/design_space.yaml                      # ~1-2 min on 2 cores incl. compile
#   pdm-sim sweep sweeps/design_space.yaml --scheduler local:2  # the same on two Dask worker processes
name: design_space
description: "Rolling model over the object's design space (131,072 Sobol' points)"
base: ../configs/paper_basic.yaml
model: rolling
method: sobol
n_samples: 131072
seed: 2024
chunk_size: 16384
parameters:
  platform.slope: {min: 0.5 deg, max: 6 deg}
  object.r_small: {min: 20 mm, max: 35 mm}
  object.r_big: {min: 36 mm, max: 50 mm}
  object.axle_length: {min: 100 mm, max: 300 mm}
  object.wheel_width: {min: 10 mm, max: 40 mm}
  contact.mu_static: {min: 0.05, max: 0.8}
  contact.mu_dynamic: {value: 0.05}    # kinetic <= static over the whole range (a validity rule)
  contact.rolling_resistance: {min: 1e-5, max: 3e-2, distribution: log_uniform_values}
outputs: [R, R_max, d_max, d_rel, t_quarter, a0, mu_required_max, slip_margin, slips, d_max_half_turn, window_limited]

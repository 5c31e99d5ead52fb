# The two-axle vehicle of configs/vehicle_two_axles.yaml (a chassis on two copies of the paper's object, a 1 kg
# box) on the slopes of the paper's Table 1, by the rolling model:
#   pdm-sim sweep sweeps/vehicle_slope.yaml
name: vehicle_slope
description: "A two-axle vehicle with a 1 kg payload on the slopes of Table 1 (rolling model)"
base: ../configs/vehicle_two_axles.yaml
model: rolling
method: grid
parameters:
  platform.slope:
    values: [0.9 deg, 1.8 deg, 2.7 deg, 3.6 deg, 4.5 deg]
outputs: [R, R_max, d_max, t_quarter, a0, mu_required_max, slip_margin, slips, d_max_half_turn, window_limited]

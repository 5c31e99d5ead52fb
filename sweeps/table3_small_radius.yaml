# The paper's Table 3: the effect of the small wheel's radius r_ws (r_wb stays 37.5 mm, so R = r_ws L0 /
# (r_wb - r_ws) runs 560 ... 1200 mm). "All other parameters are as basic test of subsection 5.1", i.e. the slope
# is the STATED 2.7 deg, which this spec uses. But the 30 mm row (t_pi/2 4.1 s, d_max 29.461 mm) is Table 1's
# 1.8 deg row, not its 2.7 deg row (3.45 s, 39.5 mm): Table 3 most likely ran at 1.8 deg. `pdm-sim compare` shows
# it and fits the slope per row; to run at the likely actual slope:
#   pdm-sim sweep sweeps/table3_small_radius.yaml --set platform.slope="1.8 deg" --out results/table3_small_radius-1.8deg
name: table3_small_radius
description: "Paper Table 3: the effect of the small wheel's radius, at the stated basic-test slope 2.7 deg"
base: ../configs/paper_basic.yaml
reference: table3_small_radius.csv
model: rolling
method: grid
parameters:
  object.r_small:
    values: [27.167 mm, 28.136 mm, 30 mm, 30.915 mm, 31.847 mm]
outputs: [R, R_max, d_max, d_rel, t_quarter, a0, mu_required_max, slip_margin, slips, d_max_half_turn, window_limited]

# The paper's Table 1: the effect of the slope beta0 on the motion. "All other parameters are as basic test of
# subsection 5.1" (configs/paper_basic.yaml: r_ws 30 mm, r_wb 37.5 mm, b 28 mm, L0 213 mm, steel, mu 0.6/0.4,
# 6 s). The paper's MSC.ADAMS values are in table1_slope.csv; `pdm-sim compare` puts them beside our models.
#   pdm-sim sweep sweeps/table1_slope.yaml                       # rolling model
#   pdm-sim sweep sweeps/table1_slope.yaml --set model=paper --out results/table1_slope-paper
name: table1_slope
description: "Paper Table 1: the effect of the slope of the surface (basic test otherwise)"
base: ../configs/paper_basic.yaml
reference: table1_slope.csv
model: rolling
method: grid
parameters:
  platform.slope:
    values: [0.9 deg, 1.8 deg, 2.7 deg, 3.6 deg, 4.5 deg]
outputs: [R, R_max, d_max, d_rel, t_quarter, a0, mu_required_max, slip_margin, slips, d_max_half_turn, window_limited]

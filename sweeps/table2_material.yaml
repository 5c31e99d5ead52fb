# The paper's Table 2: the effect of the material (mass M' and Coulomb friction mu_s / mu_d; the geometry is the
# basic test's). Each material of configs/materials.yaml supplies density (from Table 2's masses), mu_static and
# mu_dynamic, overriding the base config's steel values.
#
# Slope: the paper's text says "the slope of the surface is fixed at 2.8 deg" and this spec runs at the STATED
# 2.8 deg. But Table 2's steel row (t_pi/2 4.1 s, d_max 29.461 mm) is Table 1's 1.8 deg row, so the table was
# most likely computed at 1.8 deg. `pdm-sim compare` shows the mismatch and fits the slope that reproduces each
# row; to run at the likely actual slope:
#   pdm-sim sweep sweeps/table2_material.yaml --set platform.slope="1.8 deg" --out results/table2_material-1.8deg
name: table2_material
description: "Paper Table 2: the effect of the material, at the stated slope 2.8 deg"
base: ../configs/paper_basic.yaml
reference: table2_material.csv
model: rolling
method: grid
parameters:
  object.material:
    values: [steel, wood, brass, copper]
  platform.slope:
    value: 2.8 deg
outputs: [R, R_max, d_max, d_rel, t_quarter, a0, mu_required_max, slip_margin, slips, d_max_half_turn, window_limited]

# Calibrate the rolling model's rolling-resistance coefficient c_rr to the paper's Table 1 (MSC.ADAMS, five slopes;
# configs/data/paper_table1_adams.csv), and compare with the paper's own model: how much of the gap between the
# paper's model and ADAMS does the exact rolling model close, and how much more does an effective c_rr explain?
#   pdm-sim fit configs/fit_paper_table1.yaml --out out/fit_table1
# (configs/fit_paper_table1_twin.yaml calibrates the twin's contact softness to the same table instead.)
base: paper_basic.yaml
model: rolling
data:
  - file: data/paper_table1_adams.csv
    label: table1
    metrics: [t_quarter]           # c_rr slows the motion; R_max is reported in the comparison only
    noise: {t_quarter: 1%}         # the table prints 2-4 digits
free:
  contact.rolling_resistance: {initial: 0.001, bounds: [0, 0.05]}
compare: [paper]                   # misfit of the paper's model (and ours before calibration) for reference

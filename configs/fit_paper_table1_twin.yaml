# Calibrate the MuJoCo twin's contact softness (MuJoCo's solref time constant) to the paper's Table 1 (ADAMS):
# both t_quarter and R_max grow with softer contacts. Forward-mode derivatives through MJX (pyramidal cone: MJX's
# elliptic-cone derivatives are not finite). Slow on CPU: 5 runs x 6 s x 2000 steps per cost evaluation.
#   pdm-sim fit configs/fit_paper_table1_twin.yaml --out out/fit_table1_twin
base: paper_basic.yaml
model: twin
set:
  twin.cone: pyramidal
data:
  - file: data/paper_table1_adams.csv
    label: table1
    metrics: [t_quarter, R_max]
    noise: {t_quarter: 1%, R_max: 1%}
free:
  twin.solref_timeconst: {initial: 0.008 s, bounds: [0.002 s, 0.05 s]}
optimizer:                         # the twin's metrics come from sampled frames: the cost is piecewise smooth
  max_iter: 10                     # at the 1e-4 level, so stop at a loose gradient / cost-change tolerance
  gtol: 1.0e-3
  ftol: 1.0e-5
  max_linesearch_steps: 6
  gn_rtol: 1.0e-2
compare: [rolling, paper]

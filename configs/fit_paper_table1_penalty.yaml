# Calibrate the penalty model's friction regularisation (ADAMS's stiction transition velocity v_s) to the paper's
# Table 1 (MSC.ADAMS, five slopes), ADAMS's contact defaults otherwise (pdm/_penalty.py, benchmarks/records/penalty.md).
#   pdm-sim fit configs/fit_paper_table1_penalty.yaml --out out/fit_table1_penalty
# benchmarks/penalty_study.py does the same fit by scipy least squares, leaving out the 2.7 deg t_pi/2 that breaks
# the table's t ~ 1/sqrt(sin beta) scaling (this spec keeps every entry).
base: paper_basic.yaml
model: penalty
data:
  - file: data/paper_table1_adams.csv
    label: table1
    metrics: [t_quarter, R_max]
    noise: {t_quarter: 1%, R_max: 0.34%}   # the goals: 1 % and 3 mm of ~880 mm
free:
  penalty.stiction_velocity: {initial: 100 mm/s, bounds: [10 mm/s, 500 mm/s]}
compare: [rolling]

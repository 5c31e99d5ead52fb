# Fit a 4 s tracked run (configs/data/tracked_twin_4s.csv; truth: slope 2.7 deg, contact time constant 4 ms, release
# 15 ms after t = 0, made by the twin with twin.cone pyramidal) with the twin itself, the contact softness free.
# Native MuJoCo with central differences (derivatives: central, the default for twin fits on tracked runs): about
# 20 s of CPU; MJX forward mode (derivatives: forward) gives the same values in several times longer.
#   pdm-sim fit configs/fit_tracked_twin_4s.yaml
# Fix the contact (delete twin.solref_timeconst below, or set it with --set) or free friction the same way.
base: paper_basic.yaml
model: twin
set:
  twin.cone: pyramidal
data:
  - file: data/tracked_twin_4s.csv
    label: run
    noise: {xy: 0.5 mm, heading: 0.5 deg}
    time_offset: {initial: 0 s, bounds: [-0.1 s, 0.1 s]}
free:
  platform.slope: {initial: 2.6 deg, bounds: [1 deg, 5 deg]}
  twin.solref_timeconst: {initial: 6 ms, bounds: [1 ms, 30 ms]}
derivatives: auto                  # auto = central (native MuJoCo) here; forward = MJX jacfwd
optimizer:                         # the twin's cost is smooth only to ~1e-8 relative (contact switching): loose
  max_iter: 50                     # tolerances, as in fit_paper_table1_twin.yaml
  gtol: 1.0e-3
  ftol: 1.0e-5
  gn_rtol: 1.0e-2

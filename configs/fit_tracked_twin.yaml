# Fit a short tracked run with the MuJoCo twin itself (MJX, forward-mode derivatives): the slope from 0.8 s of the
# release (configs/data/tracked_short_twin.csv; truth 2.7 deg, made with twin.cone pyramidal).
#   pdm-sim fit configs/fit_tracked_twin.yaml
base: paper_basic.yaml
model: twin
set:
  twin.cone: pyramidal             # MJX's derivatives are finite with the pyramidal cone
data:
  - file: data/tracked_short_twin.csv
    label: short
    noise: {xy: 0.2 mm}
    time_offset: false             # the release is at t = 0 in this file
free:
  platform.slope: {initial: 2.6 deg, bounds: [1 deg, 5 deg]}
optimizer:
  # The twin's cost is smooth only to ~1e-8 relative (sub-micrometre contact jitter): a Gauss-Newton step that
  # would still gain 1e-4 of the cost moves the slope by ~0.01 of its standard error -- converged.
  gn_rtol: 1.0e-4

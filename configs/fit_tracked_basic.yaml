# Fit a tracked run of the basic test (configs/data/tracked_basic.csv, made by configs/data/make_examples.py from
# the MuJoCo twin with 0.5 mm / 0.5 deg noise; truth: slope 2.7 deg, r_small 30 mm, release 21 ms after t = 0)
# with the exact rolling model. Free: the slope, the small wheel's radius and the release time.
#   pdm-sim fit configs/fit_tracked_basic.yaml --out out/fit_tracked
base: paper_basic.yaml
model: rolling
data:
  - file: data/tracked_basic.csv
    label: basic
    noise: {xy: 0.5 mm, heading: 0.5 deg}
    time_offset: {initial: 0 s, bounds: [-0.1 s, 0.1 s]}   # the release is known to about a frame
free:
  platform.slope: {initial: 2.5 deg, bounds: [1 deg, 5 deg]}
  object.r_small: {initial: 29.5 mm, bounds: [25 mm, 35 mm]}
optimizer:
  max_iter: 200
covariance: estimated        # s^2 = RSS / (m - n); 'known' trusts the noise levels above

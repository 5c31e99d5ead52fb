# An infeasible task (pdm-sim plan configs/plan_infeasible.yaml exits 1): the move of plan_turn_rest.yaml, but at
# rest within 20 s. With c_rr = 0.003 the object needs ten or more half swings of ~5 s to lose its energy; a steeper
# slope swings faster but loses less per swing, a flatter one the reverse, so no slope in [1, 8] deg gets there in
# time. The plan reports the closest plan and what limits it (the time window).
base: paper_basic.yaml
set:
  contact.rolling_resistance: 0.003
start: {x: 0 mm, y: 0 mm, heading: 0 deg}
goal: {x: -500 mm, y: 500 mm, heading: 90 deg}
tolerance: {position: 3 mm, heading: 1 deg}
arrive: rest
time: [null, 20 s]
platform: {x: [-1400 mm, 300 mm], y: [-100 mm, 900 mm]}
free:
  object.r_big: {initial: 45 mm, bounds: [35 mm, 80 mm]}
  platform.slope: {initial: 3 deg, bounds: [1 deg, 8 deg]}
constraints: {safety: 1.5, mass: [null, 3 kg]}
starts: 2
seed: 0

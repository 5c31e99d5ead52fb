# Turn a part by 90 deg and set it down at rest 0.71 m away (pdm-sim plan configs/plan_turn_rest.yaml; docs/plan.md).
# The paper's basic object with a rolling resistance of 0.003 (hard wheels on a hard surface: 0-0.005); the plan
# chooses the big wheel's radius (the path's radius, eq. 7) and the slope so that the object comes to rest with its
# axle along the slope's gradient (heading 90 deg) at (-500, 500) mm from where it was released.
base: paper_basic.yaml
set:
  contact.rolling_resistance: 0.003
start: {x: 0 mm, y: 0 mm, heading: 0 deg}
goal: {x: -500 mm, y: 500 mm, heading: 90 deg}
tolerance: {position: 3 mm, heading: 1 deg}
arrive: rest
time: [null, 90 s]
platform: {x: [-1400 mm, 300 mm], y: [-100 mm, 900 mm]}
free:
  object.r_big: {initial: 45 mm, bounds: [35 mm, 80 mm]}
  platform.slope: {initial: 3 deg, bounds: [1 deg, 8 deg]}
constraints: {safety: 1.5, mass: [null, 3 kg]}
starts: 4
seed: 0

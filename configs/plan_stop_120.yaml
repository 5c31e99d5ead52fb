# Deliver a part to a stop with its axle at 120 deg, touching at <= 50 mm/s (pdm-sim plan configs/plan_stop_120.yaml).
# The object is released with its axle turned towards the slope (release.heading): it then swings from that heading
# to about 180 deg minus it, and arrives slowly near the end of the swing; an edge (a straight stop along the axle's
# direction at the goal) catches it there. The plan chooses the big wheel (the path's radius), the release heading
# and where the edge lies.
base: paper_basic.yaml
start: {x: 0 mm, y: 0 mm}
goal: {x: -800 mm, y: 5 mm, heading: 120 deg}
tolerance: {position: 3 mm, heading: 1 deg}
arrive: stop
stop: {type: edge, at: [-800 mm, -40 mm], angle: 120 deg}
max_speed: 50 mm/s
platform: {x: [-1300 mm, 300 mm], y: [-300 mm, 700 mm]}
free:
  object.r_big: {initial: 38 mm, bounds: [36 mm, 45 mm]}
  release.heading: {initial: 55 deg, bounds: [30 deg, 75 deg]}
  stop.y: {initial: -40 mm, bounds: [-200 mm, 200 mm]}
constraints: {safety: 1.5}
starts: 4
seed: 0

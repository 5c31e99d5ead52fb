# The shipped rig for the paper's basic object (configs/paper_basic.yaml): see docs/tracking.md.
# Surface frame: x along the initial axle (small -> big wheel), y down the slope, z the normal; origin under the
# small wheel's centre at the release. Platform markers lie flat, printed upright (top edge facing down the slope).
# Print them with: pdm-sim rig sheet rigs/basic.yaml --out targets.pdf
dictionary: DICT_4X4_50
axle_length: 213 mm            # L0: the wheel centres' distance projected on the surface
platform:                      # ArUco markers flat on the surface (size: the black square's side)
  - {id: 0, size: 60 mm, center: [400 mm, -150 mm]}
  - {id: 1, size: 60 mm, center: [400 mm, 300 mm]}
  - {id: 2, size: 60 mm, center: [400 mm, 750 mm]}
  - {id: 3, size: 60 mm, center: [-450 mm, -150 mm]}
  - {id: 4, size: 60 mm, center: [-450 mm, 300 mm]}
  - {id: 5, size: 60 mm, center: [-450 mm, 750 mm]}
targets:                       # level rider cards on bearings (docs/tracking.md): they do not spin and face up
  # outer: on the stub axle beyond each wheel's outer face, the card's plane through the axle line;
  # inner: on the axle between the wheels, lift (the bearing's radius) above it. Looking along the axle from
  # either side a camera still sees two cards on the axle, one of each wheel.
  # offset: from the card's centre along the axle to its wheel's centre; height: the axle's height under the
  # card's centre (both projected on / above the surface). Targets on the wheels' faces: mount: face.
  - {id: 10, wheel: small, face: outer, mount: rider, size: 48 mm, height: 28.68 mm, offset: 51 mm}
  - {id: 11, wheel: big, face: outer, mount: rider, size: 48 mm, height: 39.76 mm, offset: 51 mm}
  - {id: 12, wheel: small, face: inner, mount: rider, size: 48 mm, height: 32.34 mm, offset: 53 mm, lift: 5 mm}
  - {id: 13, wheel: big, face: inner, mount: rider, size: 48 mm, height: 36.10 mm, offset: 53 mm, lift: 5 mm}
camera:                        # intrinsics (or calibration: camera.yaml) and, for rendering, a pose
  width: 1280
  height: 720
  fovy: 40 deg
  position: [-800 mm, -550 mm, 850 mm]
  look_at: [0 mm, 300 mm, 0 mm]
render: {fps: 30, lead_in: 0.3 s, noise: 1.5, blur: 1, light: 0.7, crf: 20}

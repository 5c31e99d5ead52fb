# The paper's basic object (Sec. 5.1) carrying a part (issue 28): a 0.3 kg sleeve clamped on its axle between the
# wheels (it spins with the axle) and a 0.5 kg load hung in bearings on the axle, 60 mm above the surface at mid
# span (it turns with the chassis, not with the wheels). Distances along the axle and positions are from the apex A
# on the surface (the small wheel's centre is 866.5 mm from A along the axle, the big wheel's 1079.7 mm).
vehicle:
  axles:
    - angle: 0 deg
      object: {r_small: 30 mm, r_big: 37.5 mm, wheel_width: 28 mm, axle_length: 213 mm, axle_radius: 1.5 mm,
               material: steel}
  collars:
    - {axle: 0, mass: 0.3 kg, position: 973 mm, radius: 10 mm, length: 60 mm}
  payloads:
    - {mass: 0.5 kg, cog: [973 mm, 0 mm, 60 mm]}
platform:
  slope: 2.7 deg
contact:
  mu_static: 0.6
  mu_dynamic: 0.4
simulation:
  duration: 6 s

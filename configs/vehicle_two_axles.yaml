# A passive vehicle (issue 28): a chassis on two copies of the paper's basic object (steel, 30 / 37.5 mm,
# width 28 mm, L0 213 mm), their axles 20 deg apart about the common apex A, carrying a 1 kg box between them.
# Frame: A at the origin on the surface, x along the first axle's projection (the contour line at the release),
# y down the slope, z along the normal; the objects' small wheels sit 866.5 mm from A (docs/vehicle.md).
vehicle:
  axles:
    - angle: 0 deg
      object: {r_small: 30 mm, r_big: 37.5 mm, wheel_width: 28 mm, axle_length: 213 mm, axle_radius: 1.5 mm,
               material: steel}
    - angle: 20 deg
      object: {r_small: 30 mm, r_big: 37.5 mm, wheel_width: 28 mm, axle_length: 213 mm, axle_radius: 1.5 mm,
               material: steel}
  payloads:
    - size: [120 mm, 120 mm, 40 mm]        # a uniform 1 kg box on the chassis, on the 10 deg bisector
      center: [955 mm, 168 mm, 100 mm]
      mass: 1 kg
platform:
  slope: 2.7 deg
contact:
  mu_static: 0.6
  mu_dynamic: 0.4
simulation:
  duration: 6 s

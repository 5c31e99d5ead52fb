# A passive tricycle (issue 28): three aluminium wheels on three axles about one apex A, each wheel placed on its
# axle's cone (position left out: s = r cot(tilt) + b/2), and a 2 kg box on the chassis inside the triangle of
# the contacts. Frame: A at the origin on the surface, x along the middle axle at the release, y down the slope.
vehicle:
  axles:
    - {angle: 0 deg, tilt: 2 deg}
    - {angle: 25 deg, tilt: 2 deg}
    - {angle: -25 deg, tilt: 2 deg}
  wheels:
    - {axle: 0, radius: 40 mm, width: 20 mm, density: 2700 kg/m^3}
    - {axle: 1, radius: 30 mm, width: 20 mm, density: 2700 kg/m^3}
    - {axle: 2, radius: 30 mm, width: 20 mm, density: 2700 kg/m^3}
  payloads:
    - size: [200 mm, 200 mm, 40 mm]
      center: [1000 mm, 0 mm, 120 mm]
      mass: 2 kg
platform:
  slope: 2.7 deg
contact:
  mu_static: 0.6
  mu_dynamic: 0.4
simulation:
  duration: 6 s

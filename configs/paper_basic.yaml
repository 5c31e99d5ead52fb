# The basic test of the paper's Sec. 5.1: steel object, wheels 30 / 37.5 mm, width 28 mm, L0 213 mm, slope 2.7 deg.
object:
  r_small: 30 mm
  r_big: 37.5 mm
  wheel_width: 28 mm
  axle_length: 213 mm      # L0: projection of the wheel centre-to-centre distance on the surface
  axle_radius: 1.5 mm
  material: steel
  density: 7975 kg/m^3     # as stated in Sec. 5.1 (overrides the material's)
platform:
  slope: 2.7 deg
contact:
  mu_static: 0.6
  mu_dynamic: 0.4
simulation:
  duration: 6 s            # the paper simulated 6 s in ADAMS

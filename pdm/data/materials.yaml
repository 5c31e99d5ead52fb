# Materials of the paper's Table 2. Densities follow from the masses M' printed there for the basic geometry
# (r_ws 30 mm, r_wb 37.5 mm, b 28 mm: wheel volume pi b (r_ws^2 + r_wb^2) = 2.0287e-4 m^3); steel's is the
# 7975 kg/m^3 stated in Sec. 5.1. mu_static / mu_dynamic are Table 2's Coulomb coefficients.
steel:
  density: 7975 kg/m^3
  mu_static: 0.6
  mu_dynamic: 0.4
  table2_mass: 1.618 kg
wood:
  density: 438.7 kg/m^3
  mu_static: 0.6
  mu_dynamic: 0.4
  table2_mass: 0.089 kg
brass:
  density: 8601.6 kg/m^3
  mu_static: 0.35
  mu_dynamic: 0.2
  table2_mass: 1.745 kg
copper:
  density: 8961.5 kg/m^3
  mu_static: 0.8
  mu_dynamic: 0.5
  table2_mass: 1.818 kg

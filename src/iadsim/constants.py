"""Physical constants and the paper's environment values, each with its source.

Paper: "Flight Dynamics of an Aeroshell Using an Attached Inflatable Aerodynamic
Decelerator" (shared/paper).  docs/theory.md D1-D8: the project's modelling decisions.
"""

import math

DEG = math.pi / 180.0  # radians per degree

# Mars exponential density fit to the Viking descent, paper eq (23) and Sec. II.C.
MARS_SURFACE_DENSITY_KG_M3 = 0.0216
MARS_SCALE_HEIGHT_M = 9760.0

# Mars gravity, docs/theory.md D4.
MARS_GRAVITY_M_S2 = 3.71

# NASA Glenn Research Center "Mars Atmosphere Model" (metric units), docs/theory.md D4:
#   h > 7000 m:  T = -23.4 - 0.00222 h  [deg C]
#   h <= 7000 m: T = -31.0 - 0.000998 h [deg C]
GLENN_BREAK_ALTITUDE_M = 7000.0
GLENN_UPPER_T0_C = -23.4
GLENN_UPPER_LAPSE_C_PER_M = -0.00222
GLENN_LOWER_T0_C = -31.0
GLENN_LOWER_LAPSE_C_PER_M = -0.000998
CELSIUS_TO_KELVIN = 273.15

# CO2-dominated Mars air: specific gas constant and ratio of specific heats, docs/theory.md D4
# (gamma = 1.33 is consistent with Table 2's C_p,max of about 1.826).
MARS_GAS_CONSTANT_J_KG_K = 192.1
MARS_GAMMA = 1.33

# Constant-velocity case, paper Table 3: density held at this value.
CONSTANT_VELOCITY_DENSITY_KG_M3 = 2.78e-3

# Validity of the Mars exponential + Glenn model: down to -10 km (below the floor of Hellas
# Planitia, about -8.2 km, the lowest Martian surface) and up to 100 km (the Glenn upper
# formula reaches 27.8 K there and 0 K at 112.5 km, so the speed of sound stops existing).
MARS_MIN_ALTITUDE_M = -10.0e3
MARS_MAX_ALTITUDE_M = 100.0e3

# Earth: standard gravity (U.S. Standard Atmosphere 1976, g0 = 9.80665 m/s^2), the gas
# constant of sea-level air R*/M0 = 8314.32 / 28.9644 J/(kg K) and gamma = 1.4 (ibid.).
EARTH_GRAVITY_M_S2 = 9.80665
EARTH_GAS_CONSTANT_J_KG_K = 8314.32 / 28.9644
EARTH_GAMMA = 1.4

# The U.S. Standard Atmosphere 1976 table that iadsim builds from the ``ussa1976`` package:
# 0 to 150 km (the package starts at 0 m; the standard's speed of sound ends at 86 km, above
# which a = sqrt(gamma p / rho) with the model's own p and rho), every 100 m.
US1976_MIN_ALTITUDE_M = 0.0
US1976_MAX_ALTITUDE_M = 150.0e3
US1976_STEP_M = 100.0

"""Physical constants and the paper's environment values, each with its source.

Paper: "Flight Dynamics of an Aeroshell Using an Attached Inflatable Aerodynamic
Decelerator" (shared/paper).  PHYSICS.md: the project's modelling decisions.
"""

import math

DEG = math.pi / 180.0  # radians per degree

# Mars exponential density fit to the Viking descent, paper eq (23) and Sec. II.C.
MARS_SURFACE_DENSITY_KG_M3 = 0.0216
MARS_SCALE_HEIGHT_M = 9760.0

# Mars gravity, PHYSICS.md section 4.
MARS_GRAVITY_M_S2 = 3.71

# NASA Glenn Research Center "Mars Atmosphere Model" (metric units), PHYSICS.md section 4:
#   h > 7000 m:  T = -23.4 - 0.00222 h  [deg C]
#   h <= 7000 m: T = -31.0 - 0.000998 h [deg C]
GLENN_BREAK_ALTITUDE_M = 7000.0
GLENN_UPPER_T0_C = -23.4
GLENN_UPPER_LAPSE_C_PER_M = -0.00222
GLENN_LOWER_T0_C = -31.0
GLENN_LOWER_LAPSE_C_PER_M = -0.000998
CELSIUS_TO_KELVIN = 273.15

# CO2-dominated Mars air: specific gas constant and ratio of specific heats, PHYSICS.md s.4
# (gamma = 1.33 is consistent with Table 2's C_p,max of about 1.826).
MARS_GAS_CONSTANT_J_KG_K = 192.1
MARS_GAMMA = 1.33

# Constant-velocity case, paper Table 3: density held at this value.
CONSTANT_VELOCITY_DENSITY_KG_M3 = 2.78e-3

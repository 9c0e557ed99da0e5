"""Physical constants, each with its source. SI units throughout.

Vehicle data (geometry, mass, structure) live in :mod:`ahv.vehicle`, not here.
"""

# Ideal gas, air (model notes §0; US Standard Atmosphere 1976, NOAA-S/T 76-1562, Table 2 / eq. 1b).
GAMMA = 1.4
"""Ratio of specific heats of air (calorically perfect gas)."""

# US Standard Atmosphere 1976 (NOAA-S/T 76-1562).
G0 = 9.80665
"""Standard gravity [m/s^2] (US-1976, also the paper's g)."""
R_EARTH_US76 = 6_356_766.0
"""Effective Earth radius r0 used for geopotential altitude [m] (US-1976 eq. 18)."""
R_STAR = 8314.32
"""Universal gas constant as defined by US-1976 [J/(kmol K)]."""
M0_AIR = 28.9644
"""Sea-level mean molecular weight of air [kg/kmol] (US-1976)."""
P0_SEA_LEVEL = 101_325.0
"""Sea-level pressure [Pa] (US-1976)."""
T0_SEA_LEVEL = 288.15
"""Sea-level temperature [K] (US-1976)."""

R_AIR = R_STAR / M0_AIR
"""Specific gas constant of air [J/(kg K)] = R*/M0 = 287.0531 (US-1976; model notes §0 rounds to 287.05)."""
CP_AIR = GAMMA * R_AIR / (GAMMA - 1.0)
"""Specific heat at constant pressure [J/(kg K)] = gamma R / (gamma - 1) (model notes §0)."""

"""Conversion factors to SI. Inside ``ahv`` everything is SI and radians; convert once, at the edges."""

import math

DEG = math.pi / 180.0
"""Radians per degree."""
PER_DEG = 180.0 / math.pi
"""Degrees per radian (a multiplication where a kernel would divide by :data:`DEG`)."""
FT = 0.3048
"""Metres per foot (exact)."""
SLUG = 14.593902937206364
"""Kilograms per slug (lbf s^2/ft)."""
LBF = 4.4482216152605
"""Newtons per pound-force (exact)."""

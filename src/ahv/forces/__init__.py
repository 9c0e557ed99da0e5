"""First-principles forces on the vehicle: geometry, aerodynamic panels, scramjet, beam modes.

Submodules: :mod:`ahv.forces.geometry` (key points, panels, kernel parameter array),
:mod:`ahv.forces.structure` (cantilever beam modes and generalised-force integrals).
"""

"""First-principles forces on the vehicle: geometry, aerodynamic panels, scramjet, beam modes.

Submodules, from the bottom up:

* :mod:`ahv.forces.geometry`: key points, panels, outward normals and the geometry part of the kernel
  parameter array (model notes §1, §2.4);
* :mod:`ahv.forces.structure`: the two cantilever beam modes, panel rotations and generalised-force
  integrals (§1.3, §4);
* :mod:`ahv.forces.panels`: pressure of one external panel (shock or expansion), aftbody pressure, Eckert
  skin friction (§2);
* :mod:`ahv.forces.scramjet`: the 1-D engine, inlet to nozzle exit, with the thermal-choking limit (§3);
* :mod:`ahv.forces.model`: the assembled model, :class:`~ahv.forces.model.ForceModel` and its compiled
  kernels (§7).
"""

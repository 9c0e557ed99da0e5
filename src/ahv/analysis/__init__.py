"""Trim, linearisation, modal analysis (paper Tables 1 and 2), the flight envelope and calibration to
reference data.

``ahv.analysis.envelope(...)`` is :func:`ahv.analysis.envelope.envelope` and ``ahv.analysis.calibrate(...)``
is :func:`ahv.analysis.calibrate.calibrate` (each function shadows its module's name as an attribute of this
package; import the modules' other names with ``from ahv.analysis.envelope import ...`` /
``from ahv.analysis.calibrate import load_targets, ...``).
"""

from ahv.analysis.calibrate import calibrate
from ahv.analysis.envelope import envelope

__all__ = ["calibrate", "envelope"]

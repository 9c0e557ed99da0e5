"""Trim, linearisation, modal analysis (paper Tables 1 and 2) and calibration to reference data.

``ahv.analysis.calibrate(...)`` is :func:`ahv.analysis.calibrate.calibrate` (fit the factors of
:mod:`ahv.calibration` to a targets file); import the rest of that module with
``from ahv.analysis.calibrate import load_targets, ...``.
"""

from ahv.analysis.calibrate import calibrate

__all__ = ["calibrate"]

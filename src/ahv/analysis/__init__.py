"""Trim, linearisation and modal analysis (paper Tables 1 and 2), and the flight envelope.

``ahv.analysis.envelope(...)`` is :func:`ahv.analysis.envelope.envelope` (the function shadows its module's
name as an attribute of this package; import the module's other names with
``from ahv.analysis.envelope import ...``).
"""

from ahv.analysis.envelope import envelope

__all__ = ["envelope"]

"""Trim, linearisation and modal analysis (paper Tables 1 and 2)."""

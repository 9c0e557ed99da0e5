"""``ahv campaign`` (registered on the ``ahv`` app when :mod:`ahv.cli` is imported)."""

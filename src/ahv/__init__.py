"""ahv: the flexible air-breathing hypersonic vehicle (Bolender-Doman) in Python.

Model, trim, linearise, analyse and control the longitudinal dynamics of the flexible AHV of
Chen, Lin, Ma, Jin & Xu (2020), *Parameter Adaptive Terminal Sliding Mode Control of Flexible Coupling
Air-Breathing Hypersonic Vehicle*, Int. J. Aerospace Eng.

SI units and radians everywhere inside; names at the edges carry their unit (``altitude_m``, ``alpha_deg``).
Citations "model notes §x.y" in docstrings and comments refer to ``docs/model-notes.md`` of the repository
(the physics the paper leaves to its references); "paper Eq. (n)" to the paper above.
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("ahv")
except PackageNotFoundError:  # running from a source tree without installation
    __version__ = "0.0.0+unknown"

__all__ = ["__version__"]

from ahv import _numba_cache  # noqa: E402 - needs __version__; before any kernel module is imported

_numba_cache.configure()

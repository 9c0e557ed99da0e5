"""The numba settings of every compiled kernel of ``ahv``, decided and explained in one place.

Every ``@njit`` function of the package is compiled through :func:`kernel`, which passes each setting
explicitly. That matters because numba (>= 0.54) *inherits* the settings a function does not set from the
function that first calls it from compiled code (``Flags.inherit_if_not_set`` for ``nrt``, ``fastmath`` and
``error_model``), and caches that machine code on disk: a kernel without explicit flags therefore compiles
differently, and can differ in the last bit, depending on which caller compiled it first. Measured on one
machine: with ``speed_of_sound_kernel`` first compiled under the contracting table lookup, 23 of 1733
altitudes differed from ``us1976_kernel`` by 1 ulp; compiled first on its own, none did. With every flag
explicit, a kernel's machine code no longer depends on its callers. Two things still do, by construction:

* ``inline=True`` helpers are inlined into the caller's numba IR before compilation, so inside a caller they
  take *its* flags (keep them small: index arithmetic, actuator limits, a shared locate);
* LLVM may inline any small callee after compilation; the instructions keep their own flags there.

So results of separately compiled kernels are compared within a stated number of ulps in the tests, never
bit for bit; exact equality is asserted only where the same compiled function runs twice.

The settings
------------
``cache=True``
    Machine code is cached beside the source (or in ``NUMBA_CACHE_DIR``). numba notices edits of a
    function's own file only, not of the kernels it calls from other modules; ``python dev.py test`` keys its
    cache directory by the hash of the source tree for that reason.
``_nrt=False`` (default) / ``allocates=True``
    Without numba's runtime (NRT) a function can neither allocate arrays nor count references. Counting is
    what NRT does wherever a (numba-inlined) function receives an array: an atomic increment and decrement
    each time. Along the closed loop's call tree that was some 200 atomic operations per step, about half of
    a tabulated step (2.5 -> 1.3 us, ``benchmarks/bench_sim.py``). So every kernel is compiled without NRT
    and takes its work arrays from the caller; only top-level kernels that allocate those arrays (the
    closed-loop driver, the table build and slice loops) say ``allocates=True``. ``_nrt`` is an underscore
    option of numba's CPU target; were a release to drop it, the first call fails loudly ("Unrecognized
    options"), not silently slower.
``fastmath``
    IEEE-strict everywhere (``fastmath=False``: no contraction of ``a * b + c`` into a fused multiply-add,
    no reassociation), so that every physical relation gives the same bits whoever compiles it. The one
    exception is the multilinear interpolation of the force table (``ahv.table`` lookup kernels:
    ``contract=True``, and ``reassoc=True`` for the corner-cache sum): an interpolant's last bit carries no
    physics, and fused and vectorised sums are what make the lookup fast (the reassociated corner-cache sum
    measured ~2x faster than the scattered one when the cell repeats, ``ahv.table``).
``error_model="python"``
    A division by zero raises ``ZeroDivisionError`` as in Python (numba's default for ``@njit``, set here so
    that it is not inherited either); the kernels guard their divisions and return status codes.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numba

__all__ = ["COLD_COMPILE_S", "kernel", "kernel_options", "plain"]

COLD_COMPILE_S = 35.0
"""What a first simulation compiles for, measured on the 2-core reference machine with an empty numba
cache (``benchmarks/bench_first_run.py``: 32.1 s for ``ahv simulate fig3 --no-plot``, 2026-12-25, rounded
up); the compile notice quotes it."""


def kernel_options(
    *,
    allocates: bool = False,
    contract: bool = False,
    reassoc: bool = False,
    inline: bool = False,
    parallel: bool = False,
    releases_gil: bool = False,
    cache: bool = True,
) -> dict[str, Any]:
    """The explicit ``numba.njit`` keyword arguments for a kernel (see the module docstring).

    Parameters
    ----------
    allocates : bool
        The kernel allocates arrays (needs numba's runtime); default False (``_nrt=False``).
    contract, reassoc : bool
        Allow fused multiply-add contraction / reassociation (only the table's interpolation does).
    inline : bool
        Inline into each caller's numba IR (``inline="always"``); the caller's flags then apply.
    parallel : bool
        ``prange`` loops run on numba's thread pool (implies ``allocates``).
    releases_gil : bool
        Release the GIL while the kernel runs (``nogil``), so that Python threads run it in parallel
        (``ahv.gym``'s batched environment: numba's ``prange`` does not take tuples of arrays).
    cache : bool
        Cache the machine code on disk (False for generated source, which numba cannot cache).
    """
    fastmath = {flag for flag, on in (("contract", contract), ("reassoc", reassoc)) if on}
    options: dict[str, Any] = {
        "cache": cache,
        "_nrt": bool(allocates or parallel),
        "fastmath": fastmath or False,
        "error_model": "python",
    }
    if inline:
        options["inline"] = "always"
    if parallel:
        options["parallel"] = True
    if releases_gil:
        options["nogil"] = True
    return options


def kernel(func: Callable | None = None, **settings: Any) -> Callable:
    """Compile ``func`` with numba, every setting explicit (:func:`kernel_options`).

    Use as ``@kernel`` or ``@kernel(allocates=True)``, ``@kernel(inline=True)``, ``@kernel(contract=True)``.

    Examples
    --------
    >>> @kernel(cache=False)  # a doctest has no file to cache beside
    ... def twice(x):
    ...     return 2.0 * x
    >>> twice(1.5)
    3.0
    >>> kernel_options(contract=True)["fastmath"]
    {'contract'}
    """
    options = kernel_options(**settings)
    if func is None:
        return lambda f: numba.njit(**options)(f)
    return numba.njit(**options)(func)


def plain(bundle: tuple) -> tuple:
    """``bundle`` (a NamedTuple of arrays, scalars and NamedTuples) as nested plain tuples.

    Why: numba's dispatcher types a plain tuple of arrays in C, but a NamedTuple in Python (about 1 us each:
    4 us against 1.6 us for two small bundles, measured with numba 0.61), and the kernels that are entered
    again at every sample (:func:`ahv.sim.closed_loop.run_steps` for a Python controller, an environment's
    agent step) take a dozen bundles. Those kernels take plain tuples and name them again inside.
    """
    return tuple(plain(x) if isinstance(x, tuple) else x for x in bundle)

"""Comparing compiled results in the tests (``from compare import assert_ulp``).

Two *separately compiled* functions (a kernel called from Python and the same
kernel inlined into an array loop, the table build and a direct call, two kernels meant to do the same
operations) are compared within :data:`MAX_ULP` units in the last place with :func:`assert_ulp`, never bit for
bit: numba compiles a callee inside its caller, and the last bit must not be what a test asserts (see
``ahv._jit``). Exact equality is asserted only where the *same* compiled function runs twice (determinism,
resume, executors) or where the algorithm guarantees it (a table lookup on a node).
"""

from __future__ import annotations

import numpy as np

MAX_ULP = 4
"""Default tolerance of :func:`assert_ulp`: a few roundings of difference between two compilations."""


def assert_ulp(actual, desired, maxulp: int = MAX_ULP, err_msg: str = "") -> None:
    """``actual`` equals ``desired`` within ``maxulp`` ulps elementwise; NaN must match NaN, inf match inf."""
    a = np.asarray(actual, dtype=np.float64)
    d = np.asarray(desired, dtype=np.float64)
    assert a.shape == d.shape, f"shapes {a.shape} != {d.shape} {err_msg}"
    nan_a, nan_d = np.isnan(a), np.isnan(d)
    np.testing.assert_array_equal(nan_a, nan_d, err_msg=f"NaN positions differ {err_msg}")
    finite = ~nan_a
    if finite.any():
        np.testing.assert_array_max_ulp(a[finite], d[finite], maxulp=maxulp)

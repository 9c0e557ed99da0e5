"""Turn an njit scalar kernel into a compiled array loop, so each physical relation is written once.

A scalar kernel has the signature ``kernel(x0, ..., x{n_in-1}, *params) -> (r0, ..., r{n_out-1}, status)``.
:func:`array_loop` generates (once per kernel, compiled lazily on first call) an njit loop that applies the
kernel element-wise over flat float64 arrays. :func:`apply` broadcasts the inputs, runs the loop, and
returns float results for scalar inputs and arrays otherwise, together with the status array, so the
vectorised and kernel paths are the same machine code and agree exactly. :func:`evaluate` does the same for
a public function and raises its named exception for the first element whose status is not ``OK``.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import cache

import numpy as np

from ahv._jit import kernel as compile_kernel
from ahv.errors import raise_for_status


@cache
def array_loop(kernel: Callable, n_in: int, n_out: int, n_params: int) -> Callable:
    """Return an njit loop ``loop(x0..x{n_in-1}, p0..p{n_params-1}, out, status)`` over ``kernel``.

    ``out`` has shape ``(n_out, n)`` and ``status`` shape ``(n,)``. The loop is generated as source
    because numba needs the tuple indices to be literal.
    """
    xs = [f"x{j}" for j in range(n_in)]
    ps = [f"p{j}" for j in range(n_params)]
    args = ", ".join(xs + ps + ["out", "status"])
    call = ", ".join([f"{x}[i]" for x in xs] + ps)
    body = "\n".join(f"        out[{j}, i] = r[{j}]" for j in range(n_out))
    src = (
        f"def loop({args}):\n"
        f"    for i in range(x0.size):\n"
        f"        r = kernel({call})\n"
        f"{body}\n"
        f"        status[i] = r[{n_out}]\n"
    )
    namespace: dict = {"kernel": kernel}
    exec(src, namespace)  # noqa: S102 - generated from integers only
    return compile_kernel(namespace["loop"], cache=False)  # generated source: numba cannot cache it


def apply(
    kernel: Callable, inputs: tuple, params: tuple, n_out: int
) -> tuple[tuple[float | np.ndarray, ...], np.ndarray, tuple[np.ndarray, ...]]:
    """Evaluate ``kernel`` element-wise over broadcast ``inputs``.

    Returns
    -------
    results : tuple
        ``n_out`` results, Python floats if every input is a scalar, else arrays of the broadcast shape.
    status : ndarray of int64
        Kernel status per element (broadcast shape).
    arrays : tuple of ndarray
        The broadcast inputs (for error messages).
    """
    if all(np.ndim(x) == 0 for x in inputs):  # scalars: the (disk-cached) kernel itself, no loop to compile
        arrays = tuple(np.asarray(x, dtype=np.float64) for x in inputs)
        r = kernel(*(float(a) for a in arrays), *params)
        return tuple(float(v) for v in r[:n_out]), np.asarray(r[n_out], dtype=np.int64), arrays
    arrays = np.broadcast_arrays(*(np.asarray(x, dtype=np.float64) for x in inputs))
    shape = arrays[0].shape
    flat = [np.ascontiguousarray(a).ravel() for a in arrays]
    out = np.empty((n_out, flat[0].size))
    status = np.empty(flat[0].size, dtype=np.int64)
    array_loop(kernel, len(inputs), n_out, len(params))(*flat, *params, out, status)
    if shape == ():
        results = tuple(float(v) for v in out[:, 0])
    else:
        results = tuple(out[j].reshape(shape) for j in range(n_out))
    return results, status.reshape(shape), tuple(arrays)


def evaluate(
    kernel: Callable,
    function: str,
    inputs: dict,
    params: tuple,
    n_out: int,
    messages: dict,
    extra: dict | None = None,
) -> tuple[float | np.ndarray, ...]:
    """Evaluate ``kernel`` over the broadcast ``inputs`` (see :func:`apply`) and raise on a bad status.

    ``inputs`` maps argument names to the array_like arguments (in kernel order); ``messages`` and
    ``function`` go to :func:`ahv.errors.raise_for_status`, whose message fields are the broadcast inputs
    (0-d arrays as floats, so scalar calls format like array elements) plus the ``extra`` values.
    Returns the ``n_out`` results.
    """
    results, status, arrays = apply(kernel, tuple(inputs.values()), params, n_out)
    named = {k: (float(a) if a.ndim == 0 else a) for k, a in zip(inputs, arrays, strict=True)}
    raise_for_status(status, function, {**named, **(extra or {})}, messages)
    return results

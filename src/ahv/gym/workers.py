"""Persistent worker threads for the batched environment: a hand-off of microseconds, not of a pool's tens.

Why: one agent step of 64 sub-environments is about 0.5-0.8 ms of compiled work, half that per core on two.
A ``concurrent.futures`` hand-off (a queue, a future, a condition variable, the sleeping thread's wake-up)
costs some 50-100 us each way, a quarter of a block: the batch scaled 1.1-1.6x on 2 cores that way
(docs/gym.md, "Speed"). Here each extra core has a thread that stays inside a compiled, GIL-free kernel
between steps and spins on a generation counter: the driver publishes a step by a release store of the next
generation, runs its own block, and spins (acquire loads, without the GIL) until every worker has stored
that generation back.

Choice: the spin is bounded (:data:`SPIN_LOADS` loads, about a millisecond), after which the worker returns
to Python and blocks on a semaphore until the next step, so an environment that is not being stepped (an
agent thinking, a paused script) costs no CPU; the driver releases the semaphore when a worker sleeps. The
loads and stores are LLVM atomics (acquire / release; :func:`load_acquire`, :func:`store_release`), so the
hand-off is ordered on any architecture, not only on x86's strong memory model.
"""

from __future__ import annotations

import threading
import weakref
from collections.abc import Callable

import numpy as np
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

from ahv._jit import kernel

__all__ = ["DONE", "POSTED", "SPIN_LOADS", "STOP", "Workers", "load_acquire", "store_release"]

SPIN_LOADS = 2_000_000
"""Loads a waiting worker spins through before it sleeps (about 1-3 ms on the reference machine)."""
POSTED, DONE, _SLEEPING = 0, 1, 2
"""Columns of a worker's ``flags`` row: the generation posted by the driver, the one the worker completed."""
STOP = -1
"""The posted generation that ends a worker."""


@intrinsic
def load_acquire(typingctx, arr, i):
    """``arr[i]`` of a C-contiguous int64 array as an atomic load with acquire ordering."""
    if not (isinstance(arr, types.Array) and arr.dtype == types.int64):
        return None

    def codegen(context, builder, sig, args):
        ary = context.make_array(sig.args[0])(context, builder, args[0])
        ptr = cgutils.get_item_pointer(context, builder, sig.args[0], ary, [args[1]])
        return builder.load_atomic(ptr, "acquire", 8)

    return types.int64(arr, types.intp), codegen


@intrinsic
def store_release(typingctx, arr, i, value):
    """``arr[i] = value`` of a C-contiguous int64 array as an atomic store with release ordering."""
    if not (isinstance(arr, types.Array) and arr.dtype == types.int64):
        return None

    def codegen(context, builder, sig, args):
        ary = context.make_array(sig.args[0])(context, builder, args[0])
        ptr = cgutils.get_item_pointer(context, builder, sig.args[0], ary, [args[1]])
        v = context.cast(builder, args[2], sig.args[2], types.int64)
        builder.store_atomic(v, ptr, "release", 8)
        return context.get_dummy_value()

    return types.none(arr, types.intp, value), codegen


@kernel(releases_gil=True)
def wait_done(flags, generation):
    """Spin (GIL released) until every worker row of ``flags`` has stored ``generation`` as done."""
    for w in range(flags.shape[0]):
        while load_acquire(flags[w], DONE) != generation:
            pass


class Workers:
    """``len(blocks) - 1`` persistent threads that run ``step(lo, hi, *args)`` on their blocks of rows while
    the caller runs the first block (module docstring).

    Parameters
    ----------
    serve : callable
        The compiled worker loop around ``step`` (``serve(flags, done, lo, hi, args)``, a ``releases_gil``
        kernel, e.g. :func:`ahv.gym.vector.serve_rows`): it waits for a posted generation other than
        ``done``, runs ``step(lo, hi, *args)``, stores the generation as done (:func:`store_release`) and
        waits again; it returns the last generation it completed after :data:`SPIN_LOADS` loads without
        work (the thread then sleeps), or ``STOP`` when asked to.
    step : callable
        The step kernel, ``step(lo, hi, *args)`` (the caller's block runs it directly).
    blocks : list of (int, int)
        Row ranges; the first is the caller's.
    args : tuple
        The step kernel's arguments after ``lo, hi``; the same objects for every step (their arrays are
        updated in place).
    """

    def __init__(self, serve: Callable, step: Callable, blocks: list[tuple[int, int]], args: tuple) -> None:
        self.step, self.blocks, self.args = step, blocks, args
        n = len(blocks) - 1
        self.flags = np.zeros((n, 3), dtype=np.int64)
        self.generation = 0
        self.errors: list[BaseException] = []
        self._sems = [threading.Semaphore(0) for _ in range(n)]
        self._threads = [
            threading.Thread(target=_worker, args=(serve, self.flags[w], self._sems[w], blocks[w + 1], args,
                                                   self.errors), name=f"ahv-gym-worker-{w}", daemon=True)
            for w in range(n)
        ]  # fmt: skip
        for t in self._threads:
            t.start()
        self._finalizer = weakref.finalize(self, _stop, self.flags, self._sems, self._threads)

    def run(self) -> None:
        """One step of every block: post it, run the first block here, wait for the others."""
        self.generation += 1
        g = self.generation
        for w, sem in enumerate(self._sems):
            store_release_py(self.flags[w], POSTED, g)
            if self.flags[w, _SLEEPING]:
                sem.release()
        try:
            self.step(*self.blocks[0], *self.args)
        finally:
            wait_done(self.flags, g)
        if self.errors:  # a worker's block failed: its exception, here (the workers go on serving)
            exc = self.errors[0]
            self.errors.clear()
            raise exc

    def close(self) -> None:
        """Stop and join the threads (idempotent)."""
        self._finalizer()


@kernel
def _store_release_kernel(row, i, value):
    store_release(row, i, value)


def store_release_py(row: np.ndarray, i: int, value: int) -> None:
    """A release store from Python (the worker's spin loads it without the GIL)."""
    _store_release_kernel(row, i, value)


def _worker(serve: Callable, flags: np.ndarray, sem: threading.Semaphore, block: tuple[int, int], args: tuple,
            errors: list[BaseException]) -> None:  # fmt: skip
    done = 0
    lo, hi = block
    while True:
        try:
            done = serve(flags, done, lo, hi, args)
        except BaseException as exc:  # noqa: BLE001 - reported by the driver's run(), never lost in a thread
            errors.append(exc)
            done = int(flags[POSTED])
            store_release_py(flags, DONE, done)
            continue
        if done == STOP:
            return
        flags[_SLEEPING] = 1  # then look once more: a step posted before the flag was seen gets no release
        if int(flags[POSTED]) == done:
            sem.acquire()
        flags[_SLEEPING] = 0


def _stop(flags: np.ndarray, sems: list[threading.Semaphore], threads: list[threading.Thread]) -> None:
    for w, sem in enumerate(sems):
        store_release_py(flags[w], POSTED, STOP)
        sem.release()
    for t in threads:
        t.join()

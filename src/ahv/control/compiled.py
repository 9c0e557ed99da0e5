"""The dispatch of the built-in compiled controllers inside the fused simulation kernel.

numba reuses its disk cache only when every called function is statically known (a kernel passed as an
argument recompiles in every process), so the simulation calls one dispatcher, :func:`controller_step`,
which branches on the controller's integer ``kind`` to its kernel: the paper's controller
(:mod:`ahv.control.ptsmc`, kernel :func:`ahv.control.ahv_loops.controller_kernel`), the LQR baseline
(:mod:`ahv.control.lqr`) and ``ptsmc_plus`` (:mod:`ahv.control.ptsmc_plus`, kernel
:func:`ahv.control.plus_loops.plus_kernel`). The controllers themselves are listed once, in
:data:`ahv.control.registry.REGISTRY`; adding a compiled one is its module, one registry line and a branch
here. A kind without a branch returns :data:`~ahv.errors.UNKNOWN_CONTROLLER` (its own message, never taken
for a numerical failure).
"""

from __future__ import annotations

from ahv._jit import kernel
from ahv.control import lqr, ptsmc, ptsmc_plus
from ahv.control.ahv_loops import controller_kernel
from ahv.control.lqr import lqr_kernel
from ahv.control.plus_loops import plus_kernel
from ahv.errors import UNKNOWN_CONTROLLER

__all__ = ["controller_step"]


@kernel
def controller_step(kind, t, y, r, first, cp, c, cdot, cmd, diag, design, work):
    """One sample of the compiled controller ``kind`` (the interface of :mod:`ahv.control.interface`).

    Parameters
    ----------
    kind : int
        The controller's ``kind`` (:attr:`ahv.control.interface.CompiledController.kind`).
    t : float
        Time [s].
    y, r : ndarray
        Measurements (:class:`~ahv.control.interface.Y`) and commands (:class:`~ahv.control.interface.R`).
    first : bool
        The first sample of the run.
    cp, c : ndarray
        The controller's parameters and internal states.
    cdot, cmd, diag : ndarray
        Receive the state derivatives (advanced by forward Euler over the sample), the actuator commands
        ``(delta_e_cmd, phi_cmd)`` and the saved channels.
    design : ModelArrays
        The rigid design model (:class:`ahv.dynamics.eom.ModelArrays`), for a controller that evaluates it.
    work : ndarray
        Its scratch (:func:`ahv.control.ahv_loops.new_work`: kept from sample to sample).

    Returns
    -------
    int
        ``OK``, the status that stops the run, or ``UNKNOWN_CONTROLLER``.
    """
    if kind == ptsmc.KIND:
        return controller_kernel(t, y, r, first, cp, c, cdot, cmd, diag, design, work)
    if kind == lqr.KIND:
        return lqr_kernel(t, y, r, first, cp, c, cdot, cmd, diag)
    if kind == ptsmc_plus.KIND:
        return plus_kernel(t, y, r, first, cp, c, cdot, cmd, diag, design, work)
    return UNKNOWN_CONTROLLER

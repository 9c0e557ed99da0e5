"""The built-in compiled controllers, selected by an integer ``kind`` inside the fused simulation kernel.

numba reuses its disk cache only when every called function is statically known (a kernel passed as an
argument recompiles in every process), so the simulation calls one dispatcher, :func:`controller_step`,
which branches to the kernel of the controller's ``kind``: the paper's controller
(:mod:`ahv.control.ptsmc`, kernel :func:`ahv.control.ahv_loops.controller_kernel`), the LQR baseline
(:mod:`ahv.control.lqr`) and ``ptsmc_plus`` (:mod:`ahv.control.ptsmc_plus`, kernel
:func:`ahv.control.plus_loops.plus_kernel`). Adding a built-in: a kernel with this signature (unused
arguments allowed), a :class:`~ahv.control.interface.CompiledController` subclass with a new ``kind``, a
branch here and an entry in :data:`CONFIGS`.
"""

from __future__ import annotations

from ahv._jit import kernel
from ahv.control import lqr, ptsmc, ptsmc_plus
from ahv.control.ahv_loops import controller_kernel
from ahv.control.lqr import lqr_kernel
from ahv.control.plus_loops import plus_kernel
from ahv.errors import NONFINITE

__all__ = ["CONFIGS", "CONTROLLERS", "controller_step"]

CONFIGS = {"ptsmc": ptsmc.PTSMCConfig, "lqr": lqr.LQRConfig, "ptsmc_plus": ptsmc_plus.PTSMCPlusConfig}
"""Scenario ``[controller] type`` -> configuration model of each built-in compiled controller."""
CONTROLLERS = {
    "ptsmc": ptsmc.PaperController,
    "lqr": lqr.LQRController,
    "ptsmc_plus": ptsmc_plus.PlusController,
}
"""Scenario ``[controller] type`` -> the built-in compiled controller's class (its channels and units)."""


@kernel
def controller_step(kind, t, y, r, first, cp, c, cdot, cmd, diag, fp, dpd, ts, tst, tn, td, tc, work):
    """One sample of the compiled controller ``kind`` (the interface of :mod:`ahv.control.interface`).

    Parameters
    ----------
    kind : int
        The controller (``ptsmc.KIND``, ``lqr.KIND``, ``ptsmc_plus.KIND``).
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
    fp, dpd, ts, tst, tn, td, tc, work : ndarray
        The rigid design model (force parameters, dynamics parameters, force-table arrays) and scratch, for a
        controller that evaluates it (:func:`ahv.control.ahv_loops.new_work`: kept from sample to sample).

    Returns
    -------
    int
        ``OK`` or the status that stops the run.
    """
    if kind == ptsmc.KIND:
        return controller_kernel(t, y, r, first, cp, c, cdot, cmd, diag, fp, dpd, ts, tst, tn, td, tc, work)
    if kind == lqr.KIND:
        return lqr_kernel(t, y, r, first, cp, c, cdot, cmd, diag)
    if kind == ptsmc_plus.KIND:
        return plus_kernel(t, y, r, first, cp, c, cdot, cmd, diag, fp, dpd, ts, tst, tn, td, tc, work)
    return NONFINITE

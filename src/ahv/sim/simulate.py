"""Run a scenario: :func:`simulate`, the one entry point -- prepare a :class:`~ahv.sim.engine.ClosedLoop`,
run it to the end, wrap its result.

The physics lives in :mod:`ahv.sim.closed_loop`, the loop as an object in :mod:`ahv.sim.engine`, the
controllers in :mod:`ahv.control` (the interface: :mod:`ahv.control.interface`).
"""

from __future__ import annotations

import time

from ahv.sim.engine import ClosedLoop, build_controller

__all__ = ["build_controller", "simulate"]


def simulate(scenario, *, force_model=None, table=None, controller=None, progress: bool = False):
    """Run ``scenario`` (a :class:`~ahv.sim.scenario.Scenario`); return a :class:`~ahv.sim.results.SimResult`.

    The plant starts at its own trim (the flexible trim for the weak and strong models, paper Table 1)
    computed with nominal forces from the same force source; the controller designs on the rigid model at
    eta = 0 (paper Section 4). A run that leaves the force envelope or diverges returns the rows computed so
    far with ``status`` "envelope" or "diverged" and a message (nothing is lost); a plain-Python controller
    that raises ends the run with status "error" (the rows so far are kept). It does not raise for a failing
    run.

    Parameters
    ----------
    scenario : Scenario
        Flight condition, model, commands, controller, perturbation, disturbance, dt, duration, save rate.
    force_model : ForceModel, optional
        Vehicle and force options (default: the paper vehicle). A scenario ``calibration`` replaces the
        vehicle's calibration factors (:mod:`ahv.calibration`).
    table : ForceTable, optional
        Force table for ``force_source = "table"`` (default: the cached default table of the calibrated
        ``force_model``, opened once per process). A table built for another calibration raises
        :class:`~ahv.errors.ConfigError`.
    controller : optional
        Overrides the scenario's ``[controller]``: a built-in's configuration, a compiled controller, or any
        object with ``reset(trim)`` and ``step(t, y, r) -> (delta_e, phi)`` (:mod:`ahv.control.interface`).
    progress : bool
        Show a progress bar for building the force table, if one is needed, and a notice on stderr while
        numba compiles the kernels (the first run after an install).

    Notes
    -----
    ``result.info["wall_time_s"]`` is the whole call's wall time, the preparation included.
    """
    t_wall = time.perf_counter()
    loop = ClosedLoop.from_scenario(scenario, controller=controller, force_model=force_model, table=table,
                                    progress=progress)  # fmt: skip
    loop.run()
    result = loop.result()
    result.info["wall_time_s"] = time.perf_counter() - t_wall
    return result

"""Run a scenario: trim the plant, build the controller and the parameter arrays, integrate the closed loop,
wrap the result.

:func:`simulate` is the one entry point; the physics lives in :mod:`ahv.sim.closed_loop`, the controllers in
:mod:`ahv.control` (the interface: :mod:`ahv.control.interface`).
"""

from __future__ import annotations

import contextlib
import math
import sys
import threading
import time
from typing import Any

import numpy as np

from ahv.analysis.trim import trim
from ahv.control.interface import (
    COMMANDS,
    FLEX_MEASUREMENTS,
    MEASUREMENTS,
    CompiledController,
    ControllerSetup,
    channel_list,
)
from ahv.control.user import check_controller
from ahv.dynamics import DynamicModel
from ahv.dynamics.actuators import ActuatorParams
from ahv.dynamics.eom import DP, N_STATES, S
from ahv.errors import DIVERGED, NONFINITE, OK, STATUS_NAMES, ConfigError, EnvelopeError, InputError
from ahv.sim.closed_loop import (
    AWAIT,
    BASE_CHANNEL_UNITS,
    BASE_CHANNELS,
    EXTERNAL,
    N_BASE,
    N_Z,
    Workspace,
    command_at,
    run_steps,
)
from ahv.units import DEG


def _profile(segments, key: str, scale: float) -> np.ndarray:
    """Rows (kind, t0, t1, delta) for :func:`~ahv.sim.closed_loop.command_at`; ``scale``: delta to SI."""
    rows = []
    for seg in segments:
        delta = getattr(seg, key) * scale
        if seg.type == "step":
            rows.append((0.0, seg.time_s, seg.time_s, delta))
        else:
            rows.append((1.0, seg.start_s, seg.end_s, delta))
    return np.array(rows, dtype=np.float64).reshape(-1, 4)


_TRIMS: dict[tuple, tuple] = {}
_TRIMS_MAX = 32  # choice: bounds the memo; a campaign worker needs one entry, a script a few


def _plant_trim(model: str, fm, table, mach: float, altitude_m: float, actuators=None):
    """The plant's nominal trim, memoised per (model, force model, table, flight condition, actuator limits).

    A campaign simulates one scenario hundreds of times with the same force model and table; the trim is
    deterministic and the dispersions act after it (on the plant parameters and the initial state), so it
    is computed once per worker. The force model is identified by its content (the vehicle's hash, with
    its calibration, and the force options), so a fresh default ``ForceModel()`` per call (what
    :func:`simulate` builds without one) finds its trim too; the table by identity (an entry holds its
    table, so the id is not reused while the entry lives).
    """
    options = tuple(sorted(fm.options.to_dict().items()))
    act = actuators or ActuatorParams()
    key = (model, fm.vehicle.hash(), options, id(table), float(mach), float(altitude_m), act)
    hit = _TRIMS.get(key)
    if hit is not None and hit[0] is table:
        return hit[1]
    op = trim(DynamicModel(model, fm, table=table), mach, altitude_m, actuators=act)
    if len(_TRIMS) >= _TRIMS_MAX:
        _TRIMS.pop(next(iter(_TRIMS)))
    _TRIMS[key] = (table, op)
    return op


_COMPILE_NOTICE_S = 2.0  # choice: loading the cached kernels (a warm start) takes well under this


@contextlib.contextmanager
def _compile_notice(enabled: bool, delay_s: float = _COMPILE_NOTICE_S):
    """Say on stderr why the run is slow when numba compiles the closed loop (first run after an install or
    upgrade, ~30 s, cached on disk afterwards): only for the first run in a process, only if the block has
    not finished after ``delay_s``."""
    if not enabled or run_steps.overloads:
        yield
        return
    timer = threading.Timer(delay_s, lambda: print(
        "compiling the closed-loop kernels (first run after installing ahv: ~30 s; numba caches them)...",
        file=sys.stderr, flush=True,
    ))  # fmt: skip
    timer.daemon = True
    timer.start()
    try:
        yield
    finally:
        timer.cancel()


def build_controller(scenario, controller=None):
    """The controller of a run: ``controller`` if given, else the scenario's ``[controller]``.

    ``controller`` may be a built-in's configuration (e.g. :class:`ahv.control.lqr.LQRConfig`), a
    :class:`~ahv.control.interface.CompiledController`, or any object with ``reset(trim)`` and
    ``step(t, y, r)`` (a plain-Python controller). Returns a compiled controller or a checked Python object.
    """
    spec = scenario.controller if controller is None else controller
    if isinstance(spec, CompiledController):
        return spec
    if hasattr(spec, "build") and hasattr(spec, "type"):  # a configuration model (built-in or "python")
        return spec.build()
    check_controller(spec, type(spec).__name__)
    return spec


def _controller_arrays(ctrl, setup: ControllerSetup):
    """(kind, period, cp, c0, channel names, units, measures_flex) of a controller for :func:`run_steps`."""
    names, units = channel_list(ctrl)
    flex = bool(getattr(ctrl, "measures_flex", False))
    if isinstance(ctrl, CompiledController):
        cp = np.ascontiguousarray(ctrl.parameters(setup), dtype=np.float64)
        c0 = np.ascontiguousarray(ctrl.initial_state(setup), dtype=np.float64)
        return ctrl.kind, 1, cp, c0, names, units, flex
    dt_c = getattr(ctrl, "dt_s", None)
    if dt_c is None:
        return EXTERNAL, 1, np.zeros(0), np.zeros(0), names, units, flex
    period = round(dt_c / setup.dt_s)
    if period < 1 or abs(period * setup.dt_s - dt_c) > 1e-9 * dt_c:
        raise ConfigError(
            f"controller {type(ctrl).__name__}: dt_s={dt_c:g} must be a positive multiple of the scenario's "
            f"dt_s={setup.dt_s:g}"
        )
    return EXTERNAL, period, np.zeros(0), np.zeros(0), names, units, flex


def _python_loop(ctrl, args, ws, names_y, flex, n_diag, dt):
    """Run :func:`run_steps` from sample to sample of a plain-Python controller; returns (rows, status, step,
    error message or "")."""
    rows, step, resume = 0, 0, False
    commands = COMMANDS
    while True:
        rows, status, step = run_steps(
            *args[0], resume, *args[1], rows, step, *args[2], *ws.arrays(), args[3]
        )
        if status != AWAIT:
            return rows, status, step, ""
        t = step * dt
        y = dict(zip(names_y, ws.y.tolist(), strict=False))
        r = dict(zip(commands, ws.r.tolist(), strict=True))
        try:
            de, ph = ctrl.step(t, y, r)
            de, ph = float(de), float(ph)
            if not (math.isfinite(de) and math.isfinite(ph)):
                raise ValueError(f"it returned non-finite commands ({de}, {ph})")
            if n_diag:
                ws.diag[:] = np.asarray(ctrl.diagnostics(), dtype=np.float64).reshape(n_diag)
        except Exception as exc:  # noqa: BLE001 - a user's controller may raise anything: end the run
            why = " ".join(str(exc).split())
            return (
                rows,
                -1,
                step,
                f"controller {type(ctrl).__name__}.step raised at t = {t:.3f} s: "
                + (f"{type(exc).__name__}: {why}"),
            )
        ws.cmd[0], ws.cmd[1] = de, ph
        resume = True


def _envelope_exit(fm, table, states) -> tuple[str, dict[str, Any]]:
    """(message, detail) of the first of ``states`` (13-vectors: plant + actuators) that the plant's force
    source rejects, re-evaluated in Python (:meth:`ahv.table.ForceTable.lookup` or
    :meth:`ahv.forces.model.ForceModel.evaluate`); ``detail`` is :meth:`ahv.errors.EnvelopeError.detail`
    (the variable, its value, its valid range). ``("", {})`` when none is rejected (e.g. the controller's
    design model left its table at a state the plant accepts)."""
    for z in states:
        args = (z[S.H], z[S.V], z[S.ALPHA], z[S.ETA_F], z[S.ETA_A], z[N_STATES], z[N_STATES + 2])
        try:
            (table.lookup if table is not None else fm.evaluate)(*(float(a) for a in args))
        except EnvelopeError as exc:
            return str(exc), exc.detail()
        except InputError as exc:
            return str(exc), {}
    return "", {}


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
        ``force_model``). A table built for another calibration raises :class:`~ahv.errors.ConfigError`.
    controller : optional
        Overrides the scenario's ``[controller]``: a built-in's configuration, a compiled controller, or any
        object with ``reset(trim)`` and ``step(t, y, r) -> (delta_e, phi)`` (:mod:`ahv.control.interface`).
    progress : bool
        Show a progress bar for building the force table, if one is needed, and a notice on stderr while
        numba compiles the kernels (the first run after an install).
    """
    from ahv.calibration import describe_calibration
    from ahv.forces.model import ForceModel
    from ahv.sim.results import SimResult

    t_wall = time.perf_counter()
    fm = force_model or ForceModel()
    ctrl = build_controller(scenario, controller)
    if scenario.calibration is not None:
        from ahv.calibration import load_calibration

        fm = fm.with_calibration(load_calibration(scenario.calibration))
    if scenario.force_source == "table" and table is None:
        from ahv.table import cached_table

        table = cached_table(fm, progress=progress)
    elif scenario.force_source == "table":
        from ahv.calibration import check_table_calibration

        check_table_calibration(table, fm.vehicle)
    with _compile_notice(progress):  # the trim and the run compile on a first run
        tab = table if scenario.force_source == "table" else None
        p = scenario.perturbation
        plant = DynamicModel(scenario.model, fm, table=tab, perturbation=(p.thrust, p.drag, p.moment))
        pl = scenario.plant
        if pl.active:  # off-nominal plant; the controller's design model stays nominal
            plant.dp[DP.M] *= pl.mass_factor
            plant.dp[DP.IY] *= pl.inertia_factor
            plant.dp[DP.K_RHO] = pl.density_factor
        # the controller's rigid design model (eta = 0): through the table's eta = 0 slice, 4x fewer corners
        design = DynamicModel("rigid", fm, table=tab.rigid_slice() if tab is not None else None)
        act = scenario.actuators.params()
        op = _plant_trim(scenario.model, fm, tab, scenario.flight.mach, scenario.flight.altitude_m, act)
        setup = ControllerSetup(trim=op, design=design, dt_s=scenario.dt_s, actuators=act)
        kind, period, cp, c0, ctrl_names, ctrl_units, flex = _controller_arrays(ctrl, setup)
        if kind == EXTERNAL:
            ctrl.reset(op)
        z0 = np.zeros(N_Z)
        z0[:N_STATES] = op.x
        z0[N_STATES], z0[N_STATES + 2] = op.u
        off = scenario.initial_offset
        z0[S.V] += off.V_m_s
        z0[S.ALPHA] += off.alpha_deg * DEG
        z0[S.THETA] += off.alpha_deg * DEG  # keep gamma = 0: the offset is a pitch attitude error
        z0[S.Q] += off.q_deg_s * DEG
        z0[S.H] += off.h_m
        dt = scenario.dt_s
        n_steps = round(scenario.duration_s / dt)
        save_every = max(1, round(1.0 / (dt * scenario.save_rate_hz)))
        d = scenario.disturbance
        dist = np.array([
            float(d.enabled), d.alpha_amplitude_deg_s * DEG, d.alpha_omega_rad_s,
            d.q_amplitude_deg_s2 * DEG, d.q_omega_rad_s, d.alpha_phase_rad, d.q_phase_rad,
        ])  # fmt: skip
        cmds = scenario.commands
        bases = np.array([op.x[S.V], op.x[S.ALPHA], op.x[S.H]])
        profiles = (
            _profile(cmds.velocity, "delta_m_s", 1.0),
            _profile(cmds.alpha, "delta_deg", DEG),
            _profile(cmds.altitude, "delta_m", 1.0),
        )
        pre = np.array([command_at(0.0, bases[i], profiles[i])[0] for i in range(3)])
        n_diag = len(ctrl_names)
        out = np.full((n_steps // save_every + 1, N_BASE + n_diag), np.nan)
        ws = Workspace(c0.size, n_diag)
        z, c = z0.copy(), c0.copy()
        head = (int(plant.model), kind, period)
        state = (z, c, pre)
        rest = (
            n_steps, dt, save_every, z0, bases, *profiles, cmds.prefilter_time_constant_s,
            cp, fm.params, plant.dp, design.dp, act.to_array(), dist, flex, *plant.tab, *design.tab,
        )  # fmt: skip
        error = ""
        if kind == EXTERNAL:
            names_y = MEASUREMENTS + (FLEX_MEASUREMENTS if flex else ())
            loop_args = (head, state, rest, out)
            rows, status, step, error = _python_loop(ctrl, loop_args, ws, names_y, flex, n_diag, dt)
        else:
            rows, status, step = run_steps(*head, False, *state, 0, 0, *rest, *ws.arrays(), out)
    info_exit: dict[str, Any] = {}
    if error:
        kind_s, message = "error", error
    elif status == OK:
        kind_s, message = "ok", ""
    else:
        kind_s = "diverged" if status in (NONFINITE, DIVERGED) else "envelope"
        why = {
            NONFINITE: "a state or a control became non-finite",
            DIVERGED: "the state left the divergence bounds (|dV| > 50 % V0, |d alpha| > 8 deg, |q| > 1 "
            "rad/s or |eta| > 30)",
        }.get(status, "")
        if not why:  # an envelope exit: re-evaluate the run's last states to name what left its range
            why, exit_detail = _envelope_exit(fm, tab, (z, ws.zt))
            info_exit = {"t_s": step * dt, "status": STATUS_NAMES.get(status, str(status)), **exit_detail}
            why = why or "the state left the force model's or table's valid range"
        message = f"run stopped at t = {step * dt:.3f} s ({STATUS_NAMES.get(status, status)}): {why}"
    t = np.arange(rows) * save_every * dt
    names = BASE_CHANNELS + ctrl_names
    channels = {name: out[:rows, j].copy() for j, name in enumerate(names)}
    info = {
        "trim": op.to_dict(),
        "steps": int(step),
        "wall_time_s": time.perf_counter() - t_wall,
        "force_source": scenario.force_source,
        "controller": getattr(ctrl, "name", type(ctrl).__name__),
    }
    # what the plant ran with (a calibrated force_model without a scenario calibration included)
    cal_name, cal_factors = describe_calibration(
        scenario.calibration, fm.vehicle.calibration, "of the force model"
    )
    info |= {"calibration": cal_name, "calibration_factors": cal_factors}
    if info_exit:
        info["envelope_exit"] = info_exit | {"message": message}
    units = dict(zip(names, BASE_CHANNEL_UNITS + ctrl_units, strict=True))
    return SimResult(t, channels, units, kind_s, message, scenario, info)

"""The closed loop as an object: :class:`ClosedLoop`, prepared once from a scenario, then reset, run, stepped
with the caller's actuator commands, snapshot and restored, and wrapped into a result.

:func:`ahv.sim.simulate.simulate` is ``ClosedLoop.from_scenario(...).run()`` and ``.result()``; a script, an
RL agent, a tuner or an FMU host drives the same object from outside (docs/architecture.md, "The closed
loop as an engine"). The compiled loop is :func:`ahv.sim.closed_loop.run_steps`.

Examples
--------
>>> from ahv.sim.scenario import load_scenario
>>> loop = ClosedLoop.from_scenario(load_scenario("fig3").model_copy(
...     update={"force_source": "direct", "duration_s": 0.02}))
>>> loop.t, loop.status.kind
(0.0, 'running')
>>> round(loop.measurements()["V"], 3)
2392.451
>>> loop.step(*loop.trim.u, n_samples=10).kind, round(loop.t, 6)
('running', 0.01)
>>> s = loop.snapshot(); _ = loop.run(); loop.restore(s); round(loop.t, 6)
0.01
"""

from __future__ import annotations

import contextlib
import copy
import dataclasses
import math
import sys
import threading
import time
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np

from ahv._jit import plain
from ahv.analysis import trim_store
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
from ahv.dynamics import STATE_NAMES, DynamicModel
from ahv.dynamics.actuators import ACTUATOR_STATE_NAMES, ActuatorParams
from ahv.dynamics.eom import N_STATES, S
from ahv.errors import (
    DIVERGED,
    NONFINITE,
    OK,
    STATUS_NAMES,
    UNKNOWN_CONTROLLER,
    ConfigError,
    EnvelopeError,
    InputError,
)
from ahv.sim.closed_loop import (
    AWAIT,
    BASE_CHANNEL_UNITS,
    BASE_CHANNELS,
    EXTERNAL,
    IX,
    N_BASE,
    N_Z,
    PAUSED,
    CommandArrays,
    ControllerArrays,
    RunArrays,
    disturbance_array,
    new_scratch,
    new_state,
    run_steps,
)
from ahv.sim.commands import command_at
from ahv.units import DEG

__all__ = ["ClosedLoop", "LoopBundles", "LoopStatus", "Snapshot", "build_controller"]

USER_ERROR = -100
"""Status of a run ended by a plain-Python controller that raised (not a kernel status)."""


@dataclass(frozen=True)
class LoopStatus:
    """Where a :class:`ClosedLoop` stands.

    Attributes
    ----------
    kind : {"running", "ok", "diverged", "envelope", "error"}
        ``running``: it can go on; ``ok``: the scenario's duration is complete; the others: the run stopped
        (a divergence or a non-finite state, an exit from the force model's or table's envelope, a
        controller that failed) and cannot go on.
    message : str
        Why it stopped (empty while running or ok).
    detail : dict
        For an envelope exit, the variable, its value, its valid range and the time (as
        :meth:`ahv.errors.EnvelopeError.detail`); else empty.
    """

    kind: str
    message: str = ""
    detail: dict[str, Any] = field(default_factory=dict)

    @property
    def stopped(self) -> bool:
        """The run cannot go on (complete or stopped)."""
        return self.kind != "running"


@dataclass(frozen=True)
class Snapshot:
    """Everything that determines a :class:`ClosedLoop`'s future (from :meth:`ClosedLoop.snapshot`)."""

    state: tuple[np.ndarray, ...]
    rows: np.ndarray
    status: LoopStatus
    python_controller: Any = None


class LoopBundles(NamedTuple):
    """:meth:`ClosedLoop.bundles`: the first ten arguments of :func:`~ahv.sim.closed_loop.run_steps` (which
    takes them as plain tuples, :func:`ahv._jit.plain`)."""

    plant: Any
    design: Any
    ctrl: ControllerArrays
    cmds: CommandArrays
    ap: np.ndarray
    dist: np.ndarray
    run: RunArrays
    state: Any
    scratch: Any
    out: np.ndarray


_TRIMS: dict[tuple, tuple] = {}
_TRIMS_MAX = 32  # choice: bounds the memo; a campaign worker needs one entry, a script a few


def _plant_trim(model: str, fm, table, mach: float, altitude_m: float, actuators=None):
    """The plant's nominal trim, memoised per (model, force model, table, flight condition, actuator limits).

    A campaign simulates one scenario hundreds of times with the same force model and table; the trim is
    deterministic and the dispersions act after it (on the plant parameters and the initial state), so it
    is computed once per worker. The force model is identified by its content (the vehicle's hash, with
    its calibration, and the force options), so a fresh default ``ForceModel()`` per call (what
    :meth:`ClosedLoop.from_scenario` builds without one) finds its trim too; the table by identity (an entry
    holds its table, so the id is not reused while the entry lives). Across processes the trims are kept on
    disk (:mod:`ahv.analysis.trim_store`), the table identified by its cache key and eta extrapolation.
    """
    options = tuple(sorted(fm.options.to_dict().items()))
    act = actuators or ActuatorParams()
    key = (model, fm.vehicle.hash(), options, id(table), float(mach), float(altitude_m), act)
    hit = _TRIMS.get(key)
    if hit is not None and hit[0] is table:
        return hit[1]
    # across processes: the table by its content key (a table without one, built in memory, is not stored)
    table_key = "direct" if table is None else table.attrs.get("cache_key")
    disk_key = None
    if table_key is not None:
        table_id = [table_key, None if table is None else table.eta_extrapolation]
        disk_key = {
            "model": model, "vehicle": fm.vehicle.hash(), "options": dict(options), "table": table_id,
            "mach": float(mach), "altitude_m": float(altitude_m), "actuators": dataclasses.asdict(act),
        }  # fmt: skip
    op = trim_store.load(disk_key) if disk_key is not None else None
    if op is None:
        op = trim(DynamicModel(model, fm, table=table), mach, altitude_m, actuators=act)
        if disk_key is not None:
            trim_store.store(disk_key, op)
    if len(_TRIMS) >= _TRIMS_MAX:
        _TRIMS.pop(next(iter(_TRIMS)))
    _TRIMS[key] = (table, op)
    return op


_COMPILE_NOTICE_S = 2.0  # choice: loading the cached kernels (a warm start) takes well under this


@contextlib.contextmanager
def _compile_notice(enabled: bool, delay_s: float = _COMPILE_NOTICE_S):
    """Say on stderr why the run is slow when numba compiles the closed loop (a first run after an install
    or an upgrade; cached on disk afterwards): only for the first run in a process, only if the block has
    not finished after ``delay_s``, with the time it has taken so far every few seconds."""
    if not enabled or run_steps.overloads:
        yield
        return
    from ahv._jit import COLD_COMPILE_S

    t0 = time.perf_counter()
    stop = threading.Event()

    def tell() -> None:
        if stop.wait(delay_s):
            return
        print(f"compiling the closed-loop kernels (the first run after installing ahv: ~{COLD_COMPILE_S:.0f} "
              "s on 2 cores; numba caches them)...", file=sys.stderr, flush=True)  # fmt: skip
        while not stop.wait(10.0):
            print(f"  ... still compiling, {time.perf_counter() - t0:.0f} s", file=sys.stderr, flush=True)

    thread = threading.Thread(target=tell, daemon=True)
    thread.start()
    try:
        yield
    finally:
        stop.set()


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


def _controller_arrays(ctrl, setup: ControllerSetup) -> tuple[ControllerArrays, np.ndarray]:
    """(the :class:`ControllerArrays` of a controller, its initial state)."""
    flex = bool(getattr(ctrl, "measures_flex", False))
    if isinstance(ctrl, CompiledController):
        cp = np.ascontiguousarray(ctrl.parameters(setup), dtype=np.float64)
        c0 = np.ascontiguousarray(ctrl.initial_state(setup), dtype=np.float64)
        return ControllerArrays(int(ctrl.kind), 1, flex, cp), c0
    dt_c = getattr(ctrl, "dt_s", None)
    period = 1
    if dt_c is not None:
        period = round(dt_c / setup.dt_s)
        if period < 1 or abs(period * setup.dt_s - dt_c) > 1e-9 * dt_c:
            raise ConfigError(
                f"controller {type(ctrl).__name__}: dt_s={dt_c:g} must be a positive multiple of the "
                f"scenario's dt_s={setup.dt_s:g}"
            )
    return ControllerArrays(EXTERNAL, period, flex, np.zeros(0)), np.zeros(0)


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


class ClosedLoop:
    """Plant + actuators + controller of one scenario, advanced from outside (module docstring).

    Build one with :meth:`from_scenario`. It starts at t = 0 at the trim with the first sample measured;
    :meth:`run` advances it with the scenario's controller, :meth:`step` with the caller's actuator
    commands; :meth:`snapshot` / :meth:`restore` stop and go on exactly; :meth:`result` wraps the rows so
    far into a :class:`~ahv.sim.results.SimResult`.

    Attributes
    ----------
    scenario : Scenario
        The scenario (with its duration, the longest a run can go).
    plant, design : DynamicModel
        The plant (its Eq. (59) perturbations and plant factors) and the controller's rigid, nominal design
        model at eta = 0.
    trim : OperatingPoint
        The plant's trim the run starts from.
    controller : object
        The compiled controller or the plain-Python controller object.
    force_model, table :
        The (calibrated) force model and the table (None on the direct forces).
    channels, units : tuple of str
        The saved channels (:data:`~ahv.sim.closed_loop.BASE_CHANNELS`, then the controller's) and units.
    """

    def __init__(self, *, scenario, force_model, table, plant, design, trim_op, controller, setup) -> None:
        self.scenario = scenario
        self.force_model = force_model
        self.table = table
        self.plant = plant
        self.design = design
        self.trim = trim_op
        self.controller = controller
        self._ctrl, self._c0 = _controller_arrays(controller, setup)
        self._python = controller if self._ctrl.kind == EXTERNAL else None
        names, units = channel_list(controller)
        self.channels = BASE_CHANNELS + names
        self.units = BASE_CHANNEL_UNITS + units
        self._measured = MEASUREMENTS + (FLEX_MEASUREMENTS if self._ctrl.flex else ())
        s = scenario
        dt = s.dt_s
        self._ap = setup.actuators.to_array()
        self._dist = disturbance_array(s.disturbance)
        base = np.array([trim_op.x[S.V], trim_op.x[S.ALPHA], trim_op.x[S.H]])
        cmds = s.commands
        self._cmds = CommandArrays(
            base, cmds.profile("velocity"), cmds.profile("alpha"), cmds.profile("altitude"),
            float(cmds.prefilter_time_constant_s),
        )  # fmt: skip
        z0 = np.zeros(N_Z)
        z0[:N_STATES] = trim_op.x
        z0[N_STATES], z0[N_STATES + 2] = trim_op.u
        off = s.initial_offset
        z0[S.V] += off.V_m_s
        z0[S.ALPHA] += off.alpha_deg * DEG
        z0[S.THETA] += off.alpha_deg * DEG  # keep gamma = 0: the offset is a pitch attitude error
        z0[S.Q] += off.q_deg_s * DEG
        z0[S.H] += off.h_m
        n_steps = round(s.duration_s / dt)
        save_every = max(1, round(1.0 / (dt * s.save_rate_hz)))
        self._run = RunArrays(float(dt), int(n_steps), int(save_every), z0)
        self._pre0 = np.array([command_at(0.0, base[i], p)[0] for i, p in enumerate(self._cmds[1:4])])
        self._out = np.full((n_steps // save_every + 1, len(self.channels)), np.nan)
        self._scratch = new_scratch()
        self._wall = 0.0
        self.reset()

    # --- construction -----------------------------------------------------------------------------------
    @classmethod
    def from_scenario(
        cls, scenario, *, controller=None, force_model=None, table=None, progress: bool = False
    ):
        """Prepare ``scenario``: calibration, force table, plant, design model, trim, controller, commands,
        disturbances, all checked once.

        Parameters
        ----------
        scenario : Scenario
            Flight condition, model, commands, controller, perturbation, disturbance, dt, duration, save rate.
        controller : optional
            Overrides the scenario's ``[controller]``: a built-in's configuration, a compiled controller, or
            any object with ``reset(trim)`` and ``step(t, y, r) -> (delta_e, phi)``.
        force_model : ForceModel, optional
            Vehicle and force options (default: the paper vehicle); a scenario ``calibration`` replaces its
            calibration factors.
        table : ForceTable, optional
            Force table for ``force_source = "table"`` (default: the cached default table of the calibrated
            force model, opened once per process). A table built for another calibration raises
            :class:`~ahv.errors.ConfigError`.
        progress : bool
            A progress bar for building a force table, and a notice on stderr while numba compiles.
        """
        from ahv.forces.model import ForceModel

        fm = force_model or ForceModel()
        ctrl = build_controller(scenario, controller)
        if scenario.calibration is not None:
            from ahv.calibration import load_calibration

            fm = fm.with_calibration(load_calibration(scenario.calibration))
        tab = None
        if scenario.force_source == "table" and table is None:
            from ahv.table import cached_table

            tab = cached_table(fm, progress=progress)
        elif scenario.force_source == "table":
            from ahv.calibration import check_table_calibration

            check_table_calibration(table, fm.vehicle)
            tab = table
        with _compile_notice(progress):  # the trim compiles on a first run
            p = scenario.perturbation
            plant = DynamicModel(scenario.model, fm, table=tab, perturbation=(p.thrust, p.drag, p.moment),
                                 factors=scenario.plant.factors())  # fmt: skip
            # the controller's rigid, nominal design model (eta = 0): the table's eta = 0 slice (4x fewer
            # corners per lookup)
            design = DynamicModel("rigid", fm, table=tab.rigid_slice() if tab is not None else None)
            act = scenario.actuators.params()
            op = _plant_trim(scenario.model, fm, tab, scenario.flight.mach, scenario.flight.altitude_m, act)
            setup = ControllerSetup(trim=op, design=design, dt_s=scenario.dt_s, actuators=act)
            loop = cls(scenario=scenario, force_model=fm, table=tab, plant=plant, design=design, trim_op=op,
                       controller=ctrl, setup=setup)  # fmt: skip
            loop._progress = progress
        return loop

    # --- state --------------------------------------------------------------------------------------------
    def reset(self) -> None:
        """Back to t = 0 at the trim (a plain-Python controller's ``reset(trim)`` is called), first sample
        measured."""
        self._state = new_state(self._run.z_init, self._c0, len(self.channels) - N_BASE, self._ap, self._pre0)
        self._args = plain(self.bundles())  # run_steps' arguments (restore copies into these arrays)
        self._out[:] = np.nan
        self._status = LoopStatus("running")
        self._code = OK
        self._wall = 0.0
        if self._python is not None:
            self._python.reset(self.trim)
        self._advance(0, hold=True)  # measure the first sample (stops before its control)

    @property
    def t(self) -> float:
        """Time reached [s]."""
        return float(self._state.ints[IX.STEP]) * self._run.dt

    @property
    def duration_s(self) -> float:
        """The scenario's duration [s]: the end of the run."""
        return self._run.n_steps * self._run.dt

    @property
    def status(self) -> LoopStatus:
        """Where the run stands (:class:`LoopStatus`)."""
        return self._status

    @property
    def state(self) -> dict[str, float]:
        """The plant's and the actuators' states by name (SI, radians; :data:`ahv.dynamics.STATE_NAMES`
        and :data:`ahv.dynamics.actuators.ACTUATOR_STATE_NAMES`)."""
        return dict(zip(STATE_NAMES + ACTUATOR_STATE_NAMES, self._state.z.tolist(), strict=True))

    def measurements(self) -> dict[str, float]:
        """The last sample's measurements by name (:data:`ahv.control.interface.MEASUREMENTS`, and the
        flexible ones for a controller that measures them)."""
        return dict(zip(self._measured, self._state.y.tolist(), strict=False))

    def commands(self) -> dict[str, float]:
        """The last sample's commands by name (:data:`ahv.control.interface.COMMANDS`)."""
        return dict(zip(COMMANDS, self._state.r.tolist(), strict=True))

    def bundles(self) -> LoopBundles:
        """The arguments :func:`~ahv.sim.closed_loop.run_steps` advances this loop with (its state arrays,
        not copies): for code that drives many loops in one compiled call (``ahv.gym``'s batched
        environment stacks them along a leading axis)."""
        return LoopBundles(
            self.plant.arrays, self.design.arrays, self._ctrl, self._cmds, self._ap, self._dist, self._run,
            self._state, self._scratch, self._out,
        )  # fmt: skip

    # --- advancing ----------------------------------------------------------------------------------------
    def run(self, duration_s: float | None = None) -> LoopStatus:
        """Advance with the scenario's controller by ``duration_s`` [s] (default: to the end)."""
        if self._status.stopped:
            return self._status
        step = int(self._state.ints[IX.STEP])
        n = self._run.n_steps + 1 - step if duration_s is None else self._steps(duration_s)
        with _compile_notice(getattr(self, "_progress", False)):
            self._advance(step + n, hold=False)
        return self._status

    def step(self, delta_e_cmd: float, phi_cmd: float, n_samples: int = 1) -> LoopStatus:
        """Hold the actuator commands ``(delta_e_cmd [rad], phi_cmd [-])`` for ``n_samples`` controller
        samples (each ``period`` integration steps), then measure; the controller is not asked (its
        channels are saved as NaN and its states do not advance)."""
        if self._status.stopped:
            return self._status
        if not (math.isfinite(delta_e_cmd) and math.isfinite(phi_cmd)):
            raise InputError(f"ClosedLoop.step: commands ({delta_e_cmd}, {phi_cmd}) must be finite")
        if not isinstance(n_samples, (int, np.integer)) or n_samples < 1:
            raise InputError(f"ClosedLoop.step: n_samples={n_samples!r} must be an integer >= 1")
        st = self._state
        st.cmd[0], st.cmd[1] = float(delta_e_cmd), float(phi_cmd)
        self._advance(int(st.ints[IX.STEP]) + int(n_samples) * self._ctrl.period, hold=True)
        return self._status

    def _steps(self, duration_s: float) -> int:
        """``duration_s`` in integration steps (a positive multiple of ``dt_s``)."""
        dt = self._run.dt
        n = round(duration_s / dt) if math.isfinite(duration_s) else 0
        if n < 1 or abs(n * dt - duration_s) > 1e-9 * max(1.0, duration_s):
            raise InputError(
                f"ClosedLoop.run: duration_s={duration_s!r} must be a positive multiple of dt_s={dt:g}"
            )
        return n

    def _advance(self, stop_step: int, hold: bool) -> None:
        """Call the kernel until ``stop_step`` is measured, the run ends or stops (answering a Python
        controller's samples on the way). A ``stop_step`` at or past the end completes the run (the last
        row saved)."""
        if stop_step >= self._run.n_steps and stop_step > 0:
            stop_step = self._run.n_steps + 1
        t0 = time.perf_counter()
        while True:
            code = run_steps(*self._args, stop_step, hold)
            if code != AWAIT:
                break
            error = self._ask_python()
            if error:
                code = USER_ERROR
                self._status = LoopStatus("error", error)
                break
        self._wall += time.perf_counter() - t0
        self._code = code
        if code == PAUSED:
            pass
        elif code == OK:
            self._status = LoopStatus("ok")
        elif code != USER_ERROR:
            self._status = self._stopped(code)

    def _ask_python(self) -> str:
        """The Python controller's commands at the pending sample; an error message if it fails."""
        st = self._state
        t = float(st.ints[IX.STEP]) * self._run.dt
        ctrl = self._python
        try:
            de, ph = ctrl.step(t, self.measurements(), self.commands())
            de, ph = float(de), float(ph)
            if not (math.isfinite(de) and math.isfinite(ph)):
                raise ValueError(f"it returned non-finite commands ({de}, {ph})")
            n_diag = st.diag.size
            if n_diag:
                st.diag[:] = np.asarray(ctrl.diagnostics(), dtype=np.float64).reshape(n_diag)
        except Exception as exc:  # noqa: BLE001 - a user's controller may raise anything: end the run
            why = " ".join(str(exc).split())
            return (
                f"controller {type(ctrl).__name__}.step raised at t = {t:.3f} s: {type(exc).__name__}: {why}"
            )
        st.cmd[0], st.cmd[1] = de, ph
        return ""

    def sync(self, code: int) -> LoopStatus:
        """Take ``code``, the status :func:`~ahv.sim.closed_loop.run_steps` returned to code that advanced
        this loop's :meth:`bundles` itself (a compiled agent step): the loop's :attr:`status` follows."""
        self._code = code
        if code == OK:
            self._status = LoopStatus("ok")
        elif code != PAUSED:
            self._status = self.describe_stop(code)
        return self._status

    def _stopped(self, code: int) -> LoopStatus:
        """The :class:`LoopStatus` of a run the kernel stopped with ``code``."""
        return self.describe_stop(code)

    def describe_stop(self, code: int) -> LoopStatus:
        """The :class:`LoopStatus` of a run that :func:`~ahv.sim.closed_loop.run_steps` stopped with the
        status ``code`` at the state the loop holds (for code that advanced the bundles itself)."""
        t = float(self._state.ints[IX.STEP]) * self._run.dt
        name = STATUS_NAMES.get(code, str(code))
        detail: dict[str, Any] = {}
        if code in (NONFINITE, DIVERGED):
            kind = "diverged"
            why = {
                NONFINITE: "a state or a control became non-finite",
                DIVERGED: "the state left the divergence bounds (|dV| > 50 % V0, |d alpha| > 8 deg, |q| > 1 "
                "rad/s or |eta| > 30)",
            }[code]
        elif code == UNKNOWN_CONTROLLER:
            kind = "error"
            why = (f"controller kind {self._ctrl.kind} ({type(self.controller).__name__}) has no branch in "
                   "ahv.control.compiled.controller_step (register it: ahv.control.registry)")  # fmt: skip
        else:  # an envelope exit: re-evaluate the run's last states to name what left its range
            kind = "envelope"
            why, exit_detail = _envelope_exit(self.force_model, self.table, (self._state.z, self._scratch.zt))
            detail = {"t_s": t, "status": name, **exit_detail}
            why = why or "the state left the force model's or table's valid range"
        message = f"run stopped at t = {t:.3f} s ({name}): {why}"
        if detail:
            detail["message"] = message
        return LoopStatus(kind, message, detail)

    # --- snapshot / restore -----------------------------------------------------------------------------
    def snapshot(self) -> Snapshot:
        """Everything that determines the future: plant, actuators, controller (a plain-Python one by
        ``copy.deepcopy``), filters, time, the saved rows so far and the status."""
        rows = int(self._state.ints[IX.ROWS])
        python = copy.deepcopy(self._python) if self._python is not None else None
        return Snapshot(tuple(a.copy() for a in self._state), self._out[:rows].copy(), self._status, python)

    def restore(self, snapshot: Snapshot) -> None:
        """Go back to ``snapshot`` (of this loop): continuing gives the same result, bit for bit, as not
        having stopped."""
        if len(snapshot.state) != len(self._state) or any(
            a.shape != b.shape for a, b in zip(snapshot.state, self._state, strict=True)
        ):
            raise InputError("ClosedLoop.restore: the snapshot is not of this loop (its arrays differ)")
        for mine, saved in zip(self._state, snapshot.state, strict=True):
            mine[...] = saved
        self._out[:] = np.nan
        self._out[: len(snapshot.rows)] = snapshot.rows
        self._status = snapshot.status
        if snapshot.python_controller is not None:
            self._python = copy.deepcopy(snapshot.python_controller)
            self.controller = self._python

    # --- result -------------------------------------------------------------------------------------------
    def result(self):
        """The rows so far as a :class:`~ahv.sim.results.SimResult` (what ``simulate()`` returns)."""
        from ahv.calibration import describe_calibration
        from ahv.sim.results import SimResult

        rows = int(self._state.ints[IX.ROWS])
        run = self._run
        t = np.arange(rows) * run.save_every * run.dt
        channels = {name: self._out[:rows, j].copy() for j, name in enumerate(self.channels)}
        status = self._status
        kind, message = status.kind, status.message
        if kind == "running":
            kind, message = "ok", f"run paused at t = {self.t:.3f} s of {self.duration_s:g} s"
        info: dict[str, Any] = {
            "trim": self.trim.to_dict(),
            "steps": int(self._state.ints[IX.STEP]),
            "wall_time_s": self._wall,
            "force_source": self.scenario.force_source,
            "controller": getattr(self.controller, "name", type(self.controller).__name__),
        }
        # what the plant ran with (a calibrated force_model without a scenario calibration included)
        cal_name, cal_factors = describe_calibration(
            self.scenario.calibration, self.force_model.vehicle.calibration, "of the force model"
        )
        info |= {"calibration": cal_name, "calibration_factors": cal_factors}
        if status.kind == "envelope":
            info["envelope_exit"] = dict(status.detail)
        units = dict(zip(self.channels, self.units, strict=True))
        return SimResult(t, channels, units, kind, message, self.scenario, info)

    def __repr__(self) -> str:
        return (f"ClosedLoop({self.scenario.name!r}, t={self.t:g} s of {self.duration_s:g} s, "
                f"status={self._status.kind!r})")  # fmt: skip

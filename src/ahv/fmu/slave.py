"""The plant as an FMI 2.0 co-simulation slave: :class:`AhvPlant`, a :class:`pythonfmu.Fmi2Slave` over
:class:`ahv.sim.engine.ClosedLoop` (docs/fmu.md).

The FMU's wrapper library (PythonFMU's) calls this class in the host's Python: ``fmi2Instantiate``
constructs it (reads the exported parameters from ``resources/ahv_fmu.json``, builds the loop and trims;
a failure there makes the instantiation fail, the reason in the exception the log shows),
``fmi2ExitInitializationMode`` builds the loop again if the host changed a parameter, ``fmi2DoStep`` holds
the inputs for the communication step (a multiple of 1 ms, :data:`~ahv.fmu.config.DT_S`) and
``ClosedLoop.step`` sub-steps at 1 kHz with RK4; ``fmi2GetFMUstate`` / ``fmi2SetFMUstate`` are the loop's
``snapshot`` / ``restore``.

Errors: a step the FMU refuses (not a multiple of 1 ms, off the FMU's time, non-finite inputs) and a run
that stops (an envelope exit, naming the variable, its value and range; a divergence) are logged
(``logStatusError``) and make ``fmi2DoStep`` return ``fmi2Discard`` (PythonFMU's status for a step that
returns False; ``fmi2GetBooleanStatus(fmi2Terminated)`` is then true). Hosts see log messages only with
logging on (``loggingOn``; PythonFMU filters every message by it).
"""

from __future__ import annotations

import json
import math
import pickle
from pathlib import Path
from typing import Any

from pythonfmu import Boolean, DefaultExperiment, Fmi2Causality, Fmi2Slave, Fmi2Variability, Real, String
from pythonfmu.enums import Fmi2Initial, Fmi2Status

import ahv
from ahv.fmu.config import (
    CALCULATED,
    DT_S,
    INPUTS,
    OUTPUTS,
    PARAMETERS,
    UNITS,
    FmuConfig,
    FmuSetupError,
    variable_names,
)

__all__ = ["CONFIG_FILE", "AhvPlant"]

CONFIG_FILE = "ahv_fmu.json"
"""The exported parameters in the FMU's ``resources`` (written by :func:`ahv.fmu.builder.build_fmu`)."""
TIME_TOL_S = 1e-6
"""How far a host's communication point or step may be from a multiple of 1 ms [s]. Choice: far below the
1 ms step, far above the rounding a host accumulates adding steps (1e-16 relative over 1e6 s: 1e-10 s)."""
_KEEP_ALIVE: list[Any] = []
"""Instances whose initialisation failed. PythonFMU 0.7.0 releases its references to the instance, its
class and its log queue when a call raises *and* again when the host frees the instance: without these
extra references a host that retries a failed initialisation crashes (a segfault after 4 tries in a loop,
reproduced on a toy FMU). The fix belongs upstream (``PySlaveInstance::cleanPyObject`` should null the
pointers); a failed initialisation keeps a few objects alive until the process ends."""

ENTRY_GLOBALS: list[dict] = []
"""The entry script's module namespace, once per execution of the script (:data:`ahv.fmu.builder.SCRIPT`).
PythonFMU 0.7.0's wrapper executes the entry script in its module's namespace at every ``fmi2Instantiate``
and then releases that namespace, a borrowed reference (``Py_DECREF(pGlobals)`` in ``findClass``): without a
reference per execution the module's namespace is freed after the first instantiations and the next one
reads freed memory (a crash, the second run of a host; reproduced here: the second instantiation in a
process segfaulted). The fix belongs upstream; each instantiation keeps one reference to one dict."""


class _Hold:
    """The loop's controller: none (the FMU's inputs hold the actuator commands). It declares
    ``measures_flex`` so that the measurements carry the flexible states (outputs of the FMU)."""

    channels: tuple[str, ...] = ()
    measures_flex = True

    def reset(self, trim) -> None:
        pass

    def step(self, t, y, r):  # pragma: no cover - ClosedLoop.step never asks the controller
        raise RuntimeError("the FMU's inputs drive the loop")


def read_config(resources: str | None) -> FmuConfig:
    """The exported parameters from ``resources/ahv_fmu.json`` (defaults without a resources folder).

    The file also lists the variables the FMU's model description was written with (in value-reference
    order); an FMU exported by an ``ahv`` whose interface differs from this one is refused
    (:class:`FmuSetupError`: export it again), because the host addresses variables by value reference."""
    if resources is None:
        return FmuConfig()
    path = Path(resources) / CONFIG_FILE
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise FmuSetupError(f"ahv FMU: cannot read its parameters {path}: {exc}") from None
    exported = data.get("variables")
    if exported is not None and tuple(exported) != variable_names():
        raise FmuSetupError(
            f"ahv FMU: exported by ahv {data.get('ahv_version', '?')} with other variables than this ahv "
            f"{ahv.__version__} has (value references differ): export it again with `ahv export-fmu`"
        )
    return FmuConfig.checked(data.get("parameters", {}))


class AhvPlant(Fmi2Slave):
    """The flexible AHV plant (actuators, dynamics, forces) as a co-simulation slave (module docstring).

    Variables: the inputs :data:`~ahv.fmu.config.INPUTS`, the outputs :data:`~ahv.fmu.config.OUTPUTS`, the
    calculated parameters :data:`~ahv.fmu.config.CALCULATED` and the parameters
    :data:`~ahv.fmu.config.PARAMETERS`, with their units (:mod:`ahv.fmu.description`).
    """

    author = "ahv developers"
    license = "MIT"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=10.0, step_size=0.01)

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        cfg = read_config(self.resources)
        self.modelName = "AhvPlant"
        self.description = f"ahv flexible hypersonic vehicle plant: {cfg.describe()} (trimmed at start)"
        for name, _, _ in PARAMETERS:
            setattr(self, name, getattr(cfg, name))
        self._t0 = 0.0
        self._loop = None
        self._prepare(cfg)  # a failure here fails fmi2Instantiate (and the export)
        self.delta_e_cmd, self.phi_cmd = self.delta_e_trim, self.phi_trim
        self.alpha_dot_dist = self.q_dot_dist = 0.0
        for name, _, text in INPUTS:
            self.register_variable(Real(name, causality=Fmi2Causality.input, description=text))
        for k, (name, _, text) in enumerate(OUTPUTS):
            self.register_variable(
                Real(name, causality=Fmi2Causality.output, description=text, getter=lambda k=k: self._y[k])
            )
        for name, _, text in CALCULATED:
            self.register_variable(
                Real(
                    name,
                    causality=Fmi2Causality.calculatedParameter,
                    variability=Fmi2Variability.fixed,
                    initial=Fmi2Initial.calculated,
                    description=text,
                )  # fmt: skip
            )
        kinds = {"model": String, "force_source": String, "calibration": String, "disturbance": Boolean}
        for name, _, text in PARAMETERS:
            var = kinds.get(name, Real)
            self.register_variable(
                var(
                    name,
                    causality=Fmi2Causality.parameter,
                    variability=Fmi2Variability.fixed,
                    description=text,
                )
            )

    # --- the model description ----------------------------------------------------------------------------
    def to_xml(self, model_options: dict[str, str] | None = None):
        """PythonFMU's description completed for FMI 2.0 (:mod:`ahv.fmu.description`)."""
        from ahv.fmu.description import fix_model_description

        return fix_model_description(super().to_xml(model_options or {}), UNITS)

    # --- the loop -----------------------------------------------------------------------------------------
    def _config(self) -> FmuConfig:
        """The parameters as the host has set them."""
        return FmuConfig.checked({name: getattr(self, name) for name, _, _ in PARAMETERS})

    def _prepare(self, cfg: FmuConfig) -> None:
        """Build the closed loop of ``cfg`` and trim (:class:`FmuSetupError` naming the parameters)."""
        from ahv.errors import AhvError
        from ahv.sim.engine import ClosedLoop

        try:
            loop = ClosedLoop.from_scenario(cfg.scenario(), controller=_Hold())
        except FmuSetupError:
            raise
        except (AhvError, ValueError, OSError) as exc:
            why = " ".join(str(exc).split())
            raise FmuSetupError(f"ahv FMU ({cfg.describe()}): {type(exc).__name__}: {why}") from None
        self._cfg, self._loop = cfg, loop
        b = loop.bundles()
        self._state_y, self._apw, self._dist = b.state.y, b.state.apw, b.dist
        self.delta_e_trim, self.phi_trim = (float(u) for u in loop.trim.u)
        self._refresh()

    def _refresh(self) -> None:
        """The outputs from the loop's last measurement (:data:`~ahv.fmu.config.OUTPUTS`' order)."""
        from ahv.control.interface import Y
        from ahv.dynamics.actuators import AP

        y = self._state_y.tolist()
        self._y = [*y[: Y.PHI_MAX + 1], float(self._apw[AP.PHI_MAX]), *y[Y.ETA_F : Y.ETA_A_DOT + 1]]

    # --- FMI ----------------------------------------------------------------------------------------------
    def setup_experiment(self, start_time: float, stop_time: float | None, tolerance: float | None) -> None:
        self._t0 = float(start_time)

    def exit_initialization_mode(self) -> None:
        try:
            cfg = self._config()
            if cfg != self._cfg:  # the host changed a parameter: build and trim again
                self._prepare(cfg)
        except FmuSetupError as exc:
            self._fatal(exc)

    def _fatal(self, exc: BaseException) -> None:
        """Log ``exc`` and raise it: the wrapper turns it into ``fmi2Fatal`` (see :data:`_KEEP_ALIVE`)."""
        self.log(" ".join(str(exc).split()) or type(exc).__name__, Fmi2Status.fatal)
        _KEEP_ALIVE.append((self, type(self), self.log_queue))
        raise exc

    def _refuse(self, message: str) -> bool:
        self.log(f"ahv FMU: {message}", Fmi2Status.error)
        return False

    def do_step(self, current_time: float, step_size: float) -> bool:
        try:
            return self._do_step(current_time, step_size)
        except Exception as exc:  # noqa: BLE001 - a bug: fmi2Fatal with its message, not a host crash
            self._fatal(exc)
            raise  # unreachable: _fatal raises

    def _do_step(self, current_time: float, step_size: float) -> bool:
        loop = self._loop
        n = round(step_size / DT_S) if math.isfinite(step_size) else 0
        if n < 1 or abs(n * DT_S - step_size) > TIME_TOL_S:
            return self._refuse(
                f"communication step {step_size!r} s must be a positive multiple of {DT_S:g} s"
            )
        expected = self._t0 + loop.t
        if not abs(current_time - expected) <= TIME_TOL_S:
            return self._refuse(
                f"doStep at t = {current_time!r} s, but the FMU stands at t = {expected!r} s (rewind with "
                "fmi2SetFMUstate)"
            )
        if loop.status.stopped:
            return self._refuse(f"the run has ended ({loop.status.kind}): {loop.status.message}")
        inputs = (self.delta_e_cmd, self.phi_cmd, self.alpha_dot_dist, self.q_dot_dist)
        if not all(math.isfinite(u) for u in inputs):
            names = ", ".join(f"{n}={u!r}" for (n, _, _), u in zip(INPUTS, inputs, strict=True))
            return self._refuse(f"inputs {names} must be finite")
        why = self._hold_disturbance(self.alpha_dot_dist, self.q_dot_dist)
        if why:
            return self._refuse(why)
        status = loop.step(self.delta_e_cmd, self.phi_cmd, n)
        self._refresh()
        if status.kind == "running":
            return True
        message = f"{status.kind}: {status.message}"
        d = status.detail
        if d.get("variable"):
            message += f" [variable {d['variable']} = {d['value']:.6g}, valid range {d['valid_range']}]"
        return self._refuse(message)

    def _hold_disturbance(self, alpha_dot: float, q_dot: float) -> str:
        """Hold the disturbance inputs over the step: Eq. (57)-(58)'s ``A sin(omega t + phase)`` with
        ``omega = 0``, ``phase = pi/2`` (``sin`` is exactly 1 there), written into the loop's disturbance
        array. Choice: reuse the kernel's disturbance rather than add a term to the dynamics, because then
        the plant stays ``ahv simulate``'s; the price is one disturbance per channel (with the
        ``disturbance`` parameter on, the inputs must be 0). A reason to refuse the step, or ""."""
        if self._cfg.disturbance:
            if alpha_dot != 0.0 or q_dot != 0.0:
                return "the inputs alpha_dot_dist and q_dot_dist need the parameter disturbance = false"
            return ""
        from ahv.sim.closed_loop import DIST

        d = self._dist
        d[DIST.ENABLED] = 1.0 if (alpha_dot != 0.0 or q_dot != 0.0) else 0.0
        d[DIST.ALPHA_AMPLITUDE], d[DIST.Q_AMPLITUDE] = alpha_dot, q_dot
        d[DIST.ALPHA_OMEGA] = d[DIST.Q_OMEGA] = 0.0
        d[DIST.ALPHA_PHASE] = d[DIST.Q_PHASE] = 0.5 * math.pi
        return ""

    # --- FMU state ----------------------------------------------------------------------------------------
    def _get_fmu_state(self) -> dict[str, Any]:
        """The loop's snapshot, the inputs held and the parameters it belongs to."""
        return {
            "loop": self._loop.snapshot(),
            "inputs": (self.delta_e_cmd, self.phi_cmd, self.alpha_dot_dist, self.q_dot_dist),
            "config": self._cfg,
        }

    def _set_fmu_state(self, state: dict[str, Any]) -> None:
        if state.get("config") != self._cfg:
            self._fatal(
                FmuSetupError("ahv FMU: fmi2SetFMUstate: the state is of an FMU with other parameters")
            )
        self._loop.restore(state["loop"])
        self.delta_e_cmd, self.phi_cmd, self.alpha_dot_dist, self.q_dot_dist = state["inputs"]
        self._refresh()

    @staticmethod
    def _fmu_state_to_bytes(state: dict[str, Any]) -> bytes:
        # choice: pickle (the snapshot's arrays and dataclasses); PythonFMU's default is JSON of the variables
        return pickle.dumps(state, protocol=pickle.HIGHEST_PROTOCOL)

    @staticmethod
    def _fmu_state_from_bytes(data: bytes) -> dict[str, Any]:
        return pickle.loads(data)  # noqa: S301 - bytes this FMU serialised for its host

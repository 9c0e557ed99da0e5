"""The controller interface: what the closed-loop simulation gives a controller, and what it gets back.

At every controller sample the simulation calls the controller with

* ``t`` [s], the time;
* ``y``, the measured outputs by name (:data:`MEASUREMENTS`): ``V`` [m/s], ``alpha`` [rad], ``q`` [rad/s],
  ``h`` [m], ``theta`` [rad], ``gamma = theta - alpha`` [rad], the actuator positions ``delta_e`` [rad] and
  ``phi`` [-], and ``phi_max`` [-], the throttle's upper limit at this sample as a flight computer can
  compute it: min of paper Table 5's 0.55 and the thermal-choking limit less a margin, the limit evaluated
  on the controller's design model (nominal forces) at the measured h, V and alpha with eta_f = 0 (eta is
  not measured). The actuator itself stops at the true limit (the plant's, at its true eta_f), saved as the
  ``phi_limit`` channel beside this estimate (``phi_limit_est``). The flexible states ``eta_f``,
  ``eta_f_dot``, ``eta_a``, ``eta_a_dot`` (:data:`FLEX_MEASUREMENTS`) are measured only for a controller
  that declares ``measures_flex = True``; by default they are not (NaN in the compiled vector), as in the
  paper, whose controller "assumes that these coordinates are unmeasurable" (Section 5);
* ``r``, the commands by name (:data:`COMMANDS`): ``V_cmd`` [m/s], ``alpha_cmd`` [rad], ``h_cmd`` [m] and
  their rates (``V_cmd_dot``, ...), after the scenario's optional prefilter; ``h_cmd`` is the trim altitude
  plus the scenario's altitude segments (none: hold),

and the controller returns the actuator commands ``(delta_e_cmd [rad], phi_cmd [-])``, held until the next
sample; the second-order, rate- and position-limited actuators of paper Eq. (5) follow them.

Two ways to implement a controller:

* **compiled** (the built-in ones): a numba kernel with the signature of
  :func:`ahv.control.compiled.controller_step`, selected by an integer ``kind`` and composed with the plant
  into the one fused simulation kernel, described in Python by a :class:`CompiledController` (parameters,
  initial state, saved channels);
* **plain Python**: any object with the methods of :class:`Controller` (``reset(trim)``,
  ``step(t, y, r) -> (delta_e, phi)``, optionally ``dt_s``, ``channels`` and ``diagnostics()``), called from a
  Python loop that integrates the plant with the same compiled RK4 between samples.

The compiled measurement and command vectors use the layouts :class:`Y` and :class:`R` (the first five
entries of :class:`Y` have the indices of the plant state, :class:`ahv.dynamics.eom.S`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from enum import IntEnum
from typing import Any, ClassVar, Protocol, runtime_checkable

import numpy as np

from ahv.dynamics.actuators import ActuatorParams


class Y(IntEnum):
    """Index of each measured output in the compiled measurement vector."""

    V = 0
    ALPHA = 1
    Q = 2
    H = 3
    THETA = 4
    GAMMA = 5
    DELTA_E = 6
    PHI = 7
    PHI_MAX = 8
    ETA_F = 9
    ETA_F_DOT = 10
    ETA_A = 11
    ETA_A_DOT = 12


MEASUREMENTS = ("V", "alpha", "q", "h", "theta", "gamma", "delta_e", "phi", "phi_max")
"""Outputs every controller measures (names of :class:`Y` ``0 .. 8``)."""
MEASUREMENT_UNITS = ("m/s", "rad", "rad/s", "m", "rad", "rad", "rad", "-", "-")
FLEX_MEASUREMENTS = ("eta_f", "eta_f_dot", "eta_a", "eta_a_dot")
"""Flexible states, measured only by a controller that declares ``measures_flex = True``."""
N_Y = len(Y)


class R(IntEnum):
    """Index of each command in the compiled command vector."""

    V = 0
    V_DOT = 1
    ALPHA = 2
    ALPHA_DOT = 3
    H = 4
    H_DOT = 5


COMMANDS = ("V_cmd", "V_cmd_dot", "alpha_cmd", "alpha_cmd_dot", "h_cmd", "h_cmd_dot")
"""Commands a controller receives (names of :class:`R`), SI and radians."""
COMMAND_UNITS = ("m/s", "m/s^2", "rad", "rad/s", "m", "m/s")
N_R = len(R)


@runtime_checkable
class Controller(Protocol):
    """A plain-Python controller (the ``"python"`` type of a scenario's ``[controller]`` table).

    Constructed with the scenario's ``[controller.parameters]`` as keyword arguments. Optional attributes:
    ``dt_s`` (its sample time [s], a multiple of the scenario's ``dt_s``; default the scenario's ``dt_s``),
    ``measures_flex`` (default False), ``channels`` (names of values it wants saved) with
    ``diagnostics()`` returning their values (same order) after each ``step``.
    """

    def reset(self, trim: Any) -> None:
        """Called once before the run with the trim :class:`~ahv.analysis.operating_point.OperatingPoint`."""

    def step(self, t: float, y: Mapping[str, float], r: Mapping[str, float]) -> tuple[float, float]:
        """Actuator commands ``(delta_e_cmd [rad], phi_cmd [-])`` at time ``t`` [s] from ``y`` and ``r``."""


@dataclass(frozen=True)
class ControllerSetup:
    """What a controller is built from: the scenario's trim, the controller's design model and the actuators.

    Attributes
    ----------
    trim : OperatingPoint
        The plant's trim the run starts from (paper Table 1).
    design : DynamicModel
        The rigid design model at eta = 0 with nominal forces (paper Section 4), from the run's force source.
    dt_s : float
        The scenario's integration step [s].
    actuators : ActuatorParams
        The run's actuators (the scenario's ``[actuators]``; default paper Table 5): their position limits
        are the ones a controller's anti-windup must use.
    """

    trim: Any
    design: Any
    dt_s: float
    actuators: ActuatorParams = ActuatorParams()


class CompiledController:
    """A built-in controller whose step is a compiled kernel (see :mod:`ahv.control.compiled`).

    Subclasses set the class attributes and implement :meth:`parameters` and :meth:`initial_state`.

    Attributes
    ----------
    kind : int
        Selector of its kernel in :func:`ahv.control.compiled.controller_step`.
    name : str
        The scenario's ``[controller] type``.
    channels, channel_units : tuple of str
        The values it saves into every result row (its internal signals), with their units.
    measures_flex : bool
        Whether it reads the flexible states (default False).
    """

    kind: ClassVar[int]
    name: ClassVar[str]
    channels: ClassVar[tuple[str, ...]] = ()
    channel_units: ClassVar[tuple[str, ...]] = ()
    measures_flex: ClassVar[bool] = False

    def parameters(self, setup: ControllerSetup) -> np.ndarray:
        """The kernel's parameter vector for this run."""
        raise NotImplementedError

    def initial_state(self, setup: ControllerSetup) -> np.ndarray:
        """The kernel's initial internal state for this run (may be empty)."""
        raise NotImplementedError

    def __repr__(self) -> str:
        return f"{type(self).__name__}(channels={list(self.channels)})"


def channel_list(controller: Any) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """The saved channels and units a controller declares (units ``"-"`` where a Python one gives none)."""
    names = tuple(str(c) for c in getattr(controller, "channels", ()) or ())
    units = tuple(getattr(controller, "channel_units", ()) or ())
    if len(units) != len(names):
        units = ("-",) * len(names)
    return names, tuple(str(u) for u in units)

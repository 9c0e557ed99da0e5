"""Named exceptions and the status codes that compiled kernels return instead of raising.

Every exception subclasses :class:`AhvError` *and* a built-in (``ValueError`` or ``RuntimeError``), so
callers can catch either the family or the built-in. Messages name the argument, the value received and the
valid range (docs/architecture.md, "Errors").

Compiled (numba) kernels never raise: they return an integer status as their last result. The Python
wrappers turn a non-zero status into one of the exceptions below via :func:`raise_for_status`.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

# --- kernel status codes (int) ----------------------------------------------------------------------------
OK = 0
NONFINITE = 1  # an input was NaN or +-inf
BELOW_RANGE = 2  # an input below its valid range (e.g. Mach < 1 for a shock, altitude < 0)
ABOVE_RANGE = 3  # an input above its valid range (e.g. altitude > 86 km, nu > nu_max)
DETACHED = 4  # oblique shock: theta > theta_max, no attached solution
CHOKED = 5  # Rayleigh flow: heat addition beyond thermal choking
NO_SOLUTION = 6  # an inverse relation has no root for this ratio
NOT_CONVERGED = 7  # an iteration did not converge (should not happen inside the documented range)
DIVERGED = 8  # a simulation's state left its divergence bounds
UNKNOWN_CONTROLLER = 9  # a compiled controller kind without a branch in ahv.control.compiled.controller_step

STATUS_NAMES = {
    OK: "ok",
    NONFINITE: "non-finite input",
    BELOW_RANGE: "below valid range",
    ABOVE_RANGE: "above valid range",
    DETACHED: "detached shock",
    CHOKED: "thermal choking",
    NO_SOLUTION: "no solution",
    NOT_CONVERGED: "not converged",
    DIVERGED: "diverged",
    UNKNOWN_CONTROLLER: "unknown controller kind",
}


class AhvError(Exception):
    """Base class of every error raised by ``ahv``."""


class ConfigError(AhvError, ValueError):
    """An invalid parameter set, file or option (vehicle, gains, scenario, campaign)."""


class InputError(AhvError, ValueError):
    """An argument that the physics cannot accept."""


class NonFiniteInputError(InputError):
    """An input was NaN or infinite."""


class OutputPathError(InputError):
    """An output file or directory that cannot be created or written (the path and the reason are named)."""


class EnvelopeError(InputError):
    """An input outside the valid range of a relation or model (altitude, Mach, ratio, table axis).

    Where the raiser knows them, ``variable`` (a table axis or state name), ``value`` (in the axis's
    units) and ``valid_range`` ``(lo, hi)`` name what left its range; otherwise they are None.
    """

    def __init__(
        self,
        message: str,
        *,
        variable: str | None = None,
        value: float | None = None,
        valid_range: tuple[float, float] | None = None,
    ) -> None:
        super().__init__(message)
        self.variable, self.value, self.valid_range = variable, value, valid_range

    def detail(self) -> dict[str, object]:
        """``{"variable", "value", "valid_range"}`` (JSON types; None where unknown)."""
        rng = None if self.valid_range is None else [float(v) for v in self.valid_range]
        value = None if self.value is None else float(self.value)
        return {"variable": self.variable, "value": value, "valid_range": rng}


class DetachedShockError(EnvelopeError):
    """The flow deflection exceeds the maximum for an attached oblique shock (theta > theta_max)."""


class ThermalChokingError(EnvelopeError):
    """Heat addition beyond thermal choking (Rayleigh flow has no supersonic solution)."""


class ConvergenceError(AhvError, RuntimeError):
    """An iteration failed to converge inside its documented range (a bug, please report)."""


class TrimError(AhvError, RuntimeError):
    """No trim (steady level flight) was found; the message gives the best residual and the bound."""


class SimulationError(AhvError, RuntimeError):
    """A simulation stopped early (non-finite state, envelope exit); partial results are kept."""


_DEFAULT_CLASSES: dict[int, type[AhvError]] = {
    NONFINITE: NonFiniteInputError,
    BELOW_RANGE: EnvelopeError,
    ABOVE_RANGE: EnvelopeError,
    DETACHED: DetachedShockError,
    CHOKED: ThermalChokingError,
    NO_SOLUTION: EnvelopeError,
    NOT_CONVERGED: ConvergenceError,
    DIVERGED: SimulationError,
}


def _fmt(value: Any) -> str:
    if isinstance(value, (float, np.floating)):
        return f"{float(value):.10g}"
    return str(value)


def raise_for_status(
    status: np.ndarray | int,
    function: str,
    inputs: Mapping[str, Any],
    messages: Mapping[int, str | Callable[[dict[str, Any]], str]],
) -> None:
    """Raise the named exception for the first element whose status is not ``OK``.

    Parameters
    ----------
    status : int or ndarray of int
        Status code(s) returned by a kernel; broadcast-compatible with ``inputs``.
    function : str
        Public function name, used as the message prefix.
    inputs : mapping of str to scalar or ndarray
        The arguments as received (broadcast to the shape of ``status``).
    messages : mapping of status code to template
        ``str.format`` templates (or callables on the offending inputs) that state the valid range,
        e.g. ``"mach={mach} must be >= 1"``. Numeric fields are pre-formatted with 10 significant digits.
    """
    status = np.asarray(status)
    bad = np.flatnonzero(status.ravel() != OK)
    if bad.size == 0:
        return
    i = int(bad[0])
    code = int(status.ravel()[i])
    values = {
        k: (np.broadcast_to(np.asarray(v), status.shape).ravel()[i] if np.ndim(v) else np.asarray(v).item())
        for k, v in inputs.items()
    }
    template = messages.get(code)
    if code == NONFINITE and template is None:
        finite = ", ".join(f"{k}={_fmt(v)}" for k, v in values.items())
        template = f"inputs must be finite, got {finite}"
    if template is None:
        detail = STATUS_NAMES.get(code, f"status {code}")
    elif callable(template):
        detail = template(values)
    else:
        detail = template.format(**{k: _fmt(v) for k, v in values.items()})
    where = f" (element {i} of {status.size})" if status.size > 1 else ""
    raise _DEFAULT_CLASSES.get(code, InputError)(f"{function}: {detail}{where}")

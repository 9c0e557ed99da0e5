"""The built-in controllers, listed once: the table from which a scenario's ``[controller]`` schema, the list
of controller types and the compiled kinds are derived.

Adding a controller: its module (a configuration model with a ``type`` literal and ``build()``, and for a
compiled one a :class:`~ahv.control.interface.CompiledController` subclass with a new ``kind`` and its
kernel), one line in :data:`REGISTRY`, and for a compiled one the branch numba needs in
:func:`ahv.control.compiled.controller_step` (tests/test_controllers.py checks that every registered kind
reaches its kernel).

Examples
--------
>>> CONTROLLER_TYPES
('ptsmc', 'ptsmc_plus', 'lqr', 'python')
>>> BY_NAME["lqr"].controller.kind
1
"""

from __future__ import annotations

import functools
import operator
from dataclasses import dataclass
from typing import Annotated, Any

from pydantic import Field

from ahv.control.lqr import LQRConfig, LQRController
from ahv.control.ptsmc import PaperController, PTSMCConfig
from ahv.control.ptsmc_plus import PlusController, PTSMCPlusConfig
from ahv.control.user import PythonControllerConfig

__all__ = ["BY_NAME", "CONTROLLER_TYPES", "REGISTRY", "ControllerSpec", "ControllerType"]


@dataclass(frozen=True)
class ControllerType:
    """One built-in controller type.

    Attributes
    ----------
    name : str
        The scenario's ``[controller] type``.
    config : type
        Its configuration model (pydantic; the ``[controller]`` table's schema).
    controller : type or None
        Its :class:`~ahv.control.interface.CompiledController` subclass (``kind``, channels); None for the
        plain-Python controllers (``"python"``).
    summary : str
        One line for listings.
    """

    name: str
    config: type
    controller: type | None
    summary: str


REGISTRY: tuple[ControllerType, ...] = (
    ControllerType("ptsmc", PTSMCConfig, PaperController, "the paper's controller (Section 4), the default"),
    ControllerType(
        "ptsmc_plus",
        PTSMCPlusConfig,
        PlusController,
        "the paper's loops with a saturation-aware "
        "velocity reference and an altitude hold (beyond the paper)",
    ),  # fmt: skip
    ControllerType("lqr", LQRConfig, LQRController, "LQR with integral action, the baseline"),
    ControllerType("python", PythonControllerConfig, None, "your own class (a file or module)"),
)
"""Every controller a scenario can name, in the order of listings."""
BY_NAME = {t.name: t for t in REGISTRY}
CONTROLLER_TYPES = tuple(BY_NAME)
"""The valid ``[controller] type`` values."""
_UNION: Any = functools.reduce(operator.or_, (t.config for t in REGISTRY))
ControllerSpec = Annotated[_UNION, Field(discriminator="type")]
"""A scenario's ``[controller]`` table: its ``type`` (default ``"ptsmc"``, the paper's) selects the model."""

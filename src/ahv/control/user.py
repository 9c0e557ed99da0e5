"""Plain-Python controllers (``[controller] type = "python"``): loading a user's class and checking it.

A scenario names the class by ``object = "path/to/file.py:ClassName"`` (a path relative to the scenario
file, or absolute) or ``object = "package.module:ClassName"`` and gives its constructor's keyword arguments
in ``[controller.parameters]``. The class follows :class:`ahv.control.interface.Controller`. Every problem
(missing file or module, missing class, a file that fails to import, a missing or wrongly shaped method, a
constructor that rejects the parameters) is one :class:`~ahv.errors.ConfigError` line naming the object.
"""

from __future__ import annotations

import functools
import importlib
import importlib.util
import inspect
import sys
from pathlib import Path
from typing import Any, Literal

from pydantic import Field

from ahv.errors import ConfigError
from ahv.tomlfiles import StrictModel

__all__ = ["PythonControllerConfig", "check_controller", "load_object"]


class PythonControllerConfig(StrictModel):
    """A user's Python controller: the class to construct and its keyword arguments.

    Parameters
    ----------
    type : "python"
    object : str
        ``"path/to/file.py:ClassName"`` or ``"package.module:ClassName"``.
    parameters : dict
        Keyword arguments of the constructor (the ``[controller.parameters]`` table).
    """

    type: Literal["python"] = "python"
    object: str = Field(min_length=3, pattern=r"^[^:]+:[A-Za-z_][A-Za-z0-9_]*$")
    parameters: dict[str, Any] = Field(default_factory=dict)

    def build(self, setup: Any = None, base_dir: Path | None = None) -> Any:
        """Load the class, construct it with :attr:`parameters` and check its interface."""
        cls = load_object(self.object, base_dir)
        try:
            obj = cls(**self.parameters)
        except Exception as exc:  # noqa: BLE001 - the user's constructor may raise anything
            raise ConfigError(
                f"controller object {self.object!r}: constructing it with parameters "
                f"{sorted(self.parameters)} failed: {type(exc).__name__}: {' '.join(str(exc).split())}"
            ) from None
        check_controller(obj, self.object)
        return obj


def load_object(spec: str, base_dir: Path | None = None) -> type:
    """The class named by ``spec`` (``file.py:Name`` or ``module:Name``); ConfigError naming what is wrong."""
    where, _, name = spec.rpartition(":")
    if where.endswith(".py") or "/" in where or "\\" in where:
        path = Path(where)
        if not path.is_absolute() and base_dir is not None:
            path = base_dir / path
        if not path.is_file():
            raise ConfigError(f"controller object {spec!r}: file {str(path)!r} does not exist")
        module_name = f"ahv_user_controller_{abs(hash(str(path.resolve())))}"
        try:
            loader_spec = importlib.util.spec_from_file_location(module_name, path)
            module = importlib.util.module_from_spec(loader_spec)
            sys.modules[module_name] = module
            loader_spec.loader.exec_module(module)
        except Exception as exc:  # noqa: BLE001 - the user's file may raise anything on import
            sys.modules.pop(module_name, None)
            raise ConfigError(
                f"controller object {spec!r}: importing {str(path)!r} failed: {type(exc).__name__}: "
                f"{' '.join(str(exc).split())}"
            ) from None
    else:
        try:
            module = importlib.import_module(where)
        except Exception as exc:  # noqa: BLE001
            raise ConfigError(
                f"controller object {spec!r}: cannot import module {where!r}: {type(exc).__name__}: "
                f"{' '.join(str(exc).split())}"
            ) from None
    obj = getattr(module, name, None)
    if obj is None:
        raise ConfigError(f"controller object {spec!r}: {where!r} has no attribute {name!r}")
    if not inspect.isclass(obj):
        raise ConfigError(f"controller object {spec!r}: {name!r} is a {type(obj).__name__}, not a class")
    return obj


def _positional(method: Any) -> int | None:
    """Number of positional parameters of a bound method (None when it takes *args)."""
    func = getattr(method, "__func__", None)
    if func is not None and getattr(method, "__self__", None) is not None:  # a plain method: once per class
        n = _positional_of(func)
        return None if n is None else n - 1
    return _count_positional(method)


@functools.lru_cache(maxsize=256)
def _positional_of(func: Any) -> int | None:
    """:func:`_count_positional` of a function (``self`` counted), memoised: an environment or a sweep
    builds a loop with the same controller class thousands of times."""
    return _count_positional(func)


def _count_positional(fn: Any) -> int | None:
    try:
        params = inspect.signature(fn).parameters.values()
    except (TypeError, ValueError):
        return None
    if any(p.kind is inspect.Parameter.VAR_POSITIONAL for p in params):
        return None
    return sum(p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD) for p in params)


def check_controller(obj: Any, label: str) -> None:
    """Check that ``obj`` has ``reset(trim)`` and ``step(t, y, r)`` (and a sane ``dt_s``, ``channels``)."""
    for method, n in (("reset", 1), ("step", 3)):
        fn = getattr(obj, method, None)
        if not callable(fn):
            raise ConfigError(f"controller object {label!r}: it has no method {method}()")
        got = _positional(fn)
        if got is not None and got != n:
            args = "trim" if method == "reset" else "t, y, r"
            raise ConfigError(
                f"controller object {label!r}: {method}() takes {got} argument(s), expected {n} ({args})"
            )
    dt = getattr(obj, "dt_s", None)
    if dt is not None and not (isinstance(dt, (int, float)) and dt > 0):
        raise ConfigError(f"controller object {label!r}: dt_s={dt!r} must be a positive number of seconds")
    channels = getattr(obj, "channels", ())
    if channels and not callable(getattr(obj, "diagnostics", None)):
        raise ConfigError(f"controller object {label!r}: it declares channels but has no diagnostics()")

"""Build the plant FMU: :func:`build_fmu` (``ahv export-fmu``).

Choice of library: PythonFMU 0.7.0 (FMI 2.0 co-simulation, linux64 and win64 wrappers in its wheel),
because the plant is Python driving numba kernels, PythonFMU is the maintained FMI 2.0 exporter of a Python
class (``pythonfmu build``), and its wrapper calls into the host's Python in process (no second process
per step: ~10 us per ``doStep`` on a toy). PythonFMU3 is FMI 3.0 only (Simulink's FMU Import block and most
hosts in use speak FMI 2.0); UniFMU runs the model in a separate process behind a socket (one round trip
per step and per variable access). docs/fmu.md has the whole reasoning and what the host needs.

The FMU carries, in ``resources/``, a two-line entry script (:data:`SCRIPT`), the exported parameters
(``ahv_fmu.json``) and PythonFMU's own Python files; not ``ahv`` or Python: the host needs a Python with
``ahv`` installed (or ``AHV_FMU_PYTHONPATH`` naming where it is).
"""

from __future__ import annotations

import json
import os
import sys
import tempfile
from pathlib import Path

import ahv
from ahv.errors import OutputPathError
from ahv.fmu.config import FmuConfig, variable_names
from ahv.fmu.slave import CONFIG_FILE

__all__ = ["ENTRY_MODULE", "PYTHONPATH_ENV", "SCRIPT", "build_fmu"]

ENTRY_MODULE = "ahv_fmu_plant"
"""The name of the FMU's entry script (PythonFMU imports it by this name from ``resources/``)."""
PYTHONPATH_ENV = "AHV_FMU_PYTHONPATH"
"""Directories (``os.pathsep``-separated) the FMU puts first on the host Python's ``sys.path`` before it
imports ``ahv``: how to point an FMU at an ``ahv`` tree or a virtual environment's site-packages."""

SCRIPT = f'''"""Entry point of an ahv plant FMU (written by ahv.fmu.builder): the slave class is
ahv.fmu.slave.AhvPlant, imported from the host's Python; ${PYTHONPATH_ENV} lists directories to try first."""

import os
import sys

for _path in reversed([p for p in os.environ.get("{PYTHONPATH_ENV}", "").split(os.pathsep) if p]):
    if _path not in sys.path:
        sys.path.insert(0, _path)
try:
    from ahv.fmu.slave import ENTRY_GLOBALS, AhvPlant
except ImportError as _exc:
    raise ImportError(
        "this FMU needs a Python with ahv[fmu] installed (pip install 'ahv[fmu]'), or ${PYTHONPATH_ENV} set "
        f"to the directory that holds the ahv package; the host's Python {{sys.executable}} says: {{_exc}}"
    ) from None
ENTRY_GLOBALS.append(globals())  # PythonFMU 0.7.0 releases this namespace once per run (ahv.fmu.slave)

__all__ = ["AhvPlant"]
'''
"""The FMU's entry script (``resources/ahv_fmu_plant.py``)."""


def build_fmu(config: FmuConfig, out: str | os.PathLike[str]) -> Path:
    """Export the plant of ``config`` as an FMI 2.0 co-simulation FMU at ``out``.

    The export instantiates the slave once (PythonFMU writes the model description from an instance), so
    it builds and trims the plant: parameters that do not trim fail here, not in the host.

    Parameters
    ----------
    config : FmuConfig
        The FMU's parameters (the defaults of its FMI parameters).
    out : path
        The ``.fmu`` file to write (its directory is created).

    Returns
    -------
    Path
        ``out``.

    Raises
    ------
    FmuSetupError
        ``config`` does not give a plant (unknown calibration, no trim, outside the force table).
    OutputPathError
        ``out`` does not end in ``.fmu`` or cannot be written.
    """
    from pythonfmu import FmuBuilder

    out = Path(out)
    if out.suffix != ".fmu":
        raise OutputPathError(f"--out={os.fspath(out)!r}: an FMU's file name must end in .fmu")
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputPathError(f"--out={os.fspath(out)!r}: cannot create its directory: {exc}") from None
    with tempfile.TemporaryDirectory(prefix="ahv_fmu_") as tmp:
        script = Path(tmp) / f"{ENTRY_MODULE}.py"
        script.write_text(SCRIPT, encoding="utf-8")
        params = Path(tmp) / CONFIG_FILE
        meta = {
            "parameters": config.model_dump(),
            "ahv_version": ahv.__version__,
            "variables": variable_names(),
        }
        params.write_text(json.dumps(meta, indent=2) + "\n", encoding="utf-8")
        sys.modules.pop(ENTRY_MODULE, None)
        try:
            built = FmuBuilder.build_FMU(
                script, dest=out, project_files=[params], canGetAndSetFMUstate=True, canSerializeFMUstate=True
            )
        except OSError as exc:
            raise OutputPathError(f"--out={os.fspath(out)!r}: cannot be written: {exc}") from None
        finally:  # the builder leaves its script's folder on sys.path and the script imported
            while tmp in sys.path:
                sys.path.remove(tmp)
            sys.modules.pop(ENTRY_MODULE, None)
    return Path(built)

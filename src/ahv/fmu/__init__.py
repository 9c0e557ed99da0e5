"""The nonlinear plant as an FMI 2.0 co-simulation FMU (``ahv export-fmu``; docs/fmu.md).

* :mod:`ahv.fmu.config`: the FMU's parameters (:class:`~ahv.fmu.config.FmuConfig`) and its variables;
* :mod:`ahv.fmu.slave`: the slave class the FMU runs in the host's Python (PythonFMU's ``Fmi2Slave``);
* :mod:`ahv.fmu.description`: the model-description fix-up PythonFMU 0.7.0 needs for FMI 2.0;
* :mod:`ahv.fmu.builder`: :func:`~ahv.fmu.builder.build_fmu`, the export.

Needs the ``fmu`` extra (``pip install 'ahv[fmu]'``: PythonFMU); nothing else in ``ahv`` imports this
package (the CLI imports it when ``export-fmu`` runs).
"""

from __future__ import annotations

from ahv.fmu.config import FmuConfig, FmuSetupError

__all__ = ["FmuConfig", "FmuSetupError", "build_fmu"]


def build_fmu(config, out):
    """:func:`ahv.fmu.builder.build_fmu` (imported on use: it needs PythonFMU)."""
    try:
        from ahv.fmu.builder import build_fmu as build
    except ImportError as exc:
        if getattr(exc, "name", "") and exc.name.startswith("pythonfmu"):
            raise ImportError("ahv.fmu needs PythonFMU: pip install 'ahv[fmu]'") from exc
        raise
    return build(config, out)

"""Closed-loop simulation: scenarios, results, metrics and figures (paper Section 5, Figs. 2-4).

* :mod:`ahv.sim.scenario` -- validated, frozen scenario models read from TOML (:func:`load_scenario`,
  :func:`list_scenarios`; built-ins ``fig2a``, ``fig2b``, ``fig2c``, ``fig3``, ``fig4``).
* :mod:`ahv.sim.results` -- :class:`SimResult`: named channels (SI, radians) with units, status and
  provenance; CSV, netCDF and ``.mat`` export.
* :mod:`ahv.sim.metrics` -- :func:`compute_metrics`: rise/settling time, overshoot, final error, IAE/ISE,
  effort, saturation time, flexible-coordinate peak and oscillatory energy.
* :mod:`ahv.sim.plots` -- :func:`plot_fig3`, :func:`plot_fig4`, :func:`plot_comparison` (PNG; matplotlib is
  imported only when plotting).
* :mod:`ahv.sim.simulate` -- ``simulate(scenario)``, the closed-loop run itself (imported on demand).
"""

from ahv.sim.metrics import METRIC_UNITS, compute_metrics
from ahv.sim.plots import plot_comparison, plot_fig3, plot_fig4
from ahv.sim.results import CHANNEL_UNITS, CHANNELS, SimResult
from ahv.sim.scenario import Scenario, list_scenarios, load_scenario

__all__ = [
    "CHANNELS",
    "CHANNEL_UNITS",
    "METRIC_UNITS",
    "Scenario",
    "SimResult",
    "compute_metrics",
    "list_scenarios",
    "load_scenario",
    "plot_comparison",
    "plot_fig3",
    "plot_fig4",
]

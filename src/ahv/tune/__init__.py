"""Robust controller tuning by simulation over the perturbations (``ahv tune``; docs/tuning.md).

* :mod:`ahv.tune.spec` -- tuning specs: the base campaign, the controller and its parameters (bounds,
  scale), the objective and the constraints, the optimiser, the hold-out set (:func:`load_spec`).
* :mod:`ahv.tune.objective` -- a trial's requirements aggregated over its K runs (worst, percentile, mean,
  CVaR, pass rate), its feasibility and the value told to the optimiser.
* :mod:`ahv.tune.study` -- :func:`tune`, the driver: optuna asked and told in batches, the runs on the
  campaign executors, resume.
* :mod:`ahv.tune.outputs` -- ``best.toml``, ``trials.csv``, ``study.nc``, figures, hold-out comparison and
  ``summary.html``.

optuna is imported only when a study runs (``pip install 'ahv[tune]'``); the names below are imported on
first use. The command is in :mod:`ahv.cli.tune`.

Examples
--------
>>> from ahv.tune import load_spec
>>> load_spec("ptsmc-robust").objective.label()
'pass rate of the campaign criteria'
"""

from ahv._lazy import lazy_exports

_EXPORTS = {
    "TuneSpec": "spec",
    "list_specs": "spec",
    "load_spec": "spec",
    "TuneResult": "study",
    "tune": "study",
}

__all__ = sorted(_EXPORTS)


__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS, globals())

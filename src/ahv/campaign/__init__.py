"""Monte Carlo robustness campaigns (serial, process pool, Dask).

* :mod:`ahv.campaign.config` -- campaign files: dispersions (uniform, normal, truncated normal, choice,
  full-factorial levels; optional Latin hypercube), pass/fail criteria, output (:func:`load_campaign`,
  :func:`list_campaigns`; built-in ``fig4-corners``, ``fig4-mc``).
* :mod:`ahv.campaign.plan` -- per-run dispersion values from ``SeedSequence(seed).spawn(runs)`` and the
  per-run scenarios.
* :mod:`ahv.campaign.executors` -- :class:`SerialExecutor`, :class:`ProcessPoolExecutor` (default),
  :class:`DaskExecutor` (``address=`` or ``n_local=``), with bounded retries of runs whose worker died.
* :mod:`ahv.campaign.worker` -- one run in a worker (never raises for a failing run).
* :mod:`ahv.campaign.store` -- the crash-safe per-run journal (``--resume``) and the final ``campaign.nc``
  (run x time x channel) + ``metrics.csv``.
* :mod:`ahv.campaign.summary` -- statistics, worst runs, PNG figures and ``summary.html``.
* :mod:`ahv.campaign.runner` -- :func:`run_campaign`, the driver.

The names below are imported on first use, so that ``import ahv.campaign`` stays cheap. The ``ahv campaign``
command is in :mod:`ahv.cli.campaign`.

Examples
--------
>>> from ahv.campaign import load_campaign
>>> load_campaign("fig4-corners").n_runs
8
"""

from ahv._lazy import lazy_exports

_EXPORTS = {
    "Campaign": "config",
    "list_campaigns": "config",
    "load_campaign": "config",
    "CampaignError": "executors",
    "DaskExecutor": "executors",
    "Executor": "executors",
    "ProcessPoolExecutor": "executors",
    "SerialExecutor": "executors",
    "make_executor": "executors",
    "tls_security": "executors",
    "CampaignResult": "runner",
    "run_campaign": "runner",
    "open_results": "store",
    "summarize": "summary",
}

__all__ = sorted(_EXPORTS)


__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS, globals())

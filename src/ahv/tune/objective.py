"""Scoring a trial: the requirements of a spec aggregated over the K runs, feasibility and the value told.

Definitions (``x_k`` the metric of run ``k``, ``K`` runs; the *bad side* is high for the objective and for a
constraint with ``max``, low for a constraint with ``min``):

* **undefined values**: a metric is NaN when it is undefined for the run -- a settling time of a run that
  ends outside its band, any metric of a run that raised. Choice: NaN counts as the worst possible value,
  ``+inf`` on a high bad side (``-inf`` on a low one), because a run that never settles is worse than any
  that does; dropping it would reward gains that make runs fail.
* ``worst``: ``max_k x_k`` (``min_k`` on a low bad side).
* ``percentile`` (``q``): the empirical quantile, numpy's ``inverted_cdf``: the smallest ``x_(j)`` with
  ``j / K >= q / 100`` (``x_(j)`` the j-th smallest). Choice: an observed run's value rather than an
  interpolation, because the worst values may be infinite (above) and interpolating towards infinity is
  meaningless. With K = 16, p95 is the largest value (16 x 0.95 = 15.2 -> j = 16); with K = 32 the 31st.
* ``mean``: the arithmetic mean (infinite as soon as one value is).
* ``cvar`` (``alpha``): the conditional value at risk, the mean of the ``ceil(alpha K)`` worst values (the
  expected value in the worst ``alpha`` tail; ``alpha = 1`` is the mean, ``alpha <= 1 / K`` the worst).
* ``pass_rate``: the fraction of runs that pass the per-run check: ``status in statuses`` (``status``), the
  base campaign's criteria (``passed``), or the band ``run`` (:class:`ahv.campaign.config.Bound`; NaN fails
  unless ``nan_ok``).

A trial is **feasible** when every constraint holds and its objective is finite. Constraint values follow
optuna's convention (``<= 0`` satisfied): ``(value - max) / s`` or ``(min - value) / s`` with ``s = |bound|``
(1 when the bound is 0), ``min_rate - rate`` for a pass rate, and :data:`UNDEFINED_VIOLATION` for an
aggregate that is not finite; an objective that is not finite adds a violation of the same size. A trial
whose runs diverged or left the envelope is therefore an infeasible trial with its reasons, never a failed
one.

The value told to optuna (always minimised: the objective, or minus a pass rate) is, for an infeasible
trial, ``reference + 1 + total violation``, ``reference`` the largest finite value told before the trial's
batch (0 when none). Choice: TPE ranks infeasible trials after every feasible one by their violation alone
(optuna's ``constraints_func``) and ignores this value; CMA-ES knows no constraints and needs a number that
is worse than the feasible trials and grows with the violation. It depends only on earlier batches, so it is
the same whatever executor runs the trials.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = ["UNDEFINED_VIOLATION", "Score", "aggregate", "penalised", "score"]

UNDEFINED_VIOLATION = 1e9
"""Constraint value of an aggregate that is not finite (a NaN / infinite run on the bad side)."""


@dataclass
class Score:
    """A trial's requirements, evaluated.

    Attributes
    ----------
    objective : float
        The objective's aggregate (as the user reads it; a pass rate is not negated).
    loss : float
        What is minimised: ``objective``, or ``-objective`` for a pass rate.
    constraints : list of float
        Constraint values, ``<= 0`` satisfied (module docstring), in the spec's order.
    values : list of float
        The constraints' aggregates.
    feasible : bool
    reasons : list of str
        Why the trial is infeasible (empty when feasible).
    """

    objective: float
    loss: float
    constraints: list[float] = field(default_factory=list)
    values: list[float] = field(default_factory=list)
    feasible: bool = True
    reasons: list[str] = field(default_factory=list)

    @property
    def violation(self) -> float:
        """Total violation: the sum of the positive constraint values (and of an undefined objective)."""
        v = sum(max(0.0, c) for c in self.constraints)
        return v + (0.0 if math.isfinite(self.objective) else UNDEFINED_VIOLATION)


def _run_passes(req: Any, status: str, metrics: dict[str, float], criteria: Any) -> bool:
    if req.metric == "status":
        return status in req.allowed_statuses
    if req.metric == "passed":
        return criteria.evaluate(status, metrics)[0]
    return not req.run.check(float(metrics.get(req.metric, math.nan)))


def aggregate(
    req: Any, runs: list[tuple[str, dict[str, float]]], criteria: Any, high_bad: bool = True
) -> float:
    """The aggregate of one requirement over the runs (module docstring).

    Parameters
    ----------
    req : Objective or Constraint
        The requirement.
    runs : list of (status, metrics)
        The trial's runs.
    criteria : ahv.campaign.config.Criteria
        The base campaign's criteria (for ``passed``).
    high_bad : bool
        Whether large values are the bad side.

    Returns
    -------
    float

    Examples
    --------
    >>> from ahv.tune.spec import Objective
    >>> runs = [("ok", {"V_iae": v}) for v in (4.0, 1.0, 3.0, float("nan"))]
    >>> aggregate(Objective(metric="V_iae", aggregate="percentile", q=50), runs, None)
    3.0
    >>> aggregate(Objective(metric="V_iae", aggregate="cvar", alpha=0.5), runs, None)
    inf
    >>> aggregate(Objective(metric="status", aggregate="pass_rate"), runs, None)
    1.0
    """
    if req.aggregate == "pass_rate":
        return float(np.mean([_run_passes(req, s, m, criteria) for s, m in runs]))
    x = np.array([float(m.get(req.metric, math.nan)) for _, m in runs])
    x = np.where(np.isnan(x), math.inf if high_bad else -math.inf, x)
    if req.aggregate == "worst":
        return float(np.max(x) if high_bad else np.min(x))
    if req.aggregate == "mean":
        with np.errstate(invalid="ignore"):
            return float(np.mean(x))
    if req.aggregate == "percentile":
        return float(np.quantile(x, req.q / 100.0, method="inverted_cdf"))
    n_tail = max(1, math.ceil(req.alpha * x.size - 1e-12))
    tail = np.sort(x)[::-1][:n_tail] if high_bad else np.sort(x)[:n_tail]
    with np.errstate(invalid="ignore"):
        return float(np.mean(tail))


def _why_runs(req: Any, runs: list[tuple[str, dict[str, float]]], messages: list[str], criteria: Any) -> str:
    """Which runs fail a per-run check or have no value, with the first messages (for the reason text)."""
    bad = []
    for k, (status, metrics) in enumerate(runs):
        if req.aggregate == "pass_rate":
            failing = not _run_passes(req, status, metrics, criteria)
        else:
            failing = not math.isfinite(float(metrics.get(req.metric, math.nan)))
        if failing:
            bad.append(k)
    if not bad:
        return ""
    parts = []
    for k in bad[:2]:
        status = runs[k][0]
        text = f"run {k} {status}"
        if status != "ok" and messages[k]:
            text += f" ({messages[k][:120]})"
        parts.append(text)
    more = f" and {len(bad) - 2} more" if len(bad) > 2 else ""
    return f" [{len(bad)} of {len(runs)} runs: {'; '.join(parts)}{more}]"


def score(spec: Any, runs: list[tuple[str, dict[str, float]]], messages: list[str], criteria: Any) -> Score:
    """Score one trial's runs against the spec's objective and constraints.

    Parameters
    ----------
    spec : ahv.tune.spec.TuneSpec
    runs : list of (status, metrics)
        The trial's K runs, in run order.
    messages : list of str
        The runs' messages (why a run is not ok), for the reasons.
    criteria : ahv.campaign.config.Criteria
        The base campaign's criteria.

    Returns
    -------
    Score
    """
    obj = spec.objective
    value = aggregate(obj, runs, criteria, high_bad=not obj.maximize)
    loss = -value if obj.maximize else value
    out = Score(value, loss)
    if not math.isfinite(value):
        out.feasible = False
        out.reasons.append(f"objective {obj.label()} is undefined{_why_runs(obj, runs, messages, criteria)}")
    for c in spec.constraint:
        v = aggregate(c, runs, criteria, high_bad=c.min is None)
        if c.aggregate == "pass_rate":
            g = c.min_rate - v
        elif not math.isfinite(v):
            g = UNDEFINED_VIOLATION
        elif c.max is not None:
            g = (v - c.max) / (abs(c.max) or 1.0)
        else:
            g = (c.min - v) / (abs(c.min) or 1.0)
        out.values.append(v)
        out.constraints.append(float(g))
        if g > 0:
            out.feasible = False
            out.reasons.append(f"{c.label()} violated: {v:.6g}{_why_runs(c, runs, messages, criteria)}")
    return out


def penalised(s: Score, reference: float) -> float:
    """The value told to optuna (module docstring): ``loss`` when feasible, else
    ``reference + 1 + violation``."""
    if s.feasible:
        return float(s.loss)
    return float(reference + 1.0 + min(s.violation, 1e12))

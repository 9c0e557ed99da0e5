"""The study driver: ask a batch of trials from optuna, run their K dispersed runs over the executor, score
them, tell them in trial order; resume a killed study; re-evaluate the best on the hold-out set.

Determinism (docs/tuning.md, "Determinism"). Every trial flies the same K runs (runs ``0 .. K-1`` of the base
campaign with the spec's seed, :class:`ahv.campaign.plan.CampaignPlan`: common random numbers), so two
trials differ only by their gains. Trials are asked ``batch`` at a time and told only when the whole batch
has run, in trial order, so the history a trial is sampled from is every earlier batch, whatever worker
finished first. The sampler is created afresh before each ask with the seed
``SeedSequence([seed, trial number])``: a trial's parameters depend on the seed, its number and that
history only -- not on how many samplers were drawn from before, which a killed and resumed study could not
reproduce. Same seed -> same trials and same best, serial, on the pool and on Dask.

Resume. The study lives in ``OUT/study.journal`` (optuna's :class:`~optuna.storages.JournalStorage` on a
file: an append-only log of JSON lines, each batch of changes flushed and fsynced as it is written), and
each told trial's runs in ``OUT/trials/trial_NNNNNN.npz`` (written atomically before the tell). A
trial asked but not told when the driver died is still ``RUNNING`` in the journal with its parameters; on
``--resume`` it is re-run and told, and the batch is completed, so the resumed study asks and tells exactly
the trials of an uninterrupted one.
"""

from __future__ import annotations

import json
import math
import os
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ahv.campaign.executors import Executor, ProcessPoolExecutor
from ahv.campaign.plan import CampaignPlan
from ahv.campaign.runner import _Silent  # the campaign's silent progress reporter, shared
from ahv.errors import ConfigError
from ahv.fileio import atomic_write, ensure_dir
from ahv.sim.metrics import RUN_METRICS
from ahv.tune.objective import Score, penalised, score
from ahv.tune.spec import TuneSpec, complete_table, load_spec, trial_table

__all__ = ["JOURNAL_FILE", "TrialRecord", "TuneResult", "tune"]

JOURNAL_FILE = "study.journal"
TRIALS_DIR = "trials"


@dataclass
class TrialRecord:
    """One told trial: its parameters, complete controller table, runs and score."""

    number: int
    batch: int
    params: dict[str, float]
    table: dict[str, Any] | None
    status: list[str]
    message: list[str]
    metrics: np.ndarray  # (K, n_metrics), metric order of METRIC_NAMES
    wall_time_s: np.ndarray  # (K,)
    score: Score
    told: float

    def runs(self, names: list[str]) -> list[tuple[str, dict[str, float]]]:
        """``[(status, metrics)]`` of the K runs."""
        return [
            (s, dict(zip(names, row.tolist(), strict=True)))
            for s, row in zip(self.status, self.metrics, strict=True)
        ]


@dataclass
class TuneResult:
    """A finished (or stopped) study.

    Attributes
    ----------
    name : str
    out : Path
    trials : list of TrialRecord
        Every told trial, in trial order.
    best : TrialRecord or None
        The feasible trial of least loss (ties: the lowest number); None when no trial is feasible.
    start : TrialRecord or None
        The starting point (trial 0 when ``enqueue_start``).
    holdout : dict
        The hold-out comparison (empty when skipped): see :func:`ahv.tune.outputs.holdout_comparison`.
    files : dict of str to Path
    executor : str
    resumed_trials : int
        Trials already told when this invocation started.
    wall_time_s : float
    stopped : bool
        The study stopped early (``stop_after``); outputs of the told trials are written.
    """

    name: str
    out: Path
    trials: list[TrialRecord]
    best: TrialRecord | None
    start: TrialRecord | None
    holdout: dict[str, Any] = field(default_factory=dict)
    files: dict[str, Path] = field(default_factory=dict)
    executor: str = ""
    resumed_trials: int = 0
    wall_time_s: float = 0.0
    stopped: bool = False

    @property
    def n_feasible(self) -> int:
        """Feasible trials."""
        return sum(t.score.feasible for t in self.trials)

    def __repr__(self) -> str:
        best = (f"best trial {self.best.number}: objective {self.best.score.objective:.6g}"
                if self.best is not None else "no feasible trial")  # fmt: skip
        return (f"TuneResult({self.name!r}, {len(self.trials)} trials, {self.n_feasible} feasible, {best}, "
                f"out={str(self.out)!r})")  # fmt: skip


def _constraints(trial) -> list[float]:
    """optuna's ``constraints_func``: the values scored for the trial (``<= 0`` satisfied)."""
    return list(trial.user_attrs.get("constraints", [0.0]))


def _sampler(spec: TuneSpec, seed: int):
    import optuna

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        if spec.sampler == "cmaes":
            return optuna.samplers.CmaEsSampler(seed=seed, n_startup_trials=max(1, spec.startup_trials))
        # choice: multivariate TPE, because the gains of one sliding surface act together (k1 with gamma1,
        # l1 with l2): a product of independent 1-D densities cannot represent such a coupling
        return optuna.samplers.TPESampler(
            seed=seed, n_startup_trials=spec.startup_trials, multivariate=True, constraints_func=_constraints
        )


def _trial_seed(seed: int, number: int) -> int:
    return int(np.random.SeedSequence([int(seed), int(number)]).generate_state(1)[0])


def _record_path(out: Path, number: int) -> Path:
    return out / TRIALS_DIR / f"trial_{number:06d}.npz"


def _write_record(out: Path, rec: TrialRecord) -> None:
    arrays = {
        "number": np.int64(rec.number),
        "batch": np.int64(rec.batch),
        "param_names": np.array(list(rec.params), dtype=np.str_),
        "param_values": np.array(list(rec.params.values()), dtype=np.float64),
        "table_json": np.str_(json.dumps(rec.table)),
        "status": np.array(rec.status, dtype=np.str_),
        "message": np.array(rec.message, dtype=np.str_),
        "metrics": np.asarray(rec.metrics, dtype=np.float64),
        "wall_time_s": np.asarray(rec.wall_time_s, dtype=np.float64),
        "told": np.float64(rec.told),
    }

    def write(tmp: str) -> None:
        with open(tmp, "wb") as fh:
            np.savez(fh, **arrays)

    atomic_write(_record_path(out, rec.number), write)


def _read_record(out: Path, number: int, spec: TuneSpec, criteria: Any, names: list[str]) -> TrialRecord:
    with np.load(_record_path(out, number), allow_pickle=False) as z:
        params = dict(zip(z["param_names"].tolist(), z["param_values"].tolist(), strict=True))
        rec = TrialRecord(
            int(z["number"]), int(z["batch"]), params, json.loads(str(z["table_json"])),
            [str(s) for s in z["status"]], [str(s) for s in z["message"]], z["metrics"], z["wall_time_s"],
            Score(math.nan, math.nan), float(z["told"]),
        )  # fmt: skip
    rec.score = _score(spec, rec, criteria, names)
    return rec


def _score(spec: TuneSpec, rec: TrialRecord, criteria: Any, names: list[str]) -> Score:
    if rec.table is None:  # the parameters made no valid controller: infeasible without runs
        s = Score(
            math.nan, math.nan, [math.inf] * len(spec.constraint), [math.nan] * len(spec.constraint), False
        )
        s.reasons.append(rec.message[0] if rec.message else "invalid controller")
        return s
    return score(spec, rec.runs(names), rec.message, criteria)


def _select_best(records: list[TrialRecord]) -> TrialRecord | None:
    feasible = [r for r in records if r.score.feasible]
    return min(feasible, key=lambda r: (r.score.loss, r.number)) if feasible else None


def tune(
    spec: TuneSpec | str | os.PathLike[str],
    out: str | os.PathLike[str] | None = None,
    *,
    trials: int | None = None,
    runs_per_trial: int | None = None,
    seed: int | None = None,
    batch: int | None = None,
    executor: Executor | None = None,
    resume: bool = False,
    holdout: bool = True,
    plots: bool = True,
    progress: Callable[[str], Any] | None = None,
    stop_after: int | None = None,
) -> TuneResult:
    """Tune a controller by simulation over the perturbations (see the module docstring and docs/tuning.md).

    Parameters
    ----------
    spec : TuneSpec, str or path
        The spec, a built-in spec name (e.g. ``"ptsmc-robust"``) or a spec TOML path.
    out : path-like, optional
        Output directory (default ``./<spec name>``).
    trials, runs_per_trial, seed, batch : int, optional
        Override the spec's values (``trials`` may grow on ``resume``; the others fix the study).
    executor : Executor, optional
        Where the runs execute (default: a process pool, one worker per core).
    resume : bool
        Continue the study in ``out`` (same spec), re-running the trials asked but not told.
    holdout : bool
        Re-evaluate the best trial and the starting point on the spec's hold-out set at the end.
    plots : bool
        Write the PNG figures.
    progress : callable, optional
        ``progress(title)`` returns a :class:`~ahv.campaign.runner.ProgressReporter` (e.g.
        :class:`ahv.cli.campaign.RichProgress`); called once for the study and once per hold-out campaign.
    stop_after : int, optional
        Stop (as if killed) once this many trials were told in this invocation; a batch cut there keeps its
        other trials asked but not told, for ``resume`` (tests, and splitting a study over sessions).

    Returns
    -------
    TuneResult

    Raises
    ------
    ConfigError
        An invalid spec or override, a study in ``out`` without ``resume``, or a study of another spec.
    CampaignError
        The executor failed outside the simulation; the told trials are kept for ``resume``.
    """
    try:
        import optuna
    except ImportError as exc:  # pragma: no cover - the [tune] extra is missing
        raise ImportError(f"ahv.tune needs optuna (pip install 'ahv[tune]'): {exc}") from None

    t_wall = time.perf_counter()
    if not isinstance(spec, TuneSpec):
        spec = load_spec(spec)
    spec = spec.replace(trials=trials, runs_per_trial=runs_per_trial, seed=seed, batch=batch)
    campaign = spec.base_campaign()
    run_seed = spec.seed if spec.seed is not None else campaign.seed
    plan = CampaignPlan.build(campaign, runs=spec.runs_per_trial, seed=run_seed)
    criteria = campaign.criteria
    names = list(RUN_METRICS)
    start_table = complete_table(plan.base.controller)
    out_dir = ensure_dir(Path(out) if out is not None else Path(spec.name))
    (out_dir / TRIALS_DIR).mkdir(exist_ok=True)
    fingerprint = spec.identity()
    journal = out_dir / JOURNAL_FILE
    if journal.exists() and not resume:
        raise ConfigError(
            f"{out_dir} holds a study ({journal.name}): pass --resume to continue it, or choose another --out"
        )
    executor = executor or ProcessPoolExecutor()
    make_progress = progress or (lambda title: _Silent())

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    storage = optuna.storages.JournalStorage(optuna.storages.journal.JournalFileBackend(os.fspath(journal)))
    names_there = [st.study_name for st in storage.get_all_studies()]
    if names_there and spec.name not in names_there:
        raise ConfigError(
            f"--resume: {journal} holds the study {', '.join(map(repr, names_there))}, not {spec.name!r}; "
            "resume with the same spec, or choose another --out"
        )
    study = optuna.create_study(
        storage=storage, study_name=spec.name, direction="minimize", load_if_exists=True,
        sampler=_sampler(spec, _trial_seed(run_seed, 0)),
    )  # fmt: skip
    known = study.user_attrs.get("fingerprint")
    if known is None:
        study.set_user_attr("fingerprint", fingerprint)
        study.set_user_attr("spec_toml", spec.to_toml())
        if spec.enqueue_start:
            start_values = {p.path: _start_value(plan.base.controller, p.path) for p in spec.parameter}
            study.enqueue_trial(start_values, user_attrs={"start": True})
    elif known != fingerprint:
        raise ConfigError(
            f"--resume: {journal} holds a study of another spec (or another runs_per_trial / seed / batch); "
            "resume with the same spec, or choose another --out"
        )

    from optuna.trial import TrialState

    def complete() -> list[Any]:
        return sorted((t for t in study.get_trials(deepcopy=False) if t.state == TrialState.COMPLETE),
                      key=lambda t: t.number)  # fmt: skip

    resumed = len(complete())
    t_study = time.perf_counter()
    report = make_progress("ahv tune")
    K = spec.runs_per_trial
    report.start(max(spec.trials, resumed) * K, min(resumed, spec.trials) * K, 0, executor.describe())
    told_here = 0
    stopped = False
    best_loss = _best_loss(complete())
    try:
        started = False
        while not stopped:
            done_trials = complete()
            all_trials = study.get_trials(deepcopy=False)
            running = sorted((t for t in all_trials if t.state == TrialState.RUNNING), key=lambda t: t.number)
            last = max([_batch(t, -1) for t in done_trials] + [-1])
            if not running and len(done_trials) >= spec.trials:
                break
            # the batch of the trials asked but not told (a killed driver), else the next one; a batch has
            # min(batch, trials - trials told before it) trials, as in an uninterrupted study
            batch_no = _batch(running[0], last + 1) if running else last + 1
            before = [t for t in done_trials if _batch(t, -1) < batch_no]
            told_in_batch = len(done_trials) - len(before)
            size = max(min(spec.batch, spec.trials - len(before)) - told_in_batch, len(running))
            # the value of an infeasible trial is penalised from the earlier batches only (objective.py)
            reference = max([t.value for t in before if t.value is not None and math.isfinite(t.value)],
                            default=0.0)  # fmt: skip
            if not started:
                executor.start(campaign.max_retries)
                report.stage("starting workers")
                executor.prepare(plan.base.force_source, plan.base.calibration)
                started = True
            batch_trials = []
            for frozen in running:  # asked before the driver died: re-run with their stored parameters
                study.sampler = _sampler(spec, _trial_seed(run_seed, frozen.number))
                batch_trials.append(optuna.trial.Trial(study, frozen._trial_id))
            while len(batch_trials) < size:
                waiting = [
                    t.number for t in study.get_trials(deepcopy=False) if t.state == TrialState.WAITING
                ]
                number = min(waiting) if waiting else len(study.get_trials(deepcopy=False))
                study.sampler = _sampler(spec, _trial_seed(run_seed, number))
                trial = study.ask()
                trial.set_user_attr("batch", batch_no)
                batch_trials.append(trial)
            params = []
            for trial in batch_trials:
                trial.set_user_attr("batch", batch_no)
                params.append({
                    p.path: float(trial.suggest_float(p.path, p.low, p.high, log=p.scale == "log"))
                    for p in spec.parameter
                })  # fmt: skip
            report.stage(f"batch {batch_no}: trials {batch_trials[0].number}-{batch_trials[-1].number}"
                         + (f", best {_fmt(best_loss, spec)}" if best_loss is not None else ""))  # fmt: skip
            records = _evaluate(
                plan, spec, batch_trials, params, start_table, batch_no, executor, report, criteria
            )
            for trial, rec in zip(batch_trials, records, strict=True):
                rec.score = _score(spec, rec, criteria, names)
                rec.told = penalised(rec.score, reference)
                _write_record(out_dir, rec)
                trial.set_user_attr(
                    "objective", rec.score.objective if math.isfinite(rec.score.objective) else None
                )
                trial.set_user_attr("feasible", rec.score.feasible)
                trial.set_user_attr("reason", "; ".join(rec.score.reasons)[:2000])
                trial.set_user_attr("constraints", _finite_list(rec.score.constraints) or [0.0])
                study.tell(trial, rec.told)
                told_here += 1
                if rec.score.feasible and (best_loss is None or rec.score.loss < best_loss):
                    best_loss = rec.score.loss
                if stop_after is not None and told_here >= stop_after:
                    stopped = True
                    break
    except KeyboardInterrupt:
        _write_outputs_safely(out_dir, spec, study, complete, criteria, names, plan, plots)
        raise
    finally:  # also after an executor failure (CampaignError): the told trials are in the journal
        report.finish()
        executor.close()
    if told_here:  # the time the trials took, summed over the invocations that ran some (resume)
        study.set_user_attr("trials_wall_time_s", float(study.user_attrs.get("trials_wall_time_s", 0.0))
                            + time.perf_counter() - t_study)  # fmt: skip

    records = [_read_record(out_dir, t.number, spec, criteria, names) for t in complete()]
    best = _select_best(records)
    start = next((r for r in records if r.number == 0 and spec.enqueue_start), None)
    from ahv.tune import outputs

    hold: dict[str, Any] = {}
    if holdout and not stopped and spec.holdout.runs and best is not None:
        hold = outputs.run_holdout(spec, campaign, best, start_table, out_dir, executor, resume, plots,
                                   make_progress, criteria)  # fmt: skip
    files = outputs.write_outputs(out_dir, spec, plan, records, best, start, hold, plots, executor.describe(),
                                  time.perf_counter() - t_wall,
                                  float(study.user_attrs.get("trials_wall_time_s", math.nan)))  # fmt: skip
    return TuneResult(spec.name, out_dir, records, best, start, hold, files, executor.describe(), resumed,
                      time.perf_counter() - t_wall, stopped)  # fmt: skip


def _batch(trial: Any, default: int) -> int:
    """The batch a trial was asked in (its ``batch`` user attribute; ``default`` when it has none yet)."""
    return int(trial.user_attrs.get("batch", default))


def _finite_list(values: list[float]) -> list[float]:
    """Constraint values for optuna's journal (JSON): infinities capped."""
    return [float(min(max(v, -1e12), 1e12)) if not math.isnan(v) else 1e12 for v in values]


def _fmt(loss: float, spec: TuneSpec) -> str:
    value = -loss if spec.objective.maximize else loss
    return f"{spec.objective.label()} {value:.4g}"


def _best_loss(done: list[Any]) -> float | None:
    feasible = [t.value for t in done if t.user_attrs.get("feasible") and t.value is not None]
    return min(feasible) if feasible else None


def _start_value(config: Any, path: str) -> float:
    from ahv.tune.spec import resolve_parameter

    return resolve_parameter(config, path)[0]


def _evaluate(plan: CampaignPlan, spec: TuneSpec, trials: list[Any], params: list[dict[str, float]],
              start: dict[str, Any], batch_no: int, executor: Executor, report: Any,
              criteria: Any) -> list[TrialRecord]:  # fmt: skip
    """Run every trial's K runs over the executor at once (one task per trial and run) and collect them."""
    names = list(RUN_METRICS)
    K = spec.runs_per_trial
    tables: list[dict[str, Any] | None] = []
    invalid: dict[int, str] = {}
    for j, values in enumerate(params):
        try:
            tables.append(trial_table(start, values))
        except ConfigError as exc:
            tables.append(None)
            invalid[j] = f"invalid controller: {exc}"
    tasks = [plan.task(k, controller=table, index=trial.number * K + k, channels=())
             for trial, table in zip(trials, tables, strict=True) if table is not None
             for k in range(K)]  # fmt: skip
    outcomes: dict[int, Any] = {}
    for outcome in executor.map_unordered(tasks):
        outcomes[outcome.index] = outcome
        report.advance(outcome, criteria.evaluate(outcome.status, outcome.metrics)[0])
    records = []
    for j, (trial, table) in enumerate(zip(trials, tables, strict=True)):
        if table is None:
            records.append(TrialRecord(trial.number, batch_no, params[j], None, [], [invalid[j]],
                                       np.empty((0, len(names))), np.empty(0),
                                       Score(math.nan, math.nan), 0.0))  # fmt: skip
            continue
        outs = [outcomes[trial.number * K + k] for k in range(K)]
        metrics = np.array([[o.metrics.get(m, math.nan) for m in names] for o in outs], dtype=np.float64)
        records.append(TrialRecord(
            trial.number, batch_no, params[j], table, [o.status for o in outs], [o.message for o in outs],
            metrics, np.array([o.wall_time_s for o in outs]), Score(math.nan, math.nan), 0.0,
        ))  # fmt: skip
    return records


def _write_outputs_safely(out: Path, spec: TuneSpec, study: Any, complete: Callable, criteria: Any,
                          names: list[str], plan: CampaignPlan, plots: bool) -> None:  # fmt: skip
    """After an interrupt: the tables of the trials told so far (never raises over the interrupt)."""
    try:
        from ahv.tune import outputs

        records = [_read_record(out, t.number, spec, criteria, names) for t in complete()]
        outputs.write_tables(out, spec, plan, records, _select_best(records))
    except Exception:  # noqa: BLE001 - the journal is what resume needs; the tables are a courtesy
        pass

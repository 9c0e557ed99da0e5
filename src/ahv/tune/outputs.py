"""What a study writes in ``OUT``: the trial tables, ``best.toml``, the figures, the hold-out comparison and
the summary page.

::

    OUT/best.toml          the best trial's complete [controller] table (ahv simulate / campaign --controller)
    OUT/trials.csv         one row per trial: parameters, objective, constraint values, feasibility, reasons
    OUT/study.nc           the same, and every run of every trial (status, metrics): trial x run x metric
    OUT/plots/objective.png   the objective of every trial (feasible / infeasible) and the best so far
    OUT/plots/parameters.png  the objective against each parameter, with its rank correlation
    OUT/holdout/best/, OUT/holdout/start/   the hold-out campaigns (ahv.campaign: campaign.nc, summary.html)
    OUT/holdout.json       the hold-out comparison of the best trial and the starting point
    OUT/summary.json, OUT/summary.html
    OUT/study.journal, OUT/trials/   the optuna journal and the trials' runs (what --resume reads)
"""

from __future__ import annotations

import csv
import html
import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from ahv.fileio import atomic_write
from ahv.tune.objective import score

__all__ = ["holdout_comparison", "run_holdout", "write_outputs", "write_tables"]


def _text(path: Path, text: str) -> None:
    atomic_write(path, lambda tmp: Path(tmp).write_text(text, encoding="utf-8"))


def _num(x: Any) -> Any:
    if isinstance(x, (float, np.floating)):
        return float(x) if math.isfinite(x) else None
    return x


def best_toml(spec: Any, best: Any, seed: int, when: str = "") -> str:
    """The text of ``best.toml``: a description, the study's facts (``[tune]``) and the complete
    ``[controller]`` table."""
    import tomli_w

    from ahv.provenance import git_revision

    doc = {
        "description": f"{best.table.get('type')} tuned by ahv tune {spec.name}: "
        f"trial {best.number}, {spec.objective.label()} = {best.score.objective:.6g} on "
        f"{spec.runs_per_trial} runs of {spec.campaign}",
        "tune": {
            "study": spec.name,
            "trial": best.number,
            "feasible": bool(best.score.feasible),
            "objective": spec.objective.label(),
            "objective_value": float(best.score.objective),
            "campaign": spec.campaign,
            "runs_per_trial": spec.runs_per_trial,
            "seed": int(seed),
            "git_revision": str(git_revision()),
        }
        | ({"created_utc": when} if when else {}),
        "controller": best.table,
    }
    return tomli_w.dumps(doc)


def write_tables(out: Path, spec: Any, plan: Any, records: list[Any], best: Any) -> dict[str, Path]:
    """``trials.csv``, ``study.nc`` and ``best.toml`` from the told trials (also of a stopped study)."""
    import xarray as xr

    from ahv.sim.metrics import RUN_METRICS

    names = list(RUN_METRICS)
    params = [p.path for p in spec.parameter]
    cons = [c.label() for c in spec.constraint]
    files: dict[str, Path] = {}
    rows = []
    for r in records:
        row = {"trial": r.number, "batch": r.batch, "feasible": int(r.score.feasible),
               "objective": r.score.objective, "told_value": r.told}  # fmt: skip
        row |= {p: r.params.get(p, math.nan) for p in params}
        row |= {f"constraint[{i}]": v for i, v in enumerate(r.score.constraints)}
        row |= {f"constraint[{i}]_value": v for i, v in enumerate(r.score.values)}
        counts: dict[str, int] = {}
        for s in r.status:
            counts[s] = counts.get(s, 0) + 1
        row["status_counts"] = " ".join(f"{k}:{v}" for k, v in sorted(counts.items()))
        row["reason"] = "; ".join(r.score.reasons)
        rows.append(row)
    header = ["trial", "batch", "feasible", "objective", "told_value", *params]
    header += [f"constraint[{i}]" for i in range(len(cons))] + [
        f"constraint[{i}]_value" for i in range(len(cons))
    ]
    header += ["status_counts", "reason"]

    def write_csv(tmp: str) -> None:
        with open(tmp, "w", newline="", encoding="utf-8") as fh:
            fh.write(f"# objective: {spec.objective.label()}\n")
            for i, c in enumerate(cons):
                fh.write(f"# constraint[{i}]: {c} (<= 0: satisfied)\n")
            w = csv.DictWriter(fh, header, lineterminator="\n")
            w.writeheader()
            for row in rows:
                w.writerow({k: (repr(float(v)) if isinstance(v, float) else v) for k, v in row.items()})

    files["trials_csv"] = atomic_write(out / "trials.csv", write_csv)

    K = spec.runs_per_trial
    n = len(records)
    metrics = np.full((n, K, len(names)), np.nan)
    status = np.full((n, K), "", dtype=object)
    for i, r in enumerate(records):
        if r.metrics.size:
            metrics[i] = r.metrics
            status[i] = r.status
        else:
            status[i] = "not run"
    ds = xr.Dataset(
        {
            "params": (
                ("trial", "parameter"),
                np.array([[r.params.get(p, math.nan) for p in params] for r in records]).reshape(
                    n, len(params)
                ),
            ),
            "objective": (("trial",), np.array([r.score.objective for r in records])),
            "told_value": (("trial",), np.array([r.told for r in records])),
            "feasible": (("trial",), np.array([int(r.score.feasible) for r in records], dtype=np.int8)),
            "constraint_value": (
                ("trial", "constraint"),
                np.array([r.score.values for r in records]).reshape(n, len(cons)),
            ),
            "constraint_violation": (
                ("trial", "constraint"),
                np.array([r.score.constraints for r in records]).reshape(n, len(cons)),
            ),
            "reason": (("trial",), np.array(["; ".join(r.score.reasons) for r in records], dtype=object)),
            "batch": (("trial",), np.array([r.batch for r in records], dtype=np.int64)),
            "status": (("trial", "run"), status.astype(str) if n else np.empty((0, K), dtype=str)),
            "metrics": (("trial", "run", "metric"), metrics),
        },
        coords={
            "trial": np.array([r.number for r in records], dtype=np.int64),
            "parameter": params,
            "constraint": cons,
            "run": np.arange(K),
            "metric": names,
        },
        attrs={
            "title": f"ahv tune study {spec.name}",
            "objective": spec.objective.label(),
            "spec_toml": spec.to_toml(),
            "base_scenario_toml": plan.base.to_toml(),
            "seed": int(plan.seed),
            "runs_per_trial": int(K),
            "sampler": spec.sampler,
            "conventions": "constraint_violation <= 0: satisfied; objective NaN: undefined; runs are runs "
            "0..K-1 of the base campaign with seed (the same for every trial)",
        },
    )
    for j, p in enumerate(plan.params):
        ds[p] = (("run",), plan.values[:, j])
    ds["reason"] = ds["reason"].astype(str)
    files["study_nc"] = atomic_write(out / "study.nc", lambda tmp: ds.to_netcdf(tmp, engine="h5netcdf"))
    if best is not None:
        from datetime import UTC, datetime

        _text(
            out / "best.toml",
            best_toml(spec, best, plan.seed, datetime.now(UTC).isoformat(timespec="seconds")),
        )
        files["best_toml"] = out / "best.toml"
    return files


# --- hold-out -----------------------------------------------------------------------------------------------
def run_holdout(spec: Any, campaign: Any, best: Any, start_table: dict[str, Any], out: Path, executor: Any,
                resume: bool, plots: bool, make_progress: Any, criteria: Any) -> dict[str, Any]:  # fmt: skip
    """Run the hold-out campaigns of the best trial and of the starting point; compare them."""
    from ahv.campaign.plan import CampaignPlan
    from ahv.campaign.runner import run_campaign
    from ahv.campaign.store import JOURNAL, NETCDF, result_identity

    results = {}
    for which, table in (("best", best.table), ("start", start_table)):
        camp = campaign.replace(controller=table, name=f"{spec.name}-holdout-{which}")
        where = out / "holdout" / which
        fp = CampaignPlan.build(camp, runs=spec.holdout.runs, seed=spec.holdout.seed).fingerprint
        ident = result_identity(where / NETCDF) if (where / NETCDF).exists() else None
        again = (where / JOURNAL).exists() or (ident is not None and ident.get("fingerprint") == fp)
        results[which] = run_campaign(
            camp, where, runs=spec.holdout.runs, seed=spec.holdout.seed, executor=executor, resume=again,
            plots=plots, progress=make_progress(f"ahv tune: hold-out ({which})"),
        )  # fmt: skip
    comparison = holdout_comparison(spec, {k: v.out for k, v in results.items()}, criteria)
    comparison["study_objective"] = _num(best.score.objective)
    b = comparison["best"]["objective"]
    comparison["holdout_over_study"] = _num(b / best.score.objective) if best.score.objective else None
    _text(out / "holdout.json", json.dumps(comparison, indent=1, allow_nan=False))
    return comparison


def holdout_comparison(spec: Any, dirs: dict[str, Path], criteria: Any) -> dict[str, Any]:
    """Each requirement, the campaign pass rate and the 5 / 50 / 95 % quantiles of each requirement's metric
    and of each metric of the campaign's criteria (over the runs where it is finite; ``n_nan`` counts the
    others) on the hold-out campaigns in ``dirs`` (``{"best": OUT/holdout/best, "start": ...}``)."""
    from ahv.campaign.store import open_results

    out: dict[str, Any] = {"runs": spec.holdout.runs, "seed": spec.holdout.seed}
    # the requirements' metrics, then the base campaign's criteria (what `passed` is made of)
    own = [r.metric for r in (spec.objective, *spec.constraint) if r.metric not in ("status", "passed")]
    metrics_used = list(dict.fromkeys([*own, *criteria.metrics]))
    for which, d in dirs.items():
        with open_results(d) as ds:
            names = [str(m) for m in ds["metric"].values]
            M = np.asarray(ds["metrics"].values, dtype=np.float64)
            status = [str(s) for s in ds["status"].values]
            message = [str(s) for s in ds["message"].values]
            passed = np.asarray(ds["passed"].values, dtype=bool)
        runs = [(s, dict(zip(names, row.tolist(), strict=True))) for s, row in zip(status, M, strict=True)]
        sc = score(spec, runs, message, criteria)
        counts: dict[str, int] = {}
        for s in status:
            counts[s] = counts.get(s, 0) + 1
        quant = {}
        for m in metrics_used:
            x = M[:, names.index(m)]
            fin = x[np.isfinite(x)]
            quant[m] = (
                {"p5": None, "p50": None, "p95": None}
                if fin.size == 0
                else {
                    k: float(v)
                    for k, v in zip(("p5", "p50", "p95"), np.quantile(fin, [0.05, 0.5, 0.95]), strict=True)
                }
            )
            quant[m]["n_nan"] = int(np.isnan(x).sum())
        out[which] = {
            "objective": _num(sc.objective),
            "feasible": bool(sc.feasible),
            "constraints": [
                {"label": c.label(), "value": _num(v), "violation": _num(g)}
                for c, v, g in zip(spec.constraint, sc.values, sc.constraints, strict=True)
            ],
            "campaign_pass_rate": float(passed.mean()) if passed.size else None,
            "status_counts": counts,
            "quantiles": quant,
            "reasons": sc.reasons,
            "summary_html": str(Path("holdout") / which / "summary.html"),
        }
    return out


# --- figures ------------------------------------------------------------------------------------------------
def _plots(out: Path, spec: Any, records: list[Any]) -> dict[str, str]:
    from scipy.stats import spearmanr

    from ahv.campaign.summary import bare_figure, set_margins
    from ahv.fileio import save_figure

    files = {}
    if not records:
        return files
    num = np.array([r.number for r in records])
    obj = np.array([r.score.objective for r in records], dtype=np.float64)
    feas = np.array([r.score.feasible for r in records])
    fin = np.isfinite(obj)
    top = float(np.max(obj[fin])) * 1.05 if fin.any() else 1.0
    label = spec.objective.label()

    w, h = 8.0, 4.0
    fig = bare_figure(w, h)
    set_margins(fig, w, h, left=0.9, bottom=0.6)
    ax = fig.subplots()
    ax.scatter(num[feas & fin], obj[feas & fin], s=18, color="C2", label="feasible")
    ax.scatter(num[~feas & fin], obj[~feas & fin], s=18, color="C3", marker="x", label="infeasible")
    if (~fin).any():
        ax.scatter(num[~fin], np.full(int((~fin).sum()), top), s=18, color="C3", marker="^",
                   label="objective undefined (top edge)")  # fmt: skip
    best = []
    cur = math.inf
    for r in records:
        if r.score.feasible:
            cur = min(cur, r.score.loss)
        v = -cur if spec.objective.maximize else cur
        best.append(v if math.isfinite(cur) else np.nan)
    ax.step(num, best, where="post", color="k", lw=1.2, label="best feasible so far")
    ax.set_xlabel("trial")
    ax.set_ylabel(label)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.suptitle(f"ahv tune {spec.name}: {int(feas.sum())} of {len(records)} trials feasible")
    save_figure(fig, out / "plots" / "objective.png")
    files["objective_png"] = "plots/objective.png"

    params = spec.parameter
    ncols = min(3, len(params))
    nrows = math.ceil(len(params) / ncols)
    w, h = 3.4 * ncols + 0.6, 2.8 * nrows + 0.8
    fig = bare_figure(w, h)
    set_margins(fig, w, h, left=0.8, bottom=0.6, top=0.7)
    axes = fig.subplots(nrows, ncols, squeeze=False).ravel()
    for ax, p in zip(axes, params, strict=False):
        x = np.array([r.params.get(p.path, math.nan) for r in records])
        ax.scatter(x[feas & fin], obj[feas & fin], s=12, color="C2")
        ax.scatter(x[~feas & fin], obj[~feas & fin], s=12, color="C3", marker="x")
        if (~fin).any():
            ax.scatter(x[~fin], np.full(int((~fin).sum()), top), s=12, color="C3", marker="^")
        if p.scale == "log":
            ax.set_xscale("log")
        ok = feas & fin
        rho = spearmanr(x[ok], obj[ok]).statistic if _varies(x, obj, ok) else math.nan
        ax.set_title(f"{p.path}\nSpearman rho (feasible) {rho:.2f}", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.3)
    for ax in axes[len(params) :]:
        ax.set_visible(False)
    fig.suptitle(f"{label} against each parameter (green feasible, red infeasible)", fontsize=9)
    save_figure(fig, out / "plots" / "parameters.png")
    files["parameters_png"] = "plots/parameters.png"
    return files


def _varies(x: np.ndarray, y: np.ndarray, ok: np.ndarray) -> bool:
    """Whether a rank correlation is defined: more than two trials, neither the parameter nor the objective
    constant over them."""
    return bool(ok.sum() > 2 and np.ptp(x[ok]) > 0 and np.ptp(y[ok]) > 0)


def influence(spec: Any, records: list[Any]) -> dict[str, float | None]:
    """Spearman rank correlation of each parameter with the objective over the feasible trials.

    Choice: a rank correlation rather than optuna's fANOVA importances, because it needs no extra
    dependency, has a sign (which way to move the gain) and is exact on a few dozen trials; it misses
    interactions, which the parameter scatter plots show.
    """
    from scipy.stats import spearmanr

    obj = np.array([r.score.objective for r in records], dtype=np.float64)
    ok = np.array([r.score.feasible for r in records]) & np.isfinite(obj)
    out: dict[str, float | None] = {}
    for p in spec.parameter:
        x = np.array([r.params.get(p.path, math.nan) for r in records])
        if _varies(x, obj, ok):
            out[p.path] = _num(float(spearmanr(x[ok], obj[ok]).statistic))
        else:
            out[p.path] = None
    return out


# --- summary ------------------------------------------------------------------------------------------------
def write_outputs(out: Path, spec: Any, plan: Any, records: list[Any], best: Any, start: Any,
                  hold: dict[str, Any], plots: bool, executor: str,
                  wall: float, trials_wall: float = math.nan) -> dict[str, Path]:  # fmt: skip
    """Every output of a study (module docstring); returns ``name -> path``."""
    from ahv.provenance import git_revision

    files = write_tables(out, spec, plan, records, best)
    figs = _plots(out, spec, records) if plots else {}
    files |= {k: out / v for k, v in figs.items()}
    if hold:
        files["holdout_json"] = out / "holdout.json"

    def rec(r: Any) -> dict[str, Any] | None:
        if r is None:
            return None
        return {"trial": r.number, "objective": _num(r.score.objective), "feasible": bool(r.score.feasible),
                "params": r.params, "constraints": [_num(v) for v in r.score.values],
                "reasons": r.score.reasons}  # fmt: skip

    summary = {
        "study": spec.name,
        "description": spec.description,
        "objective": spec.objective.label(),
        "constraints": [c.label() for c in spec.constraint],
        "trials": len(records),
        "feasible": int(sum(r.score.feasible for r in records)),
        "best": rec(best),
        "start": rec(start),
        "influence": influence(spec, records),
        "holdout": hold,
        "runs_per_trial": spec.runs_per_trial,
        "seed": int(plan.seed),
        "sampler": spec.sampler,
        "batch": spec.batch,
        "executor": executor,
        "wall_time_s": wall,
        "trials_wall_time_s": _num(trials_wall),
        "run_wall_time_s": float(sum(float(np.sum(r.wall_time_s)) for r in records)),
        "git_revision": str(git_revision()),
        "files": {k: str(Path(v).relative_to(out)) for k, v in files.items()},
    }
    _text(out / "summary.json", json.dumps(summary, indent=1, allow_nan=False, default=_num))
    files["summary_json"] = out / "summary.json"
    _text(out / "summary.html", _html(summary, spec, figs))
    files["html"] = out / "summary.html"
    return files


def _fmt(x: Any) -> str:
    if x is None:
        return "n/a"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, (int, float)):
        return f"{x:.4g}"
    return html.escape(str(x))


def _html(s: dict[str, Any], spec: Any, figs: dict[str, str]) -> str:
    e = html.escape
    best = s["best"]
    verdict = (f"best: trial {best['trial']}, {e(s['objective'])} = {_fmt(best['objective'])}"
               if best else "no feasible trial")  # fmt: skip
    params = [p.path for p in spec.parameter]
    prow = "".join(
        f"<tr><td><code>{e(p.path)}</code></td><td>{_fmt(p.low)}</td><td>{_fmt(p.high)}</td><td>{p.scale}</td>"
        f"<td>{_fmt((s['start'] or {}).get('params', {}).get(p.path))}</td>"
        f"<td>{_fmt((best or {}).get('params', {}).get(p.path))}</td>"
        f"<td>{_fmt(s['influence'].get(p.path))}</td></tr>"
        for p in spec.parameter
    )
    hold = s["holdout"]
    hrows = ""
    if hold:
        rows = [("objective " + s["objective"], hold["best"]["objective"], hold["start"]["objective"]),
                ("campaign pass rate", hold["best"]["campaign_pass_rate"],
                 hold["start"]["campaign_pass_rate"]),
                ("feasible", hold["best"]["feasible"], hold["start"]["feasible"])]  # fmt: skip
        for cb, cs in zip(hold["best"]["constraints"], hold["start"]["constraints"], strict=True):
            rows.append((cb["label"], cb["value"], cs["value"]))
        for m, qb in hold["best"]["quantiles"].items():
            qs = hold["start"]["quantiles"][m]
            for k in ("p5", "p50", "p95"):
                rows.append((f"{m} {k}", qb[k], qs[k]))
            rows.append((f"{m} NaN runs", qb["n_nan"], qs["n_nan"]))
        hrows = "".join(
            f"<tr><td>{e(str(a))}</td><td>{_fmt(b)}</td><td>{_fmt(c)}</td></tr>" for a, b, c in rows
        )
        hrows = (f"<h2>Hold-out: {hold['runs']} runs, seed {hold['seed']}</h2><table><tr><th>requirement</th>"
                 f"<th>best</th><th>start</th></tr>{hrows}</table><p>Study objective of the best trial: "
                 f"{_fmt(hold.get('study_objective'))}; hold-out / study: "
                 f"{_fmt(hold.get('holdout_over_study'))}."
                 f' Campaign pages: <a href="holdout/best/summary.html">best</a>, '
                 f'<a href="holdout/start/summary.html">start</a>.</p>')  # fmt: skip
    sense = "maximised" if spec.objective.maximize else "minimised"
    imgs = "".join(f'<figure><img src="{e(v)}" alt="{e(k)}"></figure>' for k, v in figs.items())
    cons = "".join(f"<li>{e(c)}</li>" for c in s["constraints"]) or "<li>none</li>"
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>ahv tune {e(s["study"])}</title>
<style>
body {{ font-family: system-ui, sans-serif; margin: 2em; max-width: 1300px; }}
table {{ border-collapse: collapse; font-size: 0.85em; margin: 0.5em 0 1.5em; }}
td, th {{ border: 1px solid #ccc; padding: 2px 6px; text-align: right; }}
td:first-child, th {{ text-align: left; }}
img {{ max-width: 100%; }}
</style></head><body>
<h1>ahv tune <code>{e(s["study"])}</code></h1>
<p>{e(s["description"])}</p>
<p><b>{verdict}</b>; {s["feasible"]} of {s["trials"]} trials feasible; {s["runs_per_trial"]} runs per trial
(seed {s["seed"]}), sampler {e(s["sampler"])}, batches of {s["batch"]}, {e(s["executor"])},
the trials {_fmt(s["trials_wall_time_s"])} s (over every invocation), this invocation
{s["wall_time_s"]:.1f} s.</p>
<h2>Requirements</h2><p>objective: {e(s["objective"])} ({sense})</p>
<ul>{cons}</ul>
<h2>Parameters</h2><table><tr><th>parameter</th><th>low</th><th>high</th><th>scale</th><th>start</th>
<th>best</th><th>Spearman rho with the objective</th></tr>{prow}</table>
{hrows}
<h2>Figures</h2>{imgs}
<p>Files: <code>best.toml</code>, <code>trials.csv</code>, <code>study.nc</code>
(parameters: {e(", ".join(params))}),
<code>holdout.json</code>; git revision {e(s["git_revision"])}.</p>
</body></html>
"""

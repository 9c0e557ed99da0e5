"""Campaign summary: statistics of every metric, pass rate, worst runs, plots (PNG) and an HTML page.

:func:`summarize` reads a finished ``campaign.nc`` -- and nothing else, so a summary can always be rebuilt
from the results file -- and writes into the same directory:

* ``summary.json`` -- verdict, pass rate, status counts, per-metric statistics (count of finite values,
  mean, standard deviation, min, 5 / 50 / 95 % quantiles, max, number of NaN, failures of the metric's
  criterion, worst run), the worst runs, criteria, provenance (with the plant's ``calibration``: its name,
  ``"none"`` for the first-principles model, and ``calibration_factors``, the factors that differ from the
  default);
* ``plots/envelopes.png`` -- V and alpha over time for all runs: min-max band, mean +- one standard
  deviation, the command, and the worst failed runs;
* ``plots/histograms.png`` -- a histogram of every metric with finite values, criterion limits marked;
* ``plots/scatter.png`` -- each criterion metric (or a default set) against the dispersed fields (the 8
  with the largest Spearman rank correlation with those metrics when there are more), passed and failed
  runs coloured, criterion limits dotted; NaN metrics drawn as crosses on the top edge;
* ``summary.html`` -- a self-contained page with the tables and the three figures, the plant's
  calibration on a line of its own under the title.

The trajectory envelopes are accumulated one run at a time (Welford mean / variance, running min / max), so
the memory used does not grow with the number of runs; only the per-run metrics table (runs x 29 floats)
is held in memory.

"Worst runs" are ordered by: failed before passed, then the number of failed criteria, then the largest
normalised criterion excess (``(x - max) / |max|``, ``(min - x) / |min|``, ``(|x| - abs_max) / abs_max``;
NaN counts as infinitely bad), then the velocity tracking error ``V_iae`` (largest first).
"""

from __future__ import annotations

import html
import json
import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from ahv.errors import ConfigError
from ahv.fileio import atomic_write, save_figure
from ahv.units import DEG

__all__ = ["bare_figure", "set_margins", "summarize"]

_DEFAULT_SCATTER = (
    "V_settling_time_1ms_s",
    "alpha_settling_time_s",
    "final_V_error_m_s",
    "alpha_overshoot_deg",
)
_N_WORST = 10
_MAX_SCATTER_PARAMS = 8


def _s(value: Any) -> str:
    return value.decode() if isinstance(value, bytes) else str(value)


def _read(nc: Path) -> dict[str, Any]:
    import h5py

    from ahv.campaign.store import read_attrs

    attrs = read_attrs(nc)
    with h5py.File(nc, "r") as f:
        identity = json.loads(attrs["campaign_identity_json"])
        data = {
            "attrs": attrs,
            "identity": identity,
            "status": [_s(x) for x in f["status"][:]],
            "message": [_s(x) for x in f["message"][:]],
            "failed": [_s(x) for x in f["failed_criteria"][:]],
            "passed": np.asarray(f["passed"][:], dtype=bool),
            "metric_names": [_s(x) for x in f["metric"][:]],
            "metric_units": [_s(x) for x in f["metric_units"][:]],
            "metrics": np.asarray(f["metrics"][:], dtype=np.float64),
            "params": {p: np.asarray(f[p][:], dtype=np.float64) for p in identity["params"]},
            "channels": [_s(x) for x in f["channel"][:]] if "channel" in f else [],
            "time": np.asarray(f["time"][:]) if "time" in f else np.empty(0),
        }
    return data


def _envelopes(nc: Path, channels: list[str], n: int, worst: list[int]) -> dict[str, dict[str, np.ndarray]]:
    """Streaming min / max / mean / std over runs of V, alpha and their commands; worst runs' traces."""
    import h5py

    wanted = [c for c in ("V", "alpha") if c in channels]
    out: dict[str, dict[str, np.ndarray]] = {}
    if not wanted:
        return out
    with h5py.File(nc, "r") as f:
        traj = f["trajectory"]
        nt = traj.shape[1]
        acc = {c: {"count": np.zeros(nt), "mean": np.zeros(nt), "m2": np.zeros(nt),
                   "min": np.full(nt, np.inf), "max": np.full(nt, -np.inf)} for c in wanted}  # fmt: skip
        traces: dict[str, dict[int, np.ndarray]] = {c: {} for c in wanted}
        command: dict[str, np.ndarray] = {}
        for i in range(n):
            block = np.asarray(traj[i], dtype=np.float64)
            for c in wanted:
                x = block[:, channels.index(c)]
                ok = np.isfinite(x)
                a = acc[c]
                a["count"][ok] += 1
                delta = np.where(ok, x - a["mean"], 0.0)
                a["mean"][ok] += delta[ok] / a["count"][ok]
                a["m2"][ok] += delta[ok] * (x[ok] - a["mean"][ok])
                a["min"][ok] = np.minimum(a["min"][ok], x[ok])
                a["max"][ok] = np.maximum(a["max"][ok], x[ok])
                if i in worst:
                    traces[c][i] = x
                cmd = f"{c}_cmd"
                if (
                    cmd in channels
                    and cmd not in command
                    and np.all(np.isfinite(block[:, channels.index(cmd)]))
                ):
                    command[cmd] = block[:, channels.index(cmd)].copy()
    for c in wanted:
        a = acc[c]
        with np.errstate(invalid="ignore", divide="ignore"):
            std = np.sqrt(np.where(a["count"] > 1, a["m2"] / np.maximum(a["count"] - 1, 1), 0.0))
        empty = a["count"] == 0
        for key in ("mean", "min", "max"):
            a[key][empty] = np.nan
        std[empty] = np.nan
        out[c] = {"mean": a["mean"], "std": std, "min": a["min"], "max": a["max"], "count": a["count"],
                  "traces": traces[c], "command": command.get(f"{c}_cmd")}  # fmt: skip
    return out


def _stats(x: np.ndarray) -> dict[str, float | int]:
    finite = x[np.isfinite(x)]
    if finite.size == 0:
        nan = math.nan
        return {"n": 0, "n_nan": int(np.isnan(x).sum()), "mean": nan, "std": nan, "min": nan, "p5": nan,
                "median": nan, "p95": nan, "max": nan}  # fmt: skip
    q = np.quantile(finite, [0.05, 0.5, 0.95])
    return {
        "n": int(finite.size),
        "n_nan": int(np.isnan(x).sum()),
        "mean": float(np.mean(finite)),
        "std": float(np.std(finite, ddof=1)) if finite.size > 1 else 0.0,
        "min": float(np.min(finite)),
        "p5": float(q[0]),
        "median": float(q[1]),
        "p95": float(q[2]),
        "max": float(np.max(finite)),
    }


def _jsonable(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        v = float(value)
        return v if math.isfinite(v) else None
    if isinstance(value, np.ndarray):
        return _jsonable(value.tolist())
    return value


def summarize(out: str | os.PathLike[str], plots: bool = True) -> dict[str, Any]:
    """Summarise a finished campaign directory (see the module docstring).

    Parameters
    ----------
    out : path-like
        The campaign's output directory (holding ``campaign.nc``).
    plots : bool
        Write the PNG figures (and reference them from the HTML page).

    Returns
    -------
    dict
        The content of ``summary.json``.

    Raises
    ------
    ConfigError
        No ``campaign.nc`` in ``out``.
    """
    out = Path(out)
    nc = out / "campaign.nc"
    if not nc.is_file():
        raise ConfigError(f"summarize: no campaign.nc in {out}")
    d = _read(nc)
    attrs, n = d["attrs"], len(d["status"])
    campaign = _campaign(attrs["campaign_toml"])
    criteria = campaign.criteria if campaign is not None else None
    names, M = d["metric_names"], d["metrics"]
    n_passed = int(d["passed"].sum())
    pass_rate = n_passed / n if n else 0.0
    min_rate = float(attrs.get("min_pass_rate", 1.0))
    status_counts: dict[str, int] = {}
    for s in d["status"]:
        status_counts[s] = status_counts.get(s, 0) + 1

    bounds = dict(criteria.metrics) if criteria is not None else {}
    excess = np.full(n, -np.inf)
    n_failed_criteria = np.array([len([r for r in f.split("; ") if r]) for f in d["failed"]])
    for name, bound in bounds.items():
        col = M[:, names.index(name)]
        excess = np.maximum(excess, np.array([bound.excess(float(x)) for x in col]))
    iae = M[:, names.index("V_iae")] if "V_iae" in names else np.zeros(n)
    iae = np.where(np.isfinite(iae), iae, np.inf)
    order = sorted(
        range(n), key=lambda i: (bool(d["passed"][i]), -n_failed_criteria[i], -excess[i], -iae[i], i)
    )
    worst = order[: min(_N_WORST, n)]

    stats = {}
    for j, name in enumerate(names):
        col = M[:, j]
        entry: dict[str, Any] = {"unit": d["metric_units"][j]} | _stats(col)
        b = bounds.get(name)
        if b is not None:
            checks = [b.check(float(x)) for x in col]
            entry["criterion"] = b.model_dump(exclude_defaults=True)
            entry["n_fail"] = int(sum(1 for c in checks if c))
            ex = np.array([b.excess(float(x)) for x in col])
            entry["worst_run"] = int(np.argmax(ex)) if n else None
        stats[name] = entry

    worst_rows = []
    for i in worst:
        worst_rows.append({
            "run": i, "status": d["status"][i], "passed": bool(d["passed"][i]), "failed": d["failed"][i],
            "message": d["message"][i],
            "values": {p: float(v[i]) for p, v in d["params"].items()},
            "metrics": {k: float(M[i, names.index(k)]) for k in (bounds or {}) if k in names},
        })  # fmt: skip

    files: dict[str, str] = {
        "netcdf": "campaign.nc",
        "metrics_csv": "metrics.csv",
        "timing_csv": "timing.csv",
    }
    if plots:
        env = _envelopes(nc, d["channels"], n, [i for i in worst if not d["passed"][i]][:3])
        files |= _plots(out, d, env, bounds, stats)
    summary = {
        "campaign": attrs.get("campaign_name"),
        "description": attrs.get("campaign_description", ""),
        "runs": n,
        "passed": n_passed,
        "failed": n - n_passed,
        "pass_rate": pass_rate,
        "min_pass_rate": min_rate,
        "campaign_passed": pass_rate >= min_rate,
        "status_counts": status_counts,
        "criteria": criteria.model_dump(mode="json", exclude_defaults=True)
        | {
            "statuses": list(criteria.statuses),
            "min_pass_rate": criteria.min_pass_rate,
        }
        if criteria is not None
        else {},
        "metrics": stats,
        "worst_runs": worst_rows,
        "dispersions": list(d["params"]),
        "provenance": {
            k: attrs.get(k)
            for k in (
                "ahv_version",
                "git_revision",
                "created_utc",
                "executor",
                "seed",
                "sampling",
                "seeding",
                "wall_time_s",
                "save_rate_hz",
            )
        },  # fmt: skip
        "files": files | {"summary_json": "summary.json", "html": "summary.html"},
    }
    summary["provenance"] |= _calibration(attrs)
    summary = _jsonable(summary)
    _write_text(out / "summary.json", json.dumps(summary, indent=1, allow_nan=False))
    _write_text(out / "summary.html", _html(summary, attrs))
    return summary


def _calibration(attrs: dict) -> dict[str, Any]:
    """``calibration`` and ``calibration_factors`` of the plant, from the attributes of ``campaign.nc``
    (a file written before they were recorded: the base scenario's ``calibration`` field, factors None)."""
    if "calibration" in attrs:
        return {
            "calibration": str(attrs["calibration"]),
            "calibration_factors": json.loads(str(attrs.get("calibration_factors_json", "null"))),
        }
    import tomllib

    try:
        name = tomllib.loads(str(attrs.get("base_scenario_toml", ""))).get("calibration", "none")
    except tomllib.TOMLDecodeError:
        name = "unknown"
    return {"calibration": str(name), "calibration_factors": {} if name == "none" else None}


def _calibration_line(prov: dict) -> str:
    """The HTML line naming the plant's calibration (or that it is the first-principles model)."""
    name, factors = str(prov.get("calibration", "unknown")), prov.get("calibration_factors")
    if name == "none":
        return '<p class="calibration">plant: first principles (calibration: none)</p>'
    if name == "unknown":
        return '<p class="calibration">plant calibration: unknown (not recorded in campaign.nc)</p>'
    return (
        f'<p class="calibration calibrated">calibrated plant: {html.escape(name)} &mdash; not the '
        f"first-principles model (factors: {_factors_text(factors)})</p>"
    )


def _factors_text(factors: dict[str, Any] | None) -> str:
    """``aero_load = 0.7847, ...`` (HTML-escaped); ``unknown`` for None, ``none changed`` for ``{}``."""
    if factors is None:
        return "unknown"
    if not factors:
        return "none changed"
    parts = [f"{k} = {v:.4g}" if isinstance(v, float) else f"{k} = {v}" for k, v in factors.items()]
    return html.escape(", ".join(parts))


def _campaign(text: str) -> Any:
    """The campaign recorded in a results file (criteria only: its base scenario is not re-loaded)."""
    import tomllib

    from ahv.campaign.config import Campaign

    try:
        return Campaign.model_validate(tomllib.loads(text))
    except Exception:  # noqa: BLE001 - an old or hand-edited file: summarise without criteria
        return None


def _write_text(path: Path, text: str) -> None:
    atomic_write(path, lambda tmp: Path(tmp).write_text(text, encoding="utf-8"))


def _ranks(x: np.ndarray) -> np.ndarray:
    x = np.where(np.isfinite(x), x, np.inf)  # NaN (undefined, e.g. unsettled) ranks as the largest
    return np.argsort(np.argsort(x, kind="stable"), kind="stable").astype(float)


def _ranked_params(d: dict, metrics: list[str]) -> list[str]:
    """Dispersed fields ordered by their largest |Spearman rank correlation| with the shown metrics."""
    names, M = d["metric_names"], d["metrics"]
    score = {}
    for p, x in d["params"].items():
        rx = _ranks(x)
        best = 0.0
        for m in metrics:
            ry = _ranks(M[:, names.index(m)])
            if np.std(rx) > 0 and np.std(ry) > 0:
                best = max(best, abs(float(np.corrcoef(rx, ry)[0, 1])))
        score[p] = best
    return sorted(score, key=lambda p: -score[p])


# --- plots --------------------------------------------------------------------------------------------------
def bare_figure(w: float, h: float):
    """A bare Agg figure (no pyplot state); fixed margins: constrained layout costs seconds on big grids."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(w, h))
    FigureCanvasAgg(fig)
    return fig


def set_margins(fig, w: float, h: float, left: float = 0.8, bottom: float = 0.6, top: float = 0.6) -> None:
    """Margins in inches, converted to figure fractions (subplots_adjust)."""
    fig.subplots_adjust(left=left / w, right=1 - 0.2 / w, bottom=bottom / h, top=1 - top / h, hspace=0.55,
                        wspace=0.35)  # fmt: skip


def _plots(out: Path, d: dict, env: dict, bounds: dict, stats: dict) -> dict[str, str]:
    files = {}
    t = d["time"]
    title = f"campaign {d['attrs'].get('campaign_name')}: {int(d['passed'].sum())}/{len(d['status'])} passed"
    cal = _calibration(d["attrs"])["calibration"]
    if cal != "none":  # a figure may travel without the page: name the calibrated plant on it too
        title += f", calibration {cal}"
    if env:
        fig = bare_figure(8.0, 3.0 * len(env))
        set_margins(fig, 8.0, 3.0 * len(env))
        axes = fig.subplots(len(env), 1, squeeze=False)[:, 0]
        for ax, (c, e) in zip(axes, env.items(), strict=True):
            scale, label = (1.0 / DEG, "alpha [deg]") if c == "alpha" else (1.0, "V [m/s]")
            ax.fill_between(
                t, e["min"] * scale, e["max"] * scale, color="C0", alpha=0.2, lw=0, label="min-max"
            )
            ax.fill_between(t, (e["mean"] - e["std"]) * scale, (e["mean"] + e["std"]) * scale, color="C0",
                            alpha=0.4, lw=0, label="mean +- 1 std")  # fmt: skip
            ax.plot(t, e["mean"] * scale, color="C0", lw=1.2, label="mean")
            if e["command"] is not None:
                ax.plot(t, e["command"] * scale, "k--", lw=1.0, label="command (run 0)")
            for k, (i, x) in enumerate(sorted(e["traces"].items())):
                ax.plot(
                    t, x * scale, color="C3", lw=0.8, alpha=0.8, label="worst failed runs" if k == 0 else None
                )
                last = np.flatnonzero(np.isfinite(x))
                if last.size:
                    ax.annotate(f"run {i}", (t[last[-1]], x[last[-1]] * scale), fontsize=7, color="C3")
            ax.set_ylabel(label)
            ax.grid(alpha=0.3)
            ax.legend(fontsize=7, loc="best")
        axes[-1].set_xlabel("t [s]")
        fig.suptitle(title + " -- trajectory envelopes")
        save_figure(fig, out / "plots" / "envelopes.png")
        files["envelopes_png"] = "plots/envelopes.png"

    names, M = d["metric_names"], d["metrics"]
    shown = [j for j, name in enumerate(names) if stats[name]["n"] > 0]
    if shown:
        ncols = 4
        nrows = math.ceil(len(shown) / ncols)
        fig = bare_figure(12.0, 2.3 * nrows)
        set_margins(fig, 12.0, 2.3 * nrows, left=0.5, bottom=0.4)
        axes = fig.subplots(nrows, ncols, squeeze=False).ravel()
        for ax, j in zip(axes, shown, strict=False):
            name = names[j]
            col = M[:, j]
            finite = col[np.isfinite(col)]
            ax.hist(finite, bins=min(30, max(5, int(np.sqrt(finite.size)) + 1)), color="C0", alpha=0.8)
            b = bounds.get(name)
            if b is not None:
                for lim in (b.min, b.max):
                    if lim is not None:
                        ax.axvline(lim, color="C3", lw=1.2)
                if b.abs_max is not None:
                    for lim in (-b.abs_max, b.abs_max):
                        ax.axvline(lim, color="C3", lw=1.2)
            nan = int(np.isnan(col).sum())
            ax.set_title(f"{name} [{d['metric_units'][j]}]" + (f"  (NaN: {nan})" if nan else ""), fontsize=8)
            ax.tick_params(labelsize=7)
        for ax in axes[len(shown) :]:
            ax.set_visible(False)
        fig.suptitle(title + " -- metric histograms (red: criterion limits)")
        save_figure(fig, out / "plots" / "histograms.png")
        files["histograms_png"] = "plots/histograms.png"

    metrics = [m for m in (list(bounds) or list(_DEFAULT_SCATTER)) if m in names]
    params = _ranked_params(d, metrics)[:_MAX_SCATTER_PARAMS]
    if params and metrics:
        w, h = 2.6 * len(params) + 1.0, 2.3 * len(metrics) + 0.6
        fig = bare_figure(w, h)
        set_margins(fig, w, h, left=1.0, bottom=0.7)
        axes = fig.subplots(len(metrics), len(params), squeeze=False)
        passed = d["passed"]
        for r, m in enumerate(metrics):
            y = M[:, names.index(m)]
            finite = y[np.isfinite(y)]
            top = (float(np.max(finite)) + 0.05 * (float(np.ptp(finite)) or abs(float(np.max(finite))) or 1.0)
                   if finite.size else 1.0)  # fmt: skip
            for c, p in enumerate(params):
                ax = axes[r, c]
                x = d["params"][p]
                for mask, color, lab in ((passed, "C2", "passed"), (~passed, "C3", "failed")):
                    ok = mask & np.isfinite(y)
                    ax.scatter(
                        x[ok], y[ok], s=10, color=color, alpha=0.7, label=lab if (r, c) == (0, 0) else None
                    )
                    bad = mask & ~np.isfinite(y)
                    if np.any(bad):
                        lab = "NaN (top edge)" if (r, c) == (0, 0) and color == "C3" else None
                        ax.scatter(
                            x[bad], np.full(int(bad.sum()), top), marker="x", s=18, color=color, label=lab
                        )
                b = bounds.get(m)
                if b is not None:
                    for lim in (b.min, b.max, b.abs_max, -b.abs_max if b.abs_max is not None else None):
                        if lim is not None:
                            ax.axhline(lim, color="C3", lw=0.8, ls=":")
                if r == len(metrics) - 1:
                    ax.set_xlabel(p, fontsize=8)
                if c == 0:
                    ax.set_ylabel(m, fontsize=8)
                ax.tick_params(labelsize=7)
                ax.grid(alpha=0.3)
        axes[0, 0].legend(fontsize=7)
        fig.suptitle(title + " -- metrics vs dispersed fields (dotted: criterion limits)")
        save_figure(fig, out / "plots" / "scatter.png")
        files["scatter_png"] = "plots/scatter.png"
    return files


# --- HTML ---------------------------------------------------------------------------------------------------
def _num(x: Any, fmt: str = "{:.4g}") -> str:
    if x is None:
        return "n/a"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, (int, float)):
        return fmt.format(x)
    return html.escape(str(x))


def _html(s: dict, attrs: dict) -> str:
    e = html.escape
    verdict = "PASSED" if s["campaign_passed"] else "FAILED"
    color = "#1a7f37" if s["campaign_passed"] else "#b42318"
    crit = s["criteria"]
    crit_items = [f"<li>status in {e(', '.join(crit.get('statuses', [])))}</li>"]
    for name, b in crit.get("metrics", {}).items():
        parts = [f"{k} {v}" for k, v in b.items()]
        crit_items.append(f"<li><code>{e(name)}</code>: {e(', '.join(parts))}</li>")
    crit_items.append(
        f"<li>campaign passes when the pass rate is at least {crit.get('min_pass_rate', 1.0):g}</li>"
    )
    rows = []
    for name, st in s["metrics"].items():
        c = st.get("criterion")
        ctext = ", ".join(f"{k} {v}" for k, v in c.items()) if c else ""
        cells = [f"<code>{e(name)}</code>", e(st["unit"]), str(st["n"]), str(st["n_nan"])]
        cells += [_num(st[k]) for k in ("mean", "std", "min", "p5", "median", "p95", "max")]
        cells += [e(ctext), _num(st.get("n_fail", "")), _num(st.get("worst_run", ""))]
        rows.append("<tr>" + "".join(f"<td>{c}</td>" for c in cells) + "</tr>")
    params = s["dispersions"]
    worst = []
    for w in s["worst_runs"]:
        worst.append(
            f"<tr><td>{w['run']}</td><td>{e(w['status'])}</td><td>{'yes' if w['passed'] else 'no'}</td>"
            + "".join(f"<td>{_num(w['values'].get(p))}</td>" for p in params)
            + f"<td>{e(w['failed'])}</td><td>{e(w['message'])}</td></tr>"
        )
    imgs = "".join(
        f'<figure><img src="{e(s["files"][k])}" alt="{e(k)}"><figcaption>{e(cap)}</figcaption></figure>'
        for k, cap in (("envelopes_png", "Trajectory envelopes of V and alpha"),
                       ("histograms_png", "Metric histograms"),
                       ("scatter_png", "Metrics against the dispersed fields"))
        if k in s["files"]
    )  # fmt: skip
    status = ", ".join(f"{e(k)}: {v}" for k, v in sorted(s["status_counts"].items()))
    prov = "".join(
        f"<tr><th>{e(k)}</th><td>{_factors_text(v) if k == 'calibration_factors' else _num(v)}</td></tr>"
        for k, v in s["provenance"].items()
        if v is not None or k == "calibration_factors"
    )
    columns = ("metric", "unit", "n", "NaN", "mean", "std", "min", "5 %", "median", "95 %", "max",
               "criterion", "fails", "worst run")  # fmt: skip
    head = "".join(f"<th>{e(h)}</th>" for h in columns)
    whead = "".join(
        f"<th>{e(h)}</th>" for h in ("run", "status", "passed", *params, "failed criteria", "message")
    )
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>ahv campaign {e(str(s["campaign"]))}</title>
<style>
body {{ font-family: system-ui, sans-serif; margin: 2em; max-width: 1300px; }}
table {{ border-collapse: collapse; font-size: 0.85em; margin: 0.5em 0 1.5em; }}
td, th {{ border: 1px solid #ccc; padding: 2px 6px; text-align: right; }}
td:first-child, th {{ text-align: left; }}
.verdict {{ font-size: 1.4em; font-weight: bold; color: {color}; }}
.calibrated {{ font-weight: bold; color: #b54708; }}
img {{ max-width: 100%; }} figure {{ margin: 1em 0; }} figcaption {{ font-size: 0.9em; color: #555; }}
</style></head><body>
<h1>ahv campaign <code>{e(str(s["campaign"]))}</code></h1>
<p>{e(str(s["description"]))}</p>
{_calibration_line(s["provenance"])}
<p class="verdict">{verdict}: {s["passed"]} of {s["runs"]} runs passed (pass rate {s["pass_rate"]:.3f},
required {s["min_pass_rate"]:g})</p>
<p>Run status: {status}</p>
<h2>Criteria</h2><ul>{"".join(crit_items)}</ul>
<h2>Metrics</h2><table><tr>{head}</tr>{"".join(rows)}</table>
<h2>Worst runs</h2><table><tr>{whead}</tr>{"".join(worst)}</table>
<h2>Figures</h2>{imgs}
<h2>Provenance</h2><table>{prov}</table>
<p>Results: <code>campaign.nc</code> (run x time x channel), <code>metrics.csv</code>,
<code>timing.csv</code>.</p>
</body></html>
"""

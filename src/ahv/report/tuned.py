"""The report's "Tuned" part of "Beyond the paper": the paper's gains, ``ptsmc-robust`` and ``ptsmc_plus``
side by side on ``fig4-corners``, a hold-out of ``fig4-mc``'s dispersions and fig3 (docs/tuning.md).

Each controller flies the same plants: the paper's gains and ``ptsmc-robust`` (the shipped tuned gains,
:func:`ahv.sim.scenario.load_controller`) the campaigns ``fig4-corners`` and ``fig4-mc`` on fig4, judged
by those campaigns' criteria; ``ptsmc_plus`` their counterparts ``fig4-corners-plus`` and ``fig4-mc-plus``
(the same corners and dispersions on fig4-plus: 150-s runs, the altitude held, judged by their own
criteria; docs/campaigns.md). The hold-out is the first ``runs`` runs of the ``ptsmc-robust`` study's
hold-out (its seed, ``src/ahv/data/tune/ptsmc-robust.toml``): runs the study never flew.
``SeedSequence(seed).spawn(n)`` gives the same first children for any ``n``, so ``runs = 1000`` is the
study's hold-out exactly (the numbers of docs/tuning.md) and a smaller ``runs`` its first part.

Choice of the hold-out's default size (:data:`HOLDOUT_RUNS` = 50): the report is the README's main job,
and 50 runs per controller (with the corners, 174 runs of 100-150 s, about 20 s on 2 cores) give a
pass rate to about +-0.07 (one standard error): enough to rank 0.44, 0.65 and 0.95;
``ahv reproduce --tuned-runs 1000`` gives the study's whole hold-out (docs/tuning.md's numbers).
"""

from __future__ import annotations

import math
import shutil
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

__all__ = [
    "CONTROLLERS",
    "HOLDOUT_RUNS",
    "MARGIN_EDGES",
    "Background",
    "campaign_dirs",
    "fly_campaigns",
    "plot_margin_bins",
    "tuned_comparison",
]

CONTROLLERS = {
    "paper": "paper's gains (Tables 3-4)",
    "robust": "ptsmc-robust (tuned gains)",
    "plus": "ptsmc_plus",
}
"""Column key -> label, in the report's order."""
HOLDOUT_RUNS = 50
"""Default number of hold-out runs per controller (module docstring)."""
MARGIN_EDGES = (-0.4, -0.2, -0.1, 0.0, 0.1, 0.2, 0.4)
"""Bins of the thrust margin (thrust factor - drag factor) of the hold-out's pass rates: the Eq. (59) box
gives [-0.4, 0.4]; docs/tuning.md's table ("What limits the paper's structure") uses the same bins."""
_CAMPAIGNS = {
    "paper": ("fig4-corners", "fig4-mc"),
    "robust": ("fig4-corners", "fig4-mc"),
    "plus": ("fig4-corners-plus", "fig4-mc-plus"),
}
_FIG3 = {"paper": "fig3", "robust": "fig3", "plus": "fig3-plus"}
_FIG3_METRICS = (
    ("V_settling_time_1ms_s", "{:.2f}"),
    ("V_overshoot_percent", "{:.3f}"),
    ("alpha_settling_time_s", "{:.2f}"),
    ("alpha_overshoot_deg", "{:.3f}"),
    ("phi_cmd_excess_max", "{:.4f}"),
    ("h_error_max_m", "{:.1f}"),
)
_ALPHA_METRICS = ("alpha_settling_time_s", "alpha_overshoot_deg")  # fig3-plus has no alpha command


def _num(x: Any) -> float | None:
    x = float(x)
    return x if math.isfinite(x) else None


def _shared_pool():
    """A process pool that stays open across the six campaigns (:func:`ahv.campaign.runner.run_campaign`
    closes its executor; starting a pool, whose workers import ahv and map the table, costs seconds):
    ``close()`` keeps it, ``shutdown()`` ends it."""
    from ahv.campaign.executors import ProcessPoolExecutor

    class Shared(ProcessPoolExecutor):
        def close(self) -> None:
            pass

        def shutdown(self) -> None:
            super().close()

    return Shared()


def _campaign(key: str, which: int, robust: dict[str, Any], force_source: str | None):
    from ahv.campaign.config import load_campaign

    camp = load_campaign(_CAMPAIGNS[key][which])
    changes: dict[str, Any] = {}
    if key == "robust":
        changes |= {"controller": robust, "name": f"{camp.name}-ptsmc-robust"}
    if force_source is not None:
        changes["overrides"] = {**camp.overrides, "force_source": force_source}
    return camp.replace(**changes) if changes else camp


def _read(where: Path) -> dict[str, Any]:
    from ahv.campaign.store import open_results

    with open_results(where) as ds:
        names = [str(m) for m in ds["metric"].values]
        return {
            "thrust": np.asarray(ds["perturbation.thrust"].values, dtype=np.float64),
            "drag": np.asarray(ds["perturbation.drag"].values, dtype=np.float64),
            "moment": np.asarray(ds["perturbation.moment"].values, dtype=np.float64),
            "passed": np.asarray(ds["passed"].values, dtype=bool),
            "status": [str(s) for s in ds["status"].values],
            "failed": [str(s) for s in ds["failed_criteria"].values],
            "V_settle": np.asarray(ds["metrics"].values, dtype=np.float64)[
                :, names.index("V_settling_time_1ms_s")
            ],
        }


def _quantile(x: np.ndarray, q: float) -> float | None:
    fin = x[np.isfinite(x)]
    return float(np.quantile(fin, q)) if fin.size else None


def margin_bins(thrust: np.ndarray, drag: np.ndarray, passed: dict[str, np.ndarray]) -> list[dict[str, Any]]:
    """The pass rate of each controller per bin of the thrust margin ``thrust - drag`` (:data:`MARGIN_EDGES`;
    the last bin closed). ``passed`` maps a column key to the runs' verdicts (the same runs for every key)."""
    m = np.asarray(thrust) - np.asarray(drag)
    rows = []
    edges = MARGIN_EDGES
    for i, (lo, hi) in enumerate(zip(edges[:-1], edges[1:], strict=True)):
        last = i == len(edges) - 2
        sel = (m >= lo) & ((m <= hi) if last else (m < hi))
        n = int(sel.sum())
        row: dict[str, Any] = {"margin": f"[{lo:+.1f}, {hi:+.1f}{']' if last else ')'}", "runs": n}
        for key, p in passed.items():
            row[key] = float(np.asarray(p)[sel].mean()) if n else None
        row["formats"] = {key: "{:.2f}" for key in passed}
        rows.append(row)
    return rows


def plot_margin_bins(rows: list[dict[str, Any]], labels: dict[str, str], path: Path, title: str) -> Path:
    """Grouped bars: the pass rate of each controller per thrust-margin bin, the runs per bin on top."""
    from ahv.campaign.summary import bare_figure, set_margins
    from ahv.fileio import save_figure

    w, h = 8.0, 4.0
    fig = bare_figure(w, h)
    set_margins(fig, w, h, left=0.8, bottom=0.9, top=0.6)
    ax = fig.add_subplot(1, 1, 1)
    x = np.arange(len(rows))
    width = 0.8 / max(len(labels), 1)
    for j, (key, label) in enumerate(labels.items()):
        y = [np.nan if r[key] is None else r[key] for r in rows]
        ax.bar(x + (j - (len(labels) - 1) / 2) * width, y, width, label=label)
    for i, r in enumerate(rows):
        ax.text(x[i], 1.03, f"{r['runs']} runs", ha="center", fontsize=8)
    ax.set_xticks(x, [r["margin"] for r in rows])
    ax.set_ylim(0.0, 1.12)
    ax.set_xlabel("thrust margin: thrust factor - drag factor (Eq. 59)")
    ax.set_ylabel("pass rate (each campaign's criteria)")
    ax.set_title(title, fontsize=10)
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(0.0, -0.16), ncol=len(labels), frameon=False)
    ax.grid(True, axis="y", alpha=0.3)
    return save_figure(fig, path)


def campaign_dirs(out: Path, runs: int) -> dict[tuple[str, str], Path]:
    """(controller key, ``"corners"`` or ``"holdout"``) -> the campaign's directory under
    ``out/campaigns/tuned`` (no hold-out when ``runs`` is 0)."""
    parts = ("corners", "holdout") if runs > 0 else ("corners",)
    return {
        (k, part): out / "campaigns" / "tuned" / f"{k}-{_CAMPAIGNS[k][which]}"
        for which, part in enumerate(parts)
        for k in CONTROLLERS
    }


def fly_campaigns(
    out: Path, runs: int, force_source: str | None, checkpoint: Callable[[], None] = lambda: None
) -> None:
    """Fly the comparison's campaigns (:func:`campaign_dirs`: the corners, then ``runs`` hold-out runs, per
    controller) on one process pool, each into its directory (replaced)."""
    from ahv.campaign.runner import run_campaign
    from ahv.sim.scenario import load_controller
    from ahv.tune.spec import load_spec

    robust = load_controller("ptsmc-robust")
    seed = load_spec("ptsmc-robust").holdout.seed
    pool = _shared_pool()
    try:
        for (k, part), where in campaign_dirs(out, runs).items():
            which = 0 if part == "corners" else 1
            camp = _campaign(k, which, robust, force_source)
            shutil.rmtree(where, ignore_errors=True)  # a report re-run into its directory starts afresh
            n, s = (None, None) if part == "corners" else (runs, seed)
            run_campaign(camp, where, runs=n, seed=s, executor=pool, plots=False)
            checkpoint()
    finally:
        pool.shutdown()


class Background:
    """:func:`fly_campaigns` in a child process (:class:`ahv.report.background.Child`), so that its runs use
    the core the report's other parts leave idle; its output goes to ``campaigns/tuned/log.txt``.

    Why: the campaigns are the report's largest part (174 runs by default; ~20-30 s on 2 cores warm) and
    need nothing from the others but the force table (their workers map it); the report waits for them
    where the comparison is written.
    """

    def __init__(self, out: Path, runs: int, force_source: str | None) -> None:
        from ahv.report.background import Child

        code = (
            "import sys; from pathlib import Path; from ahv.report.tuned import fly_campaigns; "
            "fly_campaigns(Path(sys.argv[1]), int(sys.argv[2]), sys.argv[3] or None)"
        )
        self.child = Child(
            code, [str(out), str(runs), force_source or ""], out / "campaigns" / "tuned" / "log.txt"
        )
        self.log_path = self.child.log_path

    def wait(self, checkpoint: Callable[[], None] = lambda: None) -> None:
        """Wait for the child; raises ``RuntimeError`` with the last line of its log if it failed."""
        if self.child.wait(checkpoint) != 0:
            raise RuntimeError(
                f"the tuned comparison's campaigns failed ({self.log_path}): {self.child.last_line()}"
            )

    def close(self) -> None:
        """Stop the child if it still runs (the report was interrupted or failed before waiting)."""
        self.child.close()


def tuned_comparison(
    out: Path,
    *,
    runs: int,
    quick: bool,
    scenario: Callable[[str], Any],
    simulate_run: Callable[[Any], Any],
    force_source: str | None = None,
    fig3_paper: Any = None,
    fig3_plus: Any = None,
    checkpoint: Callable[[], None] = lambda: None,
    background: Background | None = None,
) -> tuple[dict[str, Any], dict[str, Any], dict[tuple[str, str], Path]]:
    """Run the comparison; return the summary section, the fig3 runs by column key and the campaign dirs
    (:func:`campaign_dirs`).

    Parameters
    ----------
    out : Path
        The report's directory; the campaigns go to ``out/campaigns/tuned/<key>-<campaign>/`` (replaced).
    runs : int
        Hold-out runs per controller (0: no hold-out).
    quick : bool
        ``--quick``: only fig3 (at the report's quick settings); the campaigns' 100-s runs are not run.
    scenario : callable
        The report's scenario by name (its quick and force-source changes applied).
    simulate_run : callable
        Runs a scenario with the report's force model and table.
    force_source : str, optional
        The report's force source for the campaigns (None: each campaign's scenario's own).
    fig3_paper, fig3_plus : SimResult, optional
        fig3 and fig3-plus's ptsmc_plus run if the report already has them (not re-run).
    checkpoint : callable
        The report's safe point for Ctrl-C.
    background : Background, optional
        The campaigns already flying in a child process (:class:`Background`, the same arguments); None:
        they are flown here.
    """
    from ahv.sim.metrics import METRIC_UNITS, compute_metrics
    from ahv.sim.scenario import load_controller
    from ahv.tune.spec import load_spec

    robust = load_controller("ptsmc-robust")
    seed = load_spec("ptsmc-robust").holdout.seed
    keys = list(CONTROLLERS)
    section: dict[str, Any] = {
        "labels": dict(CONTROLLERS),
        "campaigns": {k: {"corners": _CAMPAIGNS[k][0], "holdout": _CAMPAIGNS[k][1]} for k in keys},
        "holdout_runs": 0 if quick else int(runs),
        "holdout_seed": int(seed),
        "fig3_scenarios": dict(_FIG3),
    }
    # fig3
    fig3 = {}
    for k in keys:
        given = fig3_paper if k == "paper" else fig3_plus if k == "plus" else None
        s = scenario(_FIG3[k])
        fig3[k] = (
            given if given is not None else simulate_run(s.with_controller(robust) if k == "robust" else s)
        )
        checkpoint()
    m3 = {k: compute_metrics(r) for k, r in fig3.items()}
    section["fig3_statuses"] = {k: r.status for k, r in fig3.items()}
    section["fig3_rows"] = [
        {
            "metric": name,
            "unit": METRIC_UNITS[name],
            **{k: None if (k == "plus" and name in _ALPHA_METRICS) else _num(m3[k][name]) for k in keys},
            "formats": {k: fmt for k in keys},
        }
        for name, fmt in _FIG3_METRICS
    ]
    if quick:
        section |= {"corner_rows": None, "holdout_rows": None, "margin_rows": None}
        return section, fig3, {}
    # the corners and the hold-out, one campaign each per controller
    if background is not None:
        background.wait(checkpoint)
    else:
        fly_campaigns(out, runs, force_source, checkpoint)
    dirs = campaign_dirs(out, runs)
    data = {key: _read(where) for key, where in dirs.items()}
    for (k, part), d in data.items():  # the same plants for every controller (same dispersions, same seed)
        ref = data[("paper", part)]
        if not all(np.array_equal(d[f], ref[f]) for f in ("thrust", "drag", "moment")):
            raise RuntimeError(f"tuned comparison: {k}'s {part} campaign flew other plants than the paper's")
    c0 = data[("paper", "corners")]
    section["corner_rows"] = [
        {
            "corner": f"thrust x{c0['thrust'][i]:g}, drag x{c0['drag'][i]:g}, moment x{c0['moment'][i]:g}",
            **{
                k: "pass"
                if data[(k, "corners")]["passed"][i]
                else f"fail: {data[(k, 'corners')]['failed'][i]}"
                for k in keys
            },
        }
        for i in range(len(c0["passed"]))
    ]
    section["corners_passed"] = {k: int(data[(k, "corners")]["passed"].sum()) for k in keys}
    section["corners_total"] = len(c0["passed"])
    if runs > 0:
        h = {k: data[(k, "holdout")] for k in keys}
        rows = [
            ("pass rate (each campaign's criteria)", "-", "{:.3f}",
             {k: float(h[k]["passed"].mean()) for k in keys}),
            ("runs ok (no divergence, no envelope exit)", "-", None,
             {k: sum(st == "ok" for st in h[k]["status"]) for k in keys}),
            ("runs whose V never settles within +-1 m/s", "-", None,
             {k: int(np.isnan(h[k]["V_settle"]).sum()) for k in keys}),
            ("V settling time, median of the settled runs", "s", "{:.1f}",
             {k: _quantile(h[k]["V_settle"], 0.5) for k in keys}),
            ("V settling time, 95th percentile of the settled runs", "s", "{:.1f}",
             {k: _quantile(h[k]["V_settle"], 0.95) for k in keys}),
        ]  # fmt: skip
        section["holdout_rows"] = [
            {"metric": name, "unit": unit, **vals, **({"formats": {k: fmt for k in keys}} if fmt else {})}
            for name, unit, fmt, vals in rows
        ]
        section["margin_rows"] = margin_bins(
            h["paper"]["thrust"], h["paper"]["drag"], {k: h[k]["passed"] for k in keys}
        )
    else:
        section |= {"holdout_rows": None, "margin_rows": None}
    return section, fig3, dirs

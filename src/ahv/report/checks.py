"""The paper's Section 5 statements about Figs. 2-4, as checks on simulated runs.

Each check is a *row* (a dict) with ``id``, ``check`` (what is measured), ``paper`` (what the paper says),
``ours`` (our number, or a status string), ``criterion`` (how it is judged), ``mark`` (``"pass"``,
``"miss"`` or ``"info"``), ``note`` and the ``formats`` of its numbers (:mod:`ahv.report.formatting`).

Criteria (the paper gives statements, not numbers; the numbers are those of the simulation issue's tests):

* fig3 -- V within +-1 m/s of its command by 60 s and staying there (paper: "in 40-50 seconds"); Phi
  reaches its 0.55 limit within the first 10 s ("at the beginning of the simulation"); alpha overshoots
  (> 0) with its peak in the first 10 s, then stays within +-0.05 deg of its command from 20 s at the latest;
  actuator positions and rates inside paper Table 5; no growing flexible oscillation: the RMS of eta minus
  its 2-s moving average over the last 28 % of the run is at most that over the first 28 %.
* fig4 -- "still tracks": V within +-1 m/s by 80 s, alpha within +-0.05 deg by 20 s, the limits and the
  oscillation test as fig3; and "the convergence time becomes a little bit longer": its V settling time
  exceeds fig3's.
* fig2 -- "a larger learning gain ... causes an obvious overshoot": the UE run with the large gain
  overshoots more than twice as much as the parameter-adaptive run; "a smaller learning gain causes a
  longer convergence time": the UE run with the small gain reaches +-0.01 deg of its command for good more
  than twice as late; and "the system has a smaller overshoot and a faster convergence rate compared with
  the uncertainty estimation method when using the parameter adaptive method": the PA run's overshoot and
  time to +-0.01 deg are below those of the better UE run (a UE run that stops early counts with what it
  has for the overshoot, and is left out of the convergence comparison).

"Staying" can only be seen to the end of the run: a settling time is the last exit from the band, and a
run that ends outside the band has none (shown "n/a", a miss).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ahv.dynamics.actuators import ActuatorParams
from ahv.sim.metrics import compute_metrics
from ahv.sim.results import SimResult
from ahv.units import DEG

__all__ = [
    "FIG2_RATIO_MIN",
    "PHI_EARLY_S",
    "SETTLE_LIMITS_S",
    "fig2_checks",
    "figure_checks",
    "oscillation_ratio",
    "row",
]

SETTLE_LIMITS_S = {"fig3": {"V": 60.0, "alpha": 20.0}, "fig4": {"V": 80.0, "alpha": 20.0}}
"""Latest accepted settling time [s] per figure and channel (V band +-1 m/s, alpha band +-0.05 deg)."""
PHI_EARLY_S = 10.0
"""Phi must reach its upper limit within this time [s] (paper: "at the beginning")."""
ALPHA_PEAK_S = 10.0
"""The alpha overshoot must peak within this time [s] (paper: "in the first 10 seconds")."""
FIG2_RATIO_MIN = 2.0
"""Fig. 2: the UE runs must overshoot / converge this many times more / later than the PA run."""
FIG2_BAND_DEG = 0.01
"""Fig. 2: alpha convergence band [deg]."""
_LIMIT_RTOL = 1e-9


def row(
    id: str,
    check: str,
    paper: str,
    ours: Any,
    criterion: str,
    mark: str,
    *,
    fmt: str = "{:.3g}",
    note: str = "",
) -> dict[str, Any]:
    """One check row (see the module docstring).

    Parameters
    ----------
    id : str
        Unique row id, e.g. ``"fig3.V_settling"``.
    check, paper, criterion : str
        What is measured, what the paper states, how it is judged.
    ours : float, str or None
        Our value (``None`` when it cannot be computed; NaN is stored as ``None``).
    mark : str
        ``"pass"``, ``"miss"`` or ``"info"``.
    fmt : str
        :meth:`str.format` template of ``ours``.
    note : str
        Free text shown beside the mark.

    Returns
    -------
    dict
    """
    if isinstance(ours, (float, np.floating)):
        ours = float(ours) if math.isfinite(float(ours)) else None
    return {
        "id": id,
        "check": check,
        "paper": paper,
        "ours": ours,
        "criterion": criterion,
        "mark": mark,
        "note": note,
        "formats": {"ours": fmt},
    }


def _mark(ok: bool) -> str:
    return "pass" if ok else "miss"


def oscillation_ratio(result: SimResult, name: str) -> float:
    """Late / early RMS of ``name`` minus its 2-s moving average (the flexible oscillation left in it).

    Early: ``[0.01 T, 0.29 T)``, late: ``[0.70 T, 0.98 T)`` with ``T`` the run's end time (for 100 s the
    windows of the simulation tests, 1-29 s and 70-98 s). Returns NaN for a run too short to tell.

    Parameters
    ----------
    result : SimResult
        The run.
    name : str
        ``"eta_f"`` or ``"eta_a"``.

    Returns
    -------
    float
        The ratio (<= 1: not growing).
    """
    t = result.t
    if t.size < 10 or name not in result.channels:
        return math.nan
    x = np.asarray(result[name], dtype=float)
    dt = float(t[1] - t[0])
    window = max(1, int(round(2.0 / dt)))
    if window * 4 > t.size:
        return math.nan
    smooth = np.convolve(x, np.ones(window) / window, mode="same")
    end = float(t[-1])

    def rms(a: float, b: float) -> float:
        sel = (t >= a * end) & (t < b * end)
        return float(np.sqrt(np.mean((x[sel] - smooth[sel]) ** 2))) if np.any(sel) else math.nan

    early, late = rms(0.01, 0.29), rms(0.70, 0.98)
    if not (early > 0.0):
        return 0.0 if late == 0.0 else math.nan
    return late / early


def _first_time(result: SimResult, mask: np.ndarray) -> float:
    hits = np.flatnonzero(mask)
    return float(result.t[hits[0]]) if hits.size else math.nan


def _alpha_peak_time(result: SimResult) -> float:
    a, cmd = result["alpha"], result["alpha_cmd"]
    delta = float(cmd[-1] - a[0])
    sign = 1.0 if delta >= 0.0 else -1.0
    return float(result.t[int(np.argmax((a - cmd[-1]) * sign))])


def _settle_row(
    fig: str, key: str, result: SimResult, value: float, paper: str, label: str, band: str
) -> dict[str, Any]:
    limit = SETTLE_LIMITS_S[fig][key]
    ok = result.ok and math.isfinite(value) and value <= limit
    note = ""
    if not result.ok:
        note = f"run stopped early ({result.status})"
    elif not math.isfinite(value):
        note = "outside the band at the end of the run"
    elif key == "V" and fig == "fig3":
        note = (
            "faster than the paper"
            if value < 40.0
            else ("as the paper" if value <= 50.0 else "slower than the paper")
        )
    return row(
        f"{fig}.{key}_settling",
        f"{label} within {band} of its command from t =",
        paper,
        value,
        f"<= {limit:g} s, staying to the end",
        _mark(ok),
        fmt="{:.1f} s",
        note=note,
    )


def _limit_rows(fig: str, result: SimResult) -> list[dict[str, Any]]:
    act = ActuatorParams()
    out = []
    items = (
        ("delta_e_max", "max |delta_e|", np.abs(result["delta_e"]), act.delta_e_max, 1.0 / DEG, "deg"),
        (
            "delta_e_rate_max",
            "max |delta_e rate|",
            np.abs(result["delta_e_dot"]),
            act.delta_e_rate_max,
            1.0 / DEG,
            "deg/s",
        ),
        ("phi_max", "max Phi", result["phi"], act.phi_max, 1.0, ""),
        ("phi_min", "min Phi", -np.asarray(result["phi"]), -act.phi_min, -1.0, ""),
        ("phi_rate_max", "max |Phi rate|", np.abs(result["phi_dot"]), act.phi_rate_max, 1.0, "1/s"),
    )
    for key, label, values, limit, scale, unit in items:
        peak = float(np.max(values))
        ok = peak <= limit + _LIMIT_RTOL * max(1.0, abs(limit))
        shown = peak * scale
        bound = limit * scale
        rel = ">=" if key == "phi_min" else "<="
        out.append(
            row(
                f"{fig}.{key}",
                label,
                "actuator limits of Table 5",
                shown,
                f"{rel} {bound:g}{(' ' + unit) if unit else ''}",
                _mark(ok),
                fmt="{:.4g}" + (f" {unit}" if unit else ""),
            )
        )
    return out


def _oscillation_rows(fig: str, result: SimResult) -> list[dict[str, Any]]:
    out = []
    for name in ("eta_f", "eta_a"):
        ratio = oscillation_ratio(result, name)
        ok = result.ok and math.isfinite(ratio) and ratio <= 1.0
        note = "" if result.ok else f"run stopped early ({result.status})"
        out.append(
            row(
                f"{fig}.{name}_oscillation",
                f"{name} oscillation, late / early RMS",
                "no high-frequency, low-damping oscillation",
                ratio,
                "<= 1 (not growing)",
                _mark(ok),
                fmt="{:.3f}",
                note=note,
            )
        )
    return out


def _status_row(fig: str, result: SimResult) -> dict[str, Any]:
    return row(
        f"{fig}.status",
        f"run status ({fig})",
        "the run completes",
        result.status,
        "ok",
        _mark(result.ok),
        fmt="{}",
        note=result.message,
    )


def figure_checks(fig: str, result: SimResult, reference_v_settling_s: float | None = None) -> list[dict]:
    """The checks of paper Fig. 3 (``fig="fig3"``) or Fig. 4 (``fig="fig4"``) on one run.

    Parameters
    ----------
    fig : {"fig3", "fig4"}
        Which figure's statements.
    result : SimResult
        The run of the figure's scenario.
    reference_v_settling_s : float, optional
        fig4 only: the fig3 run's V settling time (+-1 m/s), for "the convergence time becomes a little
        bit longer"; omitted (row marked ``"not run"``) when fig3 is not available.

    Returns
    -------
    list of dict
        Check rows.
    """
    m = compute_metrics(result)
    rows = [_status_row(fig, result)]
    v_settle = m["V_settling_time_1ms_s"]
    if fig == "fig3":
        rows.append(_settle_row(fig, "V", result, v_settle, "within 40-50 s", "V", "+-1 m/s"))
        act = ActuatorParams()
        t_phi = _first_time(result, np.asarray(result["phi"]) >= act.phi_max - 1e-6)
        rows.append(
            row(
                "fig3.phi_limit",
                "Phi first at its 0.55 limit at t =",
                "at the beginning",
                t_phi,
                f"<= {PHI_EARLY_S:g} s",
                _mark(math.isfinite(t_phi) and t_phi <= PHI_EARLY_S),
                fmt="{:.2f} s",
            )
        )
        overshoot = m["alpha_overshoot_deg"]
        rows.append(
            row(
                "fig3.alpha_overshoot",
                "alpha overshoot",
                "overshoot in the first 10 s",
                overshoot,
                "> 0 deg",
                _mark(math.isfinite(overshoot) and overshoot > 0.0),
                fmt="{:.3f} deg",
            )
        )
        t_peak = _alpha_peak_time(result)
        rows.append(
            row(
                "fig3.alpha_peak_time",
                "alpha peak at t =",
                "in the first 10 s",
                t_peak,
                f"<= {ALPHA_PEAK_S:g} s",
                _mark(t_peak <= ALPHA_PEAK_S),
                fmt="{:.2f} s",
            )
        )
        rows.append(
            _settle_row(
                fig,
                "alpha",
                result,
                m["alpha_settling_time_s"],
                "then gradually converges",
                "alpha",
                "+-0.05 deg",
            )
        )
    else:
        rows.append(
            _settle_row(fig, "V", result, v_settle, "still tracks the velocity command", "V", "+-1 m/s")
        )
        rows.append(
            _settle_row(
                fig,
                "alpha",
                result,
                m["alpha_settling_time_s"],
                "still tracks the angle-of-attack command",
                "alpha",
                "+-0.05 deg",
            )
        )
        if reference_v_settling_s is None or not math.isfinite(v_settle):
            ratio, mark = None, ("not run" if reference_v_settling_s is None else "miss")
        else:
            ratio = v_settle / reference_v_settling_s if reference_v_settling_s > 0 else math.inf
            mark = _mark(ratio > 1.0)
        rows.append(
            row(
                "fig4.V_settling_vs_fig3",
                "V settling time, fig4 / fig3",
                "convergence time a little bit longer",
                ratio,
                "> 1",
                mark,
                fmt="{:.2f}",
                note="" if reference_v_settling_s is not None else "fig3 not available",
            )
        )
    rows += _limit_rows(fig, result)
    rows += _oscillation_rows(fig, result)
    return rows


def fig2_checks(runs: dict[str, SimResult]) -> list[dict[str, Any]]:
    """The checks of paper Fig. 2 on ``fig2a`` (PA), ``fig2b`` (UE, large gain), ``fig2c`` (UE, small gain).

    Parameters
    ----------
    runs : dict of str to SimResult
        The three runs by scenario name.

    Returns
    -------
    list of dict
        Check rows: each run's status, the overshoots and convergence times (``info``) and the two
        judged ratios.
    """
    rows = [_status_row(name, r) for name, r in runs.items()]
    over, conv = {}, {}
    for name, r in runs.items():
        over[name] = compute_metrics(r)["alpha_overshoot_deg"]
        conv[name] = compute_metrics(r, alpha_band_deg=FIG2_BAND_DEG)["alpha_settling_time_s"]
        gain = r.scenario.controller if r.scenario is not None else None
        law = (
            "parameter adaptive"
            if gain is None or gain.alpha_law == "parameter_adaptive"
            else (f"UE, lambda = {gain.alpha_learning_gain:g}")
        )
        rows.append(
            row(
                f"{name}.alpha_overshoot",
                f"alpha overshoot, {law} ({name})",
                "",
                over[name],
                "",
                "info",
                fmt="{:.3f} deg",
            )
        )
        rows.append(
            row(
                f"{name}.alpha_convergence",
                f"alpha within +-{FIG2_BAND_DEG:g} deg from t =, {law} ({name})",
                "",
                conv[name],
                "",
                "info",
                fmt="{:.2f} s",
                note="" if math.isfinite(conv[name]) else "not within the band at the end",
            )
        )
    pa, large = over["fig2a"], over["fig2b"]
    ratio = large / pa if pa > 0 else math.inf
    note = "" if runs["fig2b"].ok else "fig2b stopped early: its overshoot is a lower bound"
    rows.append(
        row(
            "fig2.overshoot_ratio",
            "alpha overshoot, UE large gain / parameter adaptive",
            "a larger learning gain causes an obvious overshoot",
            ratio,
            f"> {FIG2_RATIO_MIN:g}",
            _mark(ratio > FIG2_RATIO_MIN),
            fmt="{:.2f}",
            note=note,
        )
    )
    tpa, tsmall = conv["fig2a"], conv["fig2c"]
    if math.isfinite(tpa) and math.isfinite(tsmall):
        cratio = tsmall / tpa if tpa > 0 else math.inf
        ok, cnote = cratio > FIG2_RATIO_MIN, ""
    elif math.isfinite(tpa):
        cratio, ok, cnote = None, runs["fig2c"].ok, "fig2c never converges within the run"
    else:
        cratio, ok, cnote = None, False, "fig2a does not converge within the run"
    if not runs["fig2c"].ok:
        ok, cnote = False, "fig2c stopped early"
    rows.append(
        row(
            "fig2.convergence_ratio",
            f"time to +-{FIG2_BAND_DEG:g} deg, UE small gain / parameter adaptive",
            "a smaller learning gain causes a longer convergence time",
            cratio,
            f"> {FIG2_RATIO_MIN:g}",
            _mark(ok),
            fmt="{:.2f}",
            note=cnote,
        )
    )
    rows += _fig2_pa_rows(runs, over, conv)
    return rows


def _fig2_pa_rows(runs: dict[str, SimResult], over: dict[str, float], conv: dict[str, float]) -> list[dict]:
    """ "The system has a smaller overshoot and a faster convergence rate compared with the uncertainty
    estimation method when using the parameter adaptive method": PA against the better of the two UE runs."""
    ue = ("fig2b", "fig2c")
    stopped = [n for n in ue if not runs[n].ok]
    note = f"{', '.join(stopped)} stopped early: compared on the data it has" if stopped else ""
    best_over = min(over[n] for n in ue)
    oratio = over["fig2a"] / best_over if best_over > 0 else math.inf
    which = min(ue, key=lambda n: over[n])
    out = [
        row(
            "fig2.pa_overshoot",
            "alpha overshoot, parameter adaptive / smallest UE overshoot",
            "a smaller overshoot than the uncertainty-estimation method",
            oratio,
            "< 1",
            _mark(oratio < 1.0),
            fmt="{:.2f}",
            note=(f"smallest UE overshoot: {which}" + (f"; {note}" if note else "")),
        )
    ]
    finite = [conv[n] for n in ue if runs[n].ok and math.isfinite(conv[n])]
    tpa = conv["fig2a"]
    if not math.isfinite(tpa):
        cratio, ok, cnote = None, False, "fig2a does not converge within the run"
    elif finite:
        cratio = tpa / min(finite)
        ok, cnote = cratio < 1.0, note
    else:
        cratio, ok, cnote = None, not stopped, note or "no UE run converges within the run"
    out.append(
        row(
            "fig2.pa_convergence",
            f"time to +-{FIG2_BAND_DEG:g} deg, parameter adaptive / fastest UE",
            "a faster convergence rate than the uncertainty-estimation method",
            cratio,
            "< 1",
            _mark(ok),
            fmt="{:.2f}",
            note=cnote,
        )
    )
    return out

"""Tracking, effort, saturation and aeroelastic metrics of one closed-loop run.

:func:`compute_metrics` reduces a :class:`~ahv.sim.results.SimResult` to a flat dict of floats with the unit
in each key (units of every key: :data:`METRIC_UNITS`). Definitions (``y`` the response, ``y_cmd`` its command
channel, ``e = y - y_cmd`` the tracking error, ``y0 = y(t0)`` the initial value, ``y_f = y_cmd(t_end)`` the
final command, ``Delta = y_f - y0`` the commanded change):

* **reference time** ``t_ref``: the first sample at which the command differs from ``y0`` (the step time;
  ``t0`` for a step at the start). Rise and settling times are measured from ``t_ref``.
* **rise time** (``V_rise_time_s``, ``alpha_rise_time_s``): from the first crossing of ``y0 + 0.1 Delta`` to
  the first crossing of ``y0 + 0.9 Delta`` (linear interpolation between samples). A first-order lag
  gives ``ln 9 tau = 2.197 tau``.
* **settling time**: the last time ``|e|`` leaves the band, measured from ``t_ref`` (0 when it never leaves);
  ``NaN`` when the run *ends* outside the band (not settled). Bands: ``band_fraction |Delta|``
  (``V_settling_time_s``, 2 % by default: ``ln 50 tau = 3.912 tau`` for a first-order lag), +-1 m/s
  (``V_settling_time_1ms_s``), +-0.05 deg (``alpha_settling_time_s``).
* **overshoot**: ``max(0, max_t (y - y_f) sign(Delta))`` after ``t_ref``; ``V_overshoot_percent`` relative to
  ``|Delta|`` (``100 exp(-zeta pi / sqrt(1 - zeta^2))`` for a second-order step), ``alpha_overshoot_deg`` in
  degrees (the peak ``|y - y_f|`` when ``Delta = 0``).
* **final error** ``e(t_end)``, signed: ``final_V_error_m_s``, ``final_alpha_error_deg``.
* **IAE / ISE** over the whole record (trapezoidal rule): ``V_iae`` = int |e_V| dt [m], ``V_ise`` =
  int e_V^2 dt [m^2/s], ``alpha_iae_deg_s`` = int |e_alpha| dt [deg s], ``alpha_ise`` = int e_alpha^2 dt
  [deg^2 s] (degrees, like its IAE sibling). An exponential error ``Delta exp(-t / tau)`` gives
  ``IAE = tau |Delta|``.
* **control effort** = total actuator travel, int |rate| dt: ``delta_e_effort`` [rad] from ``delta_e_dot``,
  ``phi_effort`` [-] from ``phi_dot`` (the sum of ``|diff(position)|`` when the rate channel is absent).
* **saturation time**: total time at a position limit of the scenario's ``[actuators]`` (default paper
  Table 5; ``|pos - limit| <= 1e-6``: ``delta_e`` at its limits, +-30 deg by default, ``Phi`` at 0 or at
  its upper limit -- the ``phi_limit`` channel where the result has it: 0.55 or the thermal-choking limit,
  whichever is lower at that sample; else 0.55) and at a rate limit (``|rate| >= 0.995 rate_max``: 100
  deg/s, 5 /s); each sample counts for the interval to the next one (sample-and-hold).
  ``phi_choke_limited_time_s``: the time the throttle's upper limit is the choking limit (``phi_limit``
  below 0.55), whether or not Phi is at it.
* **flexible coordinates**: ``eta_*_peak`` = max |eta - eta(t0)|; ``eta_*_oscillatory_energy`` =
  int (eta - LP(eta))^2 dt [s], with LP a zero-phase (forward-backward) 2nd-order Butterworth low-pass at
  ``eta_cutoff_hz`` (0.5 Hz: well below the first bending modes, ~3-5 Hz, and above the rigid-body and
  command time scales). A pure oscillation ``A sin(w t)`` above the cutoff gives ``A^2 T / 2``; a slow
  drift gives ~0. It grows with the time the beams ring, so a growing oscillation shows up as large energy
  concentrated late in the run.

* **altitude** (a controller with an altitude loop): ``h_error_max_m`` = max |h - h_cmd| over the record,
  ``h_error_max_from_30s_m`` the same from ``h_from_s`` (30 s) on [m].
* **command excess** (windup): ``phi_cmd_excess_max`` = max over the record of the throttle command's
  distance outside its range, ``max(phi_cmd - phi_limit, phi_min - phi_cmd)`` [-] (negative: always
  inside), with ``phi_limit`` the limit at each sample (the ``phi_limit`` channel); ``phi_cmd_excess_time_s``
  the time with ``phi_cmd > phi_limit`` (the paper's "exceed[s] the ... saturation value ... for a long
  time", Section 5); ``delta_e_cmd_excess_deg`` = max(delta_e_cmd beyond its limits, 0) [deg].
* **flexible-mode growth**: ``eta_oscillation_growth`` = max over eta_f, eta_a of
  ``(rms_late + floor) / (rms_mid + floor)``, the RMS of ``eta - LP(eta)`` (the oscillatory part above) over
  the last quarter of the record (less its last ``3 / eta_cutoff_hz`` seconds, the filter's end transient)
  and over its second quarter, ``floor = 1e-4`` (eta units: far below any
  excited oscillation -- fig3 moves eta by ~1 -- so that two numerically quiet windows give ~1). A decaying
  or steady oscillation gives <= ~1, one that doubles its amplitude between the windows 2.

A metric whose channels are missing, or that is undefined (e.g. ``Delta = 0`` for a rise time, too few
samples for the filter), is ``NaN``. ``status`` is the result's status.

Examples
--------
>>> import numpy as np
>>> from ahv.sim.results import SimResult
>>> t = np.linspace(0.0, 30.0, 30001)
>>> r = SimResult(t, {"V": 2400.0 + 50.0 * (1.0 - np.exp(-t / 2.0)), "V_cmd": np.full_like(t, 2450.0)})
>>> m = compute_metrics(r)
>>> round(m["V_rise_time_s"] / 2.0, 3), round(m["V_settling_time_s"] / 2.0, 3), m["status"]
(2.197, 3.912, 'ok')
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ahv.dynamics.actuators import ActuatorParams
from ahv.sim.filters import PADLEN, filtfilt_lowpass
from ahv.sim.results import SimResult
from ahv.units import DEG

__all__ = ["METRIC_UNITS", "POSITION_TOLERANCE", "RATE_TOLERANCE", "RUN_METRICS", "compute_metrics"]

POSITION_TOLERANCE = 1e-6
"""Absolute tolerance [rad, or - for Phi] for "at a position limit"."""
MOVING_LIMIT_TOLERANCE = 1e-3
"""Tolerance [-] for "Phi at its upper limit" while that limit is the choking limit (below 0.55), which moves
with the flight state: the second-order actuator follows a limit rising at rate r with a lag of
2 zeta / omega r (0.32 s x r at Table 5's omega = 6.2, zeta = 1; ~2e-4 in fig3 from M 6 / 24 km, where the
limit rises 6e-4 /s), so 1e-3 covers limit rates up to ~3e-3 /s."""
RATE_TOLERANCE = 0.005
"""Relative tolerance for "at a rate limit": ``|rate| >= (1 - RATE_TOLERANCE) rate_max``."""

METRIC_UNITS: dict[str, str] = {
    "V_rise_time_s": "s",
    "V_settling_time_s": "s",
    "V_settling_time_1ms_s": "s",
    "V_overshoot_percent": "%",
    "final_V_error_m_s": "m/s",
    "alpha_rise_time_s": "s",
    "alpha_overshoot_deg": "deg",
    "alpha_settling_time_s": "s",
    "final_alpha_error_deg": "deg",
    "V_iae": "m",
    "V_ise": "m^2/s",
    "alpha_iae_deg_s": "deg s",
    "alpha_ise": "deg^2 s",
    "delta_e_effort": "rad",
    "phi_effort": "-",
    "delta_e_saturation_time_s": "s",
    "phi_saturation_time_s": "s",
    "delta_e_rate_saturation_time_s": "s",
    "phi_rate_saturation_time_s": "s",
    "phi_choke_limited_time_s": "s",
    "eta_f_peak": "-",
    "eta_a_peak": "-",
    "eta_f_oscillatory_energy": "s",
    "eta_a_oscillatory_energy": "s",
    "eta_oscillation_growth": "-",
    "h_error_max_m": "m",
    "h_error_max_from_30s_m": "m",
    "phi_cmd_excess_max": "-",
    "phi_cmd_excess_time_s": "s",
    "delta_e_cmd_excess_deg": "deg",
    "status": "",
}
"""Unit of every key :func:`compute_metrics` returns (``eta`` is dimensionless in the state layout)."""
RUN_METRICS: tuple[str, ...] = tuple(k for k in METRIC_UNITS if k != "status")
"""The numeric metrics of a run (:data:`METRIC_UNITS` without ``status``): a campaign's ``metric`` axis,
the tuning objectives' and constraints' metrics."""

_NAN = math.nan


def _channel(result: SimResult, name: str) -> np.ndarray | None:
    return result.channels.get(name) if result.t.size >= 2 else None


def _crossing(t: np.ndarray, y: np.ndarray, level: float, sign: float, start: int) -> float:
    """First time at or after index ``start`` where ``(y - level) * sign >= 0`` (interpolated)."""
    d = (y[start:] - level) * sign
    hits = np.flatnonzero(d >= 0.0)
    if hits.size == 0:
        return _NAN
    k = start + int(hits[0])
    if k == start:
        return float(t[k])
    d0, d1 = (y[k - 1] - level) * sign, (y[k] - level) * sign
    return float(t[k - 1] + (t[k] - t[k - 1]) * (-d0) / (d1 - d0))


def _settling(t: np.ndarray, err: np.ndarray, band: float, start: int) -> float:
    """Last exit of ``|err|`` from ``band`` after index ``start``, from ``t[start]``; NaN if unsettled."""
    if not (np.isfinite(band) and band > 0.0):
        return _NAN
    a = np.abs(err[start:])
    if not np.all(np.isfinite(a)) or a[-1] > band:
        return _NAN
    out = np.flatnonzero(a > band)
    if out.size == 0:
        return 0.0
    i = int(out[-1])  # a[i] > band >= a[i + 1]
    ti = t[start + i] + (t[start + i + 1] - t[start + i]) * (a[i] - band) / (a[i] - a[i + 1])
    return float(ti - t[start])


def _reference(t: np.ndarray, y: np.ndarray, cmd: np.ndarray) -> tuple[int, float, float]:
    """(index of t_ref, y0, Delta)."""
    y0 = float(y[0])
    delta = float(cmd[-1]) - y0
    tol = 1e-12 * max(1.0, abs(y0), abs(float(cmd[-1])))
    moved = np.flatnonzero(np.abs(cmd - y0) > tol)
    start = int(moved[0]) if moved.size else 0
    if start >= t.size - 1:
        start = max(0, t.size - 2)
    return start, y0, delta


def _tracking(t: np.ndarray, y: np.ndarray, cmd: np.ndarray, band_fraction: float) -> dict[str, float]:
    start, y0, delta = _reference(t, y, cmd)
    scale = max(1.0, abs(y0))
    meaningful = abs(delta) > 1e-12 * scale
    sign = math.copysign(1.0, delta) if meaningful else 0.0
    yf = float(cmd[-1])
    if meaningful:
        t10 = _crossing(t, y, y0 + 0.1 * delta, sign, start)
        t90 = _crossing(t, y, y0 + 0.9 * delta, sign, start)
        rise = t90 - t10
        peak = max(0.0, float(np.max((y[start:] - yf) * sign)))
    else:
        rise = _NAN
        peak = float(np.max(np.abs(y[start:] - yf)))
    err = y - cmd
    return {
        "start": start,
        "delta": delta,
        "rise": rise,
        "peak": peak,
        "settle_frac": _settling(t, err, band_fraction * abs(delta), start) if meaningful else _NAN,
        "err": err,
    }


def _effort(t: np.ndarray, pos: np.ndarray | None, rate: np.ndarray | None) -> float:
    if rate is not None:
        return float(_trapezoid(np.abs(rate), t))
    if pos is not None:
        return float(np.sum(np.abs(np.diff(pos))))
    return _NAN


def _time_where(t: np.ndarray, condition: np.ndarray) -> float:
    """Total time where ``condition`` holds, each sample held until the next one."""
    return float(np.sum(np.diff(t)[condition[:-1]]))


def _trapezoid(y: np.ndarray, t: np.ndarray) -> float:
    """Trapezoidal rule, as ``scipy.integrate.trapezoid`` (which costs ~0.3 s to import)."""
    return float((np.diff(t) * (y[1:] + y[:-1]) / 2.0).sum()) if y.size > 1 else 0.0


def _oscillatory_energy(t: np.ndarray, eta: np.ndarray, cutoff_hz: float) -> float:
    dt = float(np.median(np.diff(t)))
    if not (dt > 0.0 and np.all(np.isfinite(eta))):
        return _NAN
    fs = 1.0 / dt
    if cutoff_hz >= 0.45 * fs:
        return _NAN
    if eta.size <= PADLEN:  # the odd extension needs more samples than the padding
        return _NAN
    slow = filtfilt_lowpass(eta, cutoff_hz, fs)
    return float(_trapezoid((eta - slow) ** 2, t))


ETA_GROWTH_FLOOR = 1e-4
"""Floor [eta units] added to both RMS values of ``eta_oscillation_growth`` (module docstring)."""
GROWTH_EDGE_PERIODS = 3.0
"""The late window of ``eta_oscillation_growth`` ends this many cutoff periods (6 s at 0.5 Hz) before the
record does: the forward-backward filter's end transient (measured on fig4: ~1e-3 in the last 10 s against
~1e-5 before) is not an oscillation of the vehicle."""


def _oscillation_growth(t: np.ndarray, eta: np.ndarray, cutoff_hz: float) -> float:
    """``(rms_late + floor) / (rms_mid + floor)`` of the oscillatory part of ``eta`` (module docstring)."""
    dt = float(np.median(np.diff(t)))
    if not (dt > 0.0 and np.all(np.isfinite(eta))) or cutoff_hz >= 0.45 / dt or eta.size <= max(PADLEN, 8):
        return _NAN
    fast = eta - filtfilt_lowpass(eta, cutoff_hz, 1.0 / dt)
    n = eta.size
    edge = math.ceil(GROWTH_EDGE_PERIODS / (cutoff_hz * dt))  # the zero-phase filter's end transient
    if n - edge < 3 * n // 4 + 8:
        return _NAN
    mid, late = fast[n // 4 : n // 2], fast[3 * n // 4 : n - edge]
    rms_mid, rms_late = float(np.sqrt(np.mean(mid**2))), float(np.sqrt(np.mean(late**2)))
    return (rms_late + ETA_GROWTH_FLOOR) / (rms_mid + ETA_GROWTH_FLOOR)


def compute_metrics(
    result: SimResult,
    band_fraction: float = 0.02,
    *,
    actuators: ActuatorParams | None = None,
    V_band_m_s: float = 1.0,
    alpha_band_deg: float = 0.05,
    eta_cutoff_hz: float = 0.5,
    h_from_s: float = 30.0,
) -> dict[str, Any]:
    """Tracking, effort, saturation and flexible-mode metrics of one run (definitions: module docstring).

    Parameters
    ----------
    result : SimResult
        The run (complete or partial); uses the channels ``V, V_cmd, alpha, alpha_cmd, delta_e,
        delta_e_dot, phi, phi_dot, eta_f, eta_a, h, h_cmd, phi_cmd, phi_limit, delta_e_cmd`` where present.
    band_fraction : float, default 0.02
        Settling band of ``V_settling_time_s`` as a fraction of the commanded change.
    actuators : ActuatorParams, optional
        Position and rate limits (default: the run's scenario's ``[actuators]``, else paper Table 5).
    V_band_m_s : float, default 1
        Absolute band [m/s] of ``V_settling_time_1ms_s``.
    alpha_band_deg : float, default 0.05
        Absolute band [deg] of ``alpha_settling_time_s``.
    eta_cutoff_hz : float, default 0.5
        Low-pass cutoff [Hz] separating the oscillatory part of ``eta_f``, ``eta_a``.
    h_from_s : float, default 30
        Start [s] of the window of ``h_error_max_from_30s_m`` (the key keeps its name).

    Returns
    -------
    dict
        The keys of :data:`METRIC_UNITS` (floats, ``NaN`` where undefined) and ``status`` (str).
    """
    if not (0.0 < band_fraction < 1.0):
        from ahv.errors import ConfigError

        raise ConfigError(f"band_fraction={band_fraction} must be in (0, 1)")
    scenario = getattr(result, "scenario", None)
    act = actuators or (scenario.actuators.params() if scenario is not None else ActuatorParams())
    t = result.t
    out: dict[str, Any] = {k: _NAN for k in METRIC_UNITS if k != "status"}

    V, V_cmd = _channel(result, "V"), _channel(result, "V_cmd")
    if V is not None and V_cmd is not None:
        m = _tracking(t, V, V_cmd, band_fraction)
        err = m["err"]
        out["V_rise_time_s"] = m["rise"]
        out["V_settling_time_s"] = m["settle_frac"]
        out["V_settling_time_1ms_s"] = _settling(t, err, V_band_m_s, m["start"])
        out["V_overshoot_percent"] = 100.0 * m["peak"] / abs(m["delta"]) if abs(m["delta"]) > 0 else _NAN
        out["final_V_error_m_s"] = float(err[-1])
        out["V_iae"] = float(_trapezoid(np.abs(err), t))
        out["V_ise"] = float(_trapezoid(err**2, t))

    alpha, alpha_cmd = _channel(result, "alpha"), _channel(result, "alpha_cmd")
    if alpha is not None and alpha_cmd is not None:
        m = _tracking(t, alpha, alpha_cmd, band_fraction)
        err_deg = m["err"] / DEG
        out["alpha_rise_time_s"] = m["rise"]
        out["alpha_overshoot_deg"] = m["peak"] / DEG
        out["alpha_settling_time_s"] = _settling(t, err_deg, alpha_band_deg, m["start"])
        out["final_alpha_error_deg"] = float(err_deg[-1])
        out["alpha_iae_deg_s"] = float(_trapezoid(np.abs(err_deg), t))
        out["alpha_ise"] = float(_trapezoid(err_deg**2, t))

    for name, lo, hi, rate_max in (
        ("delta_e", act.delta_e_min, act.delta_e_max, act.delta_e_rate_max),
        ("phi", act.phi_min, act.phi_max, act.phi_rate_max),
    ):
        pos, rate = _channel(result, name), _channel(result, f"{name}_dot")
        out[f"{name}_effort"] = _effort(t, pos, rate)
        tol_hi = POSITION_TOLERANCE
        if name == "phi" and _channel(result, "phi_limit") is not None:  # the moving upper limit
            hi = _channel(result, "phi_limit")
            choked = hi < act.phi_max - POSITION_TOLERANCE
            out["phi_choke_limited_time_s"] = _time_where(t, choked)
            tol_hi = np.where(choked, MOVING_LIMIT_TOLERANCE, POSITION_TOLERANCE)
        if pos is not None:
            at_limit = (np.abs(pos - lo) <= POSITION_TOLERANCE) | (np.abs(pos - hi) <= tol_hi)
            out[f"{name}_saturation_time_s"] = _time_where(t, at_limit)
        if rate is not None:
            out[f"{name}_rate_saturation_time_s"] = _time_where(
                t, np.abs(rate) >= (1.0 - RATE_TOLERANCE) * rate_max
            )

    growth = []
    for name in ("eta_f", "eta_a"):
        eta = _channel(result, name)
        if eta is not None:
            out[f"{name}_peak"] = float(np.max(np.abs(eta - eta[0])))
            out[f"{name}_oscillatory_energy"] = _oscillatory_energy(t, eta, eta_cutoff_hz)
            growth.append(_oscillation_growth(t, eta, eta_cutoff_hz))
    if growth:
        out["eta_oscillation_growth"] = float(max(growth))

    h, h_cmd = _channel(result, "h"), _channel(result, "h_cmd")
    if h is not None and h_cmd is not None:
        err = np.abs(h - h_cmd)
        out["h_error_max_m"] = float(np.max(err))
        late = t >= h_from_s
        out["h_error_max_from_30s_m"] = float(np.max(err[late])) if np.any(late) else _NAN
    phi_cmd, phi_limit = _channel(result, "phi_cmd"), _channel(result, "phi_limit")
    if phi_cmd is not None and phi_limit is not None:
        out["phi_cmd_excess_max"] = float(np.max(np.maximum(phi_cmd - phi_limit, act.phi_min - phi_cmd)))
        out["phi_cmd_excess_time_s"] = _time_where(t, phi_cmd > phi_limit)
    de_cmd = _channel(result, "delta_e_cmd")
    if de_cmd is not None:
        beyond = np.maximum(de_cmd - act.delta_e_max, act.delta_e_min - de_cmd)
        out["delta_e_cmd_excess_deg"] = max(0.0, float(np.max(beyond))) / DEG

    out["status"] = result.status
    return out

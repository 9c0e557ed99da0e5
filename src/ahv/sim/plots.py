"""Figures laid out like the paper's Figs. 2-4, saved as PNG (matplotlib, Agg canvas, no pyplot state).

* :func:`plot_fig3` -- eight panels as paper Fig. 3: (a) V, (b) alpha, (c) delta_e, (d) Phi, (e) q,
  (f) theta, (g) eta_f, (h) eta_a; commands dashed where they exist, actuator position limits (paper
  Table 5) dotted where the signal comes near them.
* :func:`plot_fig4` -- as Fig. 4: the same with (e) the altitude instead of q.
* :func:`plot_comparison` -- Fig. 2: V and alpha of several runs on shared axes.

matplotlib is imported inside the functions, so importing :mod:`ahv.sim` does not import it. Figures are
built on a bare :class:`matplotlib.figure.Figure` with an Agg canvas (never registered with pyplot, so no
figure is left open and no GUI backend is touched) and released after saving. Angles are shown in degrees.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ahv.sim.results import SimResult
from ahv.units import DEG

__all__ = ["plot_comparison", "plot_fig3", "plot_fig4"]

# (channel, command channel or None, scale to display unit, axis label)
_PANELS = {
    "V": ("V", "V_cmd", 1.0, "V [m/s]"),
    "alpha": ("alpha", "alpha_cmd", 1.0 / DEG, "alpha [deg]"),
    "delta_e": ("delta_e", "delta_e_cmd", 1.0 / DEG, "delta_e [deg]"),
    "phi": ("phi", "phi_cmd", 1.0, "Phi [-]"),
    "q": ("q", "q_cmd", 1.0 / DEG, "q [deg/s]"),
    "h": ("h", None, 1.0, "h [m]"),
    "theta": ("theta", None, 1.0 / DEG, "theta [deg]"),
    "eta_f": ("eta_f", None, 1.0, "eta_f [-]"),
    "eta_a": ("eta_a", None, 1.0, "eta_a [-]"),
}
_FIG3 = ("V", "alpha", "delta_e", "phi", "q", "theta", "eta_f", "eta_a")
_FIG4 = ("V", "alpha", "delta_e", "phi", "h", "theta", "eta_f", "eta_a")
_TITLES = {
    "V": "velocity",
    "alpha": "angle of attack",
    "delta_e": "elevator deflection",
    "phi": "equivalence ratio",
    "q": "pitch rate",
    "h": "altitude",
    "theta": "pitch angle",
    "eta_f": "fore-beam modal coordinate",
    "eta_a": "aft-beam modal coordinate",
}


def _new_figure(width_in: float, height_in: float) -> Any:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width_in, height_in), layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _save(fig: Any, path: str | os.PathLike[str], dpi: int) -> Path:
    from ahv.fileio import save_figure

    return save_figure(fig, path, dpi)


def _suptitle(result: SimResult, what: str) -> str:
    name = result.scenario.name if result.scenario is not None else "result"
    status = "" if result.ok else f" -- {result.status}: {result.message}"
    text = f"{what}: {name}{status}"
    return text if len(text) <= 140 else text[:137] + "..."


def _limits(ax: Any, result: SimResult, key: str, scale: float) -> None:
    """Dotted lines at the actuator position limits (the scenario's, else paper Table 5) that the signal comes
    near (20 %)."""
    if key not in ("delta_e", "phi"):
        return
    from ahv.dynamics.actuators import ActuatorParams

    act = result.scenario.actuators.params() if result.scenario is not None else ActuatorParams()
    lo, hi = (act.delta_e_min, act.delta_e_max) if key == "delta_e" else (act.phi_min, act.phi_max)
    values = np.concatenate([result[n] for n in (key, f"{key}_cmd") if n in result.channels])
    values = values[np.isfinite(values)]
    for limit in (lo, hi):
        if values.size and np.min(np.abs(values - limit)) <= 0.2 * (hi - lo):
            ax.axhline(limit * scale, color="0.4", lw=0.8, ls=":")


def _eight_panels(result: SimResult, path: str | os.PathLike[str], layout: tuple[str, ...], what: str,
                  dpi: int) -> Path:  # fmt: skip
    fig = _new_figure(11.0, 12.0)
    axes = fig.subplots(4, 2, sharex=True)
    for k, (ax, key) in enumerate(zip(axes.flat, layout, strict=True)):
        name, cmd_name, scale, label = _PANELS[key]
        if name in result.channels:
            ax.plot(result.t, result[name] * scale, color="C0", lw=1.2, label=name)
            if cmd_name is not None and cmd_name in result.channels:
                ax.plot(result.t, result[cmd_name] * scale, color="C3", lw=1.0, ls="--", label=cmd_name)
                ax.legend(loc="best", fontsize="small", frameon=False)
            _limits(ax, result, key, scale)
        else:
            ax.text(0.5, 0.5, f"{name}: not recorded", transform=ax.transAxes, ha="center", va="center")
        ax.set_ylabel(label)
        ax.set_title(f"({chr(ord('a') + k)}) {_TITLES[key]}", fontsize="medium", loc="left")
        ax.grid(True, lw=0.4, alpha=0.6)
        ax.ticklabel_format(axis="y", useOffset=False)
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    fig.suptitle(_suptitle(result, what))
    return _save(fig, path, dpi)


def plot_fig3(result: SimResult, path: str | os.PathLike[str], dpi: int = 110) -> Path:
    """Eight panels like paper Fig. 3: V, alpha, delta_e, Phi, q, theta, eta_f, eta_a against time.

    Parameters
    ----------
    result : SimResult
        The run (a partial run is plotted up to where it stopped; the title carries its status).
    path : path-like
        Output PNG file (parent directories are created).
    dpi : int, default 110
        Resolution.

    Returns
    -------
    Path
        ``path``.
    """
    return _eight_panels(result, path, _FIG3, "Fig. 3 layout", dpi)


def plot_fig4(result: SimResult, path: str | os.PathLike[str], dpi: int = 110) -> Path:
    """Eight panels like paper Fig. 4: as :func:`plot_fig3` with (e) the altitude h [m] instead of q."""
    return _eight_panels(result, path, _FIG4, "Fig. 4 layout", dpi)


def plot_comparison(
    results: Mapping[str, SimResult],
    path: str | os.PathLike[str],
    dpi: int = 110,
    *,
    panels: Sequence[str] = ("V", "alpha"),
    title: str = "Fig. 2 layout: alpha-loop law comparison",
) -> Path:
    """Fig. 2 style comparison: velocity and angle of attack (or ``panels``) of several runs, one line each.

    Parameters
    ----------
    results : mapping of str to SimResult
        Label -> run (e.g. ``{"parameter adaptive": r1, "UE lambda = 5": r2}``); the commands of the first
        run that has them are drawn dashed.
    path : path-like
        Output PNG file.
    dpi : int, default 110
        Resolution.
    panels : sequence of str, default ("V", "alpha")
        The channels, one panel each, from ``V, alpha, delta_e, phi, q, h, theta, eta_f, eta_a`` (the
        first run's command drawn dashed where the channel has one: ``phi`` shows ``phi_cmd``).
    title : str
        The figure's title.

    Returns
    -------
    Path
        ``path``.
    """
    if not results:
        from ahv.errors import ConfigError

        raise ConfigError("plot_comparison: results must hold at least one run")
    unknown = [p for p in panels if p not in _PANELS]
    if unknown or not panels:
        from ahv.errors import ConfigError

        raise ConfigError(f"plot_comparison: panels {list(panels)} must be some of {', '.join(_PANELS)}")
    fig = _new_figure(10.0, 3.5 * len(panels) if len(panels) <= 2 else 2.4 * len(panels))
    axes = np.atleast_1d(fig.subplots(len(panels), 1, sharex=True))
    for ax, key in zip(axes, panels, strict=True):
        name, cmd_name, scale, label = _PANELS[key]
        cmd_drawn = False
        for i, (run_label, res) in enumerate(results.items()):
            if name not in res.channels:
                continue
            suffix = "" if res.ok else f" ({res.status})"
            ax.plot(res.t, res[name] * scale, color=f"C{i % 10}", lw=1.2, label=f"{run_label}{suffix}")
            if not cmd_drawn and cmd_name in res.channels:
                ax.plot(res.t, np.asarray(res[cmd_name]) * scale, color="k", lw=1.0, ls="--", label="command")
                cmd_drawn = True
        ax.set_ylabel(label)
        ax.set_title(_TITLES[key], fontsize="medium", loc="left")
        ax.grid(True, lw=0.4, alpha=0.6)
        ax.ticklabel_format(axis="y", useOffset=False)
        if ax.lines:
            ax.legend(loc="best", fontsize="small", frameon=False)
        else:
            ax.text(0.5, 0.5, f"{name}: not recorded", transform=ax.transAxes, ha="center", va="center")
    axes[-1].set_xlabel("t [s]")
    fig.suptitle(title)
    return _save(fig, path, dpi)

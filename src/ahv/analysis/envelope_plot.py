"""Maps of a flight envelope (:func:`ahv.analysis.envelope.envelope`) over Mach and altitude, as a PNG.

Panels (:data:`PANELS`): ``region`` -- the trimmable region, each point coloured by its reason code, with
lines of constant dynamic pressure; then one colour map per variable (``alpha_deg``, ``delta_e_deg``,
``phi``, ``phi_margin``, ``sp_unstable_root_1_s``, and for the flexible models the beam-mode frequencies
and the smaller damping ratio), blank where the point does not trim. The paper's two flight conditions
(:data:`PAPER_POINTS`) are marked on every panel.

matplotlib is imported inside the function, on a bare Agg figure (no pyplot state), as :mod:`ahv.sim.plots`;
fixed margins (a constrained layout doubles the drawing time).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ahv.fileio import save_figure

__all__ = ["PANELS", "PAPER_POINTS", "REASON_COLOURS", "plot_envelope"]

PAPER_POINTS: tuple[tuple[str, float, float], ...] = (
    ("M 8 / 26 km (Figs. 3-4)", 8.0, 26_000.0),
    ("M 6.5 / 24 km", 6.5, 24_000.0),
)
"""(label, Mach, altitude [m]) of the paper's trim conditions (Table 1; Figs. 2-4 start at the first)."""

REASON_COLOURS = {
    "trimmed": "#4daf4a",
    "throttle_limit": "#ff7f00",
    "thermal_choking": "#e41a1c",
    "table_choking": "#984ea3",
    "elevator_limit": "#377eb8",
    "alpha_range": "#a65628",
    "eta_range": "#f781bf",
    "phi_lower_limit": "#999999",
    "outside_force_model": "#bbbbbb",
    "outside_table": "#dddddd",
    "no_equilibrium": "#555555",
    "error": "#000000",
    "not_run": "#ffffff",
}
"""Colour of each reason code in the ``region`` panel."""

PANELS = {
    "region": ("trimmable region", ""),
    "alpha_deg": ("trim alpha", "deg"),
    "delta_e_deg": ("trim elevator", "deg"),
    "phi": ("trim Phi", "-"),
    "phi_margin": ("choking margin Phi_choke - Phi", "-"),
    "sp_unstable_root_1_s": ("unstable short-period root", "1/s"),
    "flex_fore_wn_rad_s": ("fore-beam mode frequency", "rad/s"),
    "flex_aft_wn_rad_s": ("aft-beam mode frequency", "rad/s"),
    "flex_zeta_min": ("smaller beam-mode damping ratio", "-"),
}
"""Panel name -> (title, unit); ``flex_zeta_min`` is min(flex_fore_zeta, flex_aft_zeta)."""


def _edges(c: np.ndarray, half_single: float) -> np.ndarray:
    """Cell edges around the grid values ``c`` (mid-points; +-``half_single`` for one value)."""
    if c.size == 1:
        return np.array([c[0] - half_single, c[0] + half_single])
    mid = 0.5 * (c[1:] + c[:-1])
    return np.concatenate([[2 * c[0] - mid[0]], mid, [2 * c[-1] - mid[-1]]])


def _default_panels(ds) -> tuple[str, ...]:
    base = ("region", "alpha_deg", "delta_e_deg", "phi", "phi_margin", "sp_unstable_root_1_s")
    if "flex_fore_wn_rad_s" in ds:
        return (*base, "flex_fore_wn_rad_s", "flex_aft_wn_rad_s", "flex_zeta_min")
    return base


def _values(ds, name: str) -> np.ndarray:
    if name == "flex_zeta_min":
        return np.fmin(ds["flex_fore_zeta"].values, ds["flex_aft_zeta"].values)
    if name not in ds:
        return np.full((ds.sizes["mach"], ds.sizes["altitude_m"]), np.nan)
    return np.asarray(ds[name].values, dtype=float)


def plot_envelope(
    ds,
    path: str | os.PathLike[str],
    *,
    panels: Sequence[str] | None = None,
    marks: Sequence[tuple[str, float, float]] = PAPER_POINTS,
    title: str | None = None,
    dpi: int = 100,
) -> Path:
    """Write the maps of ``ds`` (Mach on x, altitude in km on y) to a PNG file.

    Parameters
    ----------
    ds : xarray.Dataset
        From :func:`ahv.analysis.envelope.envelope`.
    path : path-like
        Output PNG (parent directories are created).
    panels : sequence of str, optional
        Names of :data:`PANELS` (default: region, alpha, delta_e, Phi, Phi margin, short-period root, and
        the beam modes for a flexible model).
    marks : sequence of (label, mach, altitude_m)
        Points to mark (default the paper's, :data:`PAPER_POINTS`).
    title : str, optional
        Figure title (default: model, force source, grid size, trimmed count).
    dpi : int
        Resolution.

    Returns
    -------
    Path
        ``path``.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.colors import ListedColormap
    from matplotlib.figure import Figure
    from matplotlib.patches import Patch

    panels = tuple(panels) if panels is not None else _default_panels(ds)
    unknown = [p for p in panels if p not in PANELS]
    if unknown:
        from ahv.errors import InputError

        raise InputError(f"plot_envelope: unknown panel(s) {unknown}; valid: {', '.join(PANELS)}")
    machs = np.asarray(ds.mach.values, dtype=float)
    alts_km = np.asarray(ds.altitude_m.values, dtype=float) / 1000.0
    xe, ye = _edges(machs, 0.25), _edges(alts_km, 1.25)
    ncol = min(3, len(panels))
    nrow = -(-len(panels) // ncol)
    height = 3.7 * nrow + 0.6
    fig = Figure(figsize=(4.8 * ncol, height))  # fixed margins: constrained layout doubles the time
    FigureCanvasAgg(fig)
    fig.subplots_adjust(left=0.07 if ncol > 1 else 0.15, right=0.95, bottom=0.45 / height * 1.6,
                        top=1.0 - 0.55 / height, wspace=0.32, hspace=0.38)  # fmt: skip
    axes = np.atleast_1d(fig.subplots(nrow, ncol, squeeze=False)).ravel()
    reasons = np.asarray(ds.reason.values).astype(str)
    for k, (ax, name) in enumerate(zip(axes, panels, strict=False)):
        label, unit = PANELS[name]
        if name == "region":
            codes = list(REASON_COLOURS)
            index = np.array([[codes.index(r if r in codes else "error") for r in row] for row in reasons])
            cmap = ListedColormap(list(REASON_COLOURS.values()))
            ax.pcolormesh(xe, ye, index.T, cmap=cmap, vmin=-0.5, vmax=len(codes) - 0.5, shading="flat",
                          edgecolors="white", linewidth=0.3)  # fmt: skip
            present = [c for c in codes if c in set(reasons.ravel())]
            handles = [Patch(facecolor=REASON_COLOURS[c], label=c.replace("_", " ")) for c in present]
            ax.legend(handles=handles, loc="lower right", fontsize="x-small", framealpha=0.85)
            if "dynamic_pressure_Pa" in ds and machs.size > 1 and alts_km.size > 1:
                q_kpa = np.asarray(ds["dynamic_pressure_Pa"].values, dtype=float).T / 1000.0
                cs = ax.contour(machs, alts_km, q_kpa, levels=[25, 50, 100, 150], colors="0.25",
                                linewidths=0.7, linestyles="--")  # fmt: skip
                ax.clabel(cs, fmt="%g kPa", fontsize="x-small")
        else:
            z = np.ma.masked_invalid(_values(ds, name).T)
            mesh = ax.pcolormesh(xe, ye, z, shading="flat", cmap="viridis")
            fig.colorbar(mesh, ax=ax, label=f"[{unit}]" if unit else "", fraction=0.06, pad=0.03)
        for n, (text, m, h) in enumerate(marks):
            ax.plot([m], [h / 1000.0], marker="*", ms=11, mfc="white", mec="black", ls="none", zorder=5)
            if name == "region":  # labels alternately above and below their star
                box = {"boxstyle": "round", "fc": "white", "alpha": 0.8}
                ax.annotate(text, (m, h / 1000.0), xytext=(6, 6 if n % 2 == 0 else -16),
                            textcoords="offset points", fontsize="x-small", bbox=box)  # fmt: skip
        ax.set_title(f"({chr(ord('a') + k)}) {label}", fontsize="medium", loc="left")
        ax.set_xlabel("Mach")
        ax.set_ylabel("altitude [km]")
        ax.set_xlim(xe[0], xe[-1])
        ax.set_ylim(ye[0], ye[-1])
    for ax in axes[len(panels) :]:
        ax.set_visible(False)
    if title is None:
        n_trim = int(np.asarray(ds.trimmed.values).sum())
        title = (
            f"Flight envelope: {ds.attrs.get('model', '?')} model, {ds.attrs.get('source', '?')} forces, "
            f"{n_trim} of {reasons.size} points trim"
        )
    fig.suptitle(title)
    return save_figure(fig, path, dpi)

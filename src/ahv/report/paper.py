"""The paper's published numbers and the tolerances ``ahv reproduce`` judges against.

Sources: Chen et al. (2020) Table 1 (trim points), Table 2 (eigenvalues at M 8 / 26 km, from
:data:`ahv.analysis.modes.PAPER_TABLE_2`) and the statements of its Section 5 about Figs. 2-4. The tolerances
are those of the trim / modes issue: alpha +-0.2 deg, delta_e +-0.5 deg, Phi +-0.01, eta +-10 %; Table 2
+-10 % (WCFDM +-3 %) on the real and the imaginary part of each listed eigenvalue separately.
"""

from __future__ import annotations

from ahv.analysis.modes import PAPER_TABLE_2

__all__ = [
    "PAPER_TABLE_1",
    "PAPER_TABLE_2",
    "TABLE1_QUANTITIES",
    "TABLE2_TOLERANCE_PERCENT",
    "DUPLICATED_ROW_MARK",
]

DUPLICATED_ROW_MARK = "not judged: duplicated row"
"""Mark of Table 1's two "Ma 6.5, H 24 km" rows (model notes §13.11: not used as targets)."""

PAPER_TABLE_1: tuple[dict, ...] = (
    {
        "row": "row1",
        "label": "Ma 6.5, H 24 km (first row)",
        "mach": 6.5,
        "altitude_m": 24_000.0,
        "judged": False,
        "rigid": {"alpha_deg": 3.512, "delta_e_deg": 9.976, "phi": 0.211},
        "flexible": {
            "alpha_deg": 2.820,
            "delta_e_deg": 10.8204,
            "phi": 0.233,
            "eta_f": 6.3035,
            "eta_a": 2.290,
        },
    },
    {
        "row": "row2",
        "label": "Ma 8, H 26 km",
        "mach": 8.0,
        "altitude_m": 26_000.0,
        "judged": True,
        "rigid": {"alpha_deg": 3.695, "delta_e_deg": 10.087, "phi": 0.264},
        "flexible": {
            "alpha_deg": 2.967,
            "delta_e_deg": 10.946,
            "phi": 0.2935,
            "eta_f": 6.3035,
            "eta_a": 2.290,
        },
    },
    {
        "row": "row3",
        "label": "Ma 6.5, H 24 km (second row)",
        "mach": 6.5,
        "altitude_m": 24_000.0,
        "judged": False,
        "rigid": {"alpha_deg": 3.655, "delta_e_deg": 10.593, "phi": 0.363},
        "flexible": {"alpha_deg": 2.905, "delta_e_deg": 11.521, "phi": 0.407, "eta_f": 7.009, "eta_a": 3.273},
    },
)
"""Paper Table 1, row by row in the paper's order (the first and third rows carry the same label)."""

TABLE1_QUANTITIES: dict[str, dict] = {
    "alpha_deg": {"label": "alpha [deg]", "tolerance": 0.2, "relative": False, "digits": "{:.3f}"},
    "delta_e_deg": {"label": "delta_e [deg]", "tolerance": 0.5, "relative": False, "digits": "{:.3f}"},
    "phi": {"label": "Phi [-]", "tolerance": 0.01, "relative": False, "digits": "{:.4f}"},
    "eta_f": {"label": "eta_f [-]", "tolerance": 10.0, "relative": True, "digits": "{:.3f}"},
    "eta_a": {"label": "eta_a [-]", "tolerance": 10.0, "relative": True, "digits": "{:.3f}"},
}
"""Quantity -> display label, tolerance (absolute, or percent when ``relative``) and number format."""

TABLE2_TOLERANCE_PERCENT = {"rigid": 10.0, "weak": 3.0, "strong": 10.0}
"""Relative tolerance [%] on each part of each Table 2 eigenvalue, per model (WCFDM +-3 %)."""

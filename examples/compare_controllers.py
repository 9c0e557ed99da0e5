"""The paper's controller against the LQR baseline on fig3 and fig4: one markdown table of metrics.

    python examples/compare_controllers.py            # default table (built once into the user cache)
    python examples/compare_controllers.py direct     # first-principles forces at every evaluation

The numbers are those of docs/controller.md ("The LQR baseline"); ``ahv.sim.compute_metrics`` defines each.
"""

from __future__ import annotations

import sys

import numpy as np

from ahv.sim import compute_metrics, load_scenario
from ahv.sim.scenario import Scenario
from ahv.sim.simulate import simulate

ROWS = (
    ("V settles within 1 m/s [s]", "V_settling_time_1ms_s"),
    ("V overshoot [% of the step]", "V_overshoot_percent"),
    ("final V error [m/s]", "final_V_error_m_s"),
    ("alpha settles within 0.05 deg [s]", "alpha_settling_time_s"),
    ("alpha overshoot [deg]", "alpha_overshoot_deg"),
    ("final alpha error [deg]", "final_alpha_error_deg"),
    ("Phi at its limit [s]", "phi_saturation_time_s"),
    ("Phi command beyond its limit [s]", "phi_cmd_excess_time_s"),
    ("... by at most [-]", "phi_cmd_excess_max"),
    ("elevator travel [rad]", "delta_e_effort"),
    ("throttle travel [-]", "phi_effort"),
    ("eta_f oscillatory energy [s]", "eta_f_oscillatory_energy"),
    ("eta_a oscillatory energy [s]", "eta_a_oscillatory_energy"),
    ("largest climb [m]", "climb_m"),
)


def run(name: str, controller: str, source: str) -> dict:
    data = load_scenario(name).to_dict() | {"force_source": source}
    if controller == "lqr":
        data["controller"] = {"type": "lqr"}
    r = simulate(Scenario(**data))
    m = compute_metrics(r)
    m["climb_m"] = float(np.max(r.channels["h"] - r.channels["h"][0]))
    return m


def main(source: str = "table") -> None:
    cols = [(name, ctrl) for name in ("fig3", "fig4") for ctrl in ("ptsmc", "lqr")]
    metrics = {col: run(*col, source) for col in cols}
    print("| metric | " + " | ".join(f"{n} {'paper' if c == 'ptsmc' else 'LQR'}" for n, c in cols) + " |")
    print("|---" * (len(cols) + 1) + "|")
    for label, key in ROWS:
        print(f"| {label} | " + " | ".join(f"{metrics[col][key]:.4g}" for col in cols) + " |")
    print("status: " + ", ".join(f"{n} {c}: {metrics[(n, c)]['status']}" for n, c in cols))


if __name__ == "__main__":
    main(*sys.argv[1:2])

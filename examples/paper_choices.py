"""The choices the paper leaves open, measured: fig3 (SCFDM, direct forces) with each choice changed.

    python examples/paper_choices.py

Prints one markdown table, the measurements behind docs/controller.md ("Choices the paper leaves open"):
the paper's controller on fig3 with its defaults, with the gains read in degrees, with omega_q = 0.02 and
0.2 s, with l2_hat_alpha(0) = 1, with a 0.5 ms step (against 1 ms), and fig4 at the adverse Eq. (59) corner
(thrust x 0.8, drag x 1.2). Seven runs on the first-principles forces: about 15 s once the numba cache is
warm. ``ahv.sim.compute_metrics`` defines each metric.
"""

from __future__ import annotations

import numpy as np

from ahv.sim import compute_metrics, load_scenario
from ahv.sim.scenario import Scenario
from ahv.sim.simulate import simulate


def fig3(name: str = "fig3", controller: dict | None = None, **fields) -> Scenario:
    """Built-in ``name`` on the direct forces, controller fields and top-level ``fields`` replaced."""
    data = load_scenario(name).model_dump() | {"force_source": "direct"} | fields
    data["controller"] = data["controller"] | (controller or {})
    return Scenario.model_validate(data)


def settled(t_s: float) -> str:
    return "not settled" if np.isnan(t_s) else f"{t_s:.1f}"


def main() -> None:
    runs = {
        "defaults (radians, omega_q 0.05 s, l2_hat(0) = 0, 1 ms)": fig3(),
        "gains in degrees": fig3(controller={"error_units": "deg"}),
        "omega_q = 0.02 s": fig3(controller={"omega_q_s": 0.02}),
        "omega_q = 0.2 s": fig3(controller={"omega_q_s": 0.2}),
        "l2_hat_alpha(0) = 1": fig3(controller={"l2_hat_alpha0": 1.0}),
        "dt = 0.5 ms": fig3(dt_s=0.0005),
        "fig4, thrust x 0.8, drag x 1.2": fig3(
            "fig4", perturbation={"thrust": 0.8, "drag": 1.2, "moment": 1.2}
        ),
    }
    print("| run | status | alpha overshoot [deg] | V within 1 m/s [s] | final V error [m/s] "
          "| eta_f / eta_a energy [s] |")  # fmt: skip
    print("|---" * 6 + "|")
    results = {}
    for label, s in runs.items():
        r = results[label] = simulate(s)
        m = compute_metrics(r)
        status = r.status if r.status == "ok" else f"{r.status} at {r.t[-1]:.2f} s"
        v_settled = settled(m["V_settling_time_1ms_s"])
        eta = f"{m['eta_f_oscillatory_energy']:.2f} / {m['eta_a_oscillatory_energy']:.2f}"
        print(f"| {label} | {status} | {m['alpha_overshoot_deg']:.3f} | {v_settled} "
              f"| {m['final_V_error_m_s']:.2f} | {eta} |")  # fmt: skip
    a, b = results[next(iter(runs))], results["dt = 0.5 ms"]
    print(
        f"dt 1 ms against 0.5 ms: max |dV| = {np.max(np.abs(a['V'] - b['V'])):.2e} m/s on the common samples"
    )


if __name__ == "__main__":
    main()

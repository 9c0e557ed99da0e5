"""Beyond the paper: ``ptsmc_plus`` beside the paper's controller, and ``ptsmc_plus`` off the design point.

    python examples/beyond_the_paper.py

Prints the markdown tables of docs/controller.md ("Beyond the paper"), every run SCFDM at 1 kHz on the
default force table:

1. the paper's controller (``simulate(s, controller=PTSMCConfig())``) and ``ptsmc_plus`` side by side on
   fig3-plus, fig3-plus with dV = -50 m/s, fig4-plus and climb-accelerate;
2. both on the 8 Eq. (59) corners of fig4-plus, judged by the fig4-corners-plus criteria;
3. the thrust margin of the worst corners (T x 0.8, D x 1.2; dV = 50 and 60 m/s): the estimate
   ``a_max_est`` and the plant's true full-throttle acceleration (its V-dot at the actuator's true stop,
   from the saved states, as tests/test_ptsmc_plus.py checks it), and the shortest time that true
   acceleration needs for the step along the flown path, and the worst corner with a 3 m/s reference
   lead instead of the default 1 m/s;
4. ``ptsmc_plus`` off the design point, and the paper's controller on fig3 from M 6 / 24 km and 22 km,
   where the throttle's limit is the choking limit.

39 runs of 100-150 s: about 20 s once the numba cache and the table are warm (the first run compiles for
about a minute). ``ahv.sim.compute_metrics`` defines each metric.
"""

from __future__ import annotations

import itertools

import numpy as np

from ahv.campaign import load_campaign
from ahv.control.ptsmc import PTSMCConfig
from ahv.dynamics import DynamicModel
from ahv.dynamics.eom import STATE_NAMES, S
from ahv.forces.model import ForceModel
from ahv.sim import compute_metrics, load_scenario
from ahv.sim.scenario import Scenario
from ahv.sim.simulate import simulate
from ahv.table import cached_table


def scenario(name: str, v_step: float | None = None, h_cmds: list | None = None, **fields) -> Scenario:
    """Built-in ``name`` with top-level ``fields`` replaced, the velocity step and altitude commands set."""
    data = load_scenario(name).model_dump() | fields
    if v_step is not None:
        data["commands"]["velocity"] = [{"type": "step", "time_s": 0.0, "delta_m_s": v_step}]
    if h_cmds is not None:
        data["commands"]["altitude"] = h_cmds
    return Scenario.model_validate(data)


def fly(s: Scenario, paper: bool = False):
    """(result, metrics) of ``s`` flown by ptsmc_plus, or by the paper's controller with ``paper``."""
    r = simulate(s, controller=PTSMCConfig() if paper else None)
    return r, compute_metrics(r)


def row(*cells) -> None:
    print("| " + " | ".join(str(c) for c in cells) + " |")


def head(*cells) -> None:
    print()
    row(*cells)
    print("|---" * len(cells) + "|")


def sec(x: float) -> str:
    return "not settled" if np.isnan(x) else f"{x:.1f} s"


def within_from(r, name: str, band: float) -> str:
    """The time from which |name - name_cmd| stays within ``band``."""
    out = np.flatnonzero(np.abs(r[name] - r[name + "_cmd"]) > band)
    if out.size == 0:
        return "0 s"
    return "never" if out[-1] == r.t.size - 1 else f"{r.t[out[-1] + 1]:.1f} s"


def side_by_side() -> None:
    runs = {
        "fig3-plus (dV = +50)": scenario("fig3-plus"),
        "fig3-plus, dV = -50": scenario("fig3-plus", v_step=-50.0),
        "fig4-plus (T, D, M x 1.2, disturbances)": scenario("fig4-plus"),
        "climb-accelerate (dV = +100, dh = +500 m)": scenario("climb-accelerate"),
    }
    head("scenario", "controller", "V within 1 m/s", "overshoot", "Phi at a limit", "Phi cmd excess",
         "windup", "max \\|h - h_cmd\\|", "h within 50 / 10 m from", "eta_f / eta_a energy",
         "eta growth")  # fmt: skip
    for label, s in runs.items():
        for ctrl in ("ptsmc", "ptsmc_plus"):
            r, m = fly(s, paper=ctrl == "ptsmc")
            step = abs(r["V_cmd"][-1] - r["V"][0])
            row(label if ctrl == "ptsmc" else "", ctrl, sec(m["V_settling_time_1ms_s"]),
                f"{m['V_overshoot_percent'] * step / 100:.2f} m/s", sec(m["phi_saturation_time_s"]),
                f"{m['phi_cmd_excess_max']:.4f}", sec(m["phi_cmd_excess_time_s"]),
                f"{m['h_error_max_m']:.1f} m",
                f"{within_from(r, 'h', 50.0)} / {within_from(r, 'h', 10.0)}",
                f"{m['eta_f_oscillatory_energy']:.3f} / {m['eta_a_oscillatory_energy']:.3f} s",
                f"{m['eta_oscillation_growth']:.2f}")  # fmt: skip


def corners() -> None:
    criteria = load_campaign("fig4-corners-plus").criteria
    h_30 = "max \\|h - h_cmd\\| from 30 s"
    head("T, D, M", "controller", "passed", "V within 1 m/s", "Phi cmd excess", h_30)
    passed = {"ptsmc": 0, "ptsmc_plus": 0}
    for p in itertools.product((0.8, 1.2), repeat=3):
        s = scenario("fig4-plus", perturbation=dict(zip(("thrust", "drag", "moment"), p, strict=True)))
        for ctrl in passed:
            r, m = fly(s, paper=ctrl == "ptsmc")
            ok = criteria.evaluate(r.status, m)[0]
            passed[ctrl] += ok
            row(", ".join(map(str, p)), ctrl, "yes" if ok else "no", sec(m["V_settling_time_1ms_s"]),
                f"{m['phi_cmd_excess_max']:.3f}", f"{m['h_error_max_from_30s_m']:.1f} m")  # fmt: skip
    print("passed (fig4-corners-plus criteria): " + ", ".join(f"{c} {n} of 8" for c, n in passed.items()))


def worst_corner_margin() -> None:
    """``a_max_est`` and the true full-throttle acceleration where the thrust margin is smallest."""
    head("T, D, M; dV", "V within 1 m/s", "a_max_est, 5-90 s: min - max (mean)",
         "true full-throttle V-dot, 5-90 s", "the step needs at least")  # fmt: skip
    for p, dv in itertools.product(((0.8, 1.2, 0.8), (0.8, 1.2, 1.2)), (50.0, 60.0)):
        factors = dict(zip(("thrust", "drag", "moment"), p, strict=True))
        r, m = fly(scenario("fig4-plus", v_step=dv, perturbation=factors))
        plant = DynamicModel("strong", table=cached_table(ForceModel()), perturbation=p)
        c, every = r.channels, 10  # every 0.1 s
        x = np.column_stack([c[n][::every] for n in STATE_NAMES])
        u = np.column_stack([c["delta_e"][::every], c["phi_limit"][::every]])
        a_true = np.array([plant.rhs(xi, ui)[S.V] for xi, ui in zip(x, u, strict=True)])
        t = r.t[::every]
        gained = np.concatenate([[0.0], np.cumsum(0.5 * (a_true[1:] + a_true[:-1]) * np.diff(t))])
        t_min = t[np.flatnonzero(gained >= dv)[0]] if gained[-1] >= dv else np.nan
        win = (t >= 5.0) & (t <= 90.0)
        est, tru = c["a_max_est"][::every][win], a_true[win]
        row(f"{', '.join(map(str, p))}; {dv:.0f} m/s", sec(m["V_settling_time_1ms_s"]),
            f"{est.min():.2f} - {est.max():.2f} ({est.mean():.2f}) m/s^2",
            f"{tru.min():.2f} - {tru.max():.2f} ({tru.mean():.2f}) m/s^2", sec(t_min))  # fmt: skip


def lead_max() -> None:
    """Why ``reference_lead_max_m_s`` = 1 m/s: the same worst corner with a 3 m/s lead."""
    corner = {"thrust": 0.8, "drag": 1.2, "moment": 1.2}
    for lead in (1.0, 3.0):
        ctrl = load_scenario("fig4-plus").controller.model_dump() | {"reference_lead_max_m_s": lead}
        m = fly(scenario("fig4-plus", perturbation=corner, controller=ctrl))[1]
        print(
            f"T, D, M = 0.8, 1.2, 1.2 with reference_lead_max_m_s = {lead:g} m/s: Phi command up to "
            f"{m['phi_cmd_excess_max']:.3f} above the limit, above it for {sec(m['phi_cmd_excess_time_s'])}, "
            f"V within 1 m/s from {sec(m['V_settling_time_1ms_s'])}"
        )


def off_design() -> None:
    ramp = [{"type": "ramp", "start_s": 20.0, "end_s": 80.0, "delta_m": 1000.0}]
    dive = [{"type": "step", "time_s": 0.0, "delta_m": -500.0}]
    runs = {
        "M 7 / 24 km, dV = +100 m/s": (7.0, 24_000.0, 100.0, None, 150.0),
        "M 8 / 30 km, dV = +50 m/s": (8.0, 30_000.0, 50.0, None, 150.0),
        "M 9 / 28 km, dV = +150 m/s": (9.0, 28_000.0, 150.0, None, 150.0),
        "M 8 / 26 km, dV = -100 m/s with dh = -500 m": (8.0, 26_000.0, -100.0, dive, 150.0),
        "M 8 / 26 km, altitude ramp +1000 m over 20-80 s": (8.0, 26_000.0, 0.0, ramp, 150.0),
        "M 6 / 24 km, dV = +50 m/s": (6.0, 24_000.0, 50.0, None, 100.0),
        "M 6 / 22 km, dV = +50 m/s": (6.0, 22_000.0, 50.0, None, 100.0),
    }
    head("run", "status", "V within 1 m/s", "Phi cmd excess", "max \\|h - h_cmd\\| (from 30 s; at the end)",
         "Phi limit", "estimate - true limit")  # fmt: skip
    for label, (mach, h, dv, h_cmds, duration) in runs.items():
        fields = {"flight": {"mach": mach, "altitude_m": h}, "duration_s": duration}
        r, m = fly(scenario("fig3-plus", v_step=dv, h_cmds=h_cmds, **fields))
        v_off = np.max(np.abs(r["V"] - r["V_cmd"]))
        lim, gap = r["phi_limit"], r["phi_limit_est"] - r["phi_limit"]
        h_end = abs(r["h"][-1] - r["h_cmd"][-1])
        row(label, r.status, sec(m["V_settling_time_1ms_s"]) if dv else f"held (within {v_off:.2f} m/s)",
            f"{m['phi_cmd_excess_max']:.4f}",
            f"{m['h_error_max_m']:.1f} m ({m['h_error_max_from_30s_m']:.1f} m; {h_end:.1f} m)",
            f"{lim.min():.3f} - {lim.max():.3f}", f"{gap.min():.4f} - {gap.max():.4f}")  # fmt: skip
    print("\nThe paper's controller where the choking limit binds (fig3, its alpha step included):")
    for h in (24_000.0, 22_000.0):
        r, m = fly(scenario("fig3", flight={"mach": 6.0, "altitude_m": h}), paper=True)
        gap = r["phi_limit_est"] - r["phi_limit"]
        print(
            f"  M 6 / {h / 1000:.0f} km: Phi command up to {np.max(r['phi_cmd']):.2f} against a limit of "
            f"{r['phi_limit'].min():.3f} - {r['phi_limit'].max():.3f} (estimate - true limit "
            f"{gap.min():.4f} - {gap.max():.4f}), V within 1 m/s from {sec(m['V_settling_time_1ms_s'])}"
        )


if __name__ == "__main__":
    side_by_side()
    corners()
    worst_corner_margin()
    lead_max()
    off_design()

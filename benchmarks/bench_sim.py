"""Closed-loop simulation speed: fig3 (100 s SCFDM at 1 kHz) in simulated seconds per wall second.

Measured in one run: ``simulate()`` with tabulated and with direct forces (its wall time, setup included;
warm: numba cache loaded, force table in memory, the plant trim memoised; best of 3), and the
same closed loop (plant + actuators + controller, the controller held over each 1 ms sample exactly as in
the kernel) stepped by scipy's ``solve_ivp`` (RK45) between samples over the first 2 s, extrapolated.
Also a plain-Python controller (examples/pi_controller.py, sampled at 1 kHz) on fig3's commands with the
table, and the warm start of ``ahv simulate fig3`` as a subprocess minus the kernel's own run time. Prints
one JSON line. Targets: the paper's controller through the controller interface >= 700x real time on the
table, >= 120x direct; ptsmc_plus on fig3-plus >= 500x on the table; a Python controller at 1 kHz
>= 20x; CLI overhead <= 2 s.

    .venv/bin/python benchmarks/bench_sim.py
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import time

import numpy as np
from scipy.integrate import solve_ivp

from ahv._jit import plain
from ahv.control.ahv_loops import C, new_work
from ahv.control.compiled import controller_step
from ahv.control.interface import N_R, N_Y, R, Y
from ahv.control.ptsmc import KIND, PaperController
from ahv.dynamics import DynamicModel
from ahv.dynamics.actuators import ActuatorParams
from ahv.forces.model import ForceModel
from ahv.sim.closed_loop import N_DIST, N_Z, _derivative
from ahv.sim.scenario import load_scenario
from ahv.sim.simulate import simulate
from ahv.table import cached_table
from ahv.units import DEG


def kernel_rate(scenario, table, repeat: int = 3) -> tuple[float, float]:
    simulate(scenario, table=table)  # warm (compilation, trim)
    best = float("inf")
    for _ in range(repeat):
        r = simulate(scenario, table=table)
        best = min(best, r.info["wall_time_s"])
    return scenario.duration_s / best, best


def solve_ivp_rate(scenario, segment_s: float = 2.0) -> float:
    """The fig3 loop with solve_ivp (RK45, rtol 1e-8) between 1 ms controller samples."""
    r0 = simulate(scenario.model_copy(update={"duration_s": 0.01}))
    fm = ForceModel()
    plant = DynamicModel(scenario.model, fm)
    design = DynamicModel("rigid", fm)
    ap = ActuatorParams().to_array()
    ctrl = PaperController(scenario.controller)
    cp, c = ctrl.parameters(), ctrl.initial_state()
    trim = r0.info["trim"]
    z = np.zeros(N_Z)
    for i, name in enumerate(("V", "alpha", "q", "h", "theta", "eta_f", "eta_f_dot", "eta_a", "eta_a_dot")):
        z[i] = r0[name][0]
    z[9], z[11] = trim["delta_e_deg"] * DEG, trim["phi"]
    cdot, cmd, diag = np.zeros(c.size), np.zeros(2), np.zeros(len(ctrl.channels))
    dist = np.zeros(N_DIST)
    r = np.zeros(N_R)
    r[R.V], r[R.ALPHA] = trim["velocity_m_s"] + 50.0, (trim["alpha_deg"] + 1.0) * DEG
    y = np.full(N_Y, np.nan)
    dt = scenario.dt_s
    work = new_work()

    def measure(z):
        y[:5] = z[:5]
        y[Y.GAMMA], y[Y.DELTA_E], y[Y.PHI], y[Y.PHI_MAX] = z[4] - z[1], z[9], z[11], 0.55
        return y

    # warm: the Python-called specialisations of both kernels compile (or load) outside the timing
    controller_step(KIND, 0.0, measure(z), r, True, cp, c.copy(), cdot, cmd, diag, design.arrays, work)
    arrays = plain(plant.arrays)  # as a kernel called from Python takes them (ahv._jit.plain)
    _derivative(arrays, z, cmd.copy(), 0.0, ap, dist, np.empty(N_Z), np.empty(2))
    t0 = time.perf_counter()
    for k in range(int(segment_s / dt)):
        controller_step(KIND, k * dt, measure(z), r, k == 0, cp, c, cdot, cmd, diag, design.arrays, work)
        c += dt * cdot
        held = cmd.copy()

        def f(t, y, held=held):
            dy = np.empty(N_Z)
            _derivative(arrays, y, held, t, ap, dist, dy, np.empty(2))
            return dy

        z = solve_ivp(f, (k * dt, (k + 1) * dt), z, method="RK45", rtol=1e-8, atol=1e-10).y[:, -1]
    assert np.isfinite(z).all() and c[C.Q_CMD] == c[C.Q_CMD]
    return segment_s / (time.perf_counter() - t0)


def python_controller_rate(table, repeat: int = 3) -> float:
    """fig3's commands flown by the PI example (a plain-Python controller at 1 kHz), table forces."""
    from pathlib import Path

    from ahv.sim.scenario import load_scenario as load

    scenario = load(Path(__file__).resolve().parents[1] / "examples" / "fig3-pi.toml")
    simulate(scenario.model_copy(update={"duration_s": 1.0}), table=table)  # warm
    best = min(simulate(scenario, table=table).info["wall_time_s"] for _ in range(repeat))
    return scenario.duration_s / best


def cli_overhead(kernel_s: float) -> float:
    with tempfile.TemporaryDirectory() as out:
        cmd = [sys.executable, "-m", "ahv", "simulate", "fig3", "--out", out, "--no-plot", "--json"]
        subprocess.run(cmd, capture_output=True, check=False)  # warm the numba cache and the table cache
        t0 = time.perf_counter()
        subprocess.run(cmd, capture_output=True, check=False)
        return time.perf_counter() - t0 - kernel_s


def main() -> dict:
    fig3 = load_scenario("fig3")
    table = cached_table(ForceModel(), progress=False)
    table_rate, table_wall = kernel_rate(fig3, table)
    plus_rate, _ = kernel_rate(load_scenario("fig3-plus"), table)  # ptsmc_plus: beyond the paper
    direct = fig3.model_copy(update={"force_source": "direct"})
    direct_rate, _ = kernel_rate(direct, None)
    ivp_rate = solve_ivp_rate(direct)
    py_rate = python_controller_rate(table)
    result = {
        "table_x_real_time": round(table_rate, 1),
        "ptsmc_plus_fig3_plus_table_x_real_time": round(plus_rate, 1),
        "direct_x_real_time": round(direct_rate, 1),
        "solve_ivp_x_real_time": round(ivp_rate, 3),
        "ratio_direct_kernel_over_solve_ivp": round(direct_rate / ivp_rate, 1),
        "python_controller_1khz_x_real_time": round(py_rate, 1),
        "cli_warm_overhead_s": round(cli_overhead(table_wall), 2),
        "targets": {
            "table_x_real_time": 700,
            "ptsmc_plus_fig3_plus_table_x_real_time": 500,
            "direct_x_real_time": 120,
            "python_controller_1khz_x_real_time": 20,
            "cli_warm_overhead_s": 2.0,
        },
    }
    print(json.dumps(result))
    return result


if __name__ == "__main__":
    main()

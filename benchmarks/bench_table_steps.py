"""How fine the default force table's steps are, re-derived (docs/force-table.md, "Built-in grids" and
"Lookup and out-of-range policy"). Accuracy, not speed: the numbers do not depend on the machine.

``--closed-loop``: fig3 (M 8 / 26 km, dV = +50 m/s, dalpha = +1 deg, 100 s) on tables with the default
grid's steps halved on every axis ("fine"), then the fine grid with one axis at the default step and at
twice it, and the default steps, each against the same run on the direct forces: max |V_table - V_direct|
[m/s] and max |alpha_table - alpha_direct| [deg] over the run (the closed-loop agreement of
tests/test_flight_envelope.py). Each table covers the box the direct run visits plus a margin (and eta = 0,
delta_e = 0, Phi = 0, which the controller's design model looks up, and alpha = 0, where the plant's trim
searches), its nodes on the default grid's
(every variant's nodes start where the default grid's do), so that it interpolates as the full grid of
those steps would. The "default" row is the default table (the same nodes inside the box).

``--weights``: interpolation along one axis only, the other coordinates exact, in boxes around six flexible
trims from M 5 / 22 km to M 10 / 30 km (the size of tests/test_table.py's box around the M 8 / 26 km trim):
each output at a random state from its values at the two neighbouring nodes of that axis, with linear
weights or the table's scaled ones (``ahv.table.kernels.altitude_weights``: pressure-scaled;
``mach_weights``: F ~ M), against the direct value; RMS error in % of each output's scale (max |f|, the
peak-to-peak range for an output that changes sign in the box and for the moment, as tests/test_table.py).
Altitude: linear weights at the former grid's 1.25 km step (nodes 20 + 1.25 k km), linear and
pressure-scaled at the default 6 km (nodes 14 + 6 k km); Mach at the default step 1 (nodes 4 + k), linear
and Mach-scaled.

Prints one JSON line (both parts without an option). About 1-2 minutes on 2 cores once numba's cache is
warm (the tables build in parallel, ~1 s each).

    .venv/bin/python benchmarks/bench_table_steps.py [--closed-loop | --weights]
"""

from __future__ import annotations

import json
import math
import sys
import time

import numpy as np

from ahv.analysis.trim import trim
from ahv.atmosphere import us1976_kernel
from ahv.dynamics import DynamicModel
from ahv.dynamics.eom import S
from ahv.errors import OK
from ahv.forces.model import ForceModel, forces_kernel
from ahv.sim.scenario import load_scenario
from ahv.sim.simulate import simulate
from ahv.table import AXIS_NAMES, GRIDS, TableGrid, build_table
from ahv.table.kernels import altitude_weights, mach_ratios, mach_weights
from ahv.units import DEG

MODEL = ForceModel()
DEFAULT = GRIDS["default"]
MARGIN = {"altitude_m": 500.0, "mach": 0.05, "alpha_deg": 0.5, "eta_f": 1.0, "eta_a": 1.0,
          "delta_e_deg": 1.0, "phi": 0.02}  # fmt: skip
"""Margin around the direct run's range on each axis (the table run strays a little from it)."""


def _grid(factors: list[float]) -> TableGrid:
    """The default grid's box with step ``DEFAULT.step[k] * factors[k]`` on axis k, from the same first node
    (the last node the last one inside the default box)."""
    start, stop, n = [], [], []
    for k in range(7):
        step = DEFAULT.step[k] * factors[k]
        m = math.floor((DEFAULT.stop[k] - DEFAULT.start[k]) / step + 1e-9)
        start.append(DEFAULT.start[k])
        stop.append(DEFAULT.start[k] + m * step)
        n.append(m + 1)
    return TableGrid(tuple(start), tuple(stop), tuple(n))


def _visited_box(run) -> dict[str, tuple[float, float]]:
    c = run.channels
    mach = c["V"] / np.array([us1976_kernel(h)[3] for h in c["h"]])
    values = {"altitude_m": c["h"], "mach": mach, "alpha_deg": c["alpha"] / DEG, "eta_f": c["eta_f"],
              "eta_a": c["eta_a"], "delta_e_deg": c["delta_e"] / DEG, "phi": c["phi"]}  # fmt: skip
    box = {}
    for k, axis in enumerate(AXIS_NAMES):
        lo, hi = float(values[axis].min()) - MARGIN[axis], float(values[axis].max()) + MARGIN[axis]
        if axis in ("alpha_deg", "eta_f", "eta_a", "delta_e_deg", "phi"):
            lo, hi = min(lo, 0.0), max(hi, 0.0)  # the design model's eta, delta_e, Phi = 0; the trim's search
        box[axis] = (max(lo, DEFAULT.start[k]), min(hi, DEFAULT.stop[k]))
    return box


def closed_loop() -> dict:
    scenario = load_scenario("fig3")
    direct = simulate(scenario.model_copy(update={"force_source": "direct"}))
    assert direct.status == "ok", direct.message
    box = _visited_box(direct)
    variants = {"fine": [0.5] * 7}
    for k, axis in enumerate(AXIS_NAMES):
        for factor in (1.0, 2.0):
            f = [0.5] * 7
            f[k] = factor
            variants[f"{axis} x{factor:g}"] = f
    variants["default"] = [1.0] * 7
    rows = {}
    for name, factors in variants.items():
        grid = _grid(factors).subgrid(**box)
        t0 = time.perf_counter()
        table = build_table(MODEL, grid, progress=False)
        build_s = time.perf_counter() - t0
        run = simulate(scenario, table=table)
        row = {"steps": [round(s, 6) for s in grid.step], "nodes": grid.n_nodes, "status": run.status}
        if run.status == "ok":
            row["max_dV_m_s"] = round(float(np.max(np.abs(run.channels["V"] - direct.channels["V"]))), 3)
            da = np.max(np.abs(run.channels["alpha"] - direct.channels["alpha"])) / DEG
            row["max_dalpha_deg"] = round(float(da), 4)
        else:
            row["message"] = run.message
        row["build_s"] = round(build_s, 2)
        rows[name] = row
        print(f"{name}: {json.dumps(row)}", file=sys.stderr, flush=True)
    return {"scenario": "fig3", "box": box, "axes": list(AXIS_NAMES), "variants": rows}


WEIGHT_TRIMS = [(5.0, 22_000.0), (6.5, 24_000.0), (8.0, 20_000.0), (8.0, 26_000.0), (9.0, 28_000.0),
                (10.0, 30_000.0)]  # fmt: skip
"""(Mach, altitude [m]) of the trims whose boxes the weights are measured in."""
HALF_BOX = {"altitude_m": 1000.0, "mach": 0.5, "alpha_deg": 2.0, "eta_f": 4.0, "eta_a": 2.0,
            "delta_e_deg": 4.0, "phi": 0.075}  # fmt: skip
"""Half-widths of the box around a trim: tests/test_table.py's box around the M 8 / 26 km trim."""
OUTPUTS = ["lift", "drag", "moment", "thrust", "N_f", "N_a"]


def _forces(h, mach, alpha_deg, eta_f, eta_a, de_deg, phi) -> np.ndarray | None:
    r = forces_kernel(h, mach * us1976_kernel(h)[3], alpha_deg * DEG, eta_f, eta_a, de_deg * DEG, phi,
                      MODEL.params, np.empty(0))  # fmt: skip
    return np.array(r[:6]) if r[6] == OK else None


def _scales(direct: np.ndarray) -> np.ndarray:
    scale = np.abs(direct).max(axis=0)
    for j in range(6):
        f = direct[:, j]
        if j == 2 or not (f.min() > 0.0 or f.max() < 0.0):
            scale[j] = np.ptp(f)
    return scale


def _one_axis(coords, k, first_node, step, weights) -> np.ndarray | None:
    """Interpolation of the forces at ``coords`` along axis k between its neighbouring nodes."""
    x = coords[k]
    i = math.floor((x - first_node) / step)
    lo_node = first_node + i * step
    t = (x - lo_node) / step
    lo, hi = list(coords), list(coords)
    lo[k], hi[k] = lo_node, lo_node + step
    f_lo, f_hi = _forces(*lo), _forces(*hi)
    if f_lo is None or f_hi is None:
        return None
    if weights == "linear":
        w_lo, w_hi = 1.0 - t, t
    elif weights == "pressure":
        w_lo, w_hi = altitude_weights(t, step)
    else:  # "mach"
        r_lo, r_hi = mach_ratios(i, first_node, step)
        w_lo, w_hi = mach_weights(t, r_lo, r_hi)
    return w_lo * f_lo + w_hi * f_hi


CASES = {
    "altitude linear 1.25 km": (0, 20_000.0, 1250.0, "linear"),
    "altitude linear 6 km": (0, DEFAULT.start[0], DEFAULT.step[0], "linear"),
    "altitude pressure-scaled 6 km": (0, DEFAULT.start[0], DEFAULT.step[0], "pressure"),
    "mach linear 1": (1, DEFAULT.start[1], DEFAULT.step[1], "linear"),
    "mach scaled 1": (1, DEFAULT.start[1], DEFAULT.step[1], "mach"),
}


def weights(n: int = 500) -> dict:
    out: dict = {"outputs": OUTPUTS, "trims": {}, "rms_percent": {}}
    for mach, h in WEIGHT_TRIMS:
        op = trim(DynamicModel("weak"), mach, h)
        centre = {
            "altitude_m": h, "mach": mach, "alpha_deg": op.alpha_deg, "eta_f": float(op.x[S.ETA_F]),
            "eta_a": float(op.x[S.ETA_A]), "delta_e_deg": op.delta_e_deg, "phi": float(op.u[1]),
        }  # fmt: skip
        label = f"M{mach:g}/{h / 1000:g}km"
        out["trims"][label] = {a: round(v, 4) for a, v in centre.items()}
        rng = np.random.default_rng(2026)
        samples = []
        while len(samples) < n:
            c = [centre[a] + rng.uniform(-HALF_BOX[a], HALF_BOX[a]) for a in AXIS_NAMES]
            c[6] = max(c[6], 0.0)
            exact = _forces(*c)
            if exact is None:
                continue
            approx = {name: _one_axis(c, *case) for name, case in CASES.items()}
            if any(a is None for a in approx.values()):
                continue  # a neighbouring node is choked
            samples.append((exact, approx))
        direct = np.array([s[0] for s in samples])
        scale = _scales(direct)
        for name in CASES:
            err = (np.array([s[1][name] for s in samples]) - direct) / scale * 100.0
            rms = np.sqrt((err**2).mean(axis=0))
            out["rms_percent"].setdefault(name, {})[label] = [round(float(x), 3) for x in rms]
    for name, per_trim in out["rms_percent"].items():
        values = np.array(list(per_trim.values()))
        out.setdefault("rms_percent_range", {})[name] = [round(float(values.min()), 3),
                                                         round(float(values.max()), 3)]  # fmt: skip
    return out


def main(argv: list[str]) -> None:
    report: dict = {"benchmark": "table_steps"}
    if "--weights" not in argv:
        report["closed_loop"] = closed_loop()
    if "--closed-loop" not in argv:
        report["weights"] = weights()
    print(json.dumps(report))


if __name__ == "__main__":
    main(sys.argv[1:])

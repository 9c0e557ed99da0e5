"""Speed of the plant FMU (``ahv export-fmu``) under FMPy, against ``ahv simulate`` of the same closed loop.

The closed loop: examples/pi_controller.py's PI law (a Python controller) at a 10 ms sample flying fig3's
commands (dV = +50 m/s, dalpha = +1 deg) on the strong model on the force table from the M 8 / 26 km trim,
100 s. Measured in one run, after one warm-up of each (kernels loaded, trim memoised):

* ``fmu_x_real_time``: simulated over wall time of the loop in Python over FMPy's ``FMU2Slave`` at a 10 ms
  communication step (per step: get the 14 outputs, the controller, set the 2 inputs, ``doStep``) -- target
  >= 100; ``fmu_us_per_step`` the same as microseconds per communication step;
* ``simulate_x_real_time``: ``simulate()`` (what ``ahv simulate`` runs, without its files) of the same
  loop, the controller at ``dt_s = 0.01``; ``fmu_over_simulate``: the FMU loop's wall time over it;
* ``loop_x_real_time``: the same Python loop over ``ClosedLoop.step`` directly (no FMI): what FMI and
  PythonFMU's wrapper add is ``fmu_over_loop``;
* ``instantiate_s``: ``fmi2Instantiate`` to ``fmi2ExitInitializationMode`` (the trim, memoised after the
  first instance in a process, and building the loop).

Prints one JSON line.

    .venv/bin/python benchmarks/bench_fmu.py      # ~30 s once the kernels are cached
"""

from __future__ import annotations

import importlib.util
import json
import tempfile
import time
from pathlib import Path

from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

from ahv.fmu import FmuConfig, build_fmu
from ahv.fmu.config import OUTPUTS
from ahv.units import DEG

ROOT = Path(__file__).resolve().parents[1]
PI = ROOT / "examples" / "pi_controller.py"
H = 0.01
DURATION_S = 100.0


def _pi():
    spec = importlib.util.spec_from_file_location("pi_controller_example", PI)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.PIController(dt_s=H)


def _commands(y: dict[str, float]) -> dict[str, float]:
    return {"V_cmd": y["V"] + 50.0, "V_cmd_dot": 0.0, "alpha_cmd": y["alpha"] + DEG, "alpha_cmd_dot": 0.0,
            "h_cmd": y["h"], "h_cmd_dot": 0.0}  # fmt: skip


class _Trim:
    def __init__(self, u) -> None:
        self.u = tuple(u)


def fly_fmu(fmu: Path, unzipped: str) -> tuple[float, float, float]:
    """(instantiate_s, loop wall time [s], final V) of the PI loop over the FMU."""
    md = read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    t0 = time.perf_counter()
    s = FMU2Slave(guid=md.guid, unzipDirectory=unzipped, modelIdentifier=md.coSimulation.modelIdentifier,
                  instanceName="bench")  # fmt: skip
    s.instantiate()
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    init = time.perf_counter() - t0
    names = [n for n, _, _ in OUTPUTS]
    out_vr = [vr[n] for n in names]
    in_vr = [vr["delta_e_cmd"], vr["phi_cmd"]]
    ctrl = _pi()
    ctrl.reset(_Trim(s.getReal([vr["delta_e_trim"], vr["phi_trim"]])))
    t0 = time.perf_counter()
    y = dict(zip(names, s.getReal(out_vr), strict=True))
    r = _commands(y)
    for k in range(round(DURATION_S / H)):
        s.setReal(in_vr, list(ctrl.step(k * H, y, r)))
        s.doStep(currentCommunicationPoint=k * H, communicationStepSize=H)
        y = dict(zip(names, s.getReal(out_vr), strict=True))
    wall = time.perf_counter() - t0
    s.terminate()
    s.freeInstance()
    return init, wall, y["V"]


def fly_loop() -> tuple[float, float]:
    """(loop wall time [s], final V) of the PI loop over ClosedLoop.step in Python (no FMI)."""
    from ahv.fmu.slave import _Hold
    from ahv.sim.engine import ClosedLoop

    loop = ClosedLoop.from_scenario(FmuConfig().scenario(), controller=_Hold())
    ctrl = _pi()
    ctrl.reset(loop.trim)
    t0 = time.perf_counter()
    y = loop.measurements()
    r = _commands(y)
    for k in range(round(DURATION_S / H)):
        loop.step(*ctrl.step(k * H, y, r), n_samples=round(H / 0.001))
        y = loop.measurements()
    return time.perf_counter() - t0, y["V"]


def fly_simulate() -> tuple[float, float]:
    """(wall time [s], final V) of simulate() of the same loop."""
    from ahv.sim.scenario import Scenario
    from ahv.sim.simulate import simulate

    scenario = Scenario.model_validate({
        "name": "bench-fmu", "model": "strong", "force_source": "table", "duration_s": DURATION_S,
        "dt_s": 0.001, "save_rate_hz": 1.0 / H,
        "commands": {"velocity": [{"type": "step", "time_s": 0.0, "delta_m_s": 50.0}],
                     "alpha": [{"type": "step", "time_s": 0.0, "delta_deg": 1.0}]},
        "controller": {"type": "python", "object": f"{PI}:PIController", "parameters": {"dt_s": H}},
    })  # fmt: skip
    t0 = time.perf_counter()
    result = simulate(scenario)
    return time.perf_counter() - t0, float(result["V"][-1])


def main() -> dict:
    with tempfile.TemporaryDirectory(prefix="bench_fmu_") as tmp:
        fmu = build_fmu(FmuConfig(model="strong", force_source="table"), Path(tmp) / "strong.fmu")
        unzipped = extract(str(fmu), unzipdir=str(Path(tmp) / "unzipped"))
        fly_fmu(fmu, unzipped)  # warm-up: kernels loaded, trim memoised
        fly_simulate()
        init, fmu_wall, v_fmu = fly_fmu(fmu, unzipped)
        sim_wall, v_sim = fly_simulate()
        loop_wall, v_loop = fly_loop()
    out = {
        "duration_s": DURATION_S,
        "communication_step_s": H,
        "fmu_x_real_time": DURATION_S / fmu_wall,
        "fmu_us_per_step": fmu_wall / (DURATION_S / H) * 1e6,
        "simulate_x_real_time": DURATION_S / sim_wall,
        "fmu_over_simulate": fmu_wall / sim_wall,
        "loop_x_real_time": DURATION_S / loop_wall,
        "fmu_over_loop": fmu_wall / loop_wall,
        "instantiate_s": init,
        "final_V_m_s": {"fmu": v_fmu, "simulate": v_sim, "loop": v_loop},
    }
    print(json.dumps(out))
    return out


if __name__ == "__main__":
    main()

"""The plant FMU (ahv.fmu, ``ahv export-fmu``) in a real FMI host: FMPy, in this process.

The FMU's slave runs in the host's Python: here FMPy loads the FMU's wrapper library into the test process,
whose interpreter imports ``ahv`` from the tree under test (``test_the_fmu_runs_the_tree_under_test``).
OMSimulator is skipped where its package cannot be installed (its sdist downloads the binaries from
build.openmodelica.org when it is built).
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
import textwrap
import zipfile
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("pythonfmu")
fmpy = pytest.importorskip("fmpy")

from fmpy import extract, read_model_description  # noqa: E402
from fmpy.fmi1 import FMICallException  # noqa: E402
from fmpy.fmi2 import (  # noqa: E402
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)
from fmpy.validation import validate_fmu  # noqa: E402

from ahv.fmu import FmuConfig, build_fmu  # noqa: E402
from ahv.fmu.config import OUTPUTS  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
PI = ROOT / "examples" / "pi_controller.py"
H = 0.01  # the communication step of the closed-loop tests [s]


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    """Rigid and strong FMUs on the table at M 8 / 26 km (the defaults)."""
    d = tmp_path_factory.mktemp("fmu")
    return {m: build_fmu(FmuConfig(model=m), d / f"{m}.fmu") for m in ("rigid", "strong")}


class Host:
    """An FMU2Slave with its log captured and the variables by name."""

    def __init__(self, fmu: Path, unzipped: Path | None = None, instantiate: bool = True) -> None:
        self.md = read_model_description(str(fmu))
        self.dir = unzipped or Path(extract(str(fmu)))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.log: list[tuple[int, str]] = []
        ident = self.md.coSimulation.modelIdentifier
        self.slave = FMU2Slave(guid=self.md.guid, unzipDirectory=str(self.dir), modelIdentifier=ident,
                               instanceName="ahv")  # fmt: skip
        cb = fmi2CallbackFunctions()
        cb.logger = fmi2CallbackLoggerTYPE(self._log)
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(fmpy.calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(fmpy.free)
        self._cb = cb
        if instantiate:
            self.instantiate()

    def _log(self, env, name, status, category, message) -> None:
        self.log.append((int(status), message.decode()))

    def instantiate(self) -> None:
        self.slave.instantiate(callbacks=self._cb, loggingOn=True)

    def start(self, **params) -> None:
        s = self.slave
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        for name, value in params.items():
            if isinstance(value, str):
                s.setString([self.vr[name]], [value])
            else:
                s.setReal([self.vr[name]], [float(value)])
        s.exitInitializationMode()

    def get(self, *names: str) -> list[float]:
        return self.slave.getReal([self.vr[n] for n in names])

    def outputs(self) -> dict[str, float]:
        names = [n for n, _, _ in OUTPUTS]
        return dict(zip(names, self.get(*names), strict=True))

    def set_inputs(self, delta_e: float, phi: float) -> None:
        self.slave.setReal([self.vr["delta_e_cmd"], self.vr["phi_cmd"]], [delta_e, phi])

    def close(self) -> None:
        self.slave.terminate()
        self.slave.freeInstance()


def pi_controller(**params):
    """examples/pi_controller.py's controller."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("pi_controller_example", PI)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.PIController(**params)


# --- the model description ---
@pytest.mark.parametrize("model", ["rigid", "strong"])
def test_validate_fmu_reports_nothing(fmus, model):
    assert validate_fmu(str(fmus[model])) == []


def test_pythonfmu_alone_still_misses_initial_unknowns(fmus, tmp_path):
    """The workaround's reason: PythonFMU 0.7.0's own description lists no InitialUnknowns (when this fails,
    upstream has fixed it and ahv.fmu.description's ModelStructure part can go)."""
    from pythonfmu import Fmi2Slave

    from ahv.fmu.description import missing_initial_unknowns
    from ahv.fmu.slave import AhvPlant

    with zipfile.ZipFile(fmus["rigid"]) as z:
        z.extractall(tmp_path)
    plant = AhvPlant(instance_name="t", resources=str(tmp_path / "resources"))
    raw = Fmi2Slave.to_xml(plant, {})
    assert missing_initial_unknowns(raw) == [n for n, _, _ in OUTPUTS] + ["delta_e_trim", "phi_trim"]
    assert missing_initial_unknowns(plant.to_xml({})) == []


def test_an_fmu_of_another_interface_is_refused(fmus, tmp_path):
    """The host addresses variables by value reference: an FMU whose description an ahv with other
    variables wrote (here: its recorded list edited) is refused at instantiation, naming the remedy."""
    from ahv.fmu.config import FmuSetupError, variable_names
    from ahv.fmu.slave import AhvPlant

    with zipfile.ZipFile(fmus["rigid"]) as z:
        z.extractall(tmp_path)
    md = read_model_description(str(fmus["rigid"]))
    assert (
        tuple(v.name for v in sorted(md.modelVariables, key=lambda v: v.valueReference)) == variable_names()
    )
    cfg = tmp_path / "resources" / "ahv_fmu.json"
    data = json.loads(cfg.read_text())
    data["variables"] = data["variables"][2:]
    cfg.write_text(json.dumps(data))
    with pytest.raises(FmuSetupError, match="export it again with `ahv export-fmu`"):
        AhvPlant(instance_name="t", resources=str(tmp_path / "resources"))


def test_units_and_start_values_in_the_description(fmus):
    md = read_model_description(str(fmus["strong"]))
    by = {v.name: v for v in md.modelVariables}
    assert (by["V"].unit, by["q"].unit, by["eta_f_dot"].unit, by["phi"].unit) == ("m/s", "rad/s", "1/s", "1")
    assert (by["delta_e_cmd"].causality, by["V"].causality, by["mach"].causality) == (
        "input", "output", "parameter"
    )  # fmt: skip
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate
    assert float(by["mach"].start) == 8.0 and by["model"].start == "strong"
    assert {u.name for u in md.unitDefinitions} == {"1", "m", "m/s", "rad", "rad/s", "rad/s2", "1/s"}
    assert (by["q_dot_dist"].unit, float(by["q_dot_dist"].start)) == ("rad/s2", 0.0)


# --- FMPy ---
def test_the_fmu_runs_the_tree_under_test(fmus):
    host = Host(fmus["rigid"])
    try:
        import ahv.fmu.slave

        entry = sys.modules["ahv_fmu_plant"]  # the FMU's entry script, imported by the wrapper
        assert entry.AhvPlant is ahv.fmu.slave.AhvPlant
        assert Path(ahv.fmu.slave.__file__).resolve().is_relative_to(ROOT / "src")
    finally:
        host.close()


def test_simulate_fmu_holds_the_trim(fmus):
    """With its inputs at their start values (the trim's), the strong FMU stays at the trim for 2 s: the
    trim computed here, apart from the FMU, is where it starts and where it is at 2 s."""
    from ahv.analysis.trim import trim
    from ahv.dynamics import DynamicModel
    from ahv.dynamics.eom import S
    from ahv.forces.model import ForceModel
    from ahv.table import cached_table

    fm = ForceModel()
    op = trim(DynamicModel("strong", fm, table=cached_table(fm, progress=False)), 8.0, 26000.0)
    res = fmpy.simulate_fmu(str(fmus["strong"]), stop_time=2.0, step_size=H, output_interval=H,
                            output=["V", "alpha", "q", "h", "theta", "delta_e", "phi", "eta_f"])  # fmt: skip
    assert res["time"][-1] == pytest.approx(2.0) and len(res) == 201
    for name, index, tol in (("V", S.V, 1e-6), ("alpha", S.ALPHA, 1e-9), ("h", S.H, 1e-6),
                             ("theta", S.THETA, 1e-9), ("eta_f", S.ETA_F, 1e-7)):  # fmt: skip
        np.testing.assert_allclose(res[name], op.x[index], rtol=0, atol=tol, err_msg=name)
    np.testing.assert_allclose(res["q"], 0.0, atol=1e-9)
    np.testing.assert_allclose(res["delta_e"], op.u[0], atol=1e-12)
    np.testing.assert_allclose(res["phi"], op.u[1], atol=1e-12)


def _fly_pi_over_fmu(fmu: Path, duration_s: float, late: bool = False):
    """examples/pi_controller.py's law over the FMU at a 10 ms step: dV = +50 m/s, dalpha = +1 deg from the
    trim (fig3's commands, constant from t = 0). ``late``: apply each command one step late (a broken
    loop, to show the comparison can fail)."""
    from ahv.units import DEG

    host = Host(fmu)
    host.start()
    trim_de, trim_phi = host.get("delta_e_trim", "phi_trim")
    y = host.outputs()
    ctrl = pi_controller(dt_s=H)
    ctrl.reset(type("Trim", (), {"u": (trim_de, trim_phi)})())
    r = {"V_cmd": y["V"] + 50.0, "V_cmd_dot": 0.0, "alpha_cmd": y["alpha"] + 1.0 * DEG, "alpha_cmd_dot": 0.0,
         "h_cmd": y["h"], "h_cmd_dot": 0.0}  # fmt: skip
    rows, pending = [y], (trim_de, trim_phi)
    n = round(duration_s / H)
    for k in range(n):
        u = ctrl.step(k * H, y, r)
        host.set_inputs(*(pending if late else u))
        pending = u
        host.slave.doStep(currentCommunicationPoint=k * H, communicationStepSize=H)
        y = host.outputs()
        rows.append(y)
    host.close()
    return {name: np.array([row[name] for row in rows]) for name in rows[0]}


def test_closed_loop_over_fmu_equals_ahv_simulate(fmus):
    """The PI law flown over the FMU at a 10 ms communication step equals ``ahv simulate`` (its function
    ``simulate``) of the same controller with ``dt_s = 0.01`` on the same plant, to 1e-9 relative.

    Comparable because both integrate the plant with the same RK4 at 1 kHz from the same trim and hold
    the controller's command over each 10 ms sample (simulate: the controller's period, 10 steps; the
    FMU: ``ClosedLoop.step(n_samples=10)``), and the controller sees the same measurements (the sample's)
    and commands (simulate's command profile is the same constant offset from the trim). The comparison can
    fail: applying each command one step late moves the result by far more than the tolerance."""
    from ahv.sim.scenario import Scenario
    from ahv.sim.simulate import simulate

    duration = 20.0
    scenario = Scenario.model_validate({
        "name": "fmu-pi", "model": "strong", "force_source": "table", "duration_s": duration,
        "dt_s": 0.001, "save_rate_hz": 1.0 / H,
        "commands": {"velocity": [{"type": "step", "time_s": 0.0, "delta_m_s": 50.0}],
                     "alpha": [{"type": "step", "time_s": 0.0, "delta_deg": 1.0}]},
        "controller": {"type": "python", "object": f"{PI}:PIController",
                       "parameters": {"dt_s": H}},
    })  # fmt: skip
    ref = simulate(scenario)
    assert ref.status == "ok"
    fmu = _fly_pi_over_fmu(fmus["strong"], duration)
    late = _fly_pi_over_fmu(fmus["strong"], 2.0, late=True)
    assert abs(fmu["V"][-1] - fmu["V"][0]) > 5.0  # the loop moves: the comparison is not of two trims
    for name in ("V", "alpha", "q", "h", "theta", "delta_e", "phi", "eta_f", "eta_a"):
        a, b = fmu[name], np.asarray(ref[name])
        assert a.shape == b.shape, name
        scale = np.max(np.abs(b))
        np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-9 * scale, err_msg=name)
        if name in ("alpha", "delta_e"):  # the broken loop differs by far more
            d = np.max(np.abs(late[name] - b[: late[name].size]))
            assert d > 1e-6 * scale, (name, d)


def test_fmu_state_get_set_repeats_bit_for_bit(fmus):
    """State at 1 s, run to 2 s, set the state back, run again: the same outputs bit for bit (also through
    fmi2SerializeFMUstate / fmi2DeSerializeFMUstate)."""
    host = Host(fmus["strong"])
    host.start()
    de0, phi0 = host.get("delta_e_trim", "phi_trim")

    def run(k0: int, k1: int) -> np.ndarray:
        out = []
        for k in range(k0, k1):
            # a doublet on the elevator and a throttle ramp: the state moves
            host.set_inputs(de0 + 0.01 * math.sin(2.0 * math.pi * k * H), phi0 + 0.02 * k * H)
            host.slave.doStep(currentCommunicationPoint=k * H, communicationStepSize=H)
            out.append(list(host.outputs().values()))
        return np.array(out)

    run(0, 100)
    state = host.slave.getFMUstate()
    first = run(100, 200)
    host.slave.setFMUstate(state)
    np.testing.assert_array_equal(run(100, 200), first)
    blob = host.slave.serializeFMUstate(state)
    again = host.slave.deSerializeFMUstate(blob)
    host.slave.setFMUstate(again)
    np.testing.assert_array_equal(run(100, 200), first)
    assert np.max(np.abs(first[:, 0] - first[0, 0])) > 1e-3  # V moved
    host.slave.freeFMUstate(state)
    host.slave.freeFMUstate(again)
    host.close()


def test_a_step_not_a_multiple_of_1_ms_is_refused(fmus):
    host = Host(fmus["rigid"])
    host.start()
    with pytest.raises(FMICallException) as info:
        host.slave.doStep(currentCommunicationPoint=0.0, communicationStepSize=0.0015)
    assert info.value.status == 2  # fmi2Discard
    assert any("communication step 0.0015 s must be a positive multiple of 0.001 s" in m for _, m in host.log)
    host.slave.freeInstance()


def test_an_envelope_exit_is_an_fmi_status_naming_the_variable(fmus):
    """Full nose-up elevator: alpha leaves the force table's -3..9 deg before the divergence bound (the trim
    alpha + 8 deg = 9.8 deg); doStep returns fmi2Discard and the log names alpha."""
    host = Host(fmus["rigid"])
    host.start()
    _, phi0 = host.get("delta_e_trim", "phi_trim")
    host.set_inputs(-0.5, phi0)
    with pytest.raises(FMICallException) as info:
        for k in range(2000):
            host.slave.doStep(currentCommunicationPoint=k * H, communicationStepSize=H)
    assert info.value.status == 2
    errors = [m for s, m in host.log if s >= 3]
    assert len(errors) == 1 and "envelope" in errors[0] and "variable alpha" in errors[0], host.log
    assert host.slave.getBooleanStatus(3)  # fmi2Terminated
    host.slave.freeInstance()


def test_disturbance_inputs_act_as_held_rates(fmus):
    """A q-dot disturbance input of 0.01 rad/s^2 held for 50 ms from the trim gives q = 0.01 x 0.05 (the
    aerodynamic response changes that by ~1 % this early); an alpha-dot one of 1e-3 rad/s gives
    dalpha = 5e-5 rad. With the disturbance parameter on, a non-zero input is refused."""
    for name, measured, rate in (("q_dot_dist", "q", 0.01), ("alpha_dot_dist", "alpha", 1e-3)):
        host = Host(fmus["rigid"])
        host.start()
        before = host.get(measured)[0]
        host.slave.setReal([host.vr[name]], [rate])
        for k in range(5):
            host.slave.doStep(currentCommunicationPoint=k * H, communicationStepSize=H)
        assert host.get(measured)[0] - before == pytest.approx(rate * 0.05, rel=0.05), name
        host.close()
    host = Host(fmus["rigid"])
    host.slave.setupExperiment(startTime=0.0)
    host.slave.enterInitializationMode()
    host.slave.setBoolean([host.vr["disturbance"]], [True])
    host.slave.exitInitializationMode()
    host.slave.setReal([host.vr["q_dot_dist"]], [0.01])
    with pytest.raises(FMICallException):
        host.slave.doStep(currentCommunicationPoint=0.0, communicationStepSize=H)
    assert any("need the parameter disturbance = false" in m for _, m in host.log), host.log
    host.slave.freeInstance()


HOST_ONLY = textwrap.dedent("""
    import sys
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave
    md = read_model_description({fmu!r})
    s = FMU2Slave(guid=md.guid, unzipDirectory=extract({fmu!r}), modelIdentifier="AhvPlant", instanceName="a")
    assert "ahv" not in sys.modules
    s.instantiate()
    print(sys.modules["ahv"].__file__)
    s.freeInstance()
""")


def test_ahv_fmu_pythonpath_points_the_fmu_at_an_ahv(fmus, tmp_path):
    """A host that has not imported ahv: the FMU imports it from AHV_FMU_PYTHONPATH first (here the tree
    under test, in a process without PYTHONPATH)."""
    import os

    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"} | {
        "AHV_FMU_PYTHONPATH": str(ROOT / "src")
    }
    code = HOST_ONLY.format(fmu=str(fmus["rigid"]))
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, env=env,
                       cwd=tmp_path)  # fmt: skip
    assert r.returncode == 0, r.stderr[-2000:]
    assert Path(r.stdout.strip()).resolve() == ROOT / "src" / "ahv" / "__init__.py"


# --- bad parameters ---
BAD_PARAMETERS = textwrap.dedent("""
    import gc, json, sys
    sys.path.insert(0, {tests!r})
    from test_fmu import Host
    from pathlib import Path
    from fmpy.fmi1 import FMICallException
    out = []
    for attempt in range(3):  # a host that tries again must not crash
        for params in ({{"altitude_m": 37000.0}}, {{"calibration": "no-such-calibration"}}):
            host = Host(Path({fmu!r}))
            try:
                host.start(**params)
                out.append("started")
            except FMICallException as exc:
                out.append([exc.status, [m for s, m in host.log if s >= 3]])
            host.slave.freeInstance()
            gc.collect()
        host = Host(Path({fmu!r}), unzipped=Path({bad_dir!r}), instantiate=False)
        try:
            host.instantiate()
            out.append("instantiated")
        except Exception as exc:
            out.append([str(exc), [m for s, m in host.log]])
        gc.collect()
    print(json.dumps(out))
""")


def test_bad_parameters_fail_initialisation_with_a_message_not_a_crash(fmus, tmp_path):
    """A flight condition that does not trim and an unknown calibration set by the host fail
    fmi2ExitInitializationMode (fmi2Fatal: PythonFMU turns any Python exception into it) with the reason in
    the log; an FMU whose exported parameters are bad (its resources edited) fails fmi2Instantiate. In a
    separate process, three times over, which must exit cleanly."""
    bad_dir = tmp_path / "bad"
    with zipfile.ZipFile(fmus["rigid"]) as z:
        z.extractall(bad_dir)
    cfg = bad_dir / "resources" / "ahv_fmu.json"
    data = json.loads(cfg.read_text())
    data["parameters"]["calibration"] = "no-such-calibration"
    cfg.write_text(json.dumps(data))
    code = BAD_PARAMETERS.format(tests=str(ROOT / "tests"), fmu=str(fmus["rigid"]), bad_dir=str(bad_dir))
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, (r.returncode, r.stderr[-2000:])
    out = json.loads(r.stdout.strip().splitlines()[-1])
    assert len(out) == 9
    for k in range(3):
        no_trim, no_cal, bad_export = out[3 * k : 3 * k + 3]
        assert no_trim[0] == 4 and len(no_trim[1]) >= 1
        assert "no level-flight trim for the rigid model at mach=8, altitude_m=37000" in no_trim[1][0]
        assert no_cal[0] == 4 and "calibration 'no-such-calibration'" in no_cal[1][0]
        assert bad_export[0] == "Failed to instantiate model"
        assert any("no-such-calibration" in m for m in bad_export[1]), bad_export


# --- OMSimulator ---
def test_omsimulator_loads_and_simulates_2_s(fmus, tmp_path):
    oms = pytest.importorskip(
        "OMSimulator",
        reason="OMSimulator is not installed (its 3.0.0.post198 sdist downloads the binaries from "
        "build.openmodelica.org while it builds, which this machine cannot reach)",
    )
    model = oms.CompositeModel if hasattr(oms, "CompositeModel") else None
    if model is None:  # pragma: no cover - only the 3.x API is written here
        pytest.skip("OMSimulator without the 3.x Python API")
    sim = oms.CompositeModel("ahv")  # pragma: no cover - not runnable here (see the skip)
    sim.addComponent("plant", str(fmus["strong"]))
    sim.setStopTime(2.0)
    sim.setFixedStepSize(H)
    sim.instantiate()
    sim.initialize()
    sim.simulate()
    assert sim.getReal("plant.V") == pytest.approx(2392.45, rel=1e-5)
    sim.terminate()
    sim.delete()


# --- the command ---
def _ahv(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "ahv", *args], capture_output=True, text=True, timeout=300)


def test_export_fmu_command(tmp_path):
    out = tmp_path / "sub" / "plant.fmu"
    r = _ahv("export-fmu", "--model", "weak", "--mach", "7.5", "--out", str(out), "--json")
    assert r.returncode == 0, r.stderr
    data = json.loads(r.stdout)
    assert data["fmu"] == str(out) and out.is_file() and data["model"] == "weak" and data["mach"] == 7.5
    md = read_model_description(str(out))
    start = {v.name: v.start for v in md.modelVariables}
    assert (start["model"], start["force_source"], float(start["mach"])) == ("weak", "table", 7.5)


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (("--calibration", "no-such-calibration"), "calibration 'no-such-calibration'"),
        (("--altitude-m", "37000"), "no level-flight trim for the strong model at mach=8, altitude_m=37000"),
        (("--model", "flexible"), "model: Input should be 'rigid', 'weak' or 'strong'"),
        (("--out", "plant.zip"), "an FMU's file name must end in .fmu"),
    ],
)
def test_export_fmu_bad_input_is_one_line_exit_2(tmp_path, args, needle):
    r = _ahv("export-fmu", "--out", str(tmp_path / "p.fmu"), *args)
    assert r.returncode == 2, (r.returncode, r.stderr)
    assert "Traceback" not in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert r.stderr.startswith("ahv: error: ") and needle in r.stderr, r.stderr


def test_the_cli_does_not_import_the_fmu_libraries():
    code = "import sys, ahv.cli.app; print([m for m in ('pythonfmu', 'fmpy', 'ahv.fmu') if m in sys.modules])"
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and r.stdout.strip() == "[]", (r.stdout, r.stderr)

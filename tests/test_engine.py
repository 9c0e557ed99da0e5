"""The closed loop as an engine (ahv.sim.engine.ClosedLoop): run, step, snapshot / restore, status, the
controller registry's dispatch, and the bundles the kernel takes.

Exact equality (``assert_array_equal``) is asserted where the *same* compiled kernel runs the same
arithmetic (a run against itself stopped and continued, or fed the same commands); results of separately
compiled kernels are compared elsewhere within ulps (tests/compare.py).
"""

from __future__ import annotations

import numpy as np
import pytest

from ahv.control.interface import CompiledController, ControllerSetup
from ahv.control.ptsmc import PaperController, PTSMCConfig
from ahv.control.registry import BY_NAME, CONTROLLER_TYPES, REGISTRY
from ahv.dynamics import DynamicModel, PlantFactors
from ahv.errors import UNKNOWN_CONTROLLER, ConfigError, InputError
from ahv.sim.closed_loop import BASE_CHANNELS, CH
from ahv.sim.engine import ClosedLoop
from ahv.sim.scenario import load_scenario
from ahv.sim.simulate import simulate

PLANT = ("V", "alpha", "q", "h", "theta", "eta_f", "eta_f_dot", "eta_a", "eta_a_dot", "delta_e", "phi")


def scenario(name="fig3", **update):
    """A built-in scenario with top-level fields replaced, validated again."""
    from ahv.sim.scenario import Scenario

    return Scenario.model_validate({**load_scenario(name).model_dump(), **update})


def _same(a, b, names):
    for name in names:
        np.testing.assert_array_equal(a[name], b[name], err_msg=name)


@pytest.mark.parametrize("source", ["table", "direct"])
def test_run_equals_simulate(source):
    s = scenario(force_source=source, duration_s=20.0)
    loop = ClosedLoop.from_scenario(s)
    assert loop.status.kind == "running" and loop.t == 0.0
    assert loop.run(20.0).kind == "ok" and loop.t == pytest.approx(20.0)
    a, b = loop.result(), simulate(s)
    assert a.status == b.status == "ok" and a.names == b.names
    _same(a, b, a.names)


@pytest.mark.parametrize(("name", "controller"), [("fig4", None), ("fig3-plus", None), ("fig3", "lqr")])
def test_snapshot_then_restore_continues_bit_for_bit(name, controller):
    from ahv.control.lqr import LQRConfig

    s = scenario(name, duration_s=10.0)
    ctrl = LQRConfig() if controller == "lqr" else None
    straight = ClosedLoop.from_scenario(s, controller=ctrl)
    straight.run(4.0)
    snap = straight.snapshot()
    straight.run(6.0)
    once = straight.result()
    straight.restore(snap)
    assert straight.t == pytest.approx(4.0) and straight.status.kind == "running"
    straight.run(6.0)
    again = straight.result()
    _same(once, again, once.names)
    # and a loop that never stopped gives the same rows
    whole = ClosedLoop.from_scenario(s, controller=ctrl)
    whole.run()
    _same(once, whole.result(), once.names)


def test_stepping_with_a_built_in_controllers_commands_reproduces_its_run():
    """``step()`` holds the caller's commands: fed the commands the paper's controller gave at each 1-ms
    sample (saved at 1 kHz), the plant flies the same run bit for bit; the controller's channels are NaN."""
    s = scenario(duration_s=0.5, save_rate_hz=1000.0)
    fused = simulate(s)
    loop = ClosedLoop.from_scenario(s)
    commands = list(zip(fused["delta_e_cmd"][:-1], fused["phi_cmd"][:-1], strict=True))
    for de, ph in commands[:-1]:
        assert loop.step(de, ph).kind == "running"
    assert loop.step(*commands[-1]).kind == "ok"  # the last sample's row completes the run, commands held
    stepped = loop.result()
    assert stepped.t.size == fused.t.size == 501
    _same(stepped, fused, PLANT + ("phi_limit", "phi_limit_est", "lift", "thrust"))
    for name in ("delta_e_cmd", "phi_cmd"):
        np.testing.assert_array_equal(stepped[name][:-1], fused[name][:-1])
        assert stepped[name][-1] == stepped[name][-2]
    assert np.all(np.isnan(stepped["sigma_V"]))


def test_step_holds_for_n_samples_and_measures():
    s = scenario(duration_s=1.0)
    loop = ClosedLoop.from_scenario(s)
    y0 = loop.measurements()
    assert set(y0) == {"V", "alpha", "q", "h", "theta", "gamma", "delta_e", "phi", "phi_max"}
    assert y0["V"] == pytest.approx(loop.trim.x[0], rel=1e-15) and y0["phi_max"] == 0.55
    assert loop.commands()["V_cmd"] == pytest.approx(y0["V"] + 50.0, rel=1e-15)
    loop.step(loop.trim.u[0], 0.4, n_samples=100)
    assert loop.t == pytest.approx(0.1)
    assert loop.measurements()["phi"] > loop.trim.u[1]  # the throttle moved towards the held 0.4
    assert loop.state["phi"] == loop.measurements()["phi"]
    with pytest.raises(InputError, match="n_samples=0"):
        loop.step(0.0, 0.3, n_samples=0)
    with pytest.raises(InputError, match="must be finite"):
        loop.step(np.nan, 0.3)
    with pytest.raises(InputError, match="duration_s=0.0005"):
        loop.run(0.0005)
    loop.run()
    assert loop.status.kind == "ok" and loop.run().kind == "ok"  # complete: nothing more happens


def test_reset_goes_back_to_the_trim():
    loop = ClosedLoop.from_scenario(scenario(duration_s=2.0))
    first = (loop.run(), loop.result())
    loop.reset()
    assert loop.t == 0.0 and loop.result().t.size == 0
    loop.run()
    _same(first[1], loop.result(), BASE_CHANNELS)


def test_a_python_controller_is_asked_by_run_and_answered_by_step():
    class Hold:
        channels = ("n_calls",)

        def reset(self, trim):
            self.u, self.n = tuple(float(x) for x in trim.u), 0

        def step(self, t, y, r):
            self.n += 1
            return self.u

        def diagnostics(self):
            return (self.n,)

    loop = ClosedLoop.from_scenario(scenario(duration_s=0.1), controller=Hold())
    loop.run(0.05)
    assert loop.controller.n == 50
    snap = loop.snapshot()
    loop.run()
    assert loop.controller.n == 101 and loop.result()["n_calls"][-1] == 101
    loop.restore(snap)  # the controller object comes back too (a deep copy)
    assert loop.controller.n == 50
    loop.run()
    assert loop.controller.n == 101


def test_an_envelope_exit_is_a_status_naming_the_variable():
    s = scenario(flight={"mach": 10.8, "altitude_m": 30_000.0}, duration_s=1.0)
    s = s.model_copy(update={"initial_offset": s.initial_offset.model_copy(update={"V_m_s": 100.0})})
    loop = ClosedLoop.from_scenario(s)
    status = loop.run()
    assert status.kind == "envelope" and status.stopped
    assert status.detail["variable"] == "mach" and status.detail["valid_range"] == [4.0, 11.0]
    assert "mach=11.13" in status.message
    assert loop.step(0.0, 0.2).kind == "envelope"  # a stopped run stays stopped
    assert loop.result().status == "envelope"


# --- the controller registry ------------------------------------------------------------------------------
def test_the_registry_is_the_one_list_of_controller_types():
    from ahv.sim.scenario import Scenario

    assert CONTROLLER_TYPES == tuple(t.name for t in REGISTRY) == ("ptsmc", "ptsmc_plus", "lqr", "python")
    for entry in REGISTRY:  # the scenario schema takes every registered configuration
        cfg = entry.config() if entry.name != "python" else entry.config(object="m.py:C")
        assert Scenario(name="x", controller=cfg).controller.type == entry.name
    kinds = [t.controller.kind for t in REGISTRY if t.controller is not None]
    assert len(set(kinds)) == len(kinds)  # one kernel per kind
    with pytest.raises(
        ConfigError, match="tag 'pid' .* expected tags: 'ptsmc', 'ptsmc_plus', 'lqr', 'python'"
    ):
        Scenario.from_toml_string('name = "x"\n[controller]\ntype = "pid"\n')


@pytest.mark.parametrize("name", [t.name for t in REGISTRY if t.controller is not None])
def test_every_registered_kind_reaches_its_kernel(name):
    """Each compiled controller's kind has its branch in controller_step: a short run is ok and saves the
    controller's own channels (no UNKNOWN_CONTROLLER)."""
    entry = BY_NAME[name]
    s = scenario("fig3-plus" if name == "ptsmc_plus" else "fig3", duration_s=0.05)
    r = simulate(s, controller=entry.config())
    assert r.status == "ok", r.message
    assert r.info["controller"] == name
    own = entry.controller.channels
    assert r.names[len(BASE_CHANNELS) :] == own and np.all(np.isfinite(r[own[0]]))


def test_an_unregistered_kind_gets_its_own_message():
    class Unknown(PaperController):
        kind = 99
        name = "unknown"

    r = simulate(scenario(duration_s=0.05), controller=Unknown(PTSMCConfig()))
    assert r.status == "error"
    assert "controller kind 99 (Unknown) has no branch in ahv.control.compiled.controller_step" in r.message
    assert UNKNOWN_CONTROLLER not in (0, 1, 8)  # distinct from OK, NONFINITE, DIVERGED
    assert isinstance(Unknown(), CompiledController)


# --- the bundles ----------------------------------------------------------------------------------------
def test_the_plant_takes_its_factors_and_nothing_else_writes_its_parameters():
    from ahv.dynamics.eom import DP

    nominal = DynamicModel("strong")
    heavy = DynamicModel("strong", factors=PlantFactors(mass=1.05, inertia=0.95, density=1.1))
    assert heavy.dp[DP.M] == pytest.approx(1.05 * nominal.dp[DP.M], rel=1e-15)
    assert heavy.dp[DP.IY] == pytest.approx(0.95 * nominal.dp[DP.IY], rel=1e-15)
    assert heavy.dp[DP.K_RHO] == 1.1
    with pytest.raises(ValueError, match="read-only"):
        heavy.dp[DP.M] = 1.0
    assert heavy.arrays.model == 2 and heavy.arrays.dp is heavy.dp
    with pytest.raises(ConfigError, match=r"PlantFactors.mass=2.0 must be in \[0.5, 1.5\]"):
        PlantFactors(mass=2.0)


def test_saved_channel_layout_is_named():
    assert [CH[name.upper()] for name in BASE_CHANNELS] == list(range(len(BASE_CHANNELS)))
    assert BASE_CHANNELS[CH.PHI_LIMIT_EST] == "phi_limit_est"


def test_the_setup_carries_the_scenarios_actuators():
    s = scenario(duration_s=0.05)
    narrow = s.model_copy(update={"actuators": s.actuators.model_copy(update={"delta_e_max_deg": 20.0})})
    loop = ClosedLoop.from_scenario(narrow)
    assert loop.scenario.actuators.delta_e_max_deg == 20.0
    assert isinstance(ControllerSetup(trim=loop.trim, design=loop.design, dt_s=0.001), ControllerSetup)

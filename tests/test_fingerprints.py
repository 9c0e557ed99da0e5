"""Fingerprints of every built-in closed-loop scenario: a few channels at a few times, pinned.

What they guard: the refactors of the closed loop (the engine, the bundles, the controller registry) must
not change any built-in run. Each scenario runs on the force table and on the direct forces with its own
controller -- the paper's (fig2a-c, fig3, fig4), ``ptsmc_plus`` (fig3-plus, fig4-plus, climb-accelerate) --
and fig3 and fig4 also with the LQR baseline. The values in ``tests/data/fingerprints.json`` were computed
by this file (``python tests/test_fingerprints.py --write``) at the commit the file names.

Tolerance (the compile-order tolerance of the closed-loop tests, tests/test_controllers.py): the same code
compiled in another order, or on another CPU's libm, differs in the last bits of a kernel, and the
sliding-mode loops amplify those bits. Measured here by shifting the initial velocity by two ulps
(``V_m_s = 1e-12``, :func:`ulp_spread`, recorded for every run in the data file): at the fingerprint times
every pinned channel moved by at most 3.2e-10 of its scale (V, h: the value; alpha, theta, eta, delta_e,
phi: the channel's range over the run); the chattering pitch rate far more, so q is not pinned. A pinned
value must agree within ``RTOL`` = 1e-7 of that scale: 300 times the largest two-ulp spread, and below what
a change of the code does -- a gain of the paper's controller changed in its last printed digit leaves the
tolerance 5 to 9e4 times (:func:`test_a_gain_changed_in_its_last_digit_fails_the_fingerprint`).
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "tests" / "data" / "fingerprints.json"
RTOL = 1e-7
"""Agreement asked of a pinned value, relative to the channel's scale (module docstring)."""
CHANNELS = ("V", "alpha", "h", "theta", "eta_f", "eta_a", "delta_e", "phi")
"""Pinned channels (the pitch rate q chatters: its last bits are not reproducible, module docstring)."""
RANGE_SCALED = ("alpha", "theta", "eta_f", "eta_a", "delta_e", "phi")
"""Channels whose scale is their range over the run (the others: their value)."""
TIMES_S = (1.0, 10.0, 50.0)
"""Fingerprint times [s], and the run's last sample."""
RUNS = [
    # (scenario, controller override or None)
    ("fig2a", None),
    ("fig2b", None),
    ("fig2c", None),
    ("fig3", None),
    ("fig4", None),
    ("fig3-plus", None),
    ("fig4-plus", None),
    ("climb-accelerate", None),
    ("fig3", "lqr"),
    ("fig4", "lqr"),
]
SOURCES = ("table", "direct")


def run_id(scenario: str, controller: str | None, source: str) -> str:
    return f"{scenario}{'+' + controller if controller else ''}/{source}"


def simulate_run(scenario: str, controller: str | None, source: str, **updates):
    """The built-in ``scenario`` on ``source`` with its own controller (or ``controller``)."""
    from ahv.control.lqr import LQRConfig
    from ahv.sim.scenario import load_scenario
    from ahv.sim.simulate import simulate

    s = load_scenario(scenario).model_copy(update={"force_source": source, **updates})
    return simulate(s, controller=LQRConfig() if controller == "lqr" else None)


def fingerprint(result) -> dict:
    """The pinned channels at :data:`TIMES_S` and the last sample, with each channel's scale."""
    t = result.t
    idx = [int(np.argmin(np.abs(t - ts))) for ts in TIMES_S if ts <= t[-1]] + [t.size - 1]
    out = {"status": result.status, "t_s": [float(t[i]) for i in idx]}
    for name in CHANNELS:
        x = result.channels[name]
        scale = float(np.ptp(x)) if name in RANGE_SCALED else float(np.max(np.abs(x)))
        out[name] = {"values": [float(x[i]) for i in idx], "scale": scale}
    return out


def ulp_spread(scenario: str, controller: str | None, source: str) -> dict[str, float]:
    """Largest change of each pinned channel at the fingerprint times, in units of its scale, when the
    initial velocity moves by two ulps (~4.5e-13 m/s at 2400 m/s): the size of a compile-order difference."""
    from ahv.sim.scenario import InitialOffset

    a = fingerprint(simulate_run(scenario, controller, source))
    b = fingerprint(simulate_run(scenario, controller, source, initial_offset=InitialOffset(V_m_s=1e-12)))
    return {
        c: float(np.max(np.abs(np.subtract(a[c]["values"], b[c]["values"]))) / a[c]["scale"])
        for c in CHANNELS
    }


def _pinned() -> dict:
    return json.loads(DATA.read_text())


@pytest.mark.slow
@pytest.mark.parametrize("source", SOURCES)
@pytest.mark.parametrize(
    ("scenario", "controller"), RUNS, ids=[f"{s}{'+' + c if c else ''}" for s, c in RUNS]
)
def test_builtin_scenario_matches_its_fingerprint(scenario, controller, source):
    pinned = _pinned()["runs"][run_id(scenario, controller, source)]
    now = fingerprint(simulate_run(scenario, controller, source))
    assert now["status"] == pinned["status"] == "ok"
    np.testing.assert_array_equal(now["t_s"], pinned["t_s"])
    for name in CHANNELS:
        ref = pinned[name]
        tol = RTOL * ref["scale"]
        err = np.abs(np.subtract(now[name]["values"], ref["values"]))
        assert np.all(err <= tol), (
            f"{run_id(scenario, controller, source)} {name} at t = {now['t_s']} s: {now[name]['values']} vs "
            f"pinned {ref['values']} (|diff| {err.max():.3g} > {tol:.3g} = {RTOL:g} x scale "
            f"{ref['scale']:.6g})"
        )


def test_every_builtin_closed_loop_scenario_is_fingerprinted():
    from ahv.sim.scenario import list_scenarios

    pinned = _pinned()["runs"]
    assert {s for s, _ in RUNS} == set(list_scenarios())
    assert set(pinned) == {run_id(s, c, src) for s, c in RUNS for src in SOURCES}


@pytest.mark.slow
def test_the_tolerance_is_a_hundred_times_the_two_ulp_spread():
    """The tolerance's own measurement, on the run the sliding mode makes most sensitive (fig3 on the
    table): a two-ulp change of the initial state stays 100 x inside ``RTOL``."""
    spread = ulp_spread("fig3", None, "table")
    assert max(spread.values()) <= RTOL / 100.0, spread


def _excess(now: dict, pinned: dict) -> float:
    """Largest |now - pinned| over the pinned channels and times, in units of the tolerance."""
    return max(
        float(np.max(np.abs(np.subtract(now[c]["values"], pinned[c]["values"]))))
        / (RTOL * pinned[c]["scale"])
        for c in CHANNELS
    )


@pytest.mark.slow
@pytest.mark.parametrize(
    ("loop", "gain", "value"),
    [
        # paper Tables 3-4 as printed (ahv.control.smc): each changed in its last printed digit
        ("velocity", "gamma1", 1.002),  # 1.001
        ("velocity", "k2", 0.006),  # 0.005
        ("alpha", "gamma2", 0.66),  # 0.65
        ("alpha", "mu", 56.0),  # 55
        ("pitch", "eta", 0.96),  # 0.95
        ("pitch", "lam", 11.0),  # 10
    ],
)
def test_a_gain_changed_in_its_last_digit_fails_the_fingerprint(loop, gain, value):
    """The fingerprints can fail: fig3 on the table with one gain of the paper's controller changed in its
    last printed digit leaves the tolerance (measured: 5x for the velocity loop's gamma1 1.001 -> 1.002,
    whose term k1 sig^gamma1 is 1e-4 of the law; 9e2-9e4 x for the other five)."""
    from ahv.control.ptsmc import PTSMCConfig
    from ahv.sim.scenario import load_scenario

    s = load_scenario("fig3")
    changed = s.model_copy(update={"controller": PTSMCConfig(gains={loop: {gain: value}})})
    from ahv.sim.simulate import simulate

    excess = _excess(fingerprint(simulate(changed)), _pinned()["runs"]["fig3/table"])
    print(f"{loop}.{gain} = {value}: {excess:.3g} x the tolerance")
    assert excess > 1.0


def _write() -> None:
    """Recompute every fingerprint and the two-ulp spread; write :data:`DATA` with the commit."""
    rev = subprocess.run(
        ["git", "rev-parse", "HEAD"], cwd=ROOT, capture_output=True, text=True
    ).stdout.strip()
    dirty = subprocess.run(["git", "status", "--porcelain", "src"], cwd=ROOT, capture_output=True, text=True)
    if dirty.stdout.strip():
        sys.exit("src/ has uncommitted changes: pin fingerprints from a commit")
    runs, spreads = {}, {}
    for scenario, controller in RUNS:
        for source in SOURCES:
            key = run_id(scenario, controller, source)
            runs[key] = fingerprint(simulate_run(scenario, controller, source))
            spreads[key] = ulp_spread(scenario, controller, source)
            print(key, runs[key]["status"], {c: f"{v:.1e}" for c, v in spreads[key].items()}, flush=True)
    DATA.write_text(
        json.dumps({"commit": rev, "two_ulp_spread": spreads, "runs": runs}, indent=1, sort_keys=True) + "\n"
    )


if __name__ == "__main__":
    if sys.argv[1:] == ["--write"]:
        _write()
    else:
        sys.exit("usage: python tests/test_fingerprints.py --write")


@pytest.mark.parametrize(
    ("scenario", "settle_s", "phi_limited_s"),
    [("fig3", 52.5, 47.52), ("fig4", 56.1, 33.98)],
)
def test_the_side_effects_docs_dynamics_md_quotes(scenario, settle_s, phi_limited_s):
    """docs/dynamics.md, "Calibration of the open choices towards Table 1": with the default viscous
    friction and eta_c = 0.82 the paper's controller settles fig3's velocity within 1 m/s after 52.5 s (the
    paper: 40-50 s) with Phi at its 0.55 limit for 47.5 s, fig4's after 56.1 s (direct forces; measured
    2026-12-25; the doc rounds to 0.1 s: that is the tolerance, 5 of fig3's 10-ms samples)."""
    from ahv.sim.metrics import compute_metrics

    result = simulate_run(scenario, None, "direct")
    assert compute_metrics(result)["V_settling_time_1ms_s"] == pytest.approx(settle_s, abs=0.05)
    phi, dt = result["phi"], np.diff(result.t)
    assert float(np.sum(dt[phi[:-1] >= 0.55 - 1e-6])) == pytest.approx(phi_limited_s, abs=0.1)

"""compute_metrics against analytic signals: first- and second-order step responses, clipped ramps, IAE."""

import math

import numpy as np
import pytest

from ahv.dynamics.actuators import ActuatorParams
from ahv.errors import ConfigError
from ahv.sim.metrics import METRIC_UNITS, compute_metrics
from ahv.sim.results import SimResult
from ahv.units import DEG

TAU = 2.0  # s
V0, DV = 2400.0, 100.0  # m/s
A0, DA = 0.03, 1.0 * DEG  # rad


def first_order(t, y0, delta, tau=TAU, t_step=0.0):
    """Step response of a first-order lag to a step of ``delta`` at ``t_step``."""
    s = np.clip(t - t_step, 0.0, None)
    return y0 + delta * (1.0 - np.exp(-s / tau))


def second_order(t, zeta, wn=1.0):
    """Unit step response of wn^2 / (s^2 + 2 zeta wn s + wn^2), 0 < zeta < 1."""
    wd = wn * math.sqrt(1.0 - zeta**2)
    return 1.0 - np.exp(-zeta * wn * t) * (np.cos(wd * t) + zeta / math.sqrt(1.0 - zeta**2) * np.sin(wd * t))


def lag_result(n=60_001, duration_s=60.0, t_step=0.0, dv=DV, da=DA):
    t = np.linspace(0.0, duration_s, n)
    step = (t >= t_step).astype(float)
    return SimResult(
        t,
        {
            "V": first_order(t, V0, dv, t_step=t_step),
            "V_cmd": V0 + dv * step,
            "alpha": first_order(t, A0, da, t_step=t_step),
            "alpha_cmd": A0 + da * step,
        },
    )


def test_keys_units_and_missing_channels_give_nan():
    m = compute_metrics(SimResult(np.linspace(0.0, 1.0, 11), {}, status="diverged"))
    assert set(m) == set(METRIC_UNITS)
    assert m["status"] == "diverged"
    assert all(math.isnan(v) for k, v in m.items() if k != "status")


def test_first_order_step_rise_settling_iae_ise():
    m = compute_metrics(lag_result())
    # 10-90 % rise of a first-order lag: tau ln 9 = 2.197 tau; 2 % settling: tau ln 50 = 3.912 tau
    assert m["V_rise_time_s"] == pytest.approx(TAU * math.log(9.0), rel=1e-6)
    assert m["V_settling_time_s"] == pytest.approx(TAU * math.log(50.0), rel=1e-6)
    # absolute 1 m/s band of a 100 m/s step: 100 exp(-t/tau) = 1 -> tau ln 100
    assert m["V_settling_time_1ms_s"] == pytest.approx(TAU * math.log(100.0), rel=1e-6)
    assert m["V_overshoot_percent"] == 0.0
    assert m["final_V_error_m_s"] == pytest.approx(-DV * math.exp(-60.0 / TAU), abs=1e-9)
    # IAE of an exponential error Delta exp(-t/tau) is tau Delta; ISE is tau Delta^2 / 2 (to e^-30)
    assert m["V_iae"] == pytest.approx(TAU * DV, rel=1e-6)
    assert m["V_ise"] == pytest.approx(TAU * DV**2 / 2.0, rel=1e-6)
    # alpha: 1 deg step, absolute 0.05 deg band -> tau ln 20; IAE in deg s, ISE in deg^2 s
    assert m["alpha_rise_time_s"] == pytest.approx(TAU * math.log(9.0), rel=1e-6)
    assert m["alpha_settling_time_s"] == pytest.approx(TAU * math.log(20.0), rel=1e-6)
    assert m["alpha_overshoot_deg"] == 0.0
    assert m["alpha_iae_deg_s"] == pytest.approx(TAU * 1.0, rel=1e-6)
    assert m["alpha_ise"] == pytest.approx(TAU / 2.0, rel=1e-6)
    assert m["final_alpha_error_deg"] == pytest.approx(-math.exp(-30.0), abs=1e-12)
    assert m["status"] == "ok"


def test_times_are_measured_from_a_late_step_and_a_negative_step_works():
    m = compute_metrics(lag_result(t_step=7.5, dv=-DV, da=-DA))
    assert m["V_rise_time_s"] == pytest.approx(TAU * math.log(9.0), rel=1e-6)
    assert m["V_settling_time_s"] == pytest.approx(TAU * math.log(50.0), rel=1e-6)
    assert m["alpha_settling_time_s"] == pytest.approx(TAU * math.log(20.0), rel=1e-6)
    # the step falls on a sample: the trapezoidal rule adds half a sample interval of the jump
    assert m["V_iae"] == pytest.approx(TAU * DV + 0.5 * 0.001 * DV, rel=1e-6)


def test_band_fraction_sets_the_relative_band():
    m = compute_metrics(lag_result(), band_fraction=0.05)
    assert m["V_settling_time_s"] == pytest.approx(TAU * math.log(20.0), rel=1e-6)
    with pytest.raises(ConfigError, match="band_fraction"):
        compute_metrics(lag_result(), band_fraction=0.0)


@pytest.mark.parametrize("zeta", [0.2, 0.5, 0.7])
def test_second_order_overshoot(zeta):
    t = np.linspace(0.0, 60.0, 60_001)
    y = second_order(t, zeta)
    r = SimResult(
        t,
        {
            "V": V0 + DV * y,
            "V_cmd": np.full_like(t, V0 + DV),
            "alpha": A0 + DA * y,
            "alpha_cmd": np.full_like(t, A0 + DA),
        },
    )
    m = compute_metrics(r)
    expected = math.exp(-zeta * math.pi / math.sqrt(1.0 - zeta**2))
    assert m["V_overshoot_percent"] == pytest.approx(100.0 * expected, rel=1e-5)
    assert m["alpha_overshoot_deg"] == pytest.approx(1.0 * expected, rel=1e-5)
    # the 2 % settling time lies inside the classic envelope bound ln(50 / sqrt(1 - zeta^2)) / (zeta wn)
    assert 0.0 < m["V_settling_time_s"] <= math.log(50.0 / math.sqrt(1.0 - zeta**2)) / zeta + 1e-3


def test_unsettled_run_gives_nan_settling_time():
    r = lag_result(duration_s=5.0, n=5001)  # stops at 2.5 tau: 8 % error left
    m = compute_metrics(r)
    assert math.isnan(m["V_settling_time_s"]) and math.isnan(m["alpha_settling_time_s"])
    assert m["V_rise_time_s"] == pytest.approx(TAU * math.log(9.0), rel=1e-6)
    assert m["final_V_error_m_s"] == pytest.approx(-DV * math.exp(-2.5), rel=1e-9)


def test_no_commanded_change_gives_nan_rise_and_reports_peak_deviation():
    t = np.linspace(0.0, 10.0, 1001)
    r = SimResult(t, {"alpha": A0 + 0.1 * DEG * np.sin(t), "alpha_cmd": np.full_like(t, A0)})
    m = compute_metrics(r)
    assert math.isnan(m["alpha_rise_time_s"])
    assert m["alpha_overshoot_deg"] == pytest.approx(0.1, rel=1e-4)


def test_position_saturation_time_of_clipped_ramps():
    dt = 0.001
    t = np.arange(0.0, 10.0 + dt / 2, dt)
    act = ActuatorParams()
    # delta_e ramps at 10 deg/s from 0 and clips at +30 deg at t = 3 s: 7 s at the limit
    de = np.clip(10.0 * DEG * t, act.delta_e_min, act.delta_e_max)
    # Phi falls at 0.1 /s from 0.75: clipped at the upper limit 0.55 until t = 2 s, at the lower limit 0 from
    # t = 7.5 s: 4.5 s at a limit
    phi = np.clip(0.75 - 0.1 * t, act.phi_min, act.phi_max)
    m = compute_metrics(SimResult(t, {"delta_e": de, "phi": phi}))
    assert m["delta_e_saturation_time_s"] == pytest.approx(7.0, abs=2 * dt)
    assert m["phi_saturation_time_s"] == pytest.approx(4.5, abs=2 * dt)
    # total travel from positions when no rate channel exists: 30 deg and 0.55
    assert m["delta_e_effort"] == pytest.approx(30.0 * DEG, rel=1e-9)
    assert m["phi_effort"] == pytest.approx(0.55, rel=1e-9)
    # inside the limits: no saturation
    m = compute_metrics(SimResult(t, {"delta_e": 0.5 * de, "phi": 0.05 + 0.5 * phi}))
    assert m["delta_e_saturation_time_s"] == 0.0 and m["phi_saturation_time_s"] == 0.0


def test_rate_saturation_time_and_effort_from_rates():
    dt = 0.001
    t = np.arange(0.0, 4.0 + dt / 2, dt)
    # elevator rate at the 100 deg/s limit for 1 s, then 99 deg/s (inside the 0.5 % tolerance: counts),
    # then 90 deg/s (does not count); Phi rate -5 /s for 0.5 s then 0
    de_rate = np.select([t < 1.0, t < 2.0, t < 3.0], [100.0 * DEG, 99.6 * DEG, -90.0 * DEG], 0.0)
    phi_rate = np.where(t < 0.5, -5.0, 0.0)
    r = SimResult(t, {"delta_e_dot": de_rate, "phi_dot": phi_rate})
    m = compute_metrics(r)
    assert m["delta_e_rate_saturation_time_s"] == pytest.approx(2.0, abs=2 * dt)
    assert m["phi_rate_saturation_time_s"] == pytest.approx(0.5, abs=2 * dt)
    # effort = integral of |rate|: (100 + 99.6 + 90) deg and 2.5
    assert m["delta_e_effort"] == pytest.approx(289.6 * DEG, rel=1e-3)
    assert m["phi_effort"] == pytest.approx(2.5, abs=5.0 * dt)
    assert math.isnan(m["delta_e_saturation_time_s"])  # no position channel


def test_eta_peak_and_oscillatory_energy():
    t = np.linspace(0.0, 40.0, 4001)  # 100 Hz, as saved by default
    amp, f_hz = 0.02, 4.0
    slow = 6.3 + 0.05 * (1.0 - np.exp(-t / 8.0))
    ringing = amp * np.sin(2.0 * np.pi * f_hz * t)
    r = SimResult(t, {"eta_f": slow + ringing, "eta_a": slow})
    m = compute_metrics(r)
    # a sinusoid above the 0.5 Hz cutoff: energy = amp^2 T / 2; a slow drift alone: ~0
    assert m["eta_f_oscillatory_energy"] == pytest.approx(amp**2 * 40.0 / 2.0, rel=0.02)
    assert m["eta_a_oscillatory_energy"] < 1e-4 * amp**2 * 40.0 / 2.0
    assert m["eta_a_peak"] == pytest.approx(0.05 * (1.0 - math.exp(-5.0)), rel=1e-12)
    assert m["eta_f_peak"] == pytest.approx(m["eta_a_peak"] + amp, abs=2e-3)
    # too few samples for the filter: NaN, not an error
    short = SimResult(t[:5], {"eta_f": (slow + ringing)[:5]})
    assert math.isnan(compute_metrics(short)["eta_f_oscillatory_energy"])


def test_partial_result_metrics_and_status():
    r = lag_result(duration_s=20.0, n=2001).replace(status="diverged", message="non-finite state at t = 20 s")
    m = compute_metrics(r)
    assert m["status"] == "diverged"
    assert m["V_rise_time_s"] == pytest.approx(TAU * math.log(9.0), rel=1e-4)


def test_filter_and_trapezoid_are_scipys():
    """The compiled zero-phase Butterworth and the trapezoidal rule (kept to avoid importing scipy.signal and
    scipy.integrate on every run) equal scipy's ``sosfiltfilt(butter(2, fc, fs=fs, output="sos"), x)`` and
    ``trapezoid``."""
    from scipy.integrate import trapezoid
    from scipy.signal import butter, sosfiltfilt

    from ahv.sim.filters import butter2_lowpass, filtfilt_lowpass
    from ahv.sim.metrics import _trapezoid

    rng = np.random.default_rng(2)
    for n, fc, fs in ((10, 0.5, 100.0), (301, 0.5, 100.0), (5000, 2.0, 1000.0), (64, 10.0, 25.0)):
        x = np.cumsum(rng.normal(size=n)) + np.sin(np.arange(n) * 0.7)
        sos = butter(2, fc, fs=fs, output="sos")
        np.testing.assert_allclose(butter2_lowpass(fc, fs), sos[0, [0, 1, 2, 4, 5]], rtol=1e-13, atol=1e-16)
        np.testing.assert_allclose(filtfilt_lowpass(x, fc, fs), sosfiltfilt(sos, x), rtol=1e-10, atol=1e-12)
        t = np.cumsum(rng.uniform(0.5, 1.5, n))
        assert _trapezoid(x, t) == pytest.approx(trapezoid(x, t), rel=1e-13)


# --- altitude error, command excess, flexible-mode growth (ptsmc_plus criteria) -----------------------------
def test_altitude_error_and_command_excess_on_known_signals():
    t = np.linspace(0.0, 100.0, 10_001)
    h_cmd = np.full_like(t, 26_000.0)
    h = h_cmd + 40.0 * np.exp(-t / 10.0) * np.cos(t)  # peak 40 m at t = 0; after 30 s at most 40 e^-3
    phi_limit = np.full_like(t, 0.55)
    phi_cmd = np.where((t >= 10.0) & (t < 25.0), 0.58, 0.3)  # 0.03 above the limit for 15 s
    de_cmd = np.where(t > 50.0, 32.0 * DEG, 0.0)  # 2 deg beyond the +30 deg stop
    r = SimResult(
        t, {"h": h, "h_cmd": h_cmd, "phi_cmd": phi_cmd, "phi_limit": phi_limit, "delta_e_cmd": de_cmd}
    )
    m = compute_metrics(r)
    assert m["h_error_max_m"] == pytest.approx(40.0, rel=1e-12)
    late = np.abs(h - h_cmd)[t >= 30.0]
    assert m["h_error_max_from_30s_m"] == pytest.approx(float(np.max(late)), rel=1e-12)
    assert m["h_error_max_from_30s_m"] <= 40.0 * math.exp(-3.0)
    assert m["phi_cmd_excess_max"] == pytest.approx(0.03, rel=1e-9)
    assert m["phi_cmd_excess_time_s"] == pytest.approx(15.0, abs=0.011)  # sample-and-hold at 10 ms
    assert m["delta_e_cmd_excess_deg"] == pytest.approx(2.0, rel=1e-9)
    below = compute_metrics(SimResult(t, {"phi_cmd": np.full_like(t, -0.1), "phi_limit": phi_limit}))
    assert below["phi_cmd_excess_max"] == pytest.approx(0.1, rel=1e-12)  # 0.1 below Phi = 0


@pytest.mark.parametrize("k", [0.0, 0.02])
def test_eta_oscillation_growth_of_an_exponentially_growing_sine(k):
    # eta = A exp(k t) sin(2 pi 5 t): at 5 Hz the 0.5 Hz low-pass removes nothing measurable (|H|^2 = 1e-4),
    # so the RMS^2 over [a, b] is A^2 / 2 * (exp(2 k b) - exp(2 k a)) / (2 k (b - a)) (A^2 / 2 for k = 0)
    t = np.linspace(0.0, 160.0, 16_001)
    amp = 0.05
    eta = amp * np.exp(k * t) * np.sin(2.0 * math.pi * 5.0 * t)

    def rms(a, b):
        if k == 0.0:
            return amp / math.sqrt(2.0)
        return amp * math.sqrt((math.exp(2 * k * b) - math.exp(2 * k * a)) / (4 * k * (b - a)))

    floor = 1e-4
    expected = (rms(120.0, 154.0) + floor) / (rms(40.0, 80.0) + floor)  # last quarter less 6 s; second
    m = compute_metrics(SimResult(t, {"eta_f": eta, "eta_a": 0.0 * eta}))
    assert m["eta_oscillation_growth"] == pytest.approx(expected, rel=2e-3)

"""Run a scenario: trim the plant, build the parameter arrays, integrate the closed loop, wrap the result.

:func:`simulate` is the one entry point; the physics lives in :mod:`ahv.sim.closed_loop`.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import sys
import threading
import time

import numpy as np

from ahv.analysis.trim import trim
from ahv.control.ahv_loops import CP, N_C, N_CP, C
from ahv.control.smc import ALPHA_GAINS, GAIN_FIELDS, PITCH_GAINS, VELOCITY_GAINS
from ahv.dynamics import DynamicModel
from ahv.dynamics.actuators import ActuatorParams
from ahv.dynamics.eom import DP, N_STATES, S
from ahv.errors import DIVERGED, NONFINITE, OK, STATUS_NAMES, ConfigError
from ahv.sim.closed_loop import CHANNEL_UNITS, CHANNELS, N_CHANNELS, N_Z, run_kernel
from ahv.units import DEG

DE_SECANT_MIN = 1e-3
"""Smallest |delta_e| [rad] used in the Eq. (43) secant slope (choice: avoids 0/0 at delta_e = 0)."""
PHI_SECANT_MIN = 1e-3
"""Smallest Phi used in the Eq. (43) secant slope (choice: avoids 0/0 at Phi = 0)."""

_LOOP_BASE = {"alpha": ALPHA_GAINS, "velocity": VELOCITY_GAINS, "pitch": PITCH_GAINS}
_LOOP_START = {"alpha": CP.A_K1, "velocity": CP.V_K1, "pitch": CP.Q_K1}


def controller_parameters(controller) -> np.ndarray:
    """Controller parameter vector (layout :class:`ahv.control.ahv_loops.CP`) from a scenario's controller.

    The paper's Tables 3-4 gains, with the scenario's per-loop overrides (validated by
    :class:`ahv.control.smc.SlidingGains`); the UE variant of the alpha loop takes its learning gain from
    ``alpha_learning_gain``.
    """
    cp = np.zeros(N_CP)
    for loop, base in _LOOP_BASE.items():
        overrides = dict(controller.gains.get(loop, {}))
        unknown = set(overrides) - set(GAIN_FIELDS)
        if unknown:
            raise ConfigError(
                f"controller.gains.{loop}: unknown gain(s) {sorted(unknown)}; valid: {', '.join(GAIN_FIELDS)}"
            )
        try:
            gains = dataclasses.replace(base, **overrides)
        except ConfigError as exc:
            raise ConfigError(f"controller.gains.{loop}: {exc}") from None
        cp[_LOOP_START[loop] : _LOOP_START[loop] + len(GAIN_FIELDS)] = gains.to_array()
    ue = controller.alpha_law == "uncertainty_estimation"
    cp[CP.ALPHA_LAW_UE] = float(ue)
    if ue:
        cp[CP.A_LAM] = controller.alpha_learning_gain
    cp[CP.OMEGA_Q] = controller.omega_q_s
    cp[CP.ERROR_SCALE] = 1.0 if controller.error_units == "rad" else 180.0 / math.pi
    cp[CP.DE_SECANT_MIN] = DE_SECANT_MIN
    cp[CP.PHI_SECANT_MIN] = PHI_SECANT_MIN
    return cp


def _profile(segments, scale: float) -> np.ndarray:
    """Rows (kind, t0, t1, delta) for :func:`~ahv.sim.closed_loop.command_at`; ``scale``: delta to SI."""
    rows = []
    for seg in segments:
        delta = (seg.delta_m_s if hasattr(seg, "delta_m_s") else seg.delta_deg) * scale
        if seg.type == "step":
            rows.append((0.0, seg.time_s, seg.time_s, delta))
        else:
            rows.append((1.0, seg.start_s, seg.end_s, delta))
    return np.array(rows, dtype=np.float64).reshape(-1, 4)


_TRIMS: dict[tuple, tuple] = {}
_TRIMS_MAX = 32  # choice: bounds the memo; a campaign worker needs one entry, a script a few


def _plant_trim(model: str, fm, table, mach: float, altitude_m: float):
    """The plant's nominal trim, memoised per (model, force model, table, flight condition).

    A campaign simulates one scenario hundreds of times with the same force model and table; the trim is
    deterministic and the dispersions act after it (on the plant parameters and the initial state), so it
    is computed once per worker. Entries hold their force model and table, so an id is never reused while
    its entry lives.
    """
    key = (model, id(fm), id(table), float(mach), float(altitude_m))
    hit = _TRIMS.get(key)
    if hit is not None and hit[0] is fm and hit[1] is table:
        return hit[2]
    op = trim(DynamicModel(model, fm, table=table), mach, altitude_m)
    if len(_TRIMS) >= _TRIMS_MAX:
        _TRIMS.pop(next(iter(_TRIMS)))
    _TRIMS[key] = (fm, table, op)
    return op


_COMPILE_NOTICE_S = 2.0  # choice: loading the cached kernels (a warm start) takes well under this


@contextlib.contextmanager
def _compile_notice(enabled: bool, delay_s: float = _COMPILE_NOTICE_S):
    """Say on stderr why the run is slow when numba compiles the closed loop (first run after an install or
    upgrade, ~30 s, cached on disk afterwards): only for the first run in a process, only if the block has
    not finished after ``delay_s``."""
    if not enabled or run_kernel.overloads:
        yield
        return
    timer = threading.Timer(delay_s, lambda: print(
        "compiling the closed-loop kernels (first run after installing ahv: ~30 s; numba caches them)...",
        file=sys.stderr, flush=True,
    ))  # fmt: skip
    timer.daemon = True
    timer.start()
    try:
        yield
    finally:
        timer.cancel()


def simulate(scenario, *, force_model=None, table=None, progress: bool = False):
    """Run ``scenario`` (a :class:`~ahv.sim.scenario.Scenario`); return a :class:`~ahv.sim.results.SimResult`.

    The plant starts at its own trim (the flexible trim for the weak and strong models, paper Table 1)
    computed with nominal forces from the same force source; the controller designs on the rigid model at
    eta = 0 (paper Section 4). A run that leaves the force envelope or diverges returns the rows computed so
    far with ``status`` "envelope" or "diverged" and a message (nothing is lost); it does not raise.

    Parameters
    ----------
    scenario : Scenario
        Flight condition, model, commands, controller, perturbation, disturbance, dt, duration, save rate.
    force_model : ForceModel, optional
        Vehicle and force options (default: the paper vehicle). A scenario ``calibration`` replaces the
        vehicle's calibration factors (:mod:`ahv.calibration`).
    table : ForceTable, optional
        Force table for ``force_source = "table"`` (default: the cached default table of the calibrated
        ``force_model``). A table built for another calibration raises :class:`~ahv.errors.ConfigError`.
    progress : bool
        Show a progress bar for building the force table, if one is needed, and a notice on stderr while
        numba compiles the kernels (the first run after an install).
    """
    from ahv.forces.model import ForceModel
    from ahv.sim.results import SimResult

    t_wall = time.perf_counter()
    fm = force_model or ForceModel()
    if scenario.calibration is not None:
        from ahv.calibration import load_calibration

        fm = fm.with_calibration(load_calibration(scenario.calibration))
    if scenario.force_source == "table" and table is None:
        from ahv.table import cached_table

        table = cached_table(fm, progress=progress)
    elif scenario.force_source == "table":
        from ahv.calibration import check_table_calibration

        check_table_calibration(table, fm.vehicle)
    with _compile_notice(progress):  # the trim and the run compile on a first run
        tab = table if scenario.force_source == "table" else None
        p = scenario.perturbation
        plant = DynamicModel(scenario.model, fm, table=tab, perturbation=(p.thrust, p.drag, p.moment))
        pl = scenario.plant
        if pl.active:  # off-nominal plant; the controller's design model stays nominal
            plant.dp[DP.M] *= pl.mass_factor
            plant.dp[DP.IY] *= pl.inertia_factor
            plant.dp[DP.K_RHO] = pl.density_factor
        # the controller's rigid design model (eta = 0): through the table's eta = 0 slice, 4x fewer corners
        design = DynamicModel("rigid", fm, table=tab.rigid_slice() if tab is not None else None)
        op = _plant_trim(scenario.model, fm, tab, scenario.flight.mach, scenario.flight.altitude_m)
        act = ActuatorParams()
        z0 = np.zeros(N_Z)
        z0[:N_STATES] = op.x
        z0[N_STATES], z0[N_STATES + 2] = op.u
        off = scenario.initial_offset
        z0[S.V] += off.V_m_s
        z0[S.ALPHA] += off.alpha_deg * DEG
        z0[S.THETA] += off.alpha_deg * DEG  # keep gamma = 0: the offset is a pitch attitude error
        z0[S.Q] += off.q_deg_s * DEG
        z0[S.H] += off.h_m
        c0 = np.zeros(N_C)
        c0[C.L2_HAT] = scenario.controller.l2_hat_alpha0
        c0[C.D_HAT_Q] = scenario.controller.d_hat_q0
        cp = controller_parameters(scenario.controller)
        dt = scenario.dt_s
        n_steps = round(scenario.duration_s / dt)
        save_every = max(1, round(1.0 / (dt * scenario.save_rate_hz)))
        d = scenario.disturbance
        dist = np.array([
            float(d.enabled), d.alpha_amplitude_deg_s * DEG, d.alpha_omega_rad_s,
            d.q_amplitude_deg_s2 * DEG, d.q_omega_rad_s, d.alpha_phase_rad, d.q_phase_rad,
        ])  # fmt: skip
        out = np.full((n_steps // save_every + 1, N_CHANNELS), np.nan)
        rows, status, step = run_kernel(
            int(plant.model), z0, c0, n_steps, dt, save_every,
            float(op.x[S.V]), _profile(scenario.commands.velocity, 1.0),
            float(op.x[S.ALPHA]), _profile(scenario.commands.alpha, DEG),
            scenario.commands.prefilter_time_constant_s,
            cp, fm.params, plant.dp, design.dp, act.to_array(), dist, *plant.tab, *design.tab, out,
        )  # fmt: skip
    if status == OK:
        kind, message = "ok", ""
    else:
        kind = "diverged" if status in (NONFINITE, DIVERGED) else "envelope"
        why = {
            NONFINITE: "a state or a control became non-finite",
            DIVERGED: "the state left the divergence bounds (|dV| > 50 % V0, |d alpha| > 8 deg, |q| > 1 "
            "rad/s or |eta| > 30)",
        }.get(status, "the state left the force model's or table's valid range")
        message = f"run stopped at t = {step * dt:.3f} s ({STATUS_NAMES.get(status, status)}): {why}"
    t = np.arange(rows) * save_every * dt
    channels = {name: out[:rows, j].copy() for j, name in enumerate(CHANNELS)}
    info = {
        "trim": op.to_dict(),
        "steps": int(step),
        "wall_time_s": time.perf_counter() - t_wall,
        "force_source": scenario.force_source,
    }
    units = dict(zip(CHANNELS, CHANNEL_UNITS, strict=True))
    return SimResult(t, channels, units, kind, message, scenario, info)

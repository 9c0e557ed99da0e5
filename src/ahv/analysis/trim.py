"""Trim: steady level flight (gamma = 0, q = 0) of the rigid or flexible AHV (paper Table 1).

Unknowns: alpha, delta_e, Phi (rigid) and eta_f, eta_a as well (weak or strong model; both share their
trims, since at rest the inertial couplings vanish: omega_i^2 eta_i = N_i, paper remark under Table 1).
Equations: V-dot = alpha-dot = q-dot = 0 (and eta-ddot = 0), solved with scipy's bounded least squares on
scaled residuals; theta = alpha, so gamma = 0. Bounds: the actuator position limits (paper Table 5) and the
thermal-choking limit of the combustor (with a 2 % margin), whichever is tighter.
"""

from __future__ import annotations

import math

import numpy as np

from ahv.analysis.operating_point import OperatingPoint
from ahv.atmosphere import us1976
from ahv.dynamics import DynamicModel
from ahv.dynamics.actuators import ActuatorParams
from ahv.dynamics.eom import DP, N_STATES, S
from ahv.errors import OK, TrimError
from ahv.units import DEG

ALPHA_BOUNDS = (-10.0 * DEG, 20.0 * DEG)
"""Search range for the trim angle of attack [rad] (wider than the force table's -5..10 deg)."""
ETA_BOUNDS = (-100.0, 100.0)
"""Search range for the static modal coordinates (the paper's trims are 2-7)."""
CHOKE_MARGIN = 0.98
"""Fraction of the thermal-choking Phi allowed in trim (choice: keeps the solver off the unstart edge)."""


def _choking_phi(dyn: DynamicModel, altitude_m: float, velocity: float, alphas) -> float:
    """Smallest thermal-choking Phi over the given alphas (rigid body, eta_f = 0) from the model's own force
    source: the table's interpolated limit (the one its lookup refuses at) or the direct model's."""
    return float(min(dyn.phi_choke(altitude_m, velocity, a, 0.0) for a in alphas))


def trim(
    dyn: DynamicModel,
    mach: float,
    altitude_m: float,
    *,
    actuators: ActuatorParams | None = None,
    phi_max: float | None = None,
    guess: dict[str, float] | None = None,
    tol: float = 1e-8,
) -> OperatingPoint:
    """Trim ``dyn`` in steady level flight at ``mach`` and ``altitude_m``.

    Parameters
    ----------
    dyn : DynamicModel
        Rigid, weak or strong model (the last two give the same, flexible trim).
    mach : float
        Flight Mach number (V = mach * a(h), US-1976).
    altitude_m : float
        Geometric altitude [m].
    actuators : ActuatorParams, optional
        Position limits used as bounds on delta_e and Phi (default paper Table 5).
    phi_max : float, optional
        Extra upper bound on Phi (e.g. a stricter thermal limit).
    guess : dict, optional
        Starting values ``alpha``, ``delta_e`` [rad], ``phi``, ``eta_f``, ``eta_a``.
    tol : float
        Required scaled residual norm (``converged`` is ``residual <= tol``).

    Returns
    -------
    OperatingPoint

    Raises
    ------
    TrimError
        No level-flight equilibrium inside the bounds; the message gives the best residual and the bound(s)
        the solution presses against.
    ahv.errors.EnvelopeError
        Flight condition outside the force model (altitude, Mach < 1, detached shock at the guess).
    """
    from scipy.optimize import least_squares  # here: importing scipy.optimize costs ~0.3 s of a start

    act = actuators or ActuatorParams()
    v = mach * us1976(altitude_m).speed_of_sound
    flexible = dyn.kind != "rigid"
    names = ["alpha", "delta_e", "phi"] + (["eta_f", "eta_a"] if flexible else [])
    start = {"alpha": 2.0 * DEG, "delta_e": 10.0 * DEG, "phi": 0.2, "eta_f": 0.0, "eta_a": 0.0}
    start |= guess or {}
    wf2, wa2 = dyn.dp[DP.OMEGA_F] ** 2, dyn.dp[DP.OMEGA_A] ** 2
    if flexible and guess is None:  # static deflection under the guess loads: omega^2 eta = N
        f = dyn.forces(altitude_m, v, start["alpha"], 0, 0, start["delta_e"], start["phi"])
        start["eta_f"], start["eta_a"] = f.N_f / wf2, f.N_a / wa2
    scale = np.array([dyn.dp[DP.G], 1.0, 1.0] + ([wf2, wa2] if flexible else []))
    rows = [S.V, S.ALPHA, S.Q] + ([S.ETA_F_DOT, S.ETA_A_DOT] if flexible else [])

    def state(z):
        x = np.zeros(N_STATES)
        x[S.V], x[S.ALPHA], x[S.H], x[S.THETA] = v, z[0], altitude_m, z[0]
        if flexible:
            x[S.ETA_F], x[S.ETA_A] = z[3], z[4]
        return x

    def residual(z):
        dx, st = dyn.rhs_status(state(z), z[1:3])
        return dx[rows] / scale if st == OK else np.full(len(rows), 1e3)

    # The choking Phi falls as alpha rises; bound Phi by its value over a window around the current alpha
    # and re-solve if the solution leaves the window.
    z = np.array([start[n] for n in names])
    for _ in range(4):
        window = (z[0] - 2.0 * DEG, z[0] + 2.0 * DEG)
        phi_hi = min(act.phi_max, CHOKE_MARGIN * _choking_phi(dyn, altitude_m, v, window))
        if phi_max is not None:
            phi_hi = min(phi_hi, phi_max)
        if phi_hi <= act.phi_min:
            raise TrimError(
                f"trim at mach={mach:g}, altitude_m={altitude_m:g}: the thermal-choking limit of Phi "
                f"({phi_hi:.4g} with margin) is below the actuator's lower bound Phi >= {act.phi_min:g}"
            )
        lo = [ALPHA_BOUNDS[0], act.delta_e_min, act.phi_min] + ([ETA_BOUNDS[0]] * 2 if flexible else [])
        hi = [ALPHA_BOUNDS[1], act.delta_e_max, phi_hi] + ([ETA_BOUNDS[1]] * 2 if flexible else [])
        z = np.clip(z, lo, hi)
        dyn.rhs(state(z), z[1:3])  # raises the named error if the start is outside the model
        sol = least_squares(residual, z, bounds=(lo, hi), method="trf", xtol=1e-15, ftol=1e-15, gtol=1e-15,
                            x_scale=np.array([1e-2, 1e-2, 1e-2] + ([1.0, 1.0] if flexible else [])),
                            max_nfev=2000)  # fmt: skip
        inside = window[0] <= sol.x[0] <= window[1]
        z = sol.x
        if inside:
            break
    res = float(np.linalg.norm(sol.fun))
    x = state(z)
    at_bound = []
    for i, n in enumerate(names):
        for bound, sign in ((lo[i], ">="), (hi[i], "<=")):
            if abs(z[i] - bound) <= 1e-9 * max(1.0, abs(bound)):
                at_bound.append(f"{n} {sign} {bound:.6g}")
    info = {"nfev": sol.nfev, "message": sol.message, "active_bounds": at_bound, "phi_upper_bound": phi_hi}
    if res > tol:
        where = f"; pressed against {', '.join(at_bound)}" if at_bound else ""
        raise TrimError(
            f"no level-flight trim for the {dyn.kind} model at mach={mach:g}, altitude_m={altitude_m:g}: "
            f"best scaled residual {res:.3g} > tol {tol:g} at alpha={math.degrees(z[0]):.4g} deg, "
            f"delta_e={math.degrees(z[1]):.4g} deg, phi={z[2]:.4g}{where} (bounds: delta_e in "
            f"[{math.degrees(act.delta_e_min):g}, {math.degrees(act.delta_e_max):g}] deg, "
            f"phi in [{act.phi_min:g}, {phi_hi:.4g}])"
        )
    return OperatingPoint(dyn.kind, float(mach), float(altitude_m), x, z[1:3], res, True, info)

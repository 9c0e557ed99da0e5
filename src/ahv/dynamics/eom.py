"""Equations of motion: rigid (paper Eq. 33), weak coupling (Eq. 1) and strong coupling (Eq. 2-4).

All three models share one state vector (:data:`STATE_NAMES`), so their trims, linearisations and
simulations line up; the rigid model keeps the four modal states at zero (their derivatives are zero).

    x = [V, alpha, q, h, theta, eta_f, eta_f_dot, eta_a, eta_a_dot],   u = [delta_e, Phi]

One compiled right-hand side, :func:`rhs_kernel`, serves every model (selected by an integer), so callers
compose it statically and numba's cache is reused (docs/architecture.md, "The kernel style"). Forces come
from the force model, directly (``forces_kernel``) or through the 7-D table (``table_lookup_kernel``),
selected by ``dp[DP.FORCE_SOURCE]``; perturbation factors on T, D, M_y (paper Eq. 59) are part of the
parameters.

Reading notes settled here (model notes §5), each an explicit option of :class:`DynamicsOptions`:

* the alpha equation uses ``+ g cos(gamma)/V`` (standard; the paper prints ``+ g sin(gamma)/V``, which
  cannot trim level flight) — ``alpha_gravity="cos"`` (default) or ``"paper"``;
* gravity in Eq. (2) appears on both sides as printed; it is counted once (in F_x, F_z) by default —
  ``strong_gravity="once"`` or ``"printed"``;
* the relative sign of psi_a and psi_f: ``psi_a_sign=-1`` (default, from the kinetic energy of a beam on
  the other side of the CG) or +1 as printed — the printed sign makes the structural mass matrix on
  (W, q, eta_f, eta_a) indefinite (an eigenvalue of -0.091), which turns one aeroelastic mode into a real
  divergence of ~60 1/s that the paper does not show;
* Eq. (33) omits the centripetal term in V-dot, which Eq. (2)'s F_x contains
  (``v_centripetal=False`` as printed for rigid/weak).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from enum import IntEnum
from typing import NamedTuple

import numpy as np
from numba import types
from numba.extending import overload

from ahv._jit import kernel
from ahv.constants import G0, R_EARTH_US76
from ahv.errors import NONFINITE, OK, ConfigError
from ahv.forces.model import DirectForces, choking_limit_kernel, design_forces_kernel, forces_rates_kernel
from ahv.table.kernels import TableArrays, choke_lookup_kernel, design_lookup_kernel, table_lookup_kernel

STATE_NAMES = ("V", "alpha", "q", "h", "theta", "eta_f", "eta_f_dot", "eta_a", "eta_a_dot")
STATE_UNITS = ("m/s", "rad", "rad/s", "m", "rad", "-", "1/s", "-", "1/s")
INPUT_NAMES = ("delta_e", "phi")
INPUT_UNITS = ("rad", "-")
N_STATES = len(STATE_NAMES)


class S(IntEnum):
    """Index of each state in :data:`STATE_NAMES`."""

    V = 0
    ALPHA = 1
    Q = 2
    H = 3
    THETA = 4
    ETA_F = 5
    ETA_F_DOT = 6
    ETA_A = 7
    ETA_A_DOT = 8


class Model(IntEnum):
    """Dynamic model selector."""

    RIGID = 0
    WEAK = 1
    STRONG = 2


MODEL_STATES = {
    Model.RIGID: STATE_NAMES[:5],
    Model.WEAK: STATE_NAMES,
    Model.STRONG: STATE_NAMES,
}
"""States that carry dynamics in each model (the rigid model's modal states stay at zero)."""

DP = IntEnum(
    "DP",
    [
        "M", "IY", "G", "R_E", "OMEGA_F", "OMEGA_A", "ZETA_F", "ZETA_A",
        "LAMBDA_F", "LAMBDA_A", "PSI_F", "PSI_A",
        "ALPHA_GRAVITY_PAPER", "STRONG_GRAVITY_TWICE", "V_CENTRIPETAL", "FORCE_SOURCE", "TABLE_POLICY",
        "K_T", "K_D", "K_M", "K_RHO",
    ],
    start=0,
)  # fmt: skip
N_DP = len(DP)


class ModelArrays(NamedTuple):
    """What compiled code needs of a dynamic model: the bundle :attr:`ahv.dynamics.DynamicModel.arrays`
    builds (only :mod:`ahv.dynamics` writes ``dp``; only :mod:`ahv.table` builds a table's arrays).

    Attributes
    ----------
    model : int
        :class:`Model` value.
    dp : ndarray
        Dynamics parameters (layout :class:`DP`, :func:`pack_dynamics`).
    forces : TableArrays or DirectForces
        The force source: a table (:attr:`ahv.table.ForceTable.kernel_arrays`) or the direct model
        (:attr:`ahv.forces.model.ForceModel.arrays`). Its *type* selects the source when a kernel is compiled
        (:func:`forces_at`): a run compiles only the source it uses.
    """

    model: int
    dp: np.ndarray
    forces: TableArrays | DirectForces


def model_from_tuple(t):  # pragma: no cover - compiled through its overload
    """The :class:`ModelArrays` of ``ahv._jit.plain(model_arrays)``: ``(model, dp, (force arrays...))``
    (compiled only; the force source's type from the number of its arrays)."""
    raise NotImplementedError("compiled code only")


@overload(model_from_tuple, inline="always")
def _model_from_tuple_overload(t):
    if len(t.types[2]) == len(DirectForces._fields):
        return lambda t: ModelArrays(t[0], t[1], DirectForces(*t[2]))
    return lambda t: ModelArrays(t[0], t[1], TableArrays(*t[2]))


def as_model(m):  # pragma: no cover - compiled through its overload
    """``m`` as a :class:`ModelArrays`: itself, or :func:`model_from_tuple` of its plain tuple (compiled
    only: a kernel called from Python at every step takes the plain tuple, ``ahv._jit.plain``)."""
    raise NotImplementedError("compiled code only")


@overload(as_model, inline="always")
def _as_model_overload(m):
    if isinstance(m, types.BaseNamedTuple):
        return lambda m: m
    return lambda m: model_from_tuple(m)


def _is_direct(forces) -> bool:
    """The numba type of a force source is :class:`~ahv.forces.model.DirectForces` (else a table)."""
    return isinstance(forces, types.BaseNamedTuple) and forces.instance_class is DirectForces


def _source_forces(forces, x, u, policy, diag, cache):  # pragma: no cover - compiled through its overload
    """(L, D, M_y, T, N_f, N_a, status) of a force source at state ``x``, input ``u`` (compiled only)."""
    raise NotImplementedError("compiled code only")


@overload(_source_forces, inline="always")
def _source_forces_overload(forces, x, u, policy, diag, cache):
    if _is_direct(forces):
        return lambda forces, x, u, policy, diag, cache: forces_rates_kernel(
            x[S.H], x[S.V], x[S.ALPHA], x[S.ETA_F], x[S.ETA_A], u[0], u[1],
            x[S.Q], x[S.ETA_F_DOT], x[S.ETA_A_DOT], forces.fp, diag,
        )  # fmt: skip
    return lambda forces, x, u, policy, diag, cache: table_lookup_kernel(
        x[S.H], x[S.V], x[S.ALPHA], x[S.ETA_F], x[S.ETA_A], u[0], u[1], forces, policy, cache
    )


def _source_choke(forces, h, v, alpha, eta_f, policy):  # pragma: no cover - compiled through its overload
    """(Phi_choke, status) of a force source (compiled only)."""
    raise NotImplementedError("compiled code only")


@overload(_source_choke, inline="always")
def _source_choke_overload(forces, h, v, alpha, eta_f, policy):
    if _is_direct(forces):
        return lambda forces, h, v, alpha, eta_f, policy: choking_limit_kernel(h, v, alpha, eta_f, forces.fp)
    return lambda forces, h, v, alpha, eta_f, policy: choke_lookup_kernel(h, v, alpha, eta_f, forces, policy)


def _source_design(forces, x, delta_e, phi, policy, out, cache):  # pragma: no cover - compiled only
    """The four Eq. (43) rows of (L, D, M_y, T) of a force source into ``out``; a status (compiled only)."""
    raise NotImplementedError("compiled code only")


@overload(_source_design, inline="always")
def _source_design_overload(forces, x, delta_e, phi, policy, out, cache):
    if _is_direct(forces):  # the engine and the elevator are additive: the shared airframe is computed once
        return lambda forces, x, delta_e, phi, policy, out, cache: design_forces_kernel(
            x[S.H], x[S.V], x[S.ALPHA], delta_e, phi, x[S.Q], forces.fp, out
        )
    return lambda forces, x, delta_e, phi, policy, out, cache: design_lookup_kernel(
        x[S.H], x[S.V], x[S.ALPHA], delta_e, phi, forces, policy, out, cache
    )


@kernel(inline=True)
def forces_at(x, u, m, diag, cache=None):
    """(L, D, M_y, T, N_f, N_a, status) of model ``m`` (:class:`ModelArrays`) at state ``x`` and input
    ``u``, scaled by the Eq. (59) factors.

    ``diag``: receives the direct force model's diagnostics (length ``N_DIAG``), or length 0 to skip them
    (unused with the table); the caller passes it so that this function never allocates. ``cache``: an
    optional table corner cache (:func:`ahv.table.new_corner_cache`) for repeated lookups.
    """
    dp = m.dp
    lift, drag, mom, thrust, n_f, n_a, st = _source_forces(
        m.forces, x, u, int(dp[DP.TABLE_POLICY]), diag, cache
    )
    k = dp[DP.K_RHO]  # density factor: every pressure and mass flow of the inviscid model scales with rho
    drag *= dp[DP.K_D]
    mom *= dp[DP.K_M]
    thrust *= dp[DP.K_T]
    return k * lift, k * drag, k * mom, k * thrust, k * n_f, k * n_a, st


@kernel
def choke_limit_at(h, v, alpha, eta_f, m):
    """(Phi_choke, status): the combustor's thermal-choking limit at (h, V, alpha, eta_f) from the force
    source of model ``m`` (:class:`ModelArrays`: the plant, or the controller's design model).

    The table's interpolated limit (:func:`ahv.table.choke_lookup_kernel`, the value its lookup refuses
    states at) or the direct model's (:func:`ahv.forces.model.choking_limit_kernel`); it depends on h, V,
    alpha and eta_f only (model notes §3.2). Not scaled by the Eq. (59) factors, which act on the forces.
    """
    return _source_choke(m.forces, h, v, alpha, eta_f, int(m.dp[DP.TABLE_POLICY]))


@kernel
def design_forces_at(x, delta_e, phi, m, out, cache=None):
    """Rigid design-model forces (model ``m``, :class:`ModelArrays`) at eta = 0 for the four inputs of the
    paper's Eq. (43).

    Writes rows (delta_e, phi), (0, phi), (delta_e, 0), (0, 0) of (L, D, M_y, T) into ``out`` (4, 4),
    scaled like :func:`forces_at`, and returns a status. Reads V, alpha, q, h of ``x``. ``cache``: an
    optional design-lookup corner cache (:func:`ahv.table.new_design_cache`; table source only). With the
    table as the source, one shared locate (:func:`ahv.table.design_lookup_kernel`); directly, one airframe
    evaluation with the engine and elevator twice (:func:`ahv.forces.model.design_forces_kernel`).
    """
    dp = m.dp
    st = _source_design(m.forces, x, delta_e, phi, int(dp[DP.TABLE_POLICY]), out, cache)
    if st != OK:
        return st
    k = dp[DP.K_RHO]
    for i in range(4):
        out[i, 0] *= k
        out[i, 1] *= k * dp[DP.K_D]
        out[i, 2] *= k * dp[DP.K_M]
        out[i, 3] *= k * dp[DP.K_T]
    return OK


@kernel
def _solve_strong(m, iy_eta, lam, lf, la, pf, pa, r0, r1, r2, r3, r4):
    """(U', W', q', eta_f'', eta_a'') from the 5x5 system of Eq. (2) (model notes §5.3), in closed form.

    Rows: m U' + lam q' = r0;  m W' + lf ef'' + la ea'' = r1;  lam U' + I q' - pf ef'' - pa ea'' = r2;
    lf W' - pf q' + ef'' = r3;  la W' - pa q' + ea'' = r4  (I = Iy + eta_f^2 + eta_a^2). The modal rows give
    ef'' and ea'' in W' and q'; eliminating them and U' leaves a symmetric 2x2 system in (W', q'). Block
    elimination with the pivot m, then the 2x2 Schur complement, is exact algebra for any non-singular
    matrix and stable for the (positive definite) physical mass matrix; it replaces a pivoted 5x5
    elimination at a fraction of the cost.
    """
    k = lf * pf + la * pa
    a11 = m - lf * lf - la * la
    a22 = iy_eta - pf * pf - pa * pa - lam * lam / m
    b1 = r1 - lf * r3 - la * r4
    b2 = r2 + pf * r3 + pa * r4 - lam * r0 / m
    det = a11 * a22 - k * k
    wdot = (b1 * a22 - k * b2) / det
    qdot = (a11 * b2 - k * b1) / det
    udot = (r0 - lam * qdot) / m
    return udot, wdot, qdot, r3 - lf * wdot + pf * qdot, r4 - la * wdot + pa * qdot


@kernel(inline=True)
def rhs_kernel(m, x, u, out, cache=None):
    """State derivative of the rigid, weak or strong model ``m``; writes ``out``, returns a status.

    Parameters
    ----------
    m : ModelArrays or its plain tuple
        The model (:attr:`ahv.dynamics.DynamicModel.arrays`): its :class:`Model`, force and dynamics
        parameters and force table; from Python as ``ahv._jit.plain(arrays)`` (numba's dispatcher types a
        NamedTuple in Python: 10 % of a trim's time).
    x : ndarray (9,)
        State, layout :data:`STATE_NAMES` (SI, radians).
    u : ndarray (2,)
        Inputs (delta_e [rad], Phi [-]).
    out : ndarray (9,)
        Receives dx/dt.
    cache : ndarray, optional
        Table corner cache (:func:`ahv.table.new_corner_cache`) for a caller that evaluates many nearby
        states (an integrator).

    Notes
    -----
    Rigid, paper Eq. (33) with the g cos(gamma)/V correction; weak, Eq. (1); strong, Eq. (2)-(4) solved as
    the 5x5 linear system of model notes §5.3 for (U-dot, W-dot, q-dot, eta_f-ddot, eta_a-ddot)
    (:func:`_solve_strong`). No allocation.
    """
    for i in range(N_STATES):
        if not math.isfinite(x[i]):
            return NONFINITE
    # out[:0]: an empty diag view, no allocation
    arrays = as_model(m)  # a ModelArrays, or its plain tuple from Python (DynamicModel.rhs_status)
    lift, drag, mom, thrust, n_f, n_a, st = forces_at(x, u, arrays, out[:0], cache)
    if st != OK:
        return st
    model = arrays.model
    dp = arrays.dp
    m = dp[DP.M]
    g = dp[DP.G]
    v = x[S.V]
    alpha = x[S.ALPHA]
    q = x[S.Q]
    h = x[S.H]
    theta = x[S.THETA]
    gamma = theta - alpha
    rr = dp[DP.R_E] + h
    out[S.H] = v * math.sin(gamma)
    out[S.THETA] = q
    eta_f, eta_f_dot, eta_a, eta_a_dot = x[S.ETA_F], x[S.ETA_F_DOT], x[S.ETA_A], x[S.ETA_A_DOT]
    wf, wa = dp[DP.OMEGA_F], dp[DP.OMEGA_A]
    zf, za = dp[DP.ZETA_F], dp[DP.ZETA_A]
    if model != 2:
        vdot = (thrust * math.cos(alpha) - drag) / m - g * math.sin(gamma)
        if dp[DP.V_CENTRIPETAL] > 0.5:
            vdot += v * v / rr * math.sin(gamma)
        grav = g * math.sin(gamma) if dp[DP.ALPHA_GRAVITY_PAPER] > 0.5 else g * math.cos(gamma)
        out[S.V] = vdot
        out[S.ALPHA] = q - (lift + thrust * math.sin(alpha)) / (m * v) + grav / v - v * math.cos(gamma) / rr
        out[S.Q] = mom / dp[DP.IY]
        if model == 0:
            out[S.ETA_F] = 0.0
            out[S.ETA_F_DOT] = 0.0
            out[S.ETA_A] = 0.0
            out[S.ETA_A_DOT] = 0.0
        else:
            out[S.ETA_F] = eta_f_dot
            out[S.ETA_F_DOT] = -2.0 * zf * wf * eta_f_dot - wf * wf * eta_f + n_f
            out[S.ETA_A] = eta_a_dot
            out[S.ETA_A_DOT] = -2.0 * za * wa * eta_a_dot - wa * wa * eta_a + n_a
        return OK

    # strong coupling, body axes (x forward, z down): U = V cos a, W = V sin a (paper Eq. 3)
    uu = v * math.cos(alpha)
    ww = v * math.sin(alpha)
    ax = lift * math.sin(alpha) - drag * math.cos(alpha)
    az = -(lift * math.cos(alpha) + drag * math.sin(alpha))
    g_eff = m * (g - v * v / rr)  # weight less the centripetal relief (paper's F_x, F_z)
    fx = ax + thrust - g_eff * math.sin(theta)
    fz = az + g_eff * math.cos(theta)
    if dp[DP.STRONG_GRAVITY_TWICE] > 0.5:  # as printed: m g sin(theta), -m g cos(theta) also on the LHS
        fx -= m * g * math.sin(theta)
        fz += m * g * math.cos(theta)
    lf, la = dp[DP.LAMBDA_F], dp[DP.LAMBDA_A]
    pf, pa = dp[DP.PSI_F], dp[DP.PSI_A]
    lam = la * eta_a + lf * eta_f
    udot, wdot, qdot, ef_dd, ea_dd = _solve_strong(
        m, dp[DP.IY] + eta_a * eta_a + eta_f * eta_f, lam, lf, la, pf, pa,
        fx - m * q * ww - 2.0 * q * (la * eta_a_dot + lf * eta_f_dot),
        fz + m * q * uu + q * q * lam,
        mom - q * ww * lam - 2.0 * q * (eta_a * eta_a_dot + eta_f * eta_f_dot),
        n_f + q * uu * lf - 2.0 * zf * wf * eta_f_dot - (wf * wf - q * q) * eta_f,
        n_a + q * uu * la - 2.0 * za * wa * eta_a_dot - (wa * wa - q * q) * eta_a,
    )  # fmt: skip
    out[S.V] = (uu * udot + ww * wdot) / v  # paper Eq. (4)
    out[S.ALPHA] = (uu * wdot - ww * udot) / (v * v)
    out[S.Q] = qdot
    out[S.ETA_F] = eta_f_dot
    out[S.ETA_F_DOT] = ef_dd
    out[S.ETA_A] = eta_a_dot
    out[S.ETA_A_DOT] = ea_dd
    return OK


@dataclass(frozen=True)
class DynamicsOptions:
    """Reading choices of the paper's EOM (model notes §5), each measurable on paper Table 2.

    Attributes
    ----------
    alpha_gravity : str
        ``"cos"`` (default): alpha-dot contains + g cos(gamma)/V; ``"paper"``: + g sin(gamma)/V as printed.
    strong_gravity : str
        ``"once"`` (default): gravity only in F_x, F_z of Eq. (2); ``"printed"``: also on the left side.
    psi_a_sign : int
        -1 (default) or +1 (as printed): the sign of psi_a relative to psi_f in Eq. (2). As printed, the
        mass matrix is indefinite and the SCFDM diverges structurally (model notes §5.3; docs/dynamics.md).
    v_centripetal : bool
        Add V^2 sin(gamma)/(R_e + h) to V-dot of the rigid and weak models (Eq. 33 omits it; Eq. 2 has it).
    earth_radius : float
        R_e in the centripetal terms [m]; default the US-1976 r0 = 6 356 766 m (model notes §0 choice).
    gravity : float
        g [m/s^2]; default the standard 9.80665.
    """

    alpha_gravity: str = "cos"
    strong_gravity: str = "once"
    psi_a_sign: int = -1
    v_centripetal: bool = False
    earth_radius: float = R_EARTH_US76
    gravity: float = G0

    def __post_init__(self) -> None:
        if self.alpha_gravity not in ("cos", "paper"):
            raise ConfigError(
                f"DynamicsOptions.alpha_gravity={self.alpha_gravity!r} must be 'cos' or 'paper'"
            )
        if self.strong_gravity not in ("once", "printed"):
            raise ConfigError(
                f"DynamicsOptions.strong_gravity={self.strong_gravity!r} must be 'once' or 'printed'"
            )
        if self.psi_a_sign not in (1, -1):
            raise ConfigError(f"DynamicsOptions.psi_a_sign={self.psi_a_sign!r} must be +1 or -1")
        for name in ("earth_radius", "gravity"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ConfigError(f"DynamicsOptions.{name}={value} must be finite and > 0")

    def to_dict(self) -> dict:
        """Plain dict (provenance)."""
        return asdict(self)


def pack_dynamics(
    vehicle,
    options: DynamicsOptions | None = None,
    force_source: str = "direct",
    perturbation: tuple[float, float, float] = (1.0, 1.0, 1.0),
    table_policy: int = 0,
    density_factor: float = 1.0,
    mass_factor: float = 1.0,
    inertia_factor: float = 1.0,
) -> np.ndarray:
    """Dynamics parameter vector (layout :class:`DP`) from a vehicle, options and the force source.

    ``perturbation`` holds the paper Eq. (59) scale factors (k_T, k_D, k_M) on T, D and M_y;
    ``density_factor`` scales all six force outputs (a free-stream density deviation at fixed T and Mach);
    ``mass_factor`` and ``inertia_factor`` scale m and I_y (an off-nominal plant, Monte Carlo dispersions).
    The vehicle's calibration factor ``inertial_coupling`` multiplies lambda_f, lambda_a, psi_f and psi_a
    (:mod:`ahv.calibration`; its physical limits: :func:`ahv.dynamics.coupling.coupling_limits`).
    """
    from ahv.forces.structure import beam_modes

    options = options or DynamicsOptions()
    if force_source not in ("direct", "table"):
        raise ConfigError(f"force_source={force_source!r} must be 'direct' or 'table'")
    fore, aft = beam_modes(vehicle)
    dp = np.zeros(N_DP)
    dp[DP.M] = mass_factor * (vehicle.calibration.rigid_mass * vehicle.mass.m)
    dp[DP.IY] = inertia_factor * vehicle.mass.Iy
    dp[DP.G], dp[DP.R_E] = options.gravity, options.earth_radius
    dp[DP.OMEGA_F], dp[DP.OMEGA_A] = fore.omega, aft.omega
    dp[DP.ZETA_F], dp[DP.ZETA_A] = fore.zeta, aft.zeta
    k = vehicle.calibration.inertial_coupling  # calibration factor k_c (ahv.calibration), 1 uncalibrated
    dp[DP.LAMBDA_F], dp[DP.LAMBDA_A] = k * fore.lam, k * aft.lam
    dp[DP.PSI_F], dp[DP.PSI_A] = k * fore.psi, options.psi_a_sign * (k * aft.psi)
    dp[DP.ALPHA_GRAVITY_PAPER] = float(options.alpha_gravity == "paper")
    dp[DP.STRONG_GRAVITY_TWICE] = float(options.strong_gravity == "printed")
    dp[DP.V_CENTRIPETAL] = float(options.v_centripetal)
    dp[DP.FORCE_SOURCE] = float(force_source == "table")
    dp[DP.TABLE_POLICY] = float(table_policy)
    dp[DP.K_T], dp[DP.K_D], dp[DP.K_M] = perturbation
    dp[DP.K_RHO] = density_factor
    return dp

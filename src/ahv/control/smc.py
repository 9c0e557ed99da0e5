"""Sliding-mode building blocks: sig^gamma, the nonsingular fast terminal surface, reaching and adaptive laws.

Every function here is a scalar compiled kernel (:func:`ahv._jit.kernel`) of paper Section 3 (Chen et al.
2020, Eq. (7)-(23)); the three AHV loops of Section 4 (Eq. (34)-(56)) are scalar, so the loops call these
kernels once per channel. Kernels never raise: an input outside a formula's domain gives ``NaN``
(documented per function) and the caller checks.

The law, for a scalar channel ``x' = f(x) + g(x) u + d`` tracking ``x_c`` (paper Eq. (6)):

* tracking error ``e = x - x_c``; surface ``sigma = e + integral``, with
  ``integral' = k1 sig^gamma1(e) + k2 sig^gamma2(e)`` (:func:`surface`, :func:`surface_rate`, Eq. (7));
* reaching law ``sigma' = -l1 sigma - l2 sig^eta(sigma)`` (:func:`reaching_law`, Eq. (16)), reached in
  finite time (:func:`reaching_time`, Eq. (17) -- see the correction there);
* on the surface the error obeys Eq. (10) and vanishes in finite time (:func:`sliding_time_bound`,
  Eq. (12)/(14));
* control: ideal TSMC with the true ``d`` (Eq. (19)), with an online estimate ``d_hat``,
  ``d_hat' = lambda sigma`` (Eq. (20)-(21)), both :func:`tsmc_control`; or parameter adaptive, with
  ``l2_hat' = mu |sigma|`` (Eq. (22)-(23)), :func:`ptsmc_control`.

Gains are a validated frozen :class:`SlidingGains`; the paper's Tables 3-4 are :data:`ALPHA_GAINS`,
:data:`VELOCITY_GAINS` and :data:`PITCH_GAINS`.

Units: the kernels are unit-agnostic. Because ``sig^gamma`` with ``gamma != 1`` is not scale-invariant, the
gains only mean something together with the unit of the error they act on; whether the paper's Tables 3-4
assume radians or degrees is an open question (model notes §13.8) that the AHV loop module settles, not this
one.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from ahv._jit import kernel
from ahv.errors import ConfigError

__all__ = [
    "ALPHA_GAINS",
    "GAIN_FIELDS",
    "G_MIN_ABS",
    "L2_HAT0_ALPHA",
    "PITCH_GAINS",
    "VELOCITY_GAINS",
    "SlidingGains",
    "gain_adaptation_rate",
    "ptsmc_control",
    "reaching_law",
    "reaching_time",
    "sig",
    "sliding_time_bound",
    "surface",
    "surface_rate",
    "tsmc_control",
    "uncertainty_estimate_rate",
]

G_MIN_ABS = 1e-12
"""Smallest control effectiveness ``|g|`` that the control laws divide by; below it they return NaN."""


# --- kernels -----------------------------------------------------------------------------------------------
@kernel
def sig(x: float, gamma: float, eps: float = 0.0) -> float:
    """Signed power ``sig^gamma(x) = |x|^gamma sgn(x)`` (paper Eq. (8)), optionally linear near zero.

    Parameters
    ----------
    x : float
        Argument (any unit; the result has that unit to the power ``gamma``).
    gamma : float
        Exponent [-]. The sliding-mode laws use ``gamma > 0``.
    eps : float, default 0
        Boundary layer [unit of x]: for ``|x| < eps`` the value is ``x eps^(gamma - 1)``, the chord that meets
        the power law at ``+-eps`` (continuous, finite slope). 0 (the default): the paper's Eq. (8) exactly.
        Beyond the paper (``ptsmc_plus``'s velocity loop): with ``gamma < 1`` the slope at 0 is infinite, and
        with an actuator lag in the loop that sustains a limit cycle once the error is small.

    Returns
    -------
    float
        ``|x|^gamma sgn(x)``. ``sig(0, gamma) = 0`` for ``gamma >= 0`` (for ``gamma = 0`` this is ``sgn``
        with ``sgn(0) = 0``, the limit of Eq. (16) that gives Eq. (15)); ``NaN`` for ``x = 0`` and
        ``gamma < 0`` (singular); ``NaN`` if ``x`` or ``gamma`` is NaN.

    Notes
    -----
    Odd, non-decreasing and continuous for ``gamma > 0``; ``x sig^gamma(x) = |x|^(gamma + 1)`` (the identity
    used in paper Eq. (13) and (26)). For ``0 < gamma < 1`` it is not Lipschitz at 0 (the paper calls it
    "continuous and smooth", Section 3.1; it is continuous but not differentiable there).

    Examples
    --------
    >>> sig(-4.0, 0.5)
    -2.0
    >>> sig(0.0, 0.65)
    0.0
    >>> sig(0.01, 0.5, 0.04)  # inside the boundary layer: 0.01 * 0.04^-0.5
    0.05
    """
    if eps > 0.0 and abs(x) < eps:
        return x * eps ** (gamma - 1.0)
    if x == 0.0:
        if gamma >= 0.0:
            return 0.0
        return math.nan
    return math.copysign(abs(x) ** gamma, x)


@kernel
def surface_rate(e: float, k1: float, gamma1: float, k2: float, gamma2: float, eps: float = 0.0) -> float:
    """Integrand of the nonsingular fast terminal sliding surface, ``k1 sig^gamma1(e) + k2 sig^gamma2(e)``.

    This is the time derivative of the surface's integral state (paper Eq. (7)); on the surface
    ``e' = -surface_rate(e, ...)`` (Eq. (10)).

    Parameters
    ----------
    e : float
        Tracking error ``x - x_c`` [unit of x].
    k1, gamma1 : float
        Far-field gain [unit of x^(1 - gamma1) / s] and exponent ``gamma1 >= 1`` [-].
    k2, gamma2 : float
        Near-field gain [unit of x^(1 - gamma2) / s] and exponent ``0 < gamma2 < 1`` [-].
    eps : float, default 0
        Boundary layer of both ``sig`` terms (:func:`sig`; 0: the paper's Eq. (7)).

    Returns
    -------
    float
        ``k1 sig^gamma1(e) + k2 sig^gamma2(e)`` [unit of x / s].

    Examples
    --------
    >>> surface_rate(4.0, 1.0, 1.0, 2.0, 0.5)
    8.0
    """
    return k1 * sig(e, gamma1, eps) + k2 * sig(e, gamma2, eps)


@kernel
def surface(e: float, integral: float) -> float:
    """Sliding variable ``sigma = e + integral`` (paper Eq. (7)).

    Parameters
    ----------
    e : float
        Tracking error ``x - x_c`` [unit of x].
    integral : float
        The integral state ``int_0^t (k1 sig^gamma1(e) + k2 sig^gamma2(e)) dtau`` [unit of x], whose rate is
        :func:`surface_rate`. The paper starts it at 0, so ``sigma(0) = e(0)``.

    Returns
    -------
    float
        ``sigma`` [unit of x].
    """
    return e + integral


@kernel
def reaching_law(sigma: float, l1: float, l2: float, eta: float) -> float:
    """Desired surface dynamics ``sigma' = -l1 sigma - l2 sig^eta(sigma)`` (paper Eq. (16)).

    Parameters
    ----------
    sigma : float
        Sliding variable [unit of x].
    l1 : float
        Linear (exponential) reaching gain [1/s], ``l1 > 0``.
    l2 : float
        Power reaching gain [unit of x^(1 - eta) / s], ``l2 >= 0``.
    eta : float
        Reaching exponent, ``0 < eta < 1`` [-] (``eta = 0`` is the exponential law Eq. (15)).

    Returns
    -------
    float
        ``sigma'`` [unit of x / s].

    Examples
    --------
    >>> reaching_law(4.0, 1.0, 2.0, 0.5)
    -8.0
    """
    return -l1 * sigma - l2 * sig(sigma, eta)


@kernel
def reaching_time(sigma0: float, l1: float, l2: float, eta: float) -> float:
    """Time for the reaching law (Eq. (16)) to bring ``sigma`` from ``sigma0`` exactly to 0 (Eq. (17)).

    Parameters
    ----------
    sigma0 : float
        Sliding variable at the start [unit of x].
    l1 : float
        Linear reaching gain [1/s], ``l1 >= 0``.
    l2 : float
        Power reaching gain [unit of x^(1 - eta) / s], ``l2 >= 0``.
    eta : float
        Reaching exponent, ``0 <= eta < 1`` [-].

    Returns
    -------
    float
        ``T = ln(1 + (l1 / l2) |sigma0|^(1 - eta)) / (l1 (1 - eta))`` [s]. ``0`` for ``sigma0 = 0``;
        ``|sigma0|^(1 - eta) / (l2 (1 - eta))`` for ``l1 = 0`` (the limit); ``inf`` for ``l2 = 0`` and
        ``sigma0 != 0`` (exponential decay never reaches 0); ``NaN`` for ``l1 < 0``, ``l2 < 0``,
        ``eta`` outside ``[0, 1)`` or a NaN input.

    Notes
    -----
    Correction of the paper. Eq. (17) is printed with the ratio ``l2/l1``:
    ``T = ln(1 + (l2/l1) |sigma(0)|^(1-eta)) / (l1 (1-eta))``. Solving Eq. (16) exactly -- with
    ``y = |sigma|^(1-eta)`` it becomes linear, ``y' = -(1-eta)(l1 y + l2)`` -- gives the ratio ``l1/l2``
    used here (as in the fast-terminal reaching-law literature the paper cites, its Ref. [34]). The
    printed form is also wrong in the limit ``l2 -> 0``, where it gives ``T -> 0`` instead of infinity.
    ``tests/test_smc.py`` confirms the corrected time against a closed-loop simulation.

    Examples
    --------
    >>> round(reaching_time(1.0, 2.0, 1.0, 0.5), 6)  # ln(3)
    1.098612
    """
    if not (l1 >= 0.0 and l2 >= 0.0 and 0.0 <= eta < 1.0) or math.isnan(sigma0):
        return math.nan
    s = abs(sigma0)
    if s == 0.0:
        return 0.0
    if l2 == 0.0:
        return math.inf
    y0 = s ** (1.0 - eta)
    if l1 == 0.0:
        return y0 / (l2 * (1.0 - eta))
    return math.log1p(l1 / l2 * y0) / (l1 * (1.0 - eta))


@kernel
def sliding_time_bound(e0: float, k2: float, gamma2: float) -> float:
    """Upper bound on the time for the sliding-mode error dynamics (Eq. (10)) to bring ``e`` to 0.

    Paper Eq. (12)/(14): ``T <= |e0|^(1 - gamma2) / ((1 - gamma2) k2)``, from the Lyapunov inequality
    Eq. (13), which drops the ``k1`` term (so the bound holds for any ``k1 >= 0``, ``gamma1 >= 1``).

    Parameters
    ----------
    e0 : float
        Tracking error at the instant the surface is reached [unit of x]. (Eq. (14) writes ``e(0)``; it is
        the error at the reaching instant, which is ``t = 0`` only if ``sigma(0) = 0``.)
    k2 : float
        Near-field surface gain [unit of x^(1 - gamma2) / s], ``k2 >= 0``.
    gamma2 : float
        Near-field exponent, ``0 <= gamma2 < 1`` [-].

    Returns
    -------
    float
        The bound [s]; ``0`` for ``e0 = 0``; ``inf`` for ``k2 = 0`` and ``e0 != 0``; ``NaN`` for ``k2 < 0``,
        ``gamma2`` outside ``[0, 1)`` or a NaN input.

    Examples
    --------
    >>> sliding_time_bound(4.0, 1.0, 0.5)
    4.0
    """
    if not (k2 >= 0.0 and 0.0 <= gamma2 < 1.0) or math.isnan(e0):
        return math.nan
    s = abs(e0)
    if s == 0.0:
        return 0.0
    if k2 == 0.0:
        return math.inf
    return s ** (1.0 - gamma2) / ((1.0 - gamma2) * k2)


@kernel
def uncertainty_estimate_rate(sigma: float, lam: float) -> float:
    """Adaptive law of the uncertainty estimate, ``d_hat' = lambda sigma`` (paper Eq. (20), (54)).

    Parameters
    ----------
    sigma : float
        Sliding variable [unit of x].
    lam : float
        Learning gain ``lambda >= 0`` [1/s^2].

    Returns
    -------
    float
        ``d_hat'`` [unit of x / s^2].
    """
    return lam * sigma


@kernel
def gain_adaptation_rate(sigma: float, mu: float) -> float:
    """Adaptive law of the reaching gain, ``l2_hat' = mu |sigma|`` (paper Eq. (23), (40)).

    Parameters
    ----------
    sigma : float
        Sliding variable [unit of x].
    mu : float
        Adaptation gain ``mu >= 0`` [1 / (s^2 unit of x^eta)].

    Returns
    -------
    float
        ``l2_hat'`` (``>= 0``, so ``l2_hat`` never decreases).

    Notes
    -----
    Eq. (23) has no leakage or dead zone. With the continuous ``sig^eta`` reaching term a persistent
    disturbance keeps ``|sigma| > 0``, so ``l2_hat`` keeps growing (slowly) for as long as the disturbance
    lasts; the paper's Eq. (29)-(32) bound depends on ``l2_hat`` itself.
    """
    return mu * abs(sigma)


@kernel
def tsmc_control(
    f: float,
    g: float,
    xc_dot: float,
    e: float,
    sigma: float,
    k1: float,
    gamma1: float,
    k2: float,
    gamma2: float,
    l1: float,
    l2: float,
    eta: float,
    d_hat: float,
    eps: float = 0.0,
) -> float:
    """Nonsingular fast terminal sliding-mode control (paper Eq. (19); with an estimate, Eq. (21)).

    ``u = -g^-1 [f - x_c' + k1 sig^gamma1(e) + k2 sig^gamma2(e) + l1 sigma + l2 sig^eta(sigma) + d_hat]``.
    With ``d_hat = d`` (the true uncertainty) this is the ideal law Eq. (19), which makes the surface follow
    the reaching law Eq. (16) exactly; with ``d_hat`` the state of Eq. (20) it is Eq. (21) (Eq. (53)/(56) in
    the pitch loop); with ``d_hat = 0`` it is Eq. (19) without the uncertainty term (Eq. (49) in the
    velocity loop).

    Parameters
    ----------
    f : float
        Known drift ``f(x)`` of Eq. (6) [unit of x / s].
    g : float
        Control effectiveness ``g(x)`` [unit of x / (s unit of u)]; must satisfy ``|g| >= G_MIN_ABS``.
    xc_dot : float
        Reference rate ``x_c'`` [unit of x / s].
    e : float
        Tracking error ``x - x_c`` [unit of x].
    sigma : float
        Sliding variable (:func:`surface`) [unit of x].
    k1, gamma1, k2, gamma2 : float
        Surface gains and exponents (Eq. (7)).
    l1, l2, eta : float
        Reaching-law gains and exponent (Eq. (16)).
    d_hat : float
        Uncertainty compensation [unit of x / s]: the true ``d`` (Eq. (19)), the estimate (Eq. (21)) or 0.
    eps : float, default 0
        Boundary layer of every ``sig`` term (:func:`sig`; 0: the paper's law).

    Returns
    -------
    float
        Control ``u`` [unit of u]; ``NaN`` if ``|g| < G_MIN_ABS`` (control singular) or any input is NaN --
        callers check and raise.

    Examples
    --------
    >>> tsmc_control(1.0, 2.0, 0.0, 0.0, 0.0, 1.0, 1.5, 1.0, 0.5, 1.0, 1.0, 0.5, 0.0)
    -0.5
    """
    if not abs(g) >= G_MIN_ABS:
        return math.nan
    bracket = (
        f
        - xc_dot
        + surface_rate(e, k1, gamma1, k2, gamma2, eps)
        + l1 * sigma
        + l2 * sig(sigma, eta, eps)
        + d_hat
    )
    return -bracket / g


@kernel
def ptsmc_control(
    f: float,
    g: float,
    xc_dot: float,
    e: float,
    sigma: float,
    k1: float,
    gamma1: float,
    k2: float,
    gamma2: float,
    l1: float,
    l2_hat: float,
    eta: float,
) -> float:
    """Parameter-adaptive terminal sliding-mode control (paper Eq. (22); Eq. (39) in the alpha loop).

    ``u = -g^-1 [f - x_c' + k1 sig^gamma1(e) + k2 sig^gamma2(e) + l1 sigma + l2_hat sig^eta(sigma)]``, with
    ``l2_hat`` the state of Eq. (23) (:func:`gain_adaptation_rate`). No uncertainty estimate.

    Parameters
    ----------
    f, g, xc_dot, e, sigma, k1, gamma1, k2, gamma2, l1, eta : float
        As in :func:`tsmc_control`.
    l2_hat : float
        Current adaptive reaching gain ``l2_hat`` [unit of x^(1 - eta) / s].

    Returns
    -------
    float
        Control ``u`` [unit of u]; ``NaN`` if ``|g| < G_MIN_ABS`` or any input is NaN.
    """
    return tsmc_control(f, g, xc_dot, e, sigma, k1, gamma1, k2, gamma2, l1, l2_hat, eta, 0.0)


# --- gains -------------------------------------------------------------------------------------------------
GAIN_FIELDS = ("k1", "gamma1", "k2", "gamma2", "l1", "l2", "eta", "lam", "mu")
"""Field order of :meth:`SlidingGains.to_array`."""

GAIN_RANGES: dict[str, tuple[float, bool, float, bool, str]] = {
    "k1": (0.0, False, math.inf, False, "Eq. (7)"),
    "gamma1": (1.0, True, math.inf, False, "Eq. (7)"),
    "k2": (0.0, False, math.inf, False, "Eq. (7)"),
    "gamma2": (0.0, False, 1.0, False, "Eq. (7)"),
    "l1": (0.0, False, math.inf, False, "Eq. (16)"),
    "l2": (0.0, True, math.inf, False, "Eq. (16)"),
    "eta": (0.0, False, 1.0, False, "Eq. (16)"),
    "lam": (0.0, True, math.inf, False, "Eq. (20)"),
    "mu": (0.0, True, math.inf, False, "Eq. (23)"),
}
"""Valid range of each gain the theory requires: field -> (lower, lower inclusive, upper, upper inclusive,
source equation)."""


def _fmt(value: float) -> str:
    return f"{value:.10g}"


@dataclass(frozen=True)
class SlidingGains:
    """Gains of one nonsingular fast terminal sliding-mode channel (paper Eq. (7), (16), (20), (23)).

    Parameters
    ----------
    k1 : float
        Far-field surface gain, ``k1 > 0`` (Eq. (7)).
    gamma1 : float
        Far-field surface exponent, ``gamma1 >= 1`` (Eq. (7)).
    k2 : float
        Near-field surface gain, ``k2 > 0`` (Eq. (7)).
    gamma2 : float
        Near-field surface exponent, ``0 < gamma2 < 1`` (Eq. (7)).
    l1 : float
        Linear reaching gain, ``l1 > 0`` (Eq. (16)).
    l2 : float
        Power reaching gain, ``l2 >= 0`` (Eq. (16)); for the parameter-adaptive law (Eq. (22)-(23)) the
        *initial* value ``l2_hat(0)``.
    eta : float
        Reaching exponent, ``0 < eta < 1`` (Eq. (16)).
    lam : float, default 0
        Learning gain of the uncertainty estimate, ``lambda >= 0`` (Eq. (20)); 0 means no estimate.
    mu : float, default 0
        Adaptation gain of ``l2_hat``, ``mu >= 0`` (Eq. (23)); 0 means fixed ``l2``.

    Raises
    ------
    ConfigError
        A field that is not a finite real number or lies outside its range; the message names the field,
        the value and the range.

    Notes
    -----
    The paper states ``l1, l2 > 0`` and ``mu > 0``; ``l2 = 0`` (a zero initial adaptive gain) and
    ``lam = mu = 0`` (the law without that adaptation) are admitted here. Units follow the channel's error
    (see the module docstring and model notes §13.8).
    """

    k1: float
    gamma1: float
    k2: float
    gamma2: float
    l1: float
    l2: float
    eta: float
    lam: float = 0.0
    mu: float = 0.0

    _RANGES: ClassVar[dict[str, tuple[float, bool, float, bool, str]]] = GAIN_RANGES

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            name = f.name
            value = getattr(self, name)
            lo, lo_inc, hi, hi_inc, source = self._RANGES[name]
            left = "[" if lo_inc else "("
            right = "]" if hi_inc else ")"
            valid = f"{left}{_fmt(lo)}, {_fmt(hi)}{right}"
            real = isinstance(value, (int, float, np.integer, np.floating))
            if isinstance(value, (bool, np.bool_)) or not real:
                raise ConfigError(
                    f"SlidingGains.{name} must be a real number in {valid} (paper {source}), "
                    f"got {value!r} ({type(value).__name__})"
                )
            value = float(value)
            ok_lo = value >= lo if lo_inc else value > lo
            ok_hi = value <= hi if hi_inc else value < hi
            if not (math.isfinite(value) and ok_lo and ok_hi):
                raise ConfigError(
                    f"SlidingGains.{name} = {_fmt(value)} is invalid; valid range: {name} in {valid} "
                    f"(paper {source})"
                )
            object.__setattr__(self, name, value)

    def to_array(self) -> np.ndarray:
        """The gains as a float64 array in :data:`GAIN_FIELDS` order, for numba kernels.

        Returns
        -------
        ndarray, shape (9,)
            ``[k1, gamma1, k2, gamma2, l1, l2, eta, lam, mu]``.

        Examples
        --------
        >>> VELOCITY_GAINS.to_array()[[0, 3]].tolist()
        [0.0001, 0.2]
        """
        return np.array([getattr(self, name) for name in GAIN_FIELDS], dtype=np.float64)


L2_HAT0_ALPHA = 0.0
"""Initial adaptive gain ``l2_hat_alpha(0)`` of the alpha loop -- an open choice (model notes §13.10).

Paper Table 3 gives ``mu_alpha`` but no ``l_alpha2``: it is adapted by Eq. (40) and its initial value is not
stated. 0 is chosen: the loop starts with the pure exponential reaching term ``l1 sigma`` and the power term
is built up by Eq. (40) only as far as the disturbances require. Override with
``dataclasses.replace(ALPHA_GAINS, l2=...)``.
"""

ALPHA_GAINS = SlidingGains(
    k1=0.001, gamma1=1.01, k2=0.001, gamma2=0.65, l1=1.0, l2=L2_HAT0_ALPHA, eta=0.75, lam=0.0, mu=55.0
)
"""Angle-of-attack loop, paper Table 3 (parameter-adaptive law Eq. (39)-(40)); ``l2`` is ``l2_hat(0)``."""

VELOCITY_GAINS = SlidingGains(k1=0.0001, gamma1=1.001, k2=0.005, gamma2=0.2, l1=0.1, l2=0.1, eta=0.5)
"""Velocity loop, paper Table 4 (fixed-gain law Eq. (49): no estimate, no adaptation)."""

PITCH_GAINS = SlidingGains(
    k1=0.5, gamma1=1.6, k2=0.25, gamma2=0.85, l1=0.3, l2=4.5, eta=0.95, lam=10.0, mu=0.0
)
"""Pitch-rate loop, paper Table 4 (uncertainty-estimation law Eq. (53)-(54); ``d_hat_q(0)`` is not given)."""

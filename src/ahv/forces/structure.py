"""Fuselage flexibility: two Euler-Bernoulli cantilevers clamped at the CG, one mode each (model notes §4).

The paper models the slender fuselage as two cantilever beams fixed at the centre of mass [paper, Sec. 2];
the fore beam runs from the CG to the nose (length L_f' = x_cg), the aft beam from the CG to the trailing
edge (L_a' = L - x_cg) [derived, model notes §4.1]. Each keeps its first cantilever mode.

Beam coordinate ``x`` [m]: distance from the CG along the beam, positive towards the free end (forward on
the fore beam, aft on the aft beam); ``xi = x / L'``. Deflection w(x, t) = phi(x) eta(t), positive **up**
on both beams.

Mode (textbook Euler-Bernoulli cantilever, e.g. Blevins, *Formulas for Natural Frequency and Mode Shape*,
Table 8-1; model notes §4.2):

    1 + cos(beta) cosh(beta) = 0                   -> beta = beta_1 L' = 1.8751041 (BETA1)
    sigma = (sinh beta - sin beta) / (cosh beta + cos beta) = 0.7340955
    Phi(xi) = cosh(beta xi) - cos(beta xi) - sigma (sinh(beta xi) - sin(beta xi)),   int_0^1 Phi^2 = 1
    phi(x) = Phi(x / L') / sqrt(mhat L')           (mass-normalised: int mhat phi^2 dx = 1)
    omega = beta^2 sqrt(EI / (mhat L'^4))
    lambda = mhat int phi dx,   psi = mhat int x phi dx    (paper Eq. (2) definitions; closed forms)

Units (per unit span): mhat [kg/m^2], phi [m^0.5 kg^-0.5], eta [kg^0.5 m^0.5], phi' [kg^-0.5 m^-0.5]
(rad per unit eta), lambda [kg^0.5 m^-0.5], psi [kg^0.5 m^0.5].

Panel angles (model notes §1.3, [choice; evidence derived]): each panel rotates by the **beam slope at the
free end**,

    delta_tau_f = phi_f'(L_f') eta_f   (nose up +),     delta_tau_a = phi_a'(L_a') eta_a   (tail up +).

Evidence: paper Table 1 gives alpha_rigid - alpha_flex = 3.695 - 2.967 = 0.728 deg at M8/26 km, while the
tip slope at the paper's eta_f = 6.3035 is 0.738 deg, so the bow-shock turning angle alpha + tau1l +
delta_tau_f is the same in both trims; the chord angle w_tip / L_f' would give 0.536 deg.

Generalised forces (model notes §4.3): N = int f_z phi dx + sum P_k phi(x_k). For a load that is uniform
(or linear, a + b x) on a segment, :func:`segment_integrals` gives int phi dx and int x phi dx in closed
form (antiderivatives of cosh, cos, sinh, sin).

The njit kernels take plain floats (the nondimensional ones also accept arrays); :class:`BeamMode` is the
validated Python view, :func:`beam_modes` builds both modes from a :class:`~ahv.vehicle.Vehicle`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum

import numpy as np

from ahv._jit import kernel
from ahv.errors import EnvelopeError
from ahv.vehicle import Vehicle

__all__ = [
    "AFT",
    "BETA1",
    "FORE",
    "SIGMA1",
    "B",
    "BeamMode",
    "beam_modes",
    "beams_array",
    "cantilever_characteristic",
    "mode_curvature",
    "mode_integral",
    "mode_moment_integral",
    "mode_shape",
    "mode_shear",
    "mode_slope",
    "panel_angle_change",
    "phi",
    "phi_slope",
    "segment_integrals",
]


def cantilever_characteristic(beta: float) -> float:
    """Clamped-free frequency equation 1 + cos(beta) cosh(beta); its roots are beta_n L (Blevins 8-1)."""
    return 1.0 + math.cos(beta) * math.cosh(beta)


BETA1: float = 1.8751040687119611
"""First clamped-free eigenvalue beta_1 L' = 1.87510407 [-]: the root of 1 + cos x cosh x = 0 between 1.5
and 2.5 (Blevins 8-1), as ``scipy.optimize.brentq`` finds it at the float64 limit (xtol 1e-15; the nearest
double to mpmath's 1.87510406871196116645: tests/test_structure.py). A literal, so that importing the force
model does not import scipy.optimize (~0.3 s of every command's start)."""
SIGMA1: float = (math.sinh(BETA1) - math.sin(BETA1)) / (math.cosh(BETA1) + math.cos(BETA1))
"""Mode-shape constant sigma_1 = (sinh b - sin b)/(cosh b + cos b) = 0.7340955 [-]."""


# --- nondimensional kernels (xi = x / L', 0 <= xi <= 1; analytic continuation outside) ------------------
@kernel(allocates=True)  # also on arrays, whose result it allocates
def mode_shape(xi):
    """Cantilever mode Phi(xi) = cosh b xi - cos b xi - sigma (sinh b xi - sin b xi); Phi(1) = 2."""
    b = BETA1 * xi
    return np.cosh(b) - np.cos(b) - SIGMA1 * (np.sinh(b) - np.sin(b))


@kernel(allocates=True)  # also on arrays, whose result it allocates
def mode_slope(xi):
    """dPhi/dxi = b (sinh + sin - sigma (cosh - cos)); dPhi/dxi(1) = 2.75301."""
    b = BETA1 * xi
    return BETA1 * (np.sinh(b) + np.sin(b) - SIGMA1 * (np.cosh(b) - np.cos(b)))


@kernel(allocates=True)  # also on arrays, whose result it allocates
def mode_curvature(xi):
    """d2Phi/dxi2 = b^2 (cosh + cos - sigma (sinh + sin)); zero at the free end (no moment)."""
    b = BETA1 * xi
    return BETA1 * BETA1 * (np.cosh(b) + np.cos(b) - SIGMA1 * (np.sinh(b) + np.sin(b)))


@kernel(allocates=True)  # also on arrays, whose result it allocates
def mode_shear(xi):
    """d3Phi/dxi3 = b^3 (sinh - sin - sigma (cosh + cos)); zero at the free end (no shear)."""
    b = BETA1 * xi
    return BETA1 * BETA1 * BETA1 * (np.sinh(b) - np.sin(b) - SIGMA1 * (np.cosh(b) + np.cos(b)))


@kernel(allocates=True)  # also on arrays, whose result it allocates
def mode_integral(xi):
    """int_0^xi Phi ds = (sinh - sin - sigma (cosh + cos) + 2 sigma) / b; = 2 sigma / b = 0.78299 at 1."""
    b = BETA1 * xi
    return (np.sinh(b) - np.sin(b) - SIGMA1 * (np.cosh(b) + np.cos(b)) + 2.0 * SIGMA1) / BETA1


@kernel(allocates=True)  # also on arrays, whose result it allocates
def mode_moment_integral(xi):
    """int_0^xi s Phi(s) ds, by parts: xi F(xi) - [(cosh + cos) - sigma (sinh + sin) - 2] / b^2.

    F = (sinh - sin - sigma (cosh + cos)) / b is an antiderivative of Phi. At xi = 1, F = 0 and the
    bracket is Phi''(1)/b^2 = 0, so the value is 2 / b^2 = 0.568835.
    """
    b = BETA1 * xi
    f = (np.sinh(b) - np.sin(b) - SIGMA1 * (np.cosh(b) + np.cos(b))) / BETA1
    g = (np.cosh(b) + np.cos(b) - SIGMA1 * (np.sinh(b) + np.sin(b)) - 2.0) / (BETA1 * BETA1)
    return xi * f - g


# --- dimensional kernels (beam coordinate x [m] from the CG) ---------------------------------------------
@kernel(allocates=True)  # also on arrays, whose result it allocates
def phi(x, length, mhat):
    """Mass-normalised mode phi(x) = Phi(x/L') / sqrt(mhat L') [m^0.5 kg^-0.5].

    Parameters
    ----------
    x : float
        Beam coordinate, distance from the CG towards the free end [m], 0 <= x <= length.
    length : float
        Beam length L' [m].
    mhat : float
        Beam mass per length per span [kg/m^2].
    """
    return mode_shape(x / length) / np.sqrt(mhat * length)


@kernel(allocates=True)  # also on arrays, whose result it allocates
def phi_slope(x, length, mhat):
    """Mode slope dphi/dx = Phi'(x/L') / (L' sqrt(mhat L')) [rad per unit eta]; arguments as :func:`phi`."""
    return mode_slope(x / length) / (length * np.sqrt(mhat * length))


@kernel
def segment_integrals(x0, x1, length, mhat):
    """Closed-form int_{x0}^{x1} phi dx and int_{x0}^{x1} x phi dx over a beam segment.

    A load f_z(x) = a + b x [N/m per span, upward] on [x0, x1] contributes a I0 + b I1 to the generalised
    force N (model notes §4.3); a uniform pressure load is b = 0.

    Parameters
    ----------
    x0, x1 : float
        Segment ends in beam coordinates [m], 0 <= x0, x1 <= length (not checked here; see
        :meth:`BeamMode.segment_integrals`).
    length, mhat : float
        Beam length [m] and mass per length per span [kg/m^2].

    Returns
    -------
    I0 : float
        int phi dx [m^1.5 kg^-0.5].
    I1 : float
        int x phi dx [m^2.5 kg^-0.5].
    """
    scale = 1.0 / np.sqrt(mhat * length)
    xi0 = x0 / length
    xi1 = x1 / length
    i0 = scale * length * (mode_integral(xi1) - mode_integral(xi0))
    i1 = scale * length * length * (mode_moment_integral(xi1) - mode_moment_integral(xi0))
    return i0, i1


@kernel
def panel_angle_change(tip_slope, eta):
    """Panel rotation delta_tau = phi'(L') eta [rad] (beam slope at the free end; model notes §1.3)."""
    return tip_slope * eta


class B(IntEnum):
    """Index layout of :meth:`BeamMode.to_array` / the rows of :func:`beams_array`.

    ====  ===============  ==================================================
    idx   name             meaning [unit]
    ====  ===============  ==================================================
    0     LENGTH           beam length L' [m]
    1     MHAT             mass per length per span [kg/m^2]
    2     EI               bending stiffness per span [N m^2/m]
    3     OMEGA            natural frequency [rad/s]
    4     ZETA             damping ratio [-]
    5     SCALE            1 / sqrt(mhat L') [m^0.5 kg^-0.5]
    6     TIP_DEFLECTION   phi(L') [m per unit eta]
    7     TIP_SLOPE        phi'(L') [rad per unit eta]
    8     LAMBDA           mhat int phi dx [kg^0.5 m^-0.5]
    9     PSI              mhat int x phi dx [kg^0.5 m^0.5]
    ====  ===============  ==================================================
    """

    LENGTH = 0
    MHAT = 1
    EI = 2
    OMEGA = 3
    ZETA = 4
    SCALE = 5
    TIP_DEFLECTION = 6
    TIP_SLOPE = 7
    LAMBDA = 8
    PSI = 9


FORE = 0
"""Row of the fore beam in :func:`beams_array`."""
AFT = 1
"""Row of the aft beam in :func:`beams_array`."""


@dataclass(frozen=True)
class BeamMode:
    """First cantilever mode of one beam (mass-normalised; model notes §4.2).

    Build with :meth:`from_beam` or :func:`beam_modes`. Methods take beam coordinates x [m] (from the CG
    towards the free end), scalars or arrays, and raise :class:`~ahv.errors.EnvelopeError` outside
    [0, length].
    """

    name: str
    """``"fore"`` or ``"aft"``."""
    length: float
    """Beam length L' [m]."""
    mhat: float
    """Mass per length per span [kg/m^2]."""
    EI: float
    """Bending stiffness per span [N m^2/m]."""
    zeta: float
    """Modal damping ratio [-]."""
    omega: float
    """Natural frequency (beta_1 L')^2 sqrt(EI / (mhat L'^4)) [rad/s]."""
    scale: float
    """Normalisation 1 / sqrt(mhat L') [m^0.5 kg^-0.5]: phi = scale * Phi(x / L')."""
    tip_deflection_per_eta: float
    """phi(L') = 2 scale [m per unit eta]."""
    tip_slope_per_eta: float
    """phi'(L') [rad per unit eta]; the panel rotation per unit eta (model notes §1.3)."""
    lam: float
    """lambda = mhat int_0^L' phi dx [kg^0.5 m^-0.5] (paper Eq. (2))."""
    psi: float
    """psi = mhat int_0^L' x phi dx [kg^0.5 m^0.5] (paper Eq. (2); magnitude, sign convention model notes
    §5.3)."""

    @classmethod
    def from_beam(cls, name: str, length: float, mhat: float, EI: float, zeta: float) -> BeamMode:
        """The first mode of a uniform cantilever of ``length`` [m], ``mhat`` [kg/m^2], ``EI`` [N m^2/m]."""
        scale = 1.0 / math.sqrt(mhat * length)
        i0, i1 = segment_integrals(0.0, length, length, mhat)
        return cls(
            name=name,
            length=float(length),
            mhat=float(mhat),
            EI=float(EI),
            zeta=float(zeta),
            omega=BETA1**2 * math.sqrt(EI / (mhat * length**4)),
            scale=scale,
            tip_deflection_per_eta=float(phi(length, length, mhat)),
            tip_slope_per_eta=float(phi_slope(length, length, mhat)),
            lam=mhat * float(i0),
            psi=mhat * float(i1),
        )

    @property
    def frequency_hz(self) -> float:
        """Natural frequency omega / (2 pi) [Hz]."""
        return self.omega / (2.0 * math.pi)

    def _check(self, x: np.ndarray, what: str) -> None:
        tol = 1e-12 * self.length
        if x.size and not (np.all(x >= -tol) and np.all(x <= self.length + tol)):
            bad = x[~((x >= -tol) & (x <= self.length + tol))].ravel()[0]
            raise EnvelopeError(
                f"BeamMode({self.name!r}).{what}: x={float(bad):.10g} m is outside the beam "
                f"[0, {self.length:.10g}] m"
            )

    def _eval(self, kernel, x, what: str, factor: float):
        arr = np.asarray(x, dtype=np.float64)
        self._check(arr, what)
        out = factor * kernel(arr / self.length)
        return float(out) if arr.ndim == 0 else out

    def shape(self, x):
        """Mode shape phi(x) [m^0.5 kg^-0.5] (deflection per unit eta, up +)."""
        return self._eval(mode_shape, x, "shape", self.scale)

    def slope(self, x):
        """Mode slope phi'(x) [rad per unit eta]; e.g. the aft-beam slope at the elevator, ``slope(x_cs)``."""
        return self._eval(mode_slope, x, "slope", self.scale / self.length)

    def curvature(self, x):
        """phi''(x) [m^-1.5 kg^-0.5]; EI phi'' eta is the bending moment [N m/m]."""
        return self._eval(mode_curvature, x, "curvature", self.scale / self.length**2)

    def shear(self, x):
        """phi'''(x) [m^-2.5 kg^-0.5]; EI phi''' eta is the shear force [N/m]."""
        return self._eval(mode_shear, x, "shear", self.scale / self.length**3)

    def segment_integrals(self, x0: float, x1: float) -> tuple[float, float]:
        """(int phi dx, int x phi dx) over [x0, x1] in beam coordinates (see :func:`segment_integrals`)."""
        self._check(np.array([x0, x1], dtype=np.float64), "segment_integrals")
        i0, i1 = segment_integrals(float(x0), float(x1), self.length, self.mhat)
        return float(i0), float(i1)

    def generalized_force_uniform(self, load: float, x0: float, x1: float) -> float:
        """Generalised force of a uniform upward load ``load`` [N/m per span] on [x0, x1]: load int phi dx."""
        return load * self.segment_integrals(x0, x1)[0]

    def delta_tau(self, eta):
        """Panel rotation phi'(L') eta [rad] (fore: nose up +, aft: tail up +; model notes §1.3)."""
        out = self.tip_slope_per_eta * np.asarray(eta, dtype=np.float64)
        return float(out) if out.ndim == 0 else out

    def tip_deflection(self, eta):
        """Free-end deflection phi(L') eta [m] (up +)."""
        out = self.tip_deflection_per_eta * np.asarray(eta, dtype=np.float64)
        return float(out) if out.ndim == 0 else out

    def to_array(self) -> np.ndarray:
        """The mode's numbers as a flat float64 array indexed by :class:`B`."""
        a = np.empty(len(B), dtype=np.float64)
        a[B.LENGTH] = self.length
        a[B.MHAT] = self.mhat
        a[B.EI] = self.EI
        a[B.OMEGA] = self.omega
        a[B.ZETA] = self.zeta
        a[B.SCALE] = self.scale
        a[B.TIP_DEFLECTION] = self.tip_deflection_per_eta
        a[B.TIP_SLOPE] = self.tip_slope_per_eta
        a[B.LAMBDA] = self.lam
        a[B.PSI] = self.psi
        return a


def beam_modes(vehicle: Vehicle) -> tuple[BeamMode, BeamMode]:
    """The fore and aft beam modes of ``vehicle`` (model notes §4).

    Fore beam: length x_cg, mhat_f; aft beam: length L - x_cg, mhat_a; both EI and zeta from
    ``vehicle.structure``.

    Examples
    --------
    >>> from ahv.vehicle import Vehicle
    >>> fore, aft = beam_modes(Vehicle())
    >>> round(fore.omega, 3), round(aft.omega, 3)
    (16.029, 19.57)
    """
    s, mp = vehicle.structure, vehicle.mass
    fore = BeamMode.from_beam("fore", vehicle.beam_length_fore, mp.mhat_f, s.EI, s.zeta)
    aft = BeamMode.from_beam("aft", vehicle.beam_length_aft, mp.mhat_a, s.EI, s.zeta)
    return fore, aft


def beams_array(vehicle: Vehicle) -> np.ndarray:
    """Shape ``(2, len(B))`` float64 array: rows :data:`FORE`, :data:`AFT`; columns indexed by :class:`B`."""
    fore, aft = beam_modes(vehicle)
    return np.ascontiguousarray(np.stack([fore.to_array(), aft.to_array()]))

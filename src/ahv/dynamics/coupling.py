"""Physical limits of the SCFDM's inertial coupling (paper Eq. 2): Cauchy-Schwarz bounds and definiteness.

For a mass-normalised beam mode (int m-hat phi^2 dx = 1, model notes §4.2) the Cauchy-Schwarz inequality
bounds the coupling coefficients of paper Eq. (2) by the beam's own mass distribution:

    lambda^2 = (int m-hat phi dx)^2   <= int m-hat dx     = M_beam        (the beam's mass)
    psi^2    = (int m-hat x phi dx)^2 <= int m-hat x^2 dx = J_beam        (its inertia about the CG)

and the structural mass matrix of Eq. (2) at eta = 0 on (W, q, eta_f, eta_a),

    [[m, 0, lambda_f, lambda_a], [0, I_y, -psi_f, -psi_a],
     [lambda_f, -psi_f, 1, 0], [lambda_a, -psi_a, 0, 1]],

must be positive definite for the kinetic energy to be positive (model notes §5.3). A calibration factor
k_c on lambda and psi (:attr:`ahv.calibration.Calibration.inertial_coupling`) that breaks either is a fit, not
a physical beam; :func:`coupling_limits` measures both, and :class:`ahv.dynamics.DynamicModel` warns
(:class:`PhysicalLimitWarning`) when a calibrated strong model breaks them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["CouplingLimits", "PhysicalLimitWarning", "coupling_limits"]


class PhysicalLimitWarning(UserWarning):
    """A calibrated model breaks a physical limit (a Cauchy-Schwarz bound, an indefinite mass matrix)."""


@dataclass(frozen=True)
class CouplingLimits:
    """The inertial coupling of one vehicle against its physical limits (module docstring).

    Attributes
    ----------
    scale : float
        The inertial-coupling factor k_c applied [-].
    lambda_ratio, psi_ratio : tuple of float
        (fore, aft) (k_c lambda)^2 / M_beam and (k_c psi)^2 / J_beam [-]; above 1 breaks Cauchy-Schwarz.
    cauchy_schwarz_limit : float
        The largest k_c that keeps every ratio <= 1 [-].
    min_eigenvalue : float
        Smallest eigenvalue of the mass matrix scaled to a unit diagonal (D^-1/2 M D^-1/2) [-]; <= 0 is
        indefinite (or singular).
    definite_limit : float
        The k_c at which the scaled mass matrix becomes singular (inf if never) [-]: its eigenvalues are
        1 + k_c mu with mu those of the unit-scale off-diagonal part.
    """

    scale: float
    lambda_ratio: tuple[float, float]
    psi_ratio: tuple[float, float]
    cauchy_schwarz_limit: float
    min_eigenvalue: float
    definite_limit: float

    @property
    def violations(self) -> list[str]:
        """One sentence per broken limit (empty when the coupling is physical)."""
        out = []
        for what, ratios in (("lambda", self.lambda_ratio), ("psi", self.psi_ratio)):
            for beam, r in zip(("fore", "aft"), ratios, strict=True):
                if r > 1.0 + 1e-12:
                    bound = "the beam mass" if what == "lambda" else "int m-hat x^2 dx"
                    out.append(
                        f"{what}_{beam[0]}^2 is {r:.3f} x {bound} (Cauchy-Schwarz bound 1; k_c = "
                        f"{self.scale:.4g} > {self.cauchy_schwarz_limit:.4g}): no mass distribution with the "
                        "appendix's beams gives it"
                    )
        if self.min_eigenvalue <= 0.0:
            out.append(
                f"the structural mass matrix of Eq. (2) is indefinite (smallest scaled eigenvalue "
                f"{self.min_eigenvalue:.3f}; definite for k_c < {self.definite_limit:.4g})"
            )
        return out

    def to_dict(self) -> dict:
        """JSON-ready dict, with the violations."""
        return {
            "inertial_coupling": self.scale,
            "lambda_sq_over_beam_mass": list(self.lambda_ratio),
            "psi_sq_over_beam_inertia": list(self.psi_ratio),
            "cauchy_schwarz_limit": self.cauchy_schwarz_limit,
            "mass_matrix_min_eigenvalue_scaled": self.min_eigenvalue,
            "positive_definite_limit": self.definite_limit if math.isfinite(self.definite_limit) else None,
            "violations": self.violations,
        }


def coupling_limits(vehicle, psi_a_sign: int = -1) -> CouplingLimits:
    """The inertial coupling of ``vehicle`` (with its calibration factor) against its physical limits.

    Parameters
    ----------
    vehicle : ahv.vehicle.Vehicle
        Beams (model notes §4.1), m, I_y and ``calibration.inertial_coupling``.
    psi_a_sign : int
        The sign of psi_a in Eq. (2) (:attr:`ahv.dynamics.DynamicsOptions.psi_a_sign`).

    Returns
    -------
    CouplingLimits

    Examples
    --------
    >>> from ahv.vehicle import Vehicle
    >>> lim = coupling_limits(Vehicle())
    >>> round(lim.psi_ratio[0], 3), round(lim.cauchy_schwarz_limit, 3), lim.violations
    (0.971, 1.015, [])
    """
    from ahv.forces.structure import beam_modes

    k = float(vehicle.calibration.inertial_coupling)
    fore, aft = beam_modes(vehicle)
    beam_mass = [b.mhat * b.length for b in (fore, aft)]
    beam_inertia = [b.mhat * b.length**3 / 3.0 for b in (fore, aft)]  # int_0^L m-hat x^2 dx
    lam = [fore.lam, aft.lam]
    psi = [fore.psi, aft.psi]
    lam_ratio = tuple((k * lv) ** 2 / mb for lv, mb in zip(lam, beam_mass, strict=True))
    psi_ratio = tuple((k * pv) ** 2 / jb for pv, jb in zip(psi, beam_inertia, strict=True))
    unit = [math.sqrt(mb) / lv for lv, mb in zip(lam, beam_mass, strict=True)]
    unit += [math.sqrt(jb) / pv for pv, jb in zip(psi, beam_inertia, strict=True)]
    m, iy = vehicle.calibration.rigid_mass * vehicle.mass.m, vehicle.mass.Iy
    pa = psi_a_sign * aft.psi
    off = np.array(
        [
            [0.0, 0.0, fore.lam, aft.lam],
            [0.0, 0.0, -fore.psi, -pa],
            [fore.lam, -fore.psi, 0.0, 0.0],
            [aft.lam, -pa, 0.0, 0.0],
        ]
    )
    d = 1.0 / np.sqrt(np.array([m, iy, 1.0, 1.0]))
    mu = float(np.linalg.eigvalsh(off * np.outer(d, d)).min())
    return CouplingLimits(
        scale=k,
        lambda_ratio=lam_ratio,  # type: ignore[arg-type]
        psi_ratio=psi_ratio,  # type: ignore[arg-type]
        cauchy_schwarz_limit=min(unit),
        min_eigenvalue=1.0 + k * mu,
        definite_limit=-1.0 / mu if mu < 0.0 else math.inf,
    )

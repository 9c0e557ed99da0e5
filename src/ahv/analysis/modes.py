"""Modal analysis of a :class:`~ahv.analysis.linearize.LinearModel`: eigenvalues, participation, labels.

Each eigenvalue of A gets a :class:`Mode` with its natural frequency, damping ratio, time constant, modal
participation factors and a label read from the participation (never from its position in a list), so the
short period, phugoid, altitude and flexible modes of paper Table 2 are found however the eigen-solver
orders them.

Representation
--------------
One :class:`Mode` per real eigenvalue, and one per complex-conjugate pair: the member with ``imag > 0``,
flagged ``pair=True`` (its conjugate is implied). This is how paper Table 2 lists them (``a ± b i``).

Labels
------
The participation factors p_k (state k) are grouped into

* flex: ``eta_f``, ``eta_f_dot``, ``eta_a``, ``eta_a_dot``;
* short period: ``alpha``, ``q``;
* trajectory: ``V``, ``h``, ``theta``.

The group with the largest share decides, if that share is at least 1/2 (otherwise ``"other"``):

* flex → ``"flex"`` for the weak model (paper Table 2 WCFDM "Flex"), ``"aeroelastic"`` for the strong model
  (SCFDM "Aeroelastic"); a flex-dominated *real* eigenvalue (a divergence) gets the same label;
* short period → ``"short period"`` (real pair or complex pair);
* trajectory → ``"phugoid"`` for a complex pair, ``"altitude"`` for a real eigenvalue.

The trajectory split uses oscillatory vs real, not V vs h: in the state set (V, alpha, q, h, theta) the slow
complex pair at M 8 / 26 km has its participation on h and theta (~0.5 each), and the slow real root on V
(~0.97), so the classical "phugoid = V, altitude = h" reading would swap the paper's names.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np

__all__ = ["FLEX_STATES", "LABEL_ORDER", "PAPER_TABLE_2", "Mode", "match_modes", "modes", "modes_table"]

FLEX_STATES = ("eta_f", "eta_f_dot", "eta_a", "eta_a_dot")
SHORT_PERIOD_STATES = ("alpha", "q")
TRAJECTORY_STATES = ("V", "h", "theta")
LABEL_ORDER = ("short period", "phugoid", "altitude", "flex", "aeroelastic", "other")
"""Order of :func:`modes`' output (paper Table 2's rows); within a label, by decreasing ``wn_rad_s``."""

PAPER_TABLE_2: dict[str, dict[str, tuple[complex, ...]]] = {
    "rigid": {
        "short period": (-1.25, 1.20),
        "phugoid": (complex(-1.15e-5, 3.69e-2),),
        "altitude": (-5.97e-4,),
    },
    "weak": {
        "short period": (-1.25, 1.25),
        "phugoid": (complex(1.18e-2, 1.42e-2),),
        "altitude": (-2.20e-2,),
        "flex": (complex(-0.39, 19.96), complex(-0.32, 14.93)),
    },
    "strong": {
        "short period": (-1.732, 1.670),
        "phugoid": (complex(1.18e-4, 3.02e-2),),
        "altitude": (-5.329e-4,),
        "aeroelastic": (complex(-2.344, 44.9), complex(-1.112, 26.045)),
    },
}
"""Eigenvalues at M 8, H 26 km from paper Table 2 [1/s] (complex pairs by their ``imag > 0`` member)."""

_REAL_TOL = 1e-12  # |imag| <= _REAL_TOL * max(1, |lambda|) counts as real


@dataclass(frozen=True)
class Mode:
    """One eigenvalue of A (or one complex-conjugate pair) with its modal characteristics.

    Attributes
    ----------
    eigenvalue : complex
        lambda [1/s]; for a pair, the member with ``imag > 0``.
    real : float
        Re(lambda) [1/s] (> 0 is unstable).
    imag : float
        Im(lambda) [rad/s], >= 0; the damped frequency of a pair, 0 for a real mode.
    wn_rad_s : float
        Natural frequency |lambda| [rad/s] (as ``control.damp``).
    zeta : float
        Damping ratio -Re(lambda)/|lambda| [-] (as ``control.damp``): +1 for a stable real mode, -1 for an
        unstable one; NaN for lambda = 0.
    time_constant_s : float or None
        Real modes: -1/Re(lambda) [s] (negative for an unstable mode: then |tau| is the e-folding growth
        time; inf for lambda = 0). None for a complex pair (see ``period_s``).
    period_s : float or None
        Complex pairs: 2 pi / Im(lambda) [s]; None for a real mode.
    pair : bool
        True for a complex-conjugate pair (its conjugate is not listed separately).
    participation : mapping of str to float
        Participation factor of each state, |l_k r_k| / sum_k |l_k r_k| with l, r the left and right
        eigenvectors (scale-invariant; sums to 1).
    label : str
        ``"short period"``, ``"phugoid"``, ``"altitude"``, ``"flex"``, ``"aeroelastic"`` or ``"other"``
        (module docstring).
    dominant_state : str
        The state with the largest participation.
    eigenvector : ndarray
        Right eigenvector (unit 2-norm, phased so the dominant state's component is real and positive), in
        the units of the states.
    """

    eigenvalue: complex
    real: float
    imag: float
    wn_rad_s: float
    zeta: float
    time_constant_s: float | None
    period_s: float | None
    pair: bool
    participation: MappingProxyType = field(compare=False)
    label: str
    dominant_state: str
    eigenvector: np.ndarray = field(compare=False, repr=False)

    @property
    def stable(self) -> bool:
        """Re(lambda) < 0."""
        return self.real < 0.0

    def eigenvalue_str(self, fmt: str = ".4g") -> str:
        """``"a ± b i"`` for a pair, ``"a"`` for a real mode."""
        if self.pair:
            return f"{self.real:{fmt}} ± {self.imag:{fmt}}i"
        return f"{self.real:{fmt}}"

    def to_dict(self) -> dict:
        """JSON-ready dict (no eigenvector; participation as a plain dict)."""
        return dict(
            label=self.label,
            real=self.real,
            imag=self.imag,
            pair=self.pair,
            wn_rad_s=self.wn_rad_s,
            zeta=self.zeta,
            time_constant_s=self.time_constant_s,
            period_s=self.period_s,
            dominant_state=self.dominant_state,
            participation=dict(self.participation),
        )

    def __repr__(self) -> str:
        return (
            f"Mode({self.label!r}, {self.eigenvalue_str()}, wn={self.wn_rad_s:.4g} rad/s, "
            f"zeta={self.zeta:.4g}, dominant={self.dominant_state!r})"
        )


def _label(participation: dict[str, float], pair: bool, model: str) -> str:
    groups = {
        "flex": sum(participation.get(s, 0.0) for s in FLEX_STATES),
        "short period": sum(participation.get(s, 0.0) for s in SHORT_PERIOD_STATES),
        "trajectory": sum(participation.get(s, 0.0) for s in TRAJECTORY_STATES),
    }
    group = max(groups, key=groups.get)
    if groups[group] < 0.5:
        return "other"
    if group == "flex":
        return "aeroelastic" if model == "strong" else "flex"
    if group == "short period":
        return "short period"
    return "phugoid" if pair else "altitude"


def modes(lin) -> list[Mode]:
    """Eigenvalues of ``lin.A`` as labelled :class:`Mode` records (paper Table 2).

    Parameters
    ----------
    lin : LinearModel
        From :func:`ahv.analysis.linearize.linearize` (anything with ``A``, ``state_names`` and ``model``).

    Returns
    -------
    list of Mode
        One entry per real eigenvalue and per complex pair (``imag > 0`` member), ordered by
        :data:`LABEL_ORDER`, then by decreasing natural frequency.

    Notes
    -----
    Left and right eigenvectors from ``scipy.linalg.eig(A, left=True)``; the participation factor of state
    k in mode i is p_ki = conj(vl_ki) vr_ki / (vl_i^H vr_i) (Perez-Arriaga, Verghese & Schweppe 1982), whose
    modulus is normalised to sum 1. Labels: module docstring.

    Examples
    --------
    >>> import numpy as np
    >>> from types import SimpleNamespace
    >>> a = np.array([[0.0, 1.0], [-4.0, -0.4]])
    >>> lin = SimpleNamespace(A=a, state_names=("alpha", "q"), model="rigid")
    >>> m = modes(lin)[0]
    >>> m.label, m.pair, round(m.wn_rad_s, 6), round(m.zeta, 6)
    ('short period', True, 2.0, 0.1)
    """
    a = np.asarray(lin.A, dtype=float)
    names = tuple(lin.state_names)
    model = str(getattr(lin, "model", ""))
    import scipy.linalg  # here: ~0.2 s of every command's start otherwise (ahv.analysis imports modes)

    w, vl, vr = scipy.linalg.eig(a, left=True, right=True)
    out = []
    for i, lam in enumerate(w):
        lam = complex(lam)
        is_real = abs(lam.imag) <= _REAL_TOL * max(1.0, abs(lam))
        if not is_real and lam.imag < 0.0:
            continue  # the conjugate's entry stands for the pair
        left, right = vl[:, i], vr[:, i]
        p = np.abs(np.conj(left) * right / (np.conj(left) @ right))
        p = p / p.sum()
        participation = {n: float(v) for n, v in zip(names, p, strict=True)}
        k = int(np.argmax(p))
        vec = right / np.linalg.norm(right)
        if abs(vec[k]) > 0:
            vec = vec * (abs(vec[k]) / vec[k])
        if is_real:
            vec = vec.real
            lam = complex(lam.real, 0.0)
        re, im = lam.real, lam.imag
        wn = abs(lam)
        out.append(
            Mode(
                eigenvalue=lam,
                real=float(re),
                imag=float(im),
                wn_rad_s=float(wn),
                zeta=float(-re / wn) if wn > 0 else math.nan,
                time_constant_s=(float(-1.0 / re) if re != 0.0 else math.inf) if is_real else None,
                period_s=None if is_real else float(2.0 * math.pi / im),
                pair=not is_real,
                participation=MappingProxyType(participation),
                label=_label(participation, not is_real, model),
                dominant_state=names[k],
                eigenvector=vec,
            )
        )
    out.sort(key=lambda m: (LABEL_ORDER.index(m.label), -m.wn_rad_s, m.real))
    return out


def match_modes(references, candidates) -> list:
    """Greedy nearest match of each reference eigenvalue to one of ``candidates``, in the references' order.

    Parameters
    ----------
    references : sequence of complex
        Reference eigenvalues (a pair by its Im > 0 member), e.g. paper Table 2's of one label.
    candidates : sequence of Mode
        Our modes of that label.

    Returns
    -------
    list
        For each reference, the unclaimed candidate nearest to it in relative distance
        |lambda - ref| / |ref|, or None when none is left.
    """
    free = list(candidates)
    out = []
    for p in references:
        if not free:
            out.append(None)
            continue
        p = complex(p)
        best = min(free, key=lambda m: abs(m.eigenvalue - p) / max(abs(p), 1e-12))
        free.remove(best)
        out.append(best)
    return out


def modes_table(mode_list, *, top: int = 2) -> str:
    """Plain-text table of modes: label, real, imag (± for pairs), wn, zeta, time constant, dominant states.

    Parameters
    ----------
    mode_list : list of Mode
        From :func:`modes`.
    top : int, optional
        How many of the largest participation factors to show per mode.

    Returns
    -------
    str
        One header line, a rule and one line per mode.
    """
    header = ("mode", "real [1/s]", "imag [rad/s]", "wn [rad/s]", "zeta", "tau [s]", "participation")
    rows = []
    for m in mode_list:
        parts = sorted(m.participation.items(), key=lambda kv: -kv[1])[:top]
        tau = "-" if m.time_constant_s is None else f"{m.time_constant_s:.4g}"
        rows.append(
            (
                m.label,
                f"{m.real:.4e}",
                f"±{m.imag:.4e}" if m.pair else "0",
                f"{m.wn_rad_s:.4e}",
                f"{m.zeta:.4f}",
                tau,
                ", ".join(f"{n} {v:.2f}" for n, v in parts),
            )
        )
    widths = [max(len(h), *(len(r[j]) for r in rows)) if rows else len(h) for j, h in enumerate(header)]
    align = ["<", ">", ">", ">", ">", ">", "<"]

    def line(cells):
        return "  ".join(f"{c:{al}{wd}}" for c, al, wd in zip(cells, align, widths, strict=True)).rstrip()

    lines = [line(header), "  ".join("-" * wd for wd in widths)]
    lines += [line(r) for r in rows]
    return "\n".join(lines)

"""U.S. Standard Atmosphere 1976 (NOAA-S/T 76-1562), geometric altitude -5 km to 86 km.

The 1976 model defines temperature as piecewise linear in *geopotential* altitude H; pressure follows from
the hydrostatic equation layer by layer, density from the ideal-gas law with the sea-level molecular weight
M0, and the speed of sound from the molecular-scale temperature T_M. Between 80 and 86 km the kinetic
temperature is T = T_M (M/M0), with the molecular-weight ratio of US-1976 Table 8 (linear interpolation);
pressure, density and speed of sound depend on T_M only.

Choice (model notes §6 / open question 7): the paper's altitude is read as *geometric* altitude; this module
converts it to geopotential internally with H = r0 z / (r0 + z), r0 = 6 356 766 m (US-1976 eq. 18).

The public function :func:`us1976` accepts scalars or arrays; :func:`us1976_kernel` is the numba scalar
kernel used on the hot path.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ahv import _vectorize
from ahv._jit import kernel
from ahv.constants import G0, GAMMA, M0_AIR, P0_SEA_LEVEL, R_EARTH_US76, R_STAR, T0_SEA_LEVEL
from ahv.errors import ABOVE_RANGE, BELOW_RANGE, NONFINITE, OK

Z_MIN_M = -5_000.0
"""Lowest geometric altitude of the model [m] (US-1976 lower boundary)."""
Z_MAX_M = 86_000.0
"""Highest geometric altitude of the model [m]; above 86 km US-1976 changes formulation (not needed here)."""

# US-1976 Table 4: base geopotential altitude [m'] and molecular-scale temperature gradient [K/m'].
_H_BASE = np.array([0.0, 11_000.0, 20_000.0, 32_000.0, 47_000.0, 51_000.0, 71_000.0, 84_852.0])
_LAPSE = np.array([-0.0065, 0.0, 0.0010, 0.0028, 0.0, -0.0028, -0.0020, 0.0])
_GMR = G0 * M0_AIR / R_STAR  # hydrostatic constant g0 M0 / R* [K/m']
_R_AIR = R_STAR / M0_AIR


def _layer_bases() -> tuple[np.ndarray, np.ndarray]:
    """Base temperature and pressure of each layer, integrated from sea level (US-1976 eqs. 23, 33a/b)."""
    t_base = np.empty(_H_BASE.size)
    p_base = np.empty(_H_BASE.size)
    t_base[0], p_base[0] = T0_SEA_LEVEL, P0_SEA_LEVEL
    for i in range(1, _H_BASE.size):
        dh = _H_BASE[i] - _H_BASE[i - 1]
        lapse, tb, pb = _LAPSE[i - 1], t_base[i - 1], p_base[i - 1]
        t_base[i] = tb + lapse * dh
        if lapse == 0.0:
            p_base[i] = pb * math.exp(-_GMR * dh / tb)
        else:
            p_base[i] = pb * (tb / t_base[i]) ** (_GMR / lapse)
    return t_base, p_base


_T_BASE, _P_BASE = _layer_bases()

# US-1976 Table 8: molecular-weight ratio M/M0 at geometric altitudes 80.0 ... 86.0 km in 0.5 km steps.
_MW_Z0 = 80_000.0
_MW_DZ = 500.0
_MW_RATIO = np.array(
    [1.000000, 0.999996, 0.999989, 0.999971, 0.999941, 0.999909, 0.999870,
     0.999829, 0.999786, 0.999741, 0.999694, 0.999641, 0.999579]
)  # fmt: skip


class AtmosphereState(NamedTuple):
    """Atmospheric state; fields are floats for scalar altitude, arrays otherwise.

    Attributes
    ----------
    temperature : kinetic temperature T [K]
    pressure : static pressure p [Pa]
    density : density rho [kg/m^3]
    speed_of_sound : a = sqrt(gamma R* T_M / M0) [m/s]
    geopotential_altitude : H [m']
    """

    temperature: float | np.ndarray
    pressure: float | np.ndarray
    density: float | np.ndarray
    speed_of_sound: float | np.ndarray
    geopotential_altitude: float | np.ndarray


@kernel(inline=True)
def _molecular_temperature(altitude_m):
    """(H, layer index, H - H_b, T_M) at a geometric altitude inside the model range (US-1976 eq. 18, 23)."""
    h = R_EARTH_US76 * altitude_m / (R_EARTH_US76 + altitude_m)  # geopotential, US-1976 eq. 18
    i = 0
    while i < _H_BASE.size - 2 and h >= _H_BASE[i + 1]:
        i += 1
    dh = h - _H_BASE[i]
    return h, i, dh, _T_BASE[i] + _LAPSE[i] * dh


@kernel
def speed_of_sound_kernel(altitude_m):
    """US-1976 speed of sound a = sqrt(gamma R T_M) [m/s] at a geometric altitude; NaN outside the range.

    The same value as ``us1976_kernel(altitude_m)[3]`` without the pressure (a power law per call): the
    table lookup converts airspeed to its Mach axis on every call.
    """
    if not (Z_MIN_M <= altitude_m <= Z_MAX_M):  # also False for NaN
        return np.nan
    return math.sqrt(GAMMA * _R_AIR * _molecular_temperature(altitude_m)[3])


@kernel
def us1976_kernel(altitude_m):
    """US-1976 state at one geometric altitude (compiled scalar kernel; never raises).

    Parameters
    ----------
    altitude_m : float
        Geometric altitude z [m], valid in [-5000, 86000].

    Returns
    -------
    temperature, pressure, density, speed_of_sound, geopotential_altitude : float
        [K], [Pa], [kg/m^3], [m/s], [m']; NaN when ``status != OK``.
    status : int
        ``OK``, ``NONFINITE``, ``BELOW_RANGE`` or ``ABOVE_RANGE`` (see :mod:`ahv.errors`).
    """
    nan = np.nan
    if not math.isfinite(altitude_m):
        return nan, nan, nan, nan, nan, NONFINITE
    if altitude_m < Z_MIN_M:
        return nan, nan, nan, nan, nan, BELOW_RANGE
    if altitude_m > Z_MAX_M:
        return nan, nan, nan, nan, nan, ABOVE_RANGE
    h, i, dh, t_m = _molecular_temperature(altitude_m)
    lapse = _LAPSE[i]
    if lapse == 0.0:
        p = _P_BASE[i] * math.exp(-_GMR * dh / _T_BASE[i])
    else:
        p = _P_BASE[i] * (_T_BASE[i] / t_m) ** (_GMR / lapse)
    rho = p / (_R_AIR * t_m)
    a = math.sqrt(GAMMA * _R_AIR * t_m)
    t = t_m
    if altitude_m > _MW_Z0:
        s = (altitude_m - _MW_Z0) / _MW_DZ
        j = min(int(s), _MW_RATIO.size - 2)
        w = s - j
        t = t_m * ((1.0 - w) * _MW_RATIO[j] + w * _MW_RATIO[j + 1])
    return t, p, rho, a, h, OK


_RANGE = f"[{Z_MIN_M:.0f}, {Z_MAX_M:.0f}] m (geometric)"
_MESSAGES = {
    BELOW_RANGE: "altitude_m={altitude_m} is below the US-1976 model range " + _RANGE,
    ABOVE_RANGE: "altitude_m={altitude_m} is above the US-1976 model range " + _RANGE,
    NONFINITE: "altitude_m={altitude_m} must be finite, valid range " + _RANGE,
}


def us1976(altitude_m: float | np.ndarray) -> AtmosphereState:
    """US Standard Atmosphere 1976 at geometric altitude(s).

    Parameters
    ----------
    altitude_m : float or array_like
        Geometric altitude z [m], in [-5000, 86000].

    Returns
    -------
    AtmosphereState
        ``temperature`` [K], ``pressure`` [Pa], ``density`` [kg/m^3], ``speed_of_sound`` [m/s],
        ``geopotential_altitude`` [m']; floats for a scalar input, arrays of the input's shape otherwise.

    Raises
    ------
    ahv.errors.EnvelopeError
        Altitude outside [-5000, 86000] m.
    ahv.errors.NonFiniteInputError
        NaN or infinite altitude.

    Notes
    -----
    NOAA-S/T 76-1562 (1976), eqs. 18, 23, 33a/b, 42; Tables 4 and 8. See the module docstring.

    Examples
    --------
    >>> round(us1976(26_000.0).temperature, 3)
    222.544
    """
    res = _vectorize.evaluate(us1976_kernel, "us1976", {"altitude_m": altitude_m}, (), 5, _MESSAGES)
    return AtmosphereState(*res)

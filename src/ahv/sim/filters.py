"""Zero-phase second-order Butterworth low-pass, for the flexible-mode metric (:mod:`ahv.sim.metrics`).

The same filter as ``scipy.signal.sosfiltfilt(scipy.signal.butter(2, fc, fs=fs, output="sos"), x)`` (odd
extension of 9 samples at each end, steady-state initial conditions, forward then backward pass), written as
one compiled biquad: importing ``scipy.signal`` costs ~0.8 s, more than a whole fig3 simulation, on every
``ahv simulate`` call. ``tests/test_metrics.py`` checks it against scipy.
"""

from __future__ import annotations

import math

import numpy as np

from ahv._jit import kernel

PADLEN = 9
"""Samples of odd extension at each end: scipy's default 3 (2 n_sections + 1) for one section."""


def butter2_lowpass(cutoff_hz: float, fs_hz: float) -> tuple[float, float, float, float, float]:
    """(b0, b1, b2, a1, a2) of the digital 2nd-order Butterworth low-pass (bilinear transform, prewarped).

    With k = tan(pi fc / fs): b0 = k^2 / (1 + sqrt(2) k + k^2), b1 = 2 b0, b2 = b0,
    a1 = 2 (k^2 - 1) / (1 + sqrt(2) k + k^2), a2 = (1 - sqrt(2) k + k^2) / (1 + sqrt(2) k + k^2).
    """
    k = math.tan(math.pi * cutoff_hz / fs_hz)
    norm = 1.0 + math.sqrt(2.0) * k + k * k
    b0 = k * k / norm
    return b0, 2.0 * b0, b0, 2.0 * (k * k - 1.0) / norm, (1.0 - math.sqrt(2.0) * k + k * k) / norm


@kernel
def _biquad(x, b0, b1, b2, a1, a2, z0, z1, y):
    """Transposed direct form II (as ``scipy.signal.sosfilt``) from state (z0, z1); writes ``y``."""
    for i in range(x.size):
        xi = x[i]
        yi = b0 * xi + z0
        z0 = b1 * xi - a1 * yi + z1
        z1 = b2 * xi - a2 * yi
        y[i] = yi


def filtfilt_lowpass(x: np.ndarray, cutoff_hz: float, fs_hz: float) -> np.ndarray:
    """Zero-phase 2nd-order Butterworth low-pass of ``x`` (length > :data:`PADLEN`), as sosfiltfilt."""
    b0, b1, b2, a1, a2 = butter2_lowpass(cutoff_hz, fs_hz)
    x = np.asarray(x, dtype=np.float64)
    ext = np.concatenate(
        (2.0 * x[0] - x[PADLEN:0:-1], x, 2.0 * x[-1] - x[-2 : -PADLEN - 2 : -1])
    )  # odd extension
    # steady-state initial conditions for a unit step (lfilter_zi): (I - A^T) zi = b[1:] - a[1:] b0
    r0, r1 = b1 - a1 * b0, b2 - a2 * b0
    zi0 = (r0 + r1) / (1.0 + a1 + a2)
    zi1 = r1 - a2 * zi0
    fwd = np.empty_like(ext)
    _biquad(ext, b0, b1, b2, a1, a2, zi0 * ext[0], zi1 * ext[0], fwd)
    rev = fwd[::-1].copy()
    back = np.empty_like(rev)
    _biquad(rev, b0, b1, b2, a1, a2, zi0 * rev[0], zi1 * rev[0], back)
    return back[::-1][PADLEN:-PADLEN].copy()

"""Compiled lookup kernels of the force table: locate, the corner sums (multilinear, with pressure-scaled
altitude weights), the thermal-choking limit, the corner cache and the design lookup (the lookup policy of
:mod:`ahv.table`); the bundle they take, :class:`TableArrays`.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ahv._jit import kernel
from ahv.atmosphere import speed_of_sound_kernel
from ahv.errors import (
    ABOVE_RANGE,
    BELOW_RANGE,
    CHOKED,
    NO_SOLUTION,
    NONFINITE,
    OK,
)
from ahv.table.grid import EDGE_TOL, N_AXES, N_CORNERS, N_OUT, POLICY_CLIP, POLICY_ERROR
from ahv.units import PER_DEG


class TableArrays(NamedTuple):
    """The arrays of a force table that its lookup kernels read: the one bundle compiled code passes around
    (built only by :attr:`ahv.table.ForceTable.kernel_arrays`; the direct forces are
    :class:`ahv.forces.model.DirectForces`).

    Attributes
    ----------
    start : ndarray of float64, shape (7,)
        First node of each axis of :data:`ahv.table.AXIS_NAMES` [axis units].
    step : ndarray of float64, shape (7,), (14,) or (21,)
        The axis spacings, optionally followed by their reciprocals (:func:`inverse_step`) and each axis's
        extrapolation margin in steps (:func:`extrapolation`).
    n : ndarray of int64, shape (7,)
        Nodes per axis.
    data : ndarray of float64, shape (prod(n), 6), C-contiguous
        Node values, flat index in C order of the axes.
    choke : ndarray of float64, shape (m,), (2 m,) or (0,), m = n[0] n[1] n[2] n[3]
        The thermal-choking limit at the (altitude, Mach, alpha, eta_f) nodes, optionally followed by a lower
        bound per cell (:func:`_at_or_above_limit`); empty for a table without it (schema 1).
    """

    start: np.ndarray
    step: np.ndarray
    n: np.ndarray
    data: np.ndarray
    choke: np.ndarray


ALTITUDE_SCALE_M = 6500.0
"""Pressure scale height H0 [m] of the altitude weights (:func:`altitude_weights`).

Choice: H0 = R T / g0 at T = 222 K, the US-1976 temperature near 26 km (the paper's design altitude); the
local scale height R T(h) / g0 runs from 6.34 km (15-20 km) to 7.33 km (40 km), and the residual curvature
(1/H - 1/H0)^2 it leaves is < 3 % of the pressure's own (1/H)^2 over 15-40 km.
"""


@kernel(inline=True)
def altitude_weights(t, step, exp_step=0.0):
    """Weights of the lower and upper altitude node at fraction t of a cell of height ``step`` [m].

    The forces of a node scale with the free-stream pressure p(h) (every panel load and the engine's
    momentum flux are p times a function of Mach and the angles), which falls by e^(-step/H0) per cell.
    So the table interpolates F / p multilinearly and multiplies by p(h), with p ~ exp(-h / H0):
    w_lo = (1 - t) E, w_hi = t E e^(step/H0), E = exp(-t step / H0) (H0 = :data:`ALTITUDE_SCALE_M`).
    ``exp_step`` > 0 passes e^(step/H0) (a corner cache keeps it: one exp per lookup instead of two). On a
    node the weights are exactly (1, 0) or (0, 1). Measured near the M 8 / 26 km trim with a 5 km
    altitude step: 0.05-0.09 % RMS error from the altitude axis, against 0.10-0.23 % for plain linear
    weights with the former 1.25 km step (docs/force-table.md).
    """
    if t == 0.0:
        return 1.0, 0.0
    if t == 1.0:
        return 0.0, 1.0
    c = step / ALTITUDE_SCALE_M
    e = math.exp(-t * c)
    return (1.0 - t) * e, t * e * (exp_step if exp_step > 0.0 else math.exp(c))


@kernel(inline=True)
def mach_ratios(i, start, step):
    """(step / M_lo, step / M_hi) of the Mach cell i, [M_lo, M_hi] (:func:`mach_weights`; corner caches keep
    them)."""
    mach_lo = start + i * step
    return step / mach_lo, step / (mach_lo + step)


@kernel(inline=True)
def mach_weights(t, ratio_lo, ratio_hi):
    """Weights of the lower and upper Mach node at fraction t of a Mach cell (ratios: :func:`mach_ratios`).

    At fixed pressure the loads scale like the dynamic pressure times a pressure coefficient, q Cp, with
    q ~ p M^2 and, from supersonic small-disturbance theory, Cp ~ 2 theta / sqrt(M^2 - 1) ~ 1 / M
    (Ackeret): F ~ p M. So the table interpolates F / M linearly in M and multiplies by M (measured with
    a step of 1: the drag, moment and modal forces' error from the Mach axis 3-10 times smaller than with
    linear weights; docs/force-table.md):
    w_lo = (1 - t) M / M_lo, w_hi = t M / M_hi, with M / M_lo = 1 + t step / M_lo and
    M / M_hi = 1 - (1 - t) step / M_hi, so that on a node the weights are exactly (1, 0).
    """
    if t == 0.0:
        return 1.0, 0.0
    return (1.0 - t) * (1.0 + t * ratio_lo), t * (1.0 - (1.0 - t) * ratio_hi)


@kernel(inline=True)
def node_strides(n):
    """C-order strides in nodes of the first six axes (the last axis has stride 1)."""
    k5 = n[6]
    k4 = k5 * n[5]
    k3 = k4 * n[4]
    k2 = k3 * n[3]
    k1 = k2 * n[2]
    return k1 * n[1], k1, k2, k3, k4, k5


@kernel(inline=True)
def _block_weight(b, u0, w0, u1, w1, t2, t3, t4):
    """Weight of block b (0-31) of the first five axes (upper node of axis k where bit 4 - k of b is set)."""
    w = (w0 if b & 16 else u0) * (w1 if b & 8 else u1)
    w *= t2 if b & 4 else 1.0 - t2
    w *= t3 if b & 2 else 1.0 - t3
    return w * (t4 if b & 1 else 1.0 - t4)


@kernel(inline=True)
def _keep_cell_constants(cache, k, i1, start, step):
    """Store the weight constants of the cell in ``cache[k:k + 3]``: the Mach ratios and e^(step/H0)."""
    cache[k], cache[k + 1] = mach_ratios(i1, start[1], step[1])
    cache[k + 2] = math.exp(step[0] / ALTITUDE_SCALE_M)


@kernel(inline=True)
def _axis_weights(i1, t0, t1, start, step):
    """(u0, w0, u1, w1): the altitude and Mach weights of a lookup without a cache (constants computed)."""
    u0, w0 = altitude_weights(t0, step[0])
    r_lo, r_hi = mach_ratios(i1, start[1], step[1])
    u1, w1 = mach_weights(t1, r_lo, r_hi)
    return u0, w0, u1, w1


@kernel(inline=True)
def _cell_weights(cache, k, t0, t1, step):
    """(u0, w0, u1, w1): the altitude and Mach weights from the constants of :func:`_keep_cell_constants`."""
    u0, w0 = altitude_weights(t0, step[0], cache[k + 2])
    u1, w1 = mach_weights(t1, cache[k], cache[k + 1])
    return u0, w0, u1, w1


@kernel(inline=True)
def inverse_step(step, k):
    """1 / step[k]: from the reciprocals that follow the steps (:attr:`ForceTable.kernel_arrays`, a
    multiplication per axis instead of a division), or computed (a ``step`` of the seven steps only)."""
    return step[N_AXES + k] if step.size > N_AXES else 1.0 / step[k]


@kernel(inline=True)
def extrapolation(step, k):
    """How far [in steps of axis k] a lookup extrapolates linearly beyond each end of axis k: from the
    margins that follow the reciprocals (:attr:`ForceTable.kernel_arrays`; the eta axes only, by default
    :data:`ahv.table.grid.ETA_EXTRAPOLATION_STEPS`), or 0 (no extrapolation)."""
    return step[2 * N_AXES + k] if step.size > 2 * N_AXES else 0.0


@kernel(inline=True)
def locate(x, start, inv_step, n, policy, extra=0.0):
    """Cell index i (0 <= i <= n - 2), fraction t and status of coordinate x on a uniform axis
    (``inv_step``: the reciprocal of its spacing, :func:`inverse_step`).

    t is in [0, 1] inside the axis; up to ``extra`` steps beyond an end (:func:`extrapolation`), the edge
    cell's t runs to ``-extra`` or ``1 + extra``: the multilinear weights then extrapolate that cell
    linearly. Farther out the status is ``BELOW_RANGE`` / ``ABOVE_RANGE`` (policy error), or x is clamped to
    the end of that band (policy clip). Within ``EDGE_TOL`` steps of a node, x snaps onto it, so node values
    are reproduced exactly and a lookup on a node never touches a neighbouring NaN node.
    """
    s = (x - start) * inv_step
    last = n - 1
    if s < 0.0:
        if s < -extra - EDGE_TOL:
            if policy != POLICY_CLIP:
                return 0, 0.0, BELOW_RANGE
            s = -extra
        elif s < -extra:
            s = -extra
    elif s > last:
        if s > last + extra + EDGE_TOL:
            if policy != POLICY_CLIP:
                return 0, 0.0, ABOVE_RANGE
            s = last + extra
        elif s > last + extra:
            s = last + extra
    r = math.floor(s + 0.5)
    if abs(s - r) < EDGE_TOL:
        s = r
    i = int(s)  # towards zero: a coordinate up to one step below the axis lies in the first cell
    if i > n - 2:
        i = n - 2
    return i, s - i, OK


@kernel(inline=True)
def locate_flight(h, v, alpha, eta_f, start, step, n, policy):
    """Cells and fractions of the first four axes (those of the choking limit) at (h, V, alpha, eta_f).

    The Mach coordinate uses the US-1976 speed of sound at ``h``; alpha is converted to degrees.
    """
    i0, t0, st = locate(h, start[0], inverse_step(step, 0), n[0], policy)
    if st != OK:
        return 0, 0, 0, 0, 0.0, 0.0, 0.0, 0.0, st
    a = speed_of_sound_kernel(h)
    if not a > 0.0:  # altitude outside US-1976 (only reachable with a user table and policy clip)
        return 0, 0, 0, 0, 0.0, 0.0, 0.0, 0.0, ABOVE_RANGE if h > 0.0 else BELOW_RANGE
    i1, t1, st = locate(v / a, start[1], inverse_step(step, 1), n[1], policy)
    if st != OK:
        return 0, 0, 0, 0, 0.0, 0.0, 0.0, 0.0, st
    i2, t2, st = locate(alpha * PER_DEG, start[2], inverse_step(step, 2), n[2], policy)
    if st != OK:
        return 0, 0, 0, 0, 0.0, 0.0, 0.0, 0.0, st
    i3, t3, st = locate(eta_f, start[3], inverse_step(step, 3), n[3], policy, extrapolation(step, 3))
    return i0, i1, i2, i3, t0, t1, t2, t3, st


@kernel(inline=True)
def locate_state(h, v, alpha, eta_f, eta_a, start, step, n, policy):
    """Cells and fractions of the first five axes at (h, V, alpha, eta_f, eta_a), and a status."""
    i0, i1, i2, i3, t0, t1, t2, t3, st = locate_flight(h, v, alpha, eta_f, start, step, n, policy)
    if st != OK:
        return 0, 0, 0, 0, 0, 0.0, 0.0, 0.0, 0.0, 0.0, st
    i4, t4, st = locate(eta_a, start[4], inverse_step(step, 4), n[4], policy, extrapolation(step, 4))
    return i0, i1, i2, i3, i4, t0, t1, t2, t3, t4, st


@kernel(contract=True)
def _choke_sum(i0, i1, i2, i3, t0, t1, t2, t3, n, choke):
    """Multilinear Phi_choke over the 16 (h, M, alpha, eta_f) corners of a cell.

    Plain linear weights on every axis, altitude included (the limit is a ratio of temperatures, not a
    pressure-scaled load). Nested (1 - t) a + t b, branch-free (the 16 loads issue at once); a NaN result
    (a NaN or infinite corner, possibly of zero weight) is settled by :func:`_choke_sum_careful`.
    """
    c3 = n[3]
    c2 = n[2] * c3
    c1 = n[1] * c2
    o = i0 * c1 + i1 * c2 + i2 * c3 + i3
    u0, u1, u2, u3 = 1.0 - t0, 1.0 - t1, 1.0 - t2, 1.0 - t3
    r = u0 * (
        u1 * (u2 * (u3 * choke[o] + t3 * choke[o + 1]) + t2 * (u3 * choke[o + c3] + t3 * choke[o + c3 + 1]))
        + t1 * (u2 * (u3 * choke[o + c2] + t3 * choke[o + c2 + 1])
                + t2 * (u3 * choke[o + c2 + c3] + t3 * choke[o + c2 + c3 + 1]))
    ) + t0 * (
        u1 * (u2 * (u3 * choke[o + c1] + t3 * choke[o + c1 + 1])
              + t2 * (u3 * choke[o + c1 + c3] + t3 * choke[o + c1 + c3 + 1]))
        + t1 * (u2 * (u3 * choke[o + c1 + c2] + t3 * choke[o + c1 + c2 + 1])
                + t2 * (u3 * choke[o + c1 + c2 + c3] + t3 * choke[o + c1 + c2 + c3 + 1]))
    )  # fmt: skip
    if math.isnan(r):
        return _choke_sum_careful(o, c1, c2, c3, t0, t1, t2, t3, choke)
    return r


@kernel(inline=True)
def _at_or_above_limit(phi, i0, i1, i2, i3, t0, t1, t2, t3, n, choke):
    """``phi >= `` the interpolated choking limit of the cell (:func:`_choke_sum`; False when it is NaN).

    ``choke`` may carry, after the ``m`` node limits, a lower bound per cell (the smallest of its 16
    corners, -inf where one is NaN; :attr:`ForceTable.kernel_arrays`): the interpolant, a convex
    combination of the corners, is not below it, so a ``phi`` under it is decided by one load instead of
    16 (most lookups of a simulation). To the last ulp of the contracted sum the decision is the same.
    Where eta_f extrapolates (``t3`` outside [0, 1]) the weights are not convex: the bound is not used.
    """
    m = n[0] * n[1] * n[2] * n[3]
    if (
        choke.size == 2 * m
        and 0.0 <= t3 <= 1.0
        and phi < choke[m + ((i0 * n[1] + i1) * n[2] + i2) * n[3] + i3]
    ):
        return False
    return phi >= _choke_sum(i0, i1, i2, i3, t0, t1, t2, t3, n, choke)


@kernel
def _choke_sum_careful(o, c1, c2, c3, t0, t1, t2, t3, choke):
    """:func:`_choke_sum` skipping zero weights: NaN only for a NaN corner of non-zero weight."""
    acc = 0.0
    for c in range(16):
        w = (t0 if c & 8 else 1.0 - t0) * (t1 if c & 4 else 1.0 - t1)
        w *= (t2 if c & 2 else 1.0 - t2) * (t3 if c & 1 else 1.0 - t3)
        if w == 0.0:
            continue
        acc += w * choke[o + (c1 if c & 8 else 0) + (c2 if c & 4 else 0) + (c3 if c & 2 else 0) + (c & 1)]
    return acc


@kernel
def choke_lookup_kernel(h, v, alpha, eta_f, tab, policy=POLICY_ERROR):
    """Thermal-choking limit Phi_choke at a flight state from the table (compiled; never raises).

    Parameters
    ----------
    h, v, alpha, eta_f : float
        Altitude [m], airspeed [m/s], angle of attack [rad], fore-beam coordinate [kg^0.5 m^0.5].
    tab, policy
        As :func:`table_lookup_kernel` (its ``data`` is not read).

    Returns
    -------
    phi_choke : float
        The multilinear interpolant of the node limits over the (altitude, Mach, alpha, eta_f) cell [-];
        NaN unless ``status == OK``.
    status : int
        ``OK``; ``NONFINITE``; ``BELOW_RANGE`` / ``ABOVE_RANGE`` (a coordinate off its axis);
        ``NO_SOLUTION`` when the table stores no limit (``choke`` empty, schema 1) or a corner of non-zero
        weight has none (NaN: the model fails there for another reason, e.g. a detached bow shock).
    """
    nan = np.nan
    if not (math.isfinite(h) and math.isfinite(v) and math.isfinite(alpha) and math.isfinite(eta_f)):
        return nan, NONFINITE
    start, step, n, choke = tab.start, tab.step, tab.n, tab.choke
    i0, i1, i2, i3, t0, t1, t2, t3, st = locate_flight(h, v, alpha, eta_f, start, step, n, policy)
    if st != OK:
        return nan, st
    if choke.size == 0:
        return nan, NO_SOLUTION
    pc = _choke_sum(i0, i1, i2, i3, t0, t1, t2, t3, n, choke)
    if math.isnan(pc):
        return nan, NO_SOLUTION
    return pc, OK


# The lookup kernels from here on allocate nothing, like every per-step kernel of a simulation; the
# interpolation sums may contract FMAs (ahv._jit).
@kernel(contract=True)
def table_lookup_kernel(h, v, alpha, eta_f, eta_a, delta_e, phi, tab, policy=POLICY_ERROR, cache=None):
    """Multilinear lookup of the six forces at one state (compiled; never raises).

    Parameters
    ----------
    h : float
        Geometric altitude [m].
    v : float
        Airspeed [m/s]; converted to the Mach axis with the US-1976 speed of sound at ``h``.
    alpha, delta_e : float
        Angle of attack and elevator deflection [rad] (the axes are in degrees).
    eta_f, eta_a : float
        Beam-mode generalised coordinates [kg^0.5 m^0.5].
    phi : float
        Fuel equivalence ratio [-].
    tab : TableArrays
        The table (:attr:`ForceTable.kernel_arrays`).
    policy : int
        :data:`POLICY_ERROR` (default) or :data:`POLICY_CLIP`.
    cache : ndarray of float64, shape (CORNER_CACHE_SIZE,), optional
        The corners of the last cell looked up (:func:`new_corner_cache`): a caller that looks up many
        nearby states (an integrator) passes one, and the corners are gathered only when the cell changes.

    Returns
    -------
    lift, drag, moment, thrust, n_f, n_a : float
        As :func:`~ahv.forces.model.forces_kernel`; NaN unless ``status == OK``.
    status : int
        ``OK``; ``NONFINITE``; ``BELOW_RANGE`` / ``ABOVE_RANGE`` (a coordinate off its axis, policy
        error; or an altitude outside US-1976 under either policy); ``CHOKED``: phi at or above the
        interpolated limit :func:`choke_lookup_kernel` (with a ``choke`` array), or a corner with non-zero
        weight is NaN (a node without data: without a ``choke`` array the choked nodes, else nodes where the
        model fails for another reason, whose stored status the Python wrapper reports).

    Notes
    -----
    O(1) per axis: s = (x - start) (1 / step), i = min(floor(s), n - 2), t = s - i (s snaps to a node
    within 1e-9); then :func:`_corner_sum` over the 128 corners of the cell (~0.3 us per call), or with a
    cache :func:`_cached_corner_sum`. The weights are multilinear in the fractions, except the altitude's,
    which scale with the free-stream pressure (:func:`altitude_weights`). Corners of zero weight do not
    count. No allocation.
    """
    nan = np.nan
    if not (
        math.isfinite(h) and math.isfinite(v) and math.isfinite(alpha) and math.isfinite(eta_f)
        and math.isfinite(eta_a) and math.isfinite(delta_e) and math.isfinite(phi)
    ):  # fmt: skip
        return nan, nan, nan, nan, nan, nan, NONFINITE
    start, step, n, data, choke = tab.start, tab.step, tab.n, tab.data, tab.choke
    i0, i1, i2, i3, i4, t0, t1, t2, t3, t4, st = locate_state(
        h, v, alpha, eta_f, eta_a, start, step, n, policy
    )
    if st != OK:
        return nan, nan, nan, nan, nan, nan, st
    i5, t5, st = locate(delta_e * PER_DEG, start[5], inverse_step(step, 5), n[5], policy)
    if st != OK:
        return nan, nan, nan, nan, nan, nan, st
    i6, t6, st = locate(phi, start[6], inverse_step(step, 6), n[6], policy)
    if st != OK:
        return nan, nan, nan, nan, nan, nan, st
    if choke.size > 0 and _at_or_above_limit(phi, i0, i1, i2, i3, t0, t1, t2, t3, n, choke):
        return nan, nan, nan, nan, nan, nan, CHOKED  # (a NaN limit compares False: the corners decide)
    if cache is None:
        u0, w0, u1, w1 = _axis_weights(i1, t0, t1, start, step)
        return _corner_sum(i0, i1, i2, i3, i4, i5, i6, u0, w0, u1, w1, t2, t3, t4, t5, t6, n, data)
    return _cached_corner_sum(
        i0, i1, i2, i3, i4, i5, i6, t0, t1, t2, t3, t4, t5, t6, start, step, n, data, cache
    )  # fmt: skip


CORNER_CACHE_SIZE = 4 + (N_OUT + 1) * N_CORNERS
"""Length of a corner cache: the cell's node index, its 128 corners output-major, 128 weights, and the
cell's weight constants: the Mach ratios (:func:`mach_ratios`) and e^(step/H0) of the altitude axis
(:func:`altitude_weights`)."""


def new_corner_cache() -> np.ndarray:
    """An empty corner cache for :func:`table_lookup_kernel` (it holds no cell yet)."""
    return np.full(CORNER_CACHE_SIZE, -1.0)


@kernel(contract=True, reassoc=True)
def _cached_corner_sum(i0, i1, i2, i3, i4, i5, i6, t0, t1, t2, t3, t4, t5, t6, start, step, n, data, cache):
    """:func:`_corner_sum` through a cache of the cell's corners (same value to rounding).

    When the cell differs from the cached one, its 128 corners are gathered output-major into ``cache``,
    with the cell's weight constants (:func:`_keep_cell_constants`: one exp and no division per lookup
    after that); the 128 tensor-product weights and six dot products then run over contiguous memory, which
    the compiler vectorises (reassociation allowed; measured ~2x faster than the scattered sum when the cell
    repeats, as it does from step to step of an integrator). A NaN result is settled by
    :func:`_corner_sum_careful`.
    """
    k0, k1, k2, k3, k4, k5 = node_strides(n)
    node = i0 * k0 + i1 * k1 + i2 * k2 + i3 * k3 + i4 * k4 + i5 * k5 + i6
    nc = N_CORNERS
    if cache[0] != node:
        for c in range(nc):  # corner c takes the upper node of axis k where bit 6 - k of c is set
            off = node + (k0 if c & 64 else 0) + (k1 if c & 32 else 0) + (k2 if c & 16 else 0)
            off += (k3 if c & 8 else 0) + (k4 if c & 4 else 0) + (k5 if c & 2 else 0) + (c & 1)
            for j in range(N_OUT):
                cache[1 + j * nc + c] = data[off, j]
        cache[0] = node
        _keep_cell_constants(cache, CORNER_CACHE_SIZE - 3, i1, start, step)
    u0, w0, u1, w1 = _cell_weights(cache, CORNER_CACHE_SIZE - 3, t0, t1, step)
    w = 1 + N_OUT * nc
    # weight of corner c = 4 b + k: block b's times the (delta_e, phi) pair k's, four products at a time
    # (they vectorise; doubling the 128 weights axis by axis was a chain of scalar stores, ~2x slower)
    a00, a01, a10, a11 = (1.0 - t5) * (1.0 - t6), (1.0 - t5) * t6, t5 * (1.0 - t6), t5 * t6
    for b in range(nc // 4):
        wb = _block_weight(b, u0, w0, u1, w1, t2, t3, t4)
        o = w + 4 * b
        cache[o] = wb * a00
        cache[o + 1] = wb * a01
        cache[o + 2] = wb * a10
        cache[o + 3] = wb * a11
    r0 = r1 = r2 = r3 = r4 = r5 = 0.0
    for c in range(nc):
        wc = cache[w + c]
        r0 += wc * cache[1 + c]
        r1 += wc * cache[1 + nc + c]
        r2 += wc * cache[1 + 2 * nc + c]
        r3 += wc * cache[1 + 3 * nc + c]
        r4 += wc * cache[1 + 4 * nc + c]
        r5 += wc * cache[1 + 5 * nc + c]
    if math.isnan(r0 + r1 + r2 + r3 + r4 + r5):
        return _corner_sum_careful(node, k0, k1, k2, k3, k4, k5, u0, w0, u1, w1, t2, t3, t4, t5, t6, data)
    return r0, r1, r2, r3, r4, r5, OK


@kernel
def design_lookup_kernel(h, v, alpha, delta_e, phi, tab, policy, out, cache=None):
    """Lift, drag, moment and thrust at eta_f = eta_a = 0 for four inputs, sharing one locate.

    The controller's rigid design model (paper Section 4) needs the forces at (delta_e, phi), (0, phi),
    (delta_e, 0) and (0, 0) for the Eq. (43) control effectiveness relative to zero input. The first five
    axes are located once (one atmosphere call); each of the four rows is then one :func:`_corner_sum`.
    On a table whose eta axes are the nodes {0, 1} (:meth:`ForceTable.rigid_slice`) the eta = 0 weights are
    exactly 0 or 1 and each row visits 32 corners.

    Parameters
    ----------
    h, v, alpha, delta_e, phi : float
        As :func:`table_lookup_kernel`.
    tab, policy
        As :func:`table_lookup_kernel`.
    out : ndarray (4, 4)
        Receives rows (delta_e, phi), (0, phi), (delta_e, 0), (0, 0) of (lift, drag, moment, thrust).
    cache : ndarray, optional
        A design-lookup corner cache (:func:`new_design_cache`; smaller arrays are ignored) for a caller that
        looks up nearby states (a sampled controller): the cell's corners are gathered only when it changes
        (:func:`_cached_design_sum`; same value to rounding, measured ~1.5x faster per call).

    Returns
    -------
    int
        ``OK`` or the status of the first failing lookup (``out`` then incomplete); with a ``choke`` array,
        ``CHOKED`` when phi is at or above the limit at (h, M, alpha, eta_f = 0), as row 0 would report.
    """
    if not (
        math.isfinite(h) and math.isfinite(v) and math.isfinite(alpha) and math.isfinite(delta_e)
        and math.isfinite(phi)
    ):  # fmt: skip
        return NONFINITE
    start, step, n, data, choke = tab.start, tab.step, tab.n, tab.data, tab.choke
    i0, i1, i2, i3, i4, t0, t1, t2, t3, t4, st = locate_state(h, v, alpha, 0.0, 0.0, start, step, n, policy)
    if st != OK:
        return st
    de_i, de_t, st = locate(delta_e * PER_DEG, start[5], inverse_step(step, 5), n[5], policy)
    if st != OK:
        return st
    de0_i, de0_t, st = locate(0.0, start[5], inverse_step(step, 5), n[5], policy)
    if st != OK:
        return st
    ph_i, ph_t, st = locate(phi, start[6], inverse_step(step, 6), n[6], policy)
    if st != OK:
        return st
    ph0_i, ph0_t, st = locate(0.0, start[6], inverse_step(step, 6), n[6], policy)
    if st != OK:
        return st
    if choke.size > 0 and _at_or_above_limit(phi, i0, i1, i2, i3, t0, t1, t2, t3, n, choke):
        return CHOKED
    if cache is not None and cache.size >= DESIGN_CACHE_SIZE:
        u0, w0, u1, w1 = _cached_design_sum(
            i0, i1, i2, i3, i4, t0, t1, t2, t3, t4, de_i, de_t, de0_i, de0_t, ph_i, ph_t, ph0_i, ph0_t,
            start, step, n, data, out, cache,
        )  # fmt: skip
    else:
        u0, w0, u1, w1 = _axis_weights(i1, t0, t1, start, step)
        for k in range(4):
            for j in range(4):
                out[k, j] = 0.0
        _design_corner_sum(i0, i1, i2, i3, i4, u0, w0, u1, w1, t2, t3, t4, de_i, de_t, de0_i, de0_t, ph_i,
                           ph_t, ph0_i, ph0_t, n, data, out)  # fmt: skip
    for k in range(4):
        if math.isnan(out[k, 0] + out[k, 1] + out[k, 2] + out[k, 3]):  # settle NaN corners as the lookup does
            i5, t5 = (de_i, de_t) if k == 0 or k == 2 else (de0_i, de0_t)
            i6, t6 = (ph_i, ph_t) if k < 2 else (ph0_i, ph0_t)
            lift, drag, moment, thrust, _, _, st = _corner_sum(
                i0, i1, i2, i3, i4, i5, i6, u0, w0, u1, w1, t2, t3, t4, t5, t6, n, data
            )
            if st != OK:
                return st
            out[k, 0], out[k, 1], out[k, 2], out[k, 3] = lift, drag, moment, thrust
    return OK


@kernel(contract=True)
def _design_corner_sum(i0, i1, i2, i3, i4, u0, w0, u1, w1, t2, t3, t4, de_i, de_t, de0_i, de0_t, ph_i, ph_t,
                       ph0_i, ph0_t, n, data, out):  # fmt: skip
    """Add the multilinear (L, D, M, T) of the four :func:`design_lookup_kernel` rows into ``out``.

    One pass over the blocks of the first five axes (32, enumerated by the bits of b; zero weights skipped,
    so 8 on the eta = 0 slice) serves all four rows; in each block a row adds its (delta_e, phi) corners of
    non-zero weight (1, 2 or 4: delta_e = 0 and phi = 0 are nodes of the built-in grids). NaN corners are
    not skipped here; the caller settles a NaN row with :func:`_corner_sum`.
    """
    zero = np.uint64(0)
    one = np.uint64(1)
    k0, k1, k2, k3, k4, k5 = node_strides(n)  # unsigned: no wraparound checks on the offsets
    s0, s1, s2 = np.uint64(k0), np.uint64(k1), np.uint64(k2)
    s3, s4, s5 = np.uint64(k3), np.uint64(k4), np.uint64(k5)
    base = np.uint64(i0) * s0 + np.uint64(i1) * s1 + np.uint64(i2) * s2 + np.uint64(i3) * s3
    base += np.uint64(i4) * s4
    for b in range(32):
        w = _block_weight(b, u0, w0, u1, w1, t2, t3, t4)
        if w == 0.0:
            continue
        p = base + (s0 if b & 16 else zero) + (s1 if b & 8 else zero) + (s2 if b & 4 else zero)
        p += (s3 if b & 2 else zero) + (s4 if b & 1 else zero)
        for k in range(4):
            with_de = k == 0 or k == 2
            i5, t5 = (de_i, de_t) if with_de else (de0_i, de0_t)
            i6, t6 = (ph_i, ph_t) if k < 2 else (ph0_i, ph0_t)
            q = p + np.uint64(i5) * s5 + np.uint64(i6)
            for c in range(4):
                wc = w * (t5 if c & 2 else 1.0 - t5) * (t6 if c & 1 else 1.0 - t6)
                if wc == 0.0:
                    continue
                r = q + (s5 if c & 2 else zero) + (one if c & 1 else zero)
                out[k, 0] += wc * data[r, 0]
                out[k, 1] += wc * data[r, 1]
                out[k, 2] += wc * data[r, 2]
                out[k, 3] += wc * data[r, 3]


DESIGN_SLOTS = 16
"""(delta_e, phi) nodes a design-lookup block keeps: the delta_e nodes (i, i + 1) of delta_e and of 0 times
the phi nodes (i, i + 1) of phi and of 0."""
_DESIGN_BLOCK = 4 * DESIGN_SLOTS  # values per block: its slots' lift, drag, moment and thrust
DESIGN_CACHE_SIZE = 4 + (N_CORNERS // 4 + 1) * _DESIGN_BLOCK
"""Length of a design-lookup corner cache (:func:`design_lookup_kernel`): the cell's key, the slots of the 32
blocks of the first five axes, their weighted sum, and the cell's weight constants."""


def new_design_cache() -> np.ndarray:
    """An empty design-lookup corner cache for :func:`design_lookup_kernel` (it holds no cell yet)."""
    return np.full(DESIGN_CACHE_SIZE, -1.0)


@kernel(inline=True)
def _slot_bilinear(cache, s, d, e, a5, b5, a6, b6):
    """Bilinear combination of the summed slots (d, e), (d, e + 1), (d + 1, e), (d + 1, e + 1) of one output
    (at ``cache[s]``, slot (d, e) 16 d + 4 e further) with weights (a5, b5) on delta_e and (a6, b6) on phi."""
    o = s + 16 * d + 4 * e
    return a5 * (a6 * cache[o] + b6 * cache[o + 4]) + b5 * (a6 * cache[o + 16] + b6 * cache[o + 20])


@kernel(contract=True)
def _cached_design_sum(i0, i1, i2, i3, i4, t0, t1, t2, t3, t4, de_i, de_t, de0_i, de0_t, ph_i, ph_t, ph0_i,
                       ph0_t, start, step, n, data, out, cache):  # fmt: skip
    """The four :func:`design_lookup_kernel` rows through a cache of the cell's corners (``out`` is set).

    When the cell (first five axes, delta_e and phi cells) differs from the cached one, the 16
    :data:`DESIGN_SLOTS` of each of its 32 blocks (L, D, M, T each) are gathered into ``cache``. The slots
    are then summed over the blocks of non-zero weight, 64 contiguous values at a time (vectorised), and
    each row is the bilinear combination of its four slots: (delta_e, phi), (0, phi), (delta_e, 0),
    (0, 0). Same value to rounding as :func:`_design_corner_sum` (NaN corners are not skipped here either).
    Returns the altitude and Mach weights ``(u0, w0, u1, w1)`` it used.
    """
    k0, k1, k2, k3, k4, k5 = node_strides(n)
    base = i0 * k0 + i1 * k1 + i2 * k2 + i3 * k3 + i4 * k4
    key = base + de_i * k5 + ph_i
    nb = N_CORNERS // 4
    m = _DESIGN_BLOCK
    acc = 1 + nb * m
    if cache[0] != key:
        for b in range(nb):
            p = base + (k0 if b & 16 else 0) + (k1 if b & 8 else 0) + (k2 if b & 4 else 0)
            p += (k3 if b & 2 else 0) + (k4 if b & 1 else 0)
            for sl in range(DESIGN_SLOTS):
                d = sl >> 2
                e = sl & 3
                r = p + ((de_i if d < 2 else de0_i) + (d & 1)) * k5 + (ph_i if e < 2 else ph0_i) + (e & 1)
                for j in range(4):
                    cache[1 + b * m + 4 * sl + j] = data[r, j]
        cache[0] = key
        _keep_cell_constants(cache, DESIGN_CACHE_SIZE - 3, i1, start, step)
    u0, w0, u1, w1 = _cell_weights(cache, DESIGN_CACHE_SIZE - 3, t0, t1, step)
    for k in range(m):
        cache[acc + k] = 0.0
    for b in range(nb):
        w = _block_weight(b, u0, w0, u1, w1, t2, t3, t4)
        if w == 0.0:
            continue
        o = 1 + b * m
        for k in range(m):
            cache[acc + k] += w * cache[o + k]
    a5, b5, a6, b6 = 1.0 - de_t, de_t, 1.0 - ph_t, ph_t
    c5, d5, c6, d6 = 1.0 - de0_t, de0_t, 1.0 - ph0_t, ph0_t
    for j in range(4):  # slot 4 d + e: delta_e node d (0, 1 of delta_e; 2, 3 of 0), phi node e likewise
        out[0, j] = _slot_bilinear(cache, acc + j, 0, 0, a5, b5, a6, b6)
        out[1, j] = _slot_bilinear(cache, acc + j, 2, 0, c5, d5, a6, b6)
        out[2, j] = _slot_bilinear(cache, acc + j, 0, 2, a5, b5, c6, d6)
        out[3, j] = _slot_bilinear(cache, acc + j, 2, 2, c5, d5, c6, d6)
    return u0, w0, u1, w1


@kernel(contract=True)
def _corner_sum(i0, i1, i2, i3, i4, i5, i6, u0, w0, u1, w1, t2, t3, t4, t5, t6, n, data):
    """Interpolated value of the six outputs in cell (i0 .. i6), and a status.

    ``u0, w0`` are the lower / upper altitude weights (:func:`altitude_weights`), ``t1 .. t6`` the fractions
    of the other axes. The sum over the 128 corners of the product of the axis weights (u0 or w0; t_k or
    1 - t_k) times the corner's node values, as nested loops
    over the first five axes (32 weights built up level by level, zero weights skipped); each block adds
    its weight times two runs of 12 contiguous floats (nodes (i5, i6), (i5, i6 + 1) and (i5 + 1, i6),
    (i5 + 1, i6 + 1)), and the (delta_e, phi) bilinear weights are applied once at the end. Offsets are
    unsigned, so the compiler drops the negative-index wraparound (it cost ~30 % of the loop); FMA
    contraction is allowed. A NaN in a zero-weight (delta_e, phi) node may poison this sum, so a NaN result
    is settled by :func:`_corner_sum_careful`, which returns ``CHOKED`` only for a NaN corner of non-zero
    weight.
    """
    zero = np.uint64(0)
    one = np.uint64(1)
    k0, k1, k2, k3, k4, k5 = node_strides(n)  # unsigned: no wraparound checks on the offsets
    s0, s1, s2 = np.uint64(k0), np.uint64(k1), np.uint64(k2)
    s3, s4, s5 = np.uint64(k3), np.uint64(k4), np.uint64(k5)
    base = (
        np.uint64(i0) * s0 + np.uint64(i1) * s1 + np.uint64(i2) * s2 + np.uint64(i3) * s3
        + np.uint64(i4) * s4 + np.uint64(i5) * s5 + np.uint64(i6)
    )  # fmt: skip
    p0 = p1 = p2 = p3 = p4 = p5 = p6 = p7 = p8 = p9 = p10 = p11 = 0.0
    q0 = q1 = q2 = q3 = q4 = q5 = q6 = q7 = q8 = q9 = q10 = q11 = 0.0
    for b0 in range(2):
        wh = w0 if b0 else u0
        if wh == 0.0:
            continue
        o0 = base + (s0 if b0 else zero)
        for b1 in range(2):
            wm = wh * (w1 if b1 else u1)
            if wm == 0.0:
                continue
            o1 = o0 + (s1 if b1 else zero)
            for b2 in range(2):
                w2 = wm * (t2 if b2 else 1.0 - t2)
                if w2 == 0.0:
                    continue
                o2 = o1 + (s2 if b2 else zero)
                for b3 in range(2):
                    w3 = w2 * (t3 if b3 else 1.0 - t3)
                    if w3 == 0.0:
                        continue
                    o3 = o2 + (s3 if b3 else zero)
                    for b4 in range(2):
                        w = w3 * (t4 if b4 else 1.0 - t4)
                        if w == 0.0:
                            continue
                        p = o3 + (s4 if b4 else zero)
                        q = p + s5
                        p0 += w * data[p, 0]
                        p1 += w * data[p, 1]
                        p2 += w * data[p, 2]
                        p3 += w * data[p, 3]
                        p4 += w * data[p, 4]
                        p5 += w * data[p, 5]
                        p6 += w * data[p + one, 0]
                        p7 += w * data[p + one, 1]
                        p8 += w * data[p + one, 2]
                        p9 += w * data[p + one, 3]
                        p10 += w * data[p + one, 4]
                        p11 += w * data[p + one, 5]
                        q0 += w * data[q, 0]
                        q1 += w * data[q, 1]
                        q2 += w * data[q, 2]
                        q3 += w * data[q, 3]
                        q4 += w * data[q, 4]
                        q5 += w * data[q, 5]
                        q6 += w * data[q + one, 0]
                        q7 += w * data[q + one, 1]
                        q8 += w * data[q + one, 2]
                        q9 += w * data[q + one, 3]
                        q10 += w * data[q + one, 4]
                        q11 += w * data[q + one, 5]
    u00 = (1.0 - t5) * (1.0 - t6)
    u01 = (1.0 - t5) * t6
    u10 = t5 * (1.0 - t6)
    u11 = t5 * t6
    lift = u00 * p0 + u01 * p6 + u10 * q0 + u11 * q6
    drag = u00 * p1 + u01 * p7 + u10 * q1 + u11 * q7
    moment = u00 * p2 + u01 * p8 + u10 * q2 + u11 * q8
    thrust = u00 * p3 + u01 * p9 + u10 * q3 + u11 * q9
    n_f = u00 * p4 + u01 * p10 + u10 * q4 + u11 * q10
    n_a = u00 * p5 + u01 * p11 + u10 * q5 + u11 * q11
    if math.isnan(lift + drag + moment + thrust + n_f + n_a):
        k0, k1, k2, k3, k4, k5 = node_strides(n)
        node = i0 * k0 + i1 * k1 + i2 * k2 + i3 * k3 + i4 * k4 + i5 * k5 + i6
        return _corner_sum_careful(node, k0, k1, k2, k3, k4, k5, u0, w0, u1, w1, t2, t3, t4, t5, t6, data)
    return lift, drag, moment, thrust, n_f, n_a, OK


@kernel
def _corner_sum_careful(base, s0, s1, s2, s3, s4, s5, u0, w0, u1, w1, t2, t3, t4, t5, t6, data):
    """Corner loop that skips zero weights and returns ``CHOKED`` on a NaN corner of non-zero weight.

    Corner c (0 <= c < 128) takes the upper node of axis k where bit 6 - k of c is set.
    """
    nan = np.nan
    lift = drag = moment = thrust = n_f = n_a = 0.0
    for c in range(128):
        w = (w0 if c & 64 else u0) * (w1 if c & 32 else u1) * (t2 if c & 16 else 1.0 - t2)
        w *= (t3 if c & 8 else 1.0 - t3) * (t4 if c & 4 else 1.0 - t4)
        w *= (t5 if c & 2 else 1.0 - t5) * (t6 if c & 1 else 1.0 - t6)
        if w == 0.0:
            continue
        off = base + (s0 if c & 64 else 0) + (s1 if c & 32 else 0) + (s2 if c & 16 else 0)
        off += (s3 if c & 8 else 0) + (s4 if c & 4 else 0) + (s5 if c & 2 else 0) + (c & 1)
        r0 = data[off, 0]
        r1 = data[off, 1]
        r2 = data[off, 2]
        r3 = data[off, 3]
        r4 = data[off, 4]
        r5 = data[off, 5]
        if math.isnan(r0 + r1 + r2 + r3 + r4 + r5):
            return nan, nan, nan, nan, nan, nan, CHOKED
        lift += w * r0
        drag += w * r1
        moment += w * r2
        thrust += w * r3
        n_f += w * r4
        n_a += w * r5
    return lift, drag, moment, thrust, n_f, n_a, OK

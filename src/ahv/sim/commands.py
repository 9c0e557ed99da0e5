"""Command profiles, encoded once: a channel's steps and ramps as rows ``(kind, t0, t1, delta)`` and the one
kernel that evaluates them, :func:`command_at` (in the closed loop and, through :func:`evaluate`, in Python).

A channel's command is its base value (the trim's) plus the sum of its segments: a step (kind
:data:`STEP`) adds ``delta`` for ``t >= t0``; a ramp (kind :data:`RAMP`) rises linearly from ``t0`` to
``t1`` and holds ``delta`` after.

Examples
--------
>>> rows = np.array([[STEP, 0.0, 0.0, 50.0], [RAMP, 10.0, 20.0, -10.0]])
>>> evaluate(rows, [0.0, 15.0, 30.0], base=1.0).tolist()
[51.0, 46.0, 41.0]
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ahv._jit import kernel

__all__ = ["RAMP", "STEP", "command_at", "evaluate", "profile_rows"]

STEP = 0.0
"""Row kind of a step: ``delta`` for ``t >= t0`` (``t1 == t0``)."""
RAMP = 1.0
"""Row kind of a ramp: linear from ``t0`` to ``t1``, then held."""


def profile_rows(segments, key: str, scale: float) -> np.ndarray:
    """The rows ``(kind, t0, t1, delta)`` of a channel's segments (objects with ``type`` "step" (``time_s``)
    or "ramp" (``start_s``, ``end_s``) and the delta field ``key``), ``delta`` times ``scale`` (to SI)."""
    rows = []
    for seg in segments:
        delta = getattr(seg, key) * scale
        if seg.type == "step":
            rows.append((STEP, seg.time_s, seg.time_s, delta))
        else:
            rows.append((RAMP, seg.start_s, seg.end_s, delta))
    return np.array(rows, dtype=np.float64).reshape(-1, 4)


@kernel
def command_at(t, base, profile):
    """Value and rate of a command at time ``t`` [s]: ``base`` plus the segments (rows of ``profile``)."""
    value = base
    rate = 0.0
    for i in range(profile.shape[0]):
        kind, t0, t1, delta = profile[i, 0], profile[i, 1], profile[i, 2], profile[i, 3]
        if kind < 0.5:
            if t >= t0:
                value += delta
        elif t >= t1:
            value += delta
        elif t > t0:
            value += delta * (t - t0) / (t1 - t0)
            rate += delta / (t1 - t0)
    return value, rate


def evaluate(profile: np.ndarray, t: Any, base: float = 0.0) -> np.ndarray:
    """:func:`command_at`'s value at every time of ``t`` (array-like, [s])."""
    times = np.asarray(t, dtype=np.float64)
    flat = [command_at(float(x), float(base), profile)[0] for x in times.reshape(-1)]
    return np.array(flat, dtype=np.float64).reshape(times.shape)

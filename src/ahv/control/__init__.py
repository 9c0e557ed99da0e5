"""Control: the nonsingular fast terminal sliding-mode parts of paper Section 3 (Eq. (7)-(32)).

:mod:`ahv.control.smc` holds the scalar numba kernels -- ``sig^gamma`` (Eq. (8)), the sliding surface
(Eq. (7)), the reaching law and its reaching time (Eq. (16)-(17)), the sliding-phase time bound
(Eq. (12)/(14)), the control laws (Eq. (19), (21), (22)) and the adaptive laws (Eq. (20), (23)) -- and the
validated gain sets of paper Tables 3-4.
"""

from ahv.control.smc import (
    ALPHA_GAINS,
    G_MIN_ABS,
    GAIN_FIELDS,
    L2_HAT0_ALPHA,
    PITCH_GAINS,
    VELOCITY_GAINS,
    SlidingGains,
    gain_adaptation_rate,
    ptsmc_control,
    reaching_law,
    reaching_time,
    sig,
    sliding_time_bound,
    surface,
    surface_rate,
    tsmc_control,
    uncertainty_estimate_rate,
)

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

"""A user controller for ``ahv simulate``: PI on the velocity (throttle), PI with a pitch-rate damper on the
angle of attack (elevator). The worked example of docs/controller.md.

It follows the plain-Python controller interface of ``ahv.control.interface``: constructed with the
scenario's ``[controller.parameters]`` as keyword arguments; ``reset(trim)`` once with the trim operating
point; ``step(t, y, r)`` at each sample with the measurements ``y`` and commands ``r`` (mappings, SI and
radians), returning ``(delta_e [rad], phi [-])``; optional ``dt_s``, ``channels`` and ``diagnostics()``.

Gains (choice): placed on the SCFDM linearised at M 8 / 26 km (``ahv linearize --model strong``) so that
the short period is stable and the slow modes are not destabilised; the velocity integral stops while the
throttle command is outside [0, phi_max] (anti-windup).
"""

from __future__ import annotations


class PIController:
    channels = ("int_e_V", "int_e_alpha")

    def __init__(self, kp_v=0.05, ki_v=0.0002, kp_alpha=3.0, ki_alpha=1.0, k_q=0.5, dt_s=None):
        self.kp_v, self.ki_v = kp_v, ki_v
        self.kp_alpha, self.ki_alpha, self.k_q = kp_alpha, ki_alpha, k_q
        if dt_s is not None:
            self.dt_s = dt_s  # the sample time; without it, every integration step

    def reset(self, trim):
        self.delta_e0, self.phi0 = (float(u) for u in trim.u)
        self.int_v = self.int_alpha = 0.0
        self.t_last = None

    def step(self, t, y, r):
        dt = 0.0 if self.t_last is None else t - self.t_last
        self.t_last = t
        e_v = y["V"] - r["V_cmd"]  # m/s
        e_alpha = y["alpha"] - r["alpha_cmd"]  # rad
        self.int_alpha += e_alpha * dt
        phi = self.phi0 - self.kp_v * e_v - self.ki_v * self.int_v
        # anti-windup: no integration while the throttle is at a limit and the error pushes it further
        winds_up = (phi >= y["phi_max"] and e_v < 0.0) or (phi <= 0.0 and e_v > 0.0)
        if not winds_up:
            self.int_v += e_v * dt
        # TE-down elevator (+) pitches the nose down: alpha above its command or a nose-up rate -> more
        delta_e = self.delta_e0 + self.kp_alpha * e_alpha + self.ki_alpha * self.int_alpha + self.k_q * y["q"]
        return delta_e, phi

    def diagnostics(self):
        return (self.int_v, self.int_alpha)

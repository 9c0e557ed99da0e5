"""The modelling choices the paper leaves open and how ``ahv`` settles each (for the report).

A summary of ``docs/force-model.md``, ``docs/dynamics.md`` and the scenario / controller documentation
(:mod:`ahv.sim.scenario`), with the open questions of model notes §13. The "ahv" column is read from the
objects actually used (vehicle, :class:`~ahv.forces.model.ForceOptions`,
:class:`~ahv.dynamics.eom.DynamicsOptions`, the built-in scenarios), so it always states the settings of
the run it reports.
"""

from __future__ import annotations

from typing import Any

__all__ = ["DOCS", "modelling_choices"]

DOCS = {
    "force-model": "docs/force-model.md",
    "dynamics": "docs/dynamics.md",
    "scenarios": "docs/scenarios.md",
    "controller": "docs/controller.md",
    "concepts": "docs/concepts.md",
    "fidelity": "docs/fidelity.md",
}
"""Document key -> path relative to the repository root."""


def _on(flag: bool) -> str:
    return "on" if flag else "off"


def _calibration_text(cal: Any) -> str:
    changed = cal.changed()
    if not changed:
        return "none (first principles)"
    return ", ".join(f"{k} = {v:.4g}" if isinstance(v, float) else f"{k} = {v}" for k, v in changed.items())


def modelling_choices(force_model: Any, dynamics_options: Any, scenarios: dict[str, Any]) -> list[dict]:
    """The open modelling choices with the settings of this run.

    Parameters
    ----------
    force_model : ahv.forces.model.ForceModel
        Vehicle and force options of the run.
    dynamics_options : ahv.dynamics.eom.DynamicsOptions
        EOM reading options of the run.
    scenarios : dict of str to Scenario
        The scenarios of the run by name (``fig2b``, ``fig2c``, ``fig3``, ``fig4`` are read when present).

    Returns
    -------
    list of dict
        Rows with ``topic``, ``paper`` (what the paper says or omits), ``ahv`` (the setting used),
        ``why`` and ``doc`` (a key of :data:`DOCS`).
    """
    v, fo, do = force_model.vehicle, force_model.options, dynamics_options
    g = v.geometry
    fig3 = scenarios.get("fig3")
    ctrl = fig3.controller if fig3 is not None else None
    rows = [
        (
            "Engine bookkeeping (docs/model-notes.md §13.1)",
            "thrust from a table (Ref. 31), bookkeeping not stated",
            f"station-1 control volume; inlet-turning force {_on(fo.inlet_turning)}",
            "consistent with integrating the forebody pressure separately, never free-stream-referenced "
            "thrust with forebody drag (double counting); without it trim alpha drops ~1.2 deg",
            "force-model",
        ),
        (
            "Nozzle exit area A_e (§13.2)",
            "A_e = 1.524 m^2, which conflicts with A_n A_d h_i ~ 6.8 m",
            f"A_e = {g.A_e:g} m per span, in the pressure-thrust term only",
            "the paper's number; continuity's 6.8 m changes the trim by < 0.02 deg",
            "force-model",
        ),
        (
            "Elevator placement and sign (§13.3)",
            "x_cs = 9.144 m, z_cs = 1.0668 m, signs not stated",
            "x_cs aft of and z_cs below the CG; trailing edge down positive",
            "the only placement in which trailing-edge-down trims the nose-up forebody moment",
            "force-model",
        ),
        (
            "Upper surface and nacelle split (§13.4)",
            "not stated",
            "both split at the CG, each half rotating with its own beam",
            "the beams are clamped at the CG",
            "force-model",
        ),
        (
            "Viscous drag (§13.5)",
            "not stated (Bolender-Doman 2007 is inviscid)",
            f"Eckert turbulent skin friction {_on(fo.viscous)}"
            + (f", wall temperature {fo.wall_temperature:g} K" if fo.viscous else ""),
            "moves trim Phi by ~0.045 and hardly alpha or delta_e",
            "dynamics",
        ),
        (
            "Combustion efficiency and heating value (§13.6)",
            "not given",
            f"eta_c = {v.engine.eta_c:g}, H_f = {v.engine.H_f:.3g} J/kg, f_st = {v.engine.f_st:g}",
            "Phi is governed by drag and eta_c; see the trim sensitivity table",
            "dynamics",
        ),
        (
            "Atmosphere (§13.7)",
            "not stated",
            "US Standard Atmosphere 1976, geometric altitude",
            "the standard model; 26 km geometric",
            "concepts",
        ),
        (
            "Aftbody (external nozzle) pressure",
            "not stated",
            f"{fo.aftbody_model} decay to the free-stream pressure",
            "literature model; the linear decay changes the trim by < 0.01 deg",
            "force-model",
        ),
        (
            "Elevator incidence on the flexed aft beam",
            "not stated",
            "local aft-beam slope at x_cs" if fo.elevator_local_slope else "aft-beam tip slope",
            "the elevator sits at x_cs, not at the tip",
            "force-model",
        ),
        (
            "Unsteady (piston-theory) pressures",
            "the force table has no q or eta-dot argument",
            f"piston theory {_on(fo.piston_theory)}",
            "as the paper's 7-D table",
            "force-model",
        ),
        (
            "Gravity term of alpha-dot (Eq. 1, 33, 35)",
            "printed + g sin(gamma)/V",
            f"alpha_gravity = {do.alpha_gravity!r}"
            + (" (+ g cos(gamma)/V)" if do.alpha_gravity == "cos" else ""),
            "the printed form cannot trim level flight",
            "dynamics",
        ),
        (
            "Gravity in the SCFDM (Eq. 2)",
            "appears both in F_x, F_z and on the left-hand side",
            f"strong_gravity = {do.strong_gravity!r}",
            "counted once, the SCFDM and WCFDM share their trims, as the paper states",
            "dynamics",
        ),
        (
            "Relative sign of psi_a and psi_f (Eq. 2)",
            "printed +",
            f"psi_a_sign = {do.psi_a_sign:+d}",
            "as printed (+1, selectable), the SCFDM mass matrix is indefinite and the model diverges "
            "structurally",
            "dynamics",
        ),
        (
            "Centripetal term of V-dot (Eq. 33)",
            "absent in Eq. (33), implied by Eq. (2)",
            f"v_centripetal = {do.v_centripetal}",
            "as printed in Eq. (33)",
            "dynamics",
        ),
        (
            "Earth radius R_e",
            "not given",
            f"{do.earth_radius:.0f} m (US-1976 r0)",
            "the atmosphere's own radius",
            "dynamics",
        ),
        (
            "Actuator limits (Eq. 5, Table 5)",
            "limits given, realisation not",
            "command clipped to the position limits, rate clipped, rate state frozen beyond a limit",
            "anti-windup; tested against the analytic step response",
            "dynamics",
        ),
        (
            "Table 1's duplicated 'Ma 6.5, H 24 km' row (§13.11)",
            "two rows with one label",
            "ours shown beside both, neither judged",
            "the first repeats the M 8 eta values exactly",
            "fidelity",
        ),
        (
            "Calibration factors (ahv.calibration)",
            "none: the paper's model is not disclosed beyond its appendix",
            f"the verdict's plant: {_calibration_text(v.calibration)}; the paper-matched plant "
            "(chen2020-matched) is shown apart",
            "no defensible reading reaches Tables 1-2 (two independent corrections are needed); a fit to "
            "them is labelled a calibration, with its implausible factors flagged",
            "fidelity",
        ),
        (
            "Modal labels of Table 2",
            "labels without a method",
            "from participation factors; trajectory modes split oscillatory (phugoid) vs real (altitude)",
            "never from positions in a list",
            "concepts",
        ),
    ]
    if ctrl is not None:
        rows += [
            (
                "Units of the controller gains (§13.8)",
                "Tables 3-4 give no units",
                f"errors in {ctrl.error_units}",
                "sig^gamma is not scale-invariant, so the unit changes the controller",
                "controller",
            ),
            (
                "Pitch-rate filter constant omega_q (Eq. 55, §13.9)",
                "no value",
                f"omega_q = {ctrl.omega_q_s:g} s, acting as a time constant",
                "as written in Eq. (55)",
                "controller",
            ),
            (
                "Initial adaptive gains (§13.10)",
                "not given",
                f"l2_hat_alpha(0) = {ctrl.l2_hat_alpha0:g}, d_hat_q(0) = {ctrl.d_hat_q0:g}",
                "start from no adaptation",
                "controller",
            ),
            (
                "Shaping of the command steps",
                "not stated",
                f"prefilter time constant {fig3.commands.prefilter_time_constant_s:g} s (unshaped steps)",
                "the paper states no shaping",
                "controller",
            ),
            (
                "Force source of the simulations",
                "7-D interpolation table (Ref. 31)",
                f"{fig3.force_source} (built-in scenarios)",
                "as the paper; the direct kernel is selectable",
                "scenarios",
            ),
        ]
    fig4 = scenarios.get("fig4")
    if fig4 is not None:
        p = fig4.perturbation
        rows.append(
            (
                "Signs of the Eq. (59) perturbations (Fig. 4)",
                "T, D, M_y = (1 +- 20 %) nominal",
                f"T x {p.thrust:g}, D x {p.drag:g}, M_y x {p.moment:g}",
                "one common sign; the adverse corner (T x 0.8, D x 1.2) cannot settle the +50 m/s step",
                "controller",
            )
        )
    if "fig2b" in scenarios and "fig2c" in scenarios:
        rows.append(
            (
                "Learning gains of the Fig. 2 comparison",
                "not given",
                f"large lambda = {scenarios['fig2b'].controller.alpha_learning_gain:g}, small lambda = "
                f"{scenarios['fig2c'].controller.alpha_learning_gain:g}",
                "values that show the behaviours the paper describes",
                "controller",
            )
        )
    keys = ("topic", "paper", "ahv", "why", "doc")
    return [dict(zip(keys, r, strict=True)) for r in rows]

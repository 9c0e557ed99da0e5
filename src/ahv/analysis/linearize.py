"""Numerical linearisation of the rigid, weak- and strong-coupling models about an operating point.

    d(dx)/dt = A dx + B du,    y = C dx + D du   (C = I over the states, D = 0)

The Jacobians come from central differences with a per-variable step (docs/architecture.md, "Stack": "own
central differences with per-state relative steps"), optionally improved by one Richardson extrapolation.
Only the states that carry dynamics in the chosen model are kept
(:attr:`ahv.dynamics.DynamicModel.state_names`: 5 for the rigid model, paper Eq. 33; 9 for the weak and
strong models, paper Eq. 1 and Eq. 2-4), with the 2 inputs (delta_e, Phi). Paper Table 2 lists the
eigenvalues of these matrices at M 8 / 26 km.

:class:`LinearModel` keeps the names and units of every signal, converts to a ``control.StateSpace``
(:meth:`LinearModel.to_control`) and round-trips through ``.mat`` (MATLAB/Octave) and ``.npz`` files.
"""

from __future__ import annotations

import json
import math
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ahv.analysis.operating_point import OperatingPoint
from ahv.calibration import describe_calibration
from ahv.dynamics.eom import INPUT_NAMES, INPUT_UNITS, N_STATES, STATE_NAMES, STATE_UNITS
from ahv.errors import ConfigError
from ahv.fileio import atomic_write

__all__ = [
    "INPUT_STEP_SCALES",
    "STATE_STEP_SCALES",
    "LinearModel",
    "LinearizationWarning",
    "linearize",
    "step_sizes",
]

STATE_STEP_SCALES: dict[str, float] = {
    "V": 100.0,  # m/s; the step is relative to V itself at flight speeds (V >> 100)
    "alpha": 1.0,  # rad
    "q": 1.0,  # rad/s
    "h": 1.0e3,  # m; relative to h itself above 1 km
    "theta": 1.0,  # rad
    "eta_f": 1.0,  # - (modal coordinate, trim values 1-10)
    "eta_f_dot": 1.0,  # 1/s
    "eta_a": 1.0,  # -
    "eta_a_dot": 1.0,  # 1/s
}
"""Floor of the per-state step scale: h_i = rel_step * max(|x_i|, scale_i) (units of the state)."""

INPUT_STEP_SCALES: dict[str, float] = {
    "delta_e": 1.0,  # rad
    "phi": 1.0,  # - (fuel equivalence ratio, trims 0.1-0.5)
}
"""Floor of the per-input step scale: h_j = rel_step * max(|u_j|, scale_j) (units of the input)."""


class LinearizationWarning(RuntimeWarning):
    """The operating point is not an equilibrium of the model being linearised."""


def step_sizes(values, names, scales: dict[str, float], rel_step: float) -> np.ndarray:
    """Per-variable central-difference steps ``rel_step * max(|value|, scale[name])``.

    Parameters
    ----------
    values : array_like
        Values of the variables at the operating point (SI, radians).
    names : sequence of str
        Their names (keys of ``scales``).
    scales : dict
        Step-scale floor per name (:data:`STATE_STEP_SCALES`, :data:`INPUT_STEP_SCALES`).
    rel_step : float
        Relative step [-].

    Returns
    -------
    ndarray
        Steps, in the units of each variable.
    """
    values = np.asarray(values, dtype=float)
    floors = np.array([scales[n] for n in names], dtype=float)
    return rel_step * np.maximum(np.abs(values), floors)


def _central_jacobian(f, z0: np.ndarray, steps: np.ndarray) -> np.ndarray:
    """Columns (f(z0 + h e_j) - f(z0 - h e_j)) / (2 h_j), with h_j the representable step."""
    cols = []
    for j, hj in enumerate(steps):
        zp = z0.copy()
        zm = z0.copy()
        zp[j] += hj
        zm[j] -= hj
        cols.append((f(zp) - f(zm)) / (zp[j] - zm[j]))
    return np.column_stack(cols)


@dataclass(frozen=True, eq=False)
class LinearModel:
    """Linearised model ``dx' = A dx + B du``, ``y = C dx + D du`` about an operating point.

    Attributes
    ----------
    A : ndarray (n, n)
        State matrix d f / d x [units of row state per second per unit of column state].
    B : ndarray (n, 2)
        Input matrix d f / d u.
    C : ndarray (n, n)
        Output matrix, the identity (every state is an output).
    D : ndarray (n, 2)
        Feed-through, zeros.
    state_names, state_units : tuple of str
        The model's states (5 rigid, 9 weak/strong; layout of :data:`ahv.dynamics.eom.STATE_NAMES`) and
        their SI units.
    input_names, input_units : tuple of str
        ``("delta_e", "phi")`` and ``("rad", "-")``.
    output_names : tuple of str
        Same as ``state_names``.
    op : OperatingPoint
        The point linearised about (its ``x`` holds all 9 states; the rigid model's modal states are 0).
    model : str
        ``"rigid"``, ``"weak"`` or ``"strong"``: the dynamics linearised (may differ from ``op.model``,
        e.g. the strong model about the shared flexible trim).
    info : dict
        Method details: ``rel_step``, ``richardson``, ``state_steps``, ``input_steps`` and ``f0`` (the state
        derivative at the operating point).
    calibration : str
        The plant's calibration (:mod:`ahv.calibration`): its name or file, ``"none"`` for the
        first-principles model, ``"unknown"`` when not recorded (a file written before it was).
    calibration_factors : dict or None
        Its factors that differ from the default (``{}`` for none; None when unknown).
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    state_names: tuple[str, ...]
    state_units: tuple[str, ...]
    input_names: tuple[str, ...]
    input_units: tuple[str, ...]
    output_names: tuple[str, ...]
    op: OperatingPoint
    model: str
    info: dict = field(default_factory=dict, compare=False)
    calibration: str = "unknown"
    calibration_factors: dict | None = None

    def __post_init__(self) -> None:
        for name in ("A", "B", "C", "D"):
            arr = np.array(getattr(self, name), dtype=np.float64)
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        for name in ("state_names", "state_units", "input_names", "input_units", "output_names"):
            object.__setattr__(self, name, tuple(str(s) for s in getattr(self, name)))
        n, m = len(self.state_names), len(self.input_names)
        shapes = {
            "A": (n, n),
            "B": (n, m),
            "C": (len(self.output_names), n),
            "D": (len(self.output_names), m),
        }
        for name, shape in shapes.items():
            if getattr(self, name).shape != shape:
                raise ConfigError(
                    f"LinearModel.{name} has shape {getattr(self, name).shape}, expected {shape} for "
                    f"{n} states and {m} inputs"
                )
        if len(self.state_units) != n or len(self.input_units) != m:
            raise ConfigError("LinearModel: state_units/input_units must match state_names/input_names")

    # --- views -------------------------------------------------------------------------------------------
    @property
    def n_states(self) -> int:
        return len(self.state_names)

    @property
    def n_inputs(self) -> int:
        return len(self.input_names)

    def eigenvalues(self) -> np.ndarray:
        """Eigenvalues of ``A`` [1/s], sorted by real part, then imaginary part (complex array)."""
        w = np.linalg.eigvals(self.A).astype(complex)
        return w[np.lexsort((w.imag, w.real))]

    def to_control(self):
        """The model as a ``control.StateSpace`` with named states, inputs and outputs.

        Returns
        -------
        control.StateSpace
            Continuous time; ``name`` is ``"ahv_<model>"``.
        """
        try:
            import control
        except ImportError as exc:  # pragma: no cover - python-control is optional for the core
            raise ImportError("LinearModel.to_control() needs python-control (pip install control)") from exc
        return control.StateSpace(
            self.A,
            self.B,
            self.C,
            self.D,
            states=list(self.state_names),
            inputs=list(self.input_names),
            outputs=list(self.output_names),
            name=f"ahv_{self.model}",
            remove_useless_states=False,
        )

    def __repr__(self) -> str:
        return (
            f"LinearModel({self.model}, {self.n_states} states {list(self.state_names)}, "
            f"inputs {list(self.input_names)}, about {self.op!r})"
        )

    # --- files -------------------------------------------------------------------------------------------
    def _file_dict(self) -> dict:
        return {
            "A": self.A,
            "B": self.B,
            "C": self.C,
            "D": self.D,
            "state_names": list(self.state_names),
            "state_units": list(self.state_units),
            "input_names": list(self.input_names),
            "input_units": list(self.input_units),
            "output_names": list(self.output_names),
            "model": self.model,
            "op_model": self.op.model,
            "op_x": np.asarray(self.op.x, dtype=float),
            "op_x_names": list(STATE_NAMES),
            "op_u": np.asarray(self.op.u, dtype=float),
            "mach": float(self.op.mach),
            "altitude_m": float(self.op.altitude_m),
            "op_residual": float(self.op.residual),
            "op_converged": bool(self.op.converged),
            "rel_step": float(self.info.get("rel_step", math.nan)),
            "richardson": bool(self.info.get("richardson", False)),
            "calibration": self.calibration,
            "calibration_factors_json": json.dumps(self.calibration_factors, sort_keys=True),
        }

    def save(self, path) -> Path:
        """Write the model to ``path``: ``.mat`` (MATLAB/Octave, via ``scipy.io.savemat``) or ``.npz``.

        Parameters
        ----------
        path : str or Path
            File name; the suffix picks the format.

        Returns
        -------
        Path
            The file written.

        Notes
        -----
        Variables: ``A``, ``B``, ``C``, ``D``; ``state_names``, ``state_units``, ``input_names``,
        ``input_units``, ``output_names`` (cell arrays of char in ``.mat``, string arrays in ``.npz``);
        ``model`` (the dynamics linearised); the operating point ``op_x`` (all 9 states, names in
        ``op_x_names``), ``op_u``, ``mach``, ``altitude_m``, ``op_model``, ``op_residual``, ``op_converged``;
        the method ``rel_step``, ``richardson``; the plant's ``calibration`` (a string, ``"none"`` for the
        first-principles model) and ``calibration_factors_json`` (its changed factors as JSON). In MATLAB,
        ``ss(A, B, C, D, 'StateName', state_names, 'InputName', input_names, 'OutputName', output_names)``
        rebuilds the system.

        Raises
        ------
        ConfigError
            For a suffix other than ``.mat`` or ``.npz``.
        OutputPathError
            When the file's directory cannot be created or written (it is created if missing; the write is
            atomic, :func:`ahv.fileio.atomic_write`).
        """
        path = Path(path)
        suffix = path.suffix.lower()
        data = self._file_dict()
        if suffix == ".mat":
            import scipy.io

            mat = {}
            for key, value in data.items():
                if isinstance(value, list) and value and isinstance(value[0], str):
                    cell = np.empty((len(value), 1), dtype=object)  # column cell array of char
                    for i, s in enumerate(value):
                        cell[i, 0] = s
                    mat[key] = cell
                elif isinstance(value, bool):
                    mat[key] = np.array([[value]], dtype=bool)
                else:
                    mat[key] = value

            def write(tmp: str) -> None:
                scipy.io.savemat(tmp, mat, appendmat=False, do_compression=True, oned_as="column")

        elif suffix == ".npz":
            npz = {
                k: (np.array(v, dtype=str) if isinstance(v, (list, str)) else np.asarray(v))
                for k, v in data.items()
            }

            def write(tmp: str) -> None:
                with open(tmp, "wb") as fh:
                    np.savez(fh, **npz)
        else:
            raise ConfigError(
                f"LinearModel.save: path={str(path)!r} has suffix {path.suffix!r}; use '.mat' or '.npz'"
            )
        return atomic_write(path, write)

    @classmethod
    def load(cls, path) -> LinearModel:
        """Read a model written by :meth:`save` (``.mat`` or ``.npz``).

        A file without ``calibration`` (written before it was recorded) loads with ``calibration``
        ``"unknown"``.

        Raises
        ------
        ConfigError
            For another suffix, or a file missing one of the variables :meth:`save` writes.
        """
        path = Path(path)
        suffix = path.suffix.lower()
        if suffix == ".mat":
            import scipy.io

            raw = scipy.io.loadmat(path, squeeze_me=True, chars_as_strings=True)

            def strings(key):
                v = np.atleast_1d(raw[key])
                return tuple(str(np.asarray(s).item()) if np.ndim(s) else str(s) for s in v)

            def scalar(key):
                return np.asarray(raw[key]).item()

            def matrix(key, rows, cols):
                return np.asarray(raw[key], dtype=float).reshape(rows, cols)

        elif suffix == ".npz":
            with np.load(path, allow_pickle=False) as f:
                raw = {k: f[k] for k in f.files}

            def strings(key):
                return tuple(str(s) for s in np.atleast_1d(raw[key]))

            def scalar(key):
                return raw[key].item()

            def matrix(key, rows, cols):
                return np.asarray(raw[key], dtype=float).reshape(rows, cols)

        else:
            raise ConfigError(
                f"LinearModel.load: path={str(path)!r} has suffix {path.suffix!r}; use '.mat' or '.npz'"
            )
        try:
            state_names = strings("state_names")
            input_names = strings("input_names")
            output_names = strings("output_names")
            n, m, p = len(state_names), len(input_names), len(output_names)
            op = OperatingPoint(
                model=str(scalar("op_model")),
                mach=float(scalar("mach")),
                altitude_m=float(scalar("altitude_m")),
                x=np.asarray(raw["op_x"], dtype=float).reshape(N_STATES),
                u=np.asarray(raw["op_u"], dtype=float).reshape(len(INPUT_NAMES)),
                residual=float(scalar("op_residual")),
                converged=bool(scalar("op_converged")),
                info={"loaded_from": str(path)},
            )
            return cls(
                A=matrix("A", n, n),
                B=matrix("B", n, m),
                C=matrix("C", p, n),
                D=matrix("D", p, m),
                state_names=state_names,
                state_units=strings("state_units"),
                input_names=input_names,
                input_units=strings("input_units"),
                output_names=output_names,
                op=op,
                model=str(scalar("model")),
                info={
                    "rel_step": float(scalar("rel_step")),
                    "richardson": bool(scalar("richardson")),
                    "loaded_from": str(path),
                },
                calibration=str(scalar("calibration")) if "calibration" in raw else "unknown",
                calibration_factors=json.loads(str(scalar("calibration_factors_json")))
                if "calibration_factors_json" in raw
                else None,
            )
        except KeyError as exc:
            raise ConfigError(f"LinearModel.load: {str(path)!r} has no variable {exc.args[0]!r}") from None


def linearize(
    dyn,
    op: OperatingPoint,
    *,
    rel_step: float = 1e-6,
    richardson: bool = False,
    calibration_name: str | None = None,
) -> LinearModel:
    """Linearise ``dyn`` about ``op`` by central differences with per-variable relative steps.

    Parameters
    ----------
    dyn : ahv.dynamics.DynamicModel
        The model (rigid, paper Eq. 33; weak, Eq. 1; strong, Eq. 2-4) with its force source.
    op : OperatingPoint
        State ``x`` (all 9 states) and input ``u`` to linearise about, usually a trim.
    rel_step : float, optional
        Relative step [-]; state i moves by h_i = rel_step * max(|x_i|, s_i) with the floors s_i of
        :data:`STATE_STEP_SCALES` (V 100 m/s, angles 1 rad, q 1 rad/s, h 1 km, eta 1, eta-dot 1/s), input j
        by rel_step * max(|u_j|, s_j) (:data:`INPUT_STEP_SCALES`: delta_e 1 rad, Phi 1). Default 1e-6.
    richardson : bool, optional
        If True, return the Richardson extrapolation (4 D(h/2) - D(h)) / 3 of the central differences D
        (truncation error O(h^4) instead of O(h^2); three times the evaluations).
    calibration_name : str, optional
        The name (or file) of the calibration of ``dyn``'s force model, recorded in
        :attr:`LinearModel.calibration` (e.g. the ``--calibration`` value); without it a calibrated model is
        recorded as ``"unnamed"`` and the first-principles one as ``"none"``
        (:func:`ahv.calibration.describe_calibration`).

    Returns
    -------
    LinearModel
        A, B over ``dyn.state_names`` (5 or 9 states) and the 2 inputs; C = I, D = 0.

    Raises
    ------
    ConfigError
        For a non-positive ``rel_step`` or an operating point of the wrong shape.
    ahv.errors.EnvelopeError
        (and the force model's other named errors) when a perturbed point leaves the force model's range.

    Warns
    -----
    LinearizationWarning
        When ``op`` is not an equilibrium of ``dyn``: some state derivative, divided by its state's step
        scale, exceeds 1e-6 per second (A and B are still returned, about that point).

    Notes
    -----
    Central differences use the representable step (x + h) - (x - h) as the denominator. At M 8 / 26 km the
    significant entries vary on a scale of ~0.05 rad in alpha, so with the default step the truncation
    error (h^2 f''' / 6) is ~1e-10 relative and round-off (eps |f| / h) dominates at ~1e-7 on the smallest
    significant entries; a Richardson estimate at rel_step 1e-4 confirms both (tests). Richardson pays off
    for coarse steps (rel_step >= 1e-4); at 1e-6 it mostly amplifies round-off. The modal-state steps
    (1e-6 at eta ~ 4) also suit the stiff-beam limit used as a cross-check.

    With the 7-D force table as the force source the right-hand side is piecewise multilinear, so the
    differences give the slope of the table cell (the mean of the two cells on a node); Richardson
    extrapolation does not improve that.

    Examples
    --------
    >>> import numpy as np
    >>> from ahv.analysis.operating_point import OperatingPoint
    >>> class Toy:  # any object with .kind, .state_names and .rhs(x, u)
    ...     kind, state_names = "rigid", ("V", "alpha", "q", "h", "theta")
    ...     def rhs(self, x, u):
    ...         vdot = -0.01 * (x[0] - 2000.0) + u[1]
    ...         return np.r_[vdot, -x[1] + x[2], -2.0 * x[1] + u[0], 0, x[2], 0, 0, 0, 0]
    >>> op = OperatingPoint("rigid", 8.0, 26e3, np.r_[2000.0, 0, 0, 26e3, 0, 0, 0, 0, 0], [0.0, 0.0])
    >>> lin = linearize(Toy(), op)
    >>> np.round(lin.A[:3, :3], 6)
    array([[-0.01,  0.  ,  0.  ],
           [ 0.  , -1.  ,  1.  ],
           [ 0.  , -2.  ,  0.  ]])
    """
    if not (math.isfinite(rel_step) and 0.0 < rel_step < 1e-1):
        raise ConfigError(f"linearize: rel_step={rel_step!r} must be in (0, 0.1)")
    x_full = np.array(op.x, dtype=float)
    u0 = np.array(op.u, dtype=float)
    if x_full.shape != (N_STATES,) or u0.shape != (len(INPUT_NAMES),):
        raise ConfigError(
            f"linearize: op.x has shape {x_full.shape} and op.u {u0.shape}; expected ({N_STATES},) and "
            f"({len(INPUT_NAMES)},)"
        )
    state_names = tuple(dyn.state_names)
    idx = np.array([STATE_NAMES.index(n) for n in state_names])
    x0 = x_full[idx]

    def fx(xr):
        x = x_full.copy()
        x[idx] = xr
        return np.asarray(dyn.rhs(x, u0), dtype=float)[idx]

    def fu(u):
        return np.asarray(dyn.rhs(x_full, u), dtype=float)[idx]

    hx = step_sizes(x0, state_names, STATE_STEP_SCALES, rel_step)
    hu = step_sizes(u0, INPUT_NAMES, INPUT_STEP_SCALES, rel_step)
    a = _central_jacobian(fx, x0, hx)
    b = _central_jacobian(fu, u0, hu)
    if richardson:
        a = (4.0 * _central_jacobian(fx, x0, hx / 2.0) - a) / 3.0
        b = (4.0 * _central_jacobian(fu, u0, hu / 2.0) - b) / 3.0

    f0 = fx(x0)
    floors = np.array([STATE_STEP_SCALES[n] for n in state_names])
    scaled = np.abs(f0) / np.maximum(np.abs(x0), floors)
    if np.max(scaled) > 1e-6:
        worst = int(np.argmax(scaled))
        warnings.warn(
            f"linearize: the operating point is not an equilibrium of the {dyn.kind} model: "
            f"d{state_names[worst]}/dt = {f0[worst]:.3e} {STATE_UNITS[idx[worst]]}/s "
            f"(op trimmed for {op.model!r})",
            LinearizationWarning,
            stacklevel=2,
        )
    n = len(state_names)
    fm = getattr(dyn, "force_model", None)  # absent on a bare rhs (the doctest's Toy)
    if fm is not None:
        cal_name, cal_factors = describe_calibration(calibration_name, fm.vehicle.calibration)
    else:
        cal_name, cal_factors = (calibration_name or "unknown"), None
    return LinearModel(
        A=a,
        B=b,
        C=np.eye(n),
        D=np.zeros((n, len(INPUT_NAMES))),
        state_names=state_names,
        state_units=tuple(STATE_UNITS[i] for i in idx),
        input_names=INPUT_NAMES,
        input_units=INPUT_UNITS,
        output_names=state_names,
        op=op,
        model=str(dyn.kind),
        info={
            "rel_step": float(rel_step),
            "richardson": bool(richardson),
            "state_steps": dict(zip(state_names, map(float, hx), strict=True)),
            "input_steps": dict(zip(INPUT_NAMES, map(float, hu), strict=True)),
            "f0": dict(zip(state_names, map(float, f0), strict=True)),
        },
        calibration=cal_name,
        calibration_factors=cal_factors,
    )

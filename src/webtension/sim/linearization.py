"""Linearization of a nonlinear line about its operating point, and the paper's subsystem in it.

:func:`linearize` turns any right-hand side ``f(t, x, u)`` (with an output map) into a named
``control.StateSpace`` by central differences. :func:`linearize_line` does it for a line of the
simulator (:class:`webtension.sim.line.Line`, whose compiled form exposes the right-hand side of
the nonlinear physics): states, inputs and outputs keep the simulator's names.

:func:`dancer_subsystem` cuts the paper's three-roller subsystem out of that linearization:
roller 0 (upstream of the dancer), the dancer roller 1 and roller 2, spans 1 and 2, with the
span tensions T0 (upstream of roller 0) and T3 (downstream of roller 2) and the dancer velocity
U taken as inputs, and the rows and columns rescaled to the paper's variables (roller web speed
V = R ω). The result has exactly the layout of
:func:`webtension.model.paper_active.active_matrices` (states V0, T1, V1, T2, V2, X; inputs T0,
T3, U), so the two can be compared term by term (:func:`compare_with_paper`).

What the comparison shows (``docs/linearization.md``): conservation of mass in a span of
varying length, ``d/dt[L/(1+e)] = v_up/(1+e_up) − v_dn/(1+e)``, linearizes to the paper's (2)
and (4) *without* their X terms, every speed and U coefficient multiplied by ``1 + e_r``
(``e_r = t_r/EA``, the operating strain, which the paper neglects against 1). The X term is
``∂/∂L`` of ``(EA (1+e)²/L)·[...]``, and the bracket is zero at the operating point.

Examples
--------
>>> import numpy as np
>>> sys = linearize(lambda t, x, u: np.array([-2.0 * x[0] ** 3 + u[0]]), [1.0], [2.0],
...                 state_names=["x"], input_names=["u"])
>>> round(float(sys.A[0, 0]), 6), round(float(sys.B[0, 0]), 6)
(-6.0, 1.0)
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import control
import numpy as np
from numpy.typing import ArrayLike

from webtension.core.types import FloatArray
from webtension.errors import ParameterError

__all__ = [
    "linearize",
    "linearize_line",
    "signal_label",
    "DancerSubsystem",
    "dancer_subsystem",
    "compare_with_paper",
    "PAPER_STATES",
    "PAPER_INPUTS",
    "LinePlant",
    "line_plant",
    "line_time_scale",
]


#: States and inputs of the paper's subsystem, eqs (1)–(6).
PAPER_STATES: tuple[str, ...] = ("V0", "T1", "V1", "T2", "V2", "X")
PAPER_INPUTS: tuple[str, ...] = ("T0", "T3", "U")


def _jacobian(func: Callable[[FloatArray], FloatArray], at: FloatArray,
              rel_step: float) -> FloatArray:
    base = func(at)
    jac = np.zeros((base.size, at.size))
    for i in range(at.size):
        h = rel_step * max(1.0, abs(float(at[i])))
        plus = at.copy()
        minus = at.copy()
        plus[i] += h
        minus[i] -= h
        jac[:, i] = (func(plus) - func(minus)) / (2.0 * h)
    return jac


def linearize(rhs: Callable[[float, FloatArray, FloatArray], ArrayLike], x0: ArrayLike,
              u0: ArrayLike, *, output: Callable[[float, FloatArray, FloatArray], ArrayLike]
              | None = None, t: float = 0.0, rel_step: float = 1e-6,
              state_names: Sequence[str] | None = None,
              input_names: Sequence[str] | None = None,
              output_names: Sequence[str] | None = None,
              name: str = "linearized") -> control.StateSpace:
    """Linearize ``dx/dt = rhs(t, x, u)``, ``y = output(t, x, u)`` about ``(x0, u0)``.

    Parameters
    ----------
    rhs : callable
        ``rhs(t, x, u) -> dx/dt``.
    x0, u0 : array_like
        Operating point (need not be an equilibrium: the affine term is dropped).
    output : callable, optional
        ``output(t, x, u) -> y``; default ``y = x``.
    t : float
        Time at which to evaluate, s.
    rel_step : float
        Central-difference step, relative to ``max(1, |value|)`` of each variable.
    state_names, input_names, output_names : sequence of str, optional
        Labels of the StateSpace.
    name : str
        Name of the StateSpace.

    Returns
    -------
    control.StateSpace
        ``A = ∂rhs/∂x``, ``B = ∂rhs/∂u``, ``C = ∂output/∂x``, ``D = ∂output/∂u``.
    """
    x = np.asarray(x0, dtype=np.float64).ravel().copy()
    u = np.asarray(u0, dtype=np.float64).ravel().copy()
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(u))):
        raise ParameterError("x0/u0", "non-finite values", "a finite operating point")
    if not rel_step > 0:
        raise ParameterError("rel_step", rel_step, "> 0")

    def f_x(z: FloatArray) -> FloatArray:
        return np.asarray(rhs(t, z, u), dtype=np.float64).ravel()

    def f_u(v: FloatArray) -> FloatArray:
        return np.asarray(rhs(t, x, v), dtype=np.float64).ravel()

    a = _jacobian(f_x, x, rel_step)
    b = _jacobian(f_u, u, rel_step) if u.size else np.zeros((x.size, 0))
    if output is None:
        c = np.eye(x.size)
        d = np.zeros((x.size, u.size))
    else:
        out = output

        def g_x(z: FloatArray) -> FloatArray:
            return np.asarray(out(t, z, u), dtype=np.float64).ravel()

        def g_u(v: FloatArray) -> FloatArray:
            return np.asarray(out(t, x, v), dtype=np.float64).ravel()

        c = _jacobian(g_x, x, rel_step)
        d = _jacobian(g_u, u, rel_step) if u.size else np.zeros((c.shape[0], 0))
    kwargs: dict[str, Any] = {"name": signal_label(name)}
    if state_names is not None:
        kwargs["states"] = [signal_label(n) for n in state_names]
    if input_names is not None:
        kwargs["inputs"] = [signal_label(n) for n in input_names]
    if output_names is not None:
        kwargs["outputs"] = [signal_label(n) for n in output_names]
    return control.StateSpace(a, b, c, d, **kwargs)


def signal_label(name: str) -> str:
    """A simulator name as a python-control signal label (``.`` is not allowed there: ``_``).

    Parameters
    ----------
    name : str
        E.g. ``"span6.tension_N"``.

    Examples
    --------
    >>> signal_label("span6.tension_N")
    'span6_tension_N'
    """
    return name.replace(".", "_")


def _compiled(line: Any) -> Any:
    return line.compile() if hasattr(line, "compile") else line


def linearize_line(line: Any, *, outputs: Sequence[str] | None = None,
                   x0: ArrayLike | None = None, u0: ArrayLike | None = None,
                   rel_step: float = 1e-6) -> control.StateSpace:
    """Linearize a simulator line about its operating point.

    Parameters
    ----------
    line : Line or CompiledLine
        A line of :mod:`webtension.sim` (``load_line("osu")``) or its compiled form.
    outputs : sequence of str, optional
        Names of auxiliary outputs (``"span6.tension_N"``...; see ``CompiledLine.aux_names``);
        default: every span tension.
    x0, u0 : array_like, optional
        Operating point (default: the compiled line's steady state and zero inputs).
    rel_step : float
        Central-difference step (relative).

    Returns
    -------
    control.StateSpace
        Named with the simulator's state, input and output names (``.`` replaced by ``_``,
        see :func:`signal_label`).

    Examples
    --------
    >>> from webtension.sim import load_line
    >>> sys = linearize_line(load_line("osu"), outputs=["span6.tension_N"])
    >>> sys.output_labels, sys.input_labels[-1]
    (['span6_tension_N'], 'active_velocity_cmd_m_s')
    """
    # a dancer at rest under stick-slip friction has no small-signal slope (see
    # CompiledLine.without_dancer_friction): the linear model leaves that friction out
    plant = _compiled(line).without_dancer_friction()
    names = tuple(plant.aux_names)
    if outputs is None:
        outputs = [n for n in names if n.endswith(".tension_N")]
    rows = []
    for out in outputs:
        if out not in names:
            raise ParameterError("outputs", out, f"one of {list(names)}")
        rows.append(names.index(out))
    index = np.asarray(rows, dtype=np.int64)
    x = plant.x0 if x0 is None else np.asarray(x0, dtype=np.float64)
    u = plant.u0 if u0 is None else np.asarray(u0, dtype=np.float64)

    def rhs(t: float, z: FloatArray, v: FloatArray) -> FloatArray:
        return np.asarray(plant.rhs(t, z, v)[0], dtype=np.float64)

    def output(t: float, z: FloatArray, v: FloatArray) -> FloatArray:
        return np.asarray(plant.rhs(t, z, v)[1], dtype=np.float64)[index]

    return linearize(rhs, x, u, output=output, rel_step=rel_step,
                     state_names=plant.state_names, input_names=plant.input_names,
                     output_names=list(outputs), name=f"{getattr(line, 'name', 'line')}_lin")


@dataclass(frozen=True)
class DancerSubsystem:
    """The paper's three-roller subsystem, cut out of a line's linearization.

    Parameters
    ----------
    A : ndarray
        (6, 6), states (V0, T1, V1, T2, V2, X) in the paper's units (m/s, N, m).
    B : ndarray
        (6, 3), inputs (T0, T3, U).
    elements : tuple of str
        Names of roller 0, the dancer roller and roller 2 in the line.
    spans : tuple of str
        Names of the spans carrying T0, T1, T2, T3.
    section : DancerSection
        The line's parameters in the paper's form (for ``webtension.model.paper_active``).
    strain : float
        Operating strain e_r = t_r / EA of the dancer's spans.
    """

    A: FloatArray
    B: FloatArray
    elements: tuple[str, str, str]
    spans: tuple[str, str, str, str]
    section: Any
    strain: float

    def state_space(self) -> control.StateSpace:
        """As a named ``control.StateSpace`` with outputs T1, T2, X (like the paper's)."""
        c = np.zeros((3, 6))
        c[0, 1] = c[1, 3] = c[2, 5] = 1.0
        return control.StateSpace(self.A, self.B, c, np.zeros((3, 3)), states=list(PAPER_STATES),
                                  inputs=list(PAPER_INPUTS), outputs=["T1", "T2", "X"],
                                  name="active_dancer_first_principles")


def dancer_subsystem(line: Any, dancer: str, *, rel_step: float = 1e-6) -> DancerSubsystem:
    """Cut the paper's subsystem (eqs 1–6) around ``dancer`` out of the line's linearization.

    Parameters
    ----------
    line : Line
        A simulator line (``webtension.sim.load_line(...)``) in which ``dancer`` has a roller on
        each side and a span beyond each of them.
    dancer : str
        Name of the dancer element.
    rel_step : float
        Central-difference step (relative).

    Returns
    -------
    DancerSubsystem
        A (6, 6) and B (6, 3) in the paper's layout, and the matching ``DancerSection``.

    References
    ----------
    .. [1] Dwivedula, Zhu & Pagilla, "Characteristics of active and passive dancers: A
       comparative study", Control Eng. Practice 14 (2006) 409-423, eqs. (1)-(6).

    Examples
    --------
    >>> from webtension.sim import load_line
    >>> sub = dancer_subsystem(load_line("osu"), "active")
    >>> sub.elements, sub.spans
    (('idlerA', 'active', 'idlerB'), ('span4', 'span5', 'span6', 'span7'))
    """
    from webtension.model.params import DancerSection, Roller, Web

    names = [e.name for e in line.elements]
    if dancer not in names or line.element(dancer).dancer is None:
        raise ParameterError("dancer", dancer, "the name of a dancer element of the line")
    n_el = len(names)
    n_sp = len(line.spans)
    endless = line.settings.topology == "endless"
    d = names.index(dancer)
    if not endless and not (2 <= d <= n_el - 3):
        raise ParameterError("dancer", dancer, "a dancer with a roller and a span beyond it on "
                             "each side (the paper's three-roller subsystem)")
    up, dn = (d - 1) % n_el, (d + 1) % n_el
    # span i runs from element i to element i + 1
    span_t0, span_t1, span_t2, span_t3 = ((d - 2) % n_sp, (d - 1) % n_sp, d % n_sp,
                                          (d + 1) % n_sp)
    plant = line.compile()
    sys = linearize_line(plant, rel_step=rel_step, outputs=[])
    jac_a = np.asarray(sys.A)
    span_names = [s.name for s in line.spans]

    def state(name: str) -> int:
        return int(plant.index(name))

    rollers = (names[up], dancer, names[dn])
    radii = [line.element(n).radius for n in rollers]
    idx = [state(f"{rollers[0]}.omega_rad_s"), state(f"{span_names[span_t1]}.elastic_tension_N"),
           state(f"{rollers[1]}.omega_rad_s"), state(f"{span_names[span_t2]}.elastic_tension_N"),
           state(f"{rollers[2]}.omega_rad_s"), state(f"{dancer}.position_m")]
    # paper variables z = S⁻¹ s with s the simulator's states: ω = V / R
    to_sim = np.array([1.0 / radii[0], 1.0, 1.0 / radii[1], 1.0, 1.0 / radii[2], 1.0])
    a = jac_a[np.ix_(idx, idx)] * to_sim[None, :] / to_sim[:, None]
    inputs = [state(f"{span_names[span_t0]}.elastic_tension_N"),
              state(f"{span_names[span_t3]}.elastic_tension_N"),
              state(f"{dancer}.velocity_m_s")]
    b = jac_a[np.ix_(idx, inputs)] / to_sim[:, None]
    # in the paper dX/dt = U exactly: the row of X is the kinematic identity
    a[5, :] = 0.0
    b[5, :] = [0.0, 0.0, 1.0]
    dancer_roller = line.element(dancer)
    tension = line.span_tension(span_t1)
    section = DancerSection(
        web=Web(ea=line.web.ea),
        roller=Roller(radius=dancer_roller.radius, inertia=dancer_roller.inertia,
                      bearing_friction=dancer_roller.friction),
        L1=line.spans[span_t1].length, L2=line.spans[span_t2].length,
        speed=line.settings.speed, tension=tension)
    return DancerSubsystem(
        A=a, B=b, elements=(rollers[0], rollers[1], rollers[2]),
        spans=(span_names[span_t0], span_names[span_t1], span_names[span_t2],
               span_names[span_t3]),
        section=section, strain=tension / line.web.ea)


def compare_with_paper(subsystem: DancerSubsystem) -> list[dict[str, Any]]:
    """Term-by-term table: first-principles linearization vs the paper's eqs (1)–(6).

    Parameters
    ----------
    subsystem : DancerSubsystem
        From :func:`dancer_subsystem`.

    Returns
    -------
    list of dict
        One row per nonzero term of either model: ``equation`` (``"dT1/dt"``...), ``term``
        (the variable it multiplies), ``first_principles``, ``paper`` (x_terms=True) and
        ``paper_no_x`` (x_terms=False) coefficients.

    Examples
    --------
    >>> from webtension.sim import load_line
    >>> rows = compare_with_paper(dancer_subsystem(load_line("osu"), "active"))
    >>> [r for r in rows if r["equation"] == "dT1/dt" and r["term"] == "X"][0]["first_principles"]
    0.0
    """
    from webtension.model.paper_active import active_matrices

    a_paper, b_paper, _, _ = active_matrices(subsystem.section, x_terms=True)
    a_nox, b_nox, _, _ = active_matrices(subsystem.section, x_terms=False)
    rows = []
    for i, eq in enumerate(PAPER_STATES):
        for j, term in enumerate(PAPER_STATES + PAPER_INPUTS):
            mats = [(m_a if j < 6 else m_b) for m_a, m_b in ((subsystem.A, subsystem.B),
                                                             (a_paper, b_paper),
                                                             (a_nox, b_nox))]
            col = j if j < 6 else j - 6
            values = [float(m[i, col]) for m in mats]
            if all(abs(v) < 1e-9 * (1 + abs(values[1])) for v in values):
                continue
            rows.append({"equation": f"d{eq}/dt", "term": term,
                         "first_principles": 0.0 if abs(values[0]) < 1e-12 else values[0],
                         "paper": values[1], "paper_no_x": values[2]})
    return rows


@dataclass(frozen=True, eq=False)
class LinePlant:
    """The linear model of a simulator line from its controlled actuator to its sensor.

    Attributes
    ----------
    system : control.StateSpace
        Continuous SISO model (the line's actuator dynamics and load-cell filter included).
    line : str
        Line name.
    actuator_input : str
        The input driven (e.g. ``"active.velocity_cmd_m_s"``).
    sensor_state : str
        The state read (e.g. ``"lcB.filtered_N"``).
    speed : float
        Line speed at the operating point, m/s (NaN when unknown).
    sample_period : float
        The line's outer-loop sample period, s.
    label : str
        A description for reports.
    time_scale_s : float or None
        The line's transport time through its longest span, s (:func:`line_time_scale`): the
        settling rule's ``τ_line``.
    """

    system: control.StateSpace
    line: str
    actuator_input: str
    sensor_state: str
    speed: float
    sample_period: float
    label: str
    time_scale_s: float | None = None


def line_time_scale(line: Any) -> float | None:
    """The web's transport time through the line's longest span, ``max L_i / v``, s.

    The time scale of the settling rule (``docs/closed-loop.md``): a loop on this line must
    forget a disturbance within 100 of them.

    Parameters
    ----------
    line : Line
        A loaded line.

    Returns
    -------
    float or None
        None for a line without spans or at standstill (no transport time).

    Examples
    --------
    >>> from webtension.sim.loading import load_line
    >>> round(line_time_scale(load_line("fife")), 4)  # 1.0 m at 1.52 m/s
    0.6579
    """
    lengths = [float(span.length) for span in getattr(line, "spans", ())]
    speed = float(getattr(getattr(line, "settings", None), "speed", math.nan))
    if not lengths or not (math.isfinite(speed) and speed > 0):
        return None
    tau = max(lengths) / speed
    return tau if math.isfinite(tau) and tau > 0 else None


def line_plant(line: Any, *, lock_other_dancers: bool = True) -> LinePlant:
    """Linearise a simulator line (:func:`webtension.sim.linearization.linearize_line`) and cut out
    the loop of its ``[control]`` table: actuator command → filtered load-cell reading.

    Parameters
    ----------
    line : str, Path or Line
        Built-in line name (``"osu"``, ``"fife"``), TOML file, or a loaded line.
    lock_other_dancers : bool
        Lock every dancer except the controlled one (the paper's "active only" runs).

    Returns
    -------
    LinePlant

    Raises
    ------
    ParameterError
        When the line has no ``[control]`` table, or its actuator or sensor is not in the line.

    See Also
    --------
    linearize_line : the full linearization.
    webtension.analysis.closed_loop.analyze_loop : analyse the loop on this plant.
    """
    from webtension.sim.loading import load_line

    obj = line if hasattr(line, "compile") else load_line(line)
    spec = obj.control
    if spec is None:
        raise ParameterError("line", getattr(obj, "name", line), "a line with a [control] table "
                             "(sensor and actuator)")
    if lock_other_dancers:
        others = [e.name for e in obj.elements if e.dancer is not None and e.name != spec.actuator]
        if others:
            obj = obj.with_locked(*others)
    compiled = obj.compile()
    inputs = list(compiled.input_names)
    matches = [i for i, name in enumerate(inputs) if name.split(".")[0] == spec.actuator]
    if not matches:
        raise ParameterError("control.actuator", spec.actuator, f"an element with an input "
                             f"(inputs: {inputs})")
    iu = matches[0]
    sensor = f"{spec.sensor}.filtered_N"
    states = list(compiled.state_names)
    if sensor not in states:
        raise ParameterError("control.sensor", spec.sensor, "a load cell of the line")
    full = linearize_line(obj)
    c = np.zeros((1, full.nstates))
    c[0, states.index(sensor)] = 1.0
    system = control.ss(np.asarray(full.A), np.asarray(full.B)[:, iu:iu + 1], c, [[0.0]])
    speed = float(getattr(obj.settings, "speed", math.nan)) if hasattr(obj, "settings") \
        else math.nan
    name = str(getattr(obj, "name", line))
    label = (f"linearised {name} line (webtension.sim.linearization): {inputs[iu]} -> {sensor}"
             + (", other dancers locked" if lock_other_dancers else ""))
    return LinePlant(system=system, line=name, actuator_input=inputs[iu], sensor_state=sensor,
                     speed=speed, sample_period=float(spec.sample_period), label=label,
                     time_scale_s=line_time_scale(obj))

"""The node tree of a served line: what is published, in which unit and range, what is writable.

This module knows nothing of OPC UA: it turns a :class:`~webtension.sim.stepper.LineStepper`
(and the controller it runs) into a list of :class:`NodeSpec`, each with a function that reads
its present value and, for a setpoint, a function that applies a new one (raising
:class:`~webtension.errors.ParameterError` when the value is not allowed). The server maps
these onto OPC UA variables (``webtension.opcua._server``); docs/opcua.md shows the tree.
"""

from __future__ import annotations

import inspect
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from webtension.core.contract import FLAG_UNSTABLE
from webtension.errors import ParameterError
from webtension.sim.line import Line
from webtension.sim.stepper import LineStepper

__all__ = ["NodeSpec", "build_nodes", "command_limit", "gain_range", "UNECE_CODES",
           "GAIN_FACTOR", "TENSION_RATE"]

#: UNECE Recommendation 20 common codes of the units the tree uses (OPC UA Part 8 EUInformation).
UNECE_CODES: dict[str, str] = {"N": "NEW", "m/s": "MTS", "m": "MTR", "s": "SEC"}

#: Units of the gains of the registered PI controllers (command m/s, tension N).
_GAIN_UNITS: dict[str, str] = {"kp": "(m/s)/N", "ki": "(m/s)/(N*s)"}

#: Allowed line speed and tension reference, as multiples of the line's operating values.
SPEED_RANGE = (0.05, 3.0)
REFERENCE_RANGE = (0.1, 3.0)

#: A written controller parameter stays within this factor of its design value (the value the
#: server started with): 4 is 12 dB of loop gain, beyond a tuned loop's usual gain margin.
GAIN_FACTOR = 4.0

#: Default ramp rate of the tension reference, in line references per second (Fife: 10 N/s;
#: a 66.7 -> 80 N step taken at once slackens span11 and swings it 0-205 N).
TENSION_RATE = 0.15

#: EURange of a dancer position whose stroke has no end stop, m (EURanges must be finite; a
#: metre either side of mid-stroke is beyond any dancer's travel, so it never clips a value).
_UNLIMITED_STROKE = 1.0

#: Command limit of a speed-trim actuator (a roller, no velocity limit of its own), as a share
#: of the line speed: a trim corrects the draw; half the line speed bounds any correction
#: without letting a command reverse the roller.
_TRIM_SHARE = 0.5

#: Time over which an untuned (zero) integral gain may at most integrate a full-reference
#: error into a full-scale command, s: the bound of ``ki`` when it starts at 0.
_KI_HORIZON = 0.1


@dataclass(frozen=True)
class NodeSpec:
    """One variable of the tree.

    Parameters
    ----------
    path : tuple of str
        Browse names below the line's object, e.g. ``("Spans", "span11", "Tension")``.
    unit : str
        Engineering unit ("" for none).
    low, high : float
        EURange (NaN: no range property).
    kind : str
        ``"double"``, ``"boolean"``, ``"uint32"`` or ``"string"``.
    description : str
        One line for the node's Description attribute.
    read : callable
        ``read() -> value`` now.
    write : callable or None
        ``write(value)`` for a setpoint; raises ParameterError when the value is refused.
    dimension : str or None
        For a setpoint with a unit: the :mod:`webtension.units` dimension a string value with a
        unit (``"300 fpm"``) is converted from.
    tick : callable or None
        ``tick(seconds)``: called before each cycle's advance with the line time it covers
        (a ramp moves its setpoint on).
    restart : callable or None
        ``restart()``: put the setpoint back to its value at the start.
    """

    path: tuple[str, ...]
    unit: str
    low: float
    high: float
    kind: str
    description: str
    read: Callable[[], Any]
    write: Callable[[Any], None] | None = None
    dimension: str | None = None
    tick: Callable[[float], None] | None = None
    restart: Callable[[], None] | None = None

    @property
    def writable(self) -> bool:
        """Whether a client may write it."""
        return self.write is not None


def _in_range(name: str, value: float, low: float, high: float, unit: str) -> float:
    if not (math.isfinite(value) and low <= value <= high):
        raise ParameterError(name, value, f"{low:g} to {high:g} {unit}".rstrip())
    return value


def build_nodes(stepper: LineStepper, controller_name: str | None = None,
                controller_options: dict[str, Any] | None = None, *,
                tension_rate: float | None = None) -> list[NodeSpec]:
    """The variables of a served line, in browse order.

    Parameters
    ----------
    stepper : LineStepper
        The running line.
    controller_name : str, optional
        Registered name of the built-in controller (its float parameters become writable gains).
    controller_options : dict, optional
        The options it was built with (the design values the gains' ranges are set around).
    tension_rate : float, optional
        Ramp rate of ``TensionReference`` changes, N/s (default :data:`TENSION_RATE` x the
        line's reference per second).

    Returns
    -------
    list of NodeSpec
        Measurements first, then the setpoints.
    """
    line = stepper.line
    plant = stepper.plant
    # A tension's EURange ends at the line's runaway limit ([line] max_tension, else 50 x the
    # largest operating tension: sim.engine.RUNAWAY_FACTOR). A span above it stops the line
    # (published Bad from then on), so no Good value lies outside the range.
    t_max = stepper.runaway_tension
    v_nom = line.settings.speed
    nodes: list[NodeSpec] = [NodeSpec(("SimulatedTime",), "s", math.nan, math.nan, "double",
                                      "line time simulated since the server started",
                                      lambda: stepper.time)]
    aux = plant.aux_names

    def aux_reader(k: int) -> Callable[[], float]:
        return lambda: float(stepper.aux[k])

    def state_reader(k: int) -> Callable[[], float]:
        return lambda: float(stepper.x[k])

    for s in plant.span_names:
        nodes.append(NodeSpec(("Spans", s, "Tension"), "N", 0.0, t_max, "double",
                              f"tension of {s}", aux_reader(aux.index(f"{s}.tension_N"))))
    for e in plant.element_names:
        nodes.append(NodeSpec(("Rollers", e, "Speed"), "m/s", 0.0, SPEED_RANGE[1] * v_nom,
                              "double", f"web speed on {e}",
                              aux_reader(aux.index(f"{e}.speed_m_s"))))
    for e_idx in plant.dancer_elements:
        name = plant.element_names[e_idx]
        d = line.elements[e_idx].dancer
        assert d is not None
        low = d.stroke_min if math.isfinite(d.stroke_min) else -_UNLIMITED_STROKE
        high = d.stroke_max if math.isfinite(d.stroke_max) else _UNLIMITED_STROKE
        nodes.append(NodeSpec(("Dancers", name, "Position"), "m", low, high, "double",
                              f"position of {name} (0 mid-stroke)",
                              state_reader(plant.index(f"{name}.position_m"))))
    for c in plant.load_cell_names:
        nodes.append(NodeSpec(("LoadCells", c, "Reading"), "N", 0.0, t_max, "double",
                              f"filtered reading of load cell {c}",
                              state_reader(plant.index(f"{c}.filtered_N"))))
    if line.control is not None:
        c_max = command_limit(line)
        nodes += [
            NodeSpec(("Control", "Command"), "m/s", -c_max, c_max, "double",
                     f"command held on {line.control.actuator} (velocity or speed trim)",
                     lambda: stepper.command),
            NodeSpec(("Control", "Flags"), "", math.nan, math.nan, "uint16",
                     "the controller's status word, the PLC block's Status (1 dropout, "
                     "2 saturated, 4 unstable or line diverged, 8 web break)",
                     lambda: (stepper.flags & 0xFFFF) | (FLAG_UNSTABLE if stepper.diverged
                                                         else 0)),
        ]
    nodes += _setpoints(stepper, controller_name, controller_options or {}, tension_rate)
    return nodes


def _setpoints(stepper: LineStepper, name: str | None, options: dict[str, Any],
               tension_rate: float | None) -> list[NodeSpec]:
    line = stepper.line
    v_nom = line.settings.speed
    v_lo, v_hi = SPEED_RANGE[0] * v_nom, SPEED_RANGE[1] * v_nom

    def set_speed(value: float) -> None:
        stepper.set_line_speed(_in_range("LineSpeedSetpoint", value, v_lo, v_hi, "m/s"))

    def restart_speed() -> None:  # the plant is back at its initial speed: no ramp
        stepper.set_line_speed(v_nom, acceleration=math.inf)

    out = [NodeSpec(("Setpoints", "LineSpeedSetpoint"), "m/s", v_lo, v_hi, "double",
                    "line speed setpoint (ramped at the server's acceleration)",
                    lambda: stepper.speed_target, set_speed, "speed", restart=restart_speed)]
    spec = line.control
    if spec is None:
        return out
    r_lo, r_hi = REFERENCE_RANGE[0] * spec.reference, REFERENCE_RANGE[1] * spec.reference
    rate = TENSION_RATE * spec.reference if tension_rate is None else float(tension_rate)
    if not (math.isfinite(rate) and rate > 0):
        raise ParameterError("--tension-rate", tension_rate, "a finite rate > 0 N/s")
    reference = {"target": stepper.reference, "start": stepper.reference}
    enabled0 = stepper.enabled

    def set_reference(value: float) -> None:
        reference["target"] = _in_range("TensionReference", value, r_lo, r_hi, "N")

    def ramp_reference(seconds: float) -> None:
        now, target = stepper.reference, reference["target"]
        if now != target:
            step = rate * seconds
            stepper.reference = min(target, now + step) if target > now else max(target,
                                                                                  now - step)

    def restart_reference() -> None:
        reference["target"] = stepper.reference = reference["start"]
        stepper.enabled = enabled0

    def set_enable(value: bool) -> None:
        stepper.enabled = bool(value)

    out += [
        NodeSpec(("Setpoints", "TensionReference"), "N", r_lo, r_hi, "double",
                 f"tension reference of the {spec.sensor} loop (ramped at {rate:g} N/s)",
                 lambda: reference["target"], set_reference, "force", ramp_reference,
                 restart_reference),
        NodeSpec(("Setpoints", "DancerEnable"), "", math.nan, math.nan, "boolean",
                 f"{spec.actuator}'s controller on (bumpless) or off (command 0)",
                 lambda: stepper.enabled, set_enable),
    ]
    if stepper.options.external:
        c_max = command_limit(line)

        def set_command(value: float) -> None:
            stepper.external_command = _in_range("DancerCommand", value, -c_max, c_max, "m/s")

        def restart_command() -> None:
            stepper.external_command = 0.0

        out.append(NodeSpec(("Setpoints", "DancerCommand"), "m/s", -c_max, c_max, "double",
                            f"external controller's command to {spec.actuator} (velocity "
                            f"or speed trim)", lambda: stepper.external_command, set_command,
                            "speed", restart=restart_command))
    elif name is not None:
        out += _gain_nodes(stepper, name, options)
    return out


def command_limit(line: Line) -> float:
    """Largest command on the line's controlled actuator: its velocity limit, or half the
    line speed (a roller's speed trim).

    Parameters
    ----------
    line : Line
        A line with a ``[control]`` table.

    Returns
    -------
    float
        The limit, m/s.
    """
    spec = line.control
    assert spec is not None
    elem = line.element(spec.actuator)
    act = elem.dancer.actuator if elem.dancer is not None else None
    if act is not None and hasattr(act, "max_velocity"):
        return float(act.max_velocity)
    if act is not None and hasattr(act, "max_flow"):
        return float(act.max_flow / act.area)
    return _TRIM_SHARE * line.settings.speed


def gain_range(name: str, design: float, line: Line) -> tuple[float, float]:
    """Allowed values of a written controller parameter.

    Parameters
    ----------
    name : str
        Parameter name (``kp``, ``ki``, ...).
    design : float
        Its design value (what the server started with).
    line : Line
        The served line (its reference and command limit scale an untuned gain).

    Returns
    -------
    (float, float)
        ``(low, high)``: 0 to :data:`GAIN_FACTOR` x the design value, on the design's side of
        0 (never of the other sign). A gain that starts at 0 (untuned) may go up to the gain
        that turns a full-reference error into the actuator's full command, at once (``kp``)
        or within 0.1 s (``ki``); another parameter starting at 0 stays at 0.
    """
    if design > 0:
        return 0.0, GAIN_FACTOR * design
    if design < 0:
        return GAIN_FACTOR * design, 0.0
    spec = line.control
    if spec is None or name not in _GAIN_UNITS or spec.reference <= 0:
        return 0.0, 0.0
    kp_full = command_limit(line) / spec.reference
    return 0.0, kp_full if name == "kp" else kp_full / _KI_HORIZON


def _within_declared(served: tuple[float, float],
                     declared: tuple[float, float] | None) -> tuple[float, float]:
    """``served`` cut to ``declared``; a design outside ``declared`` keeps an empty range at
    the nearer declared end (every write is then refused with the declared limits)."""
    if declared is None:
        return served
    low, high = max(served[0], declared[0]), min(served[1], declared[1])
    if low > high:
        edge = declared[0] if served[1] < declared[0] else declared[1]
        return edge, edge
    return low, high


def _gain_nodes(stepper: LineStepper, name: str, options: dict[str, Any]) -> list[NodeSpec]:
    """Writable float parameters of the controller's constructor (not its sample period)."""
    from webtension.control.registry import capabilities, controller_class, make_controller

    signature = inspect.signature(controller_class(name).__init__)
    current = {k: v for k, v in options.items() if k != "sample_period"}
    fixed = {"sample_period": stepper.ctrl_every * stepper.dt} if (
        "sample_period" in signature.parameters) else {}
    gains: list[str] = []
    for p_name, p in signature.parameters.items():
        if p_name in ("self", "sample_period") or p.kind in (p.VAR_KEYWORD, p.VAR_POSITIONAL):
            continue
        value = current.get(p_name, p.default)
        if isinstance(value, bool) or not isinstance(value, int | float):
            continue
        current[p_name] = float(value)
        gains.append(p_name)
    # The served range is the design's neighbourhood cut to what the class declares
    # (Capabilities.ranges): the node's EURange then never offers a value make_controller
    # would refuse, and an operator reads the true limits before writing.
    declared = capabilities(name).ranges
    ranges = {g: _within_declared(gain_range(g, current[g], stepper.line), declared.get(g))
              for g in gains}
    design = {g: current[g] for g in gains}

    def reader(key: str) -> Callable[[], float]:
        return lambda: float(current[key])

    def writer(key: str) -> Callable[[float], None]:
        def write(value: float) -> None:
            low, high = ranges[key]
            if not (math.isfinite(value) and low <= value <= high):
                raise ParameterError(key, value, f"{low:g} to {high:g} (within "
                                     f"{GAIN_FACTOR:g} x the design value {design[key]:g})")
            apply(key, float(value))
        return write

    def apply(key: str, value: float) -> None:
        trial = {**current, **fixed, key: value}
        try:
            kernel = make_controller(name, **trial).kernel()
        except (TypeError, ValueError) as exc:
            raise ParameterError(key, value, f"a value {name} accepts ({exc})") from None
        stepper.set_controller_params(kernel.params)
        current[key] = value

    def restarter(key: str) -> Callable[[], None]:
        return lambda: apply(key, design[key])

    return [NodeSpec(("Setpoints", "Controller", g), _GAIN_UNITS.get(g, ""), *ranges[g],
                     "double", f"{name} parameter {g} (state kept when changed; "
                     f"{ranges[g][0]:g} to {ranges[g][1]:g})", reader(g), writer(g),
                     restart=restarter(g)) for g in gains]

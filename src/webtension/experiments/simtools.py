"""Small helpers the experiments share around the nonlinear simulator (webtension.sim).

Nothing here models physics: lines come from :func:`webtension.sim.load_line`, runs from
:func:`webtension.sim.simulate`, spectra from :mod:`webtension.analysis.spectrum`. These
helpers change a built-in line's parameters, run it without raising on a diverging closed loop
(a divergence is a result to report, not a crash), judge every run with the one working-loop
definition (:func:`webtension.analysis.working_loop.assess_loop`) and read the paper's figure
of merit.
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np

from webtension.analysis.spectrum import amplitude_at
from webtension.analysis.working_loop import LoopAssessment, actuator_limits, assess_loop
from webtension.sim import SimOptions, SimulationWarning, load_line, simulate

__all__ = [
    "EndlessNames",
    "Run",
    "endless_names",
    "amplitude",
    "disturbance_circumference",
    "load",
    "replace_element",
    "run_line",
    "with_actuator",
    "with_dancer",
    "with_load_cell",
    "with_span_length",
]

def load(name: str) -> Any:
    """A built-in line of the simulator.

    Parameters
    ----------
    name : str
        ``"osu"`` or ``"fife"``.

    Returns
    -------
    webtension.sim.Line
    """
    return load_line(name)


def replace_element(line: Any, name: str, **changes: Any) -> Any:
    """A copy of ``line`` with fields of element ``name`` changed (``radius=...``).

    Parameters
    ----------
    line : webtension.sim.Line
        The line.
    name : str
        Element name.
    **changes : Any
        Fields of :class:`webtension.sim.Element`.

    Returns
    -------
    webtension.sim.Line
    """
    elements = tuple(dataclasses.replace(e, **changes) if e.name == name else e
                     for e in line.elements)
    return dataclasses.replace(line, elements=elements)


def with_dancer(line: Any, name: str, **changes: Any) -> Any:
    """A copy of ``line`` with fields of dancer ``name`` changed (``damping=...``).

    Parameters
    ----------
    line : webtension.sim.Line
        The line.
    name : str
        Element name of the dancer.
    **changes : Any
        Fields of :class:`webtension.sim.Dancer`.

    Returns
    -------
    webtension.sim.Line
    """
    dancer = line.element(name).dancer
    return replace_element(line, name, dancer=dataclasses.replace(dancer, **changes))


def with_actuator(line: Any, name: str, **changes: Any) -> Any:
    """A copy of ``line`` with fields of the actuator of dancer ``name`` changed.

    Parameters
    ----------
    line : webtension.sim.Line
        The line.
    name : str
        Element name of the active dancer.
    **changes : Any
        Fields of its actuator (``bandwidth=...``).

    Returns
    -------
    webtension.sim.Line
    """
    dancer = line.element(name).dancer
    actuator = dataclasses.replace(dancer.actuator, **changes)
    return with_dancer(line, name, actuator=actuator)


def with_load_cell(line: Any, name: str, **changes: Any) -> Any:
    """A copy of ``line`` with fields of load cell ``name`` changed (``bandwidth``, ``span``).

    Parameters
    ----------
    line : webtension.sim.Line
        The line.
    name : str
        Load-cell name.
    **changes : Any
        Fields of :class:`webtension.sim.LoadCell`.

    Returns
    -------
    webtension.sim.Line
    """
    cells = tuple(dataclasses.replace(c, **changes) if c.name == name else c
                  for c in line.load_cells)
    return dataclasses.replace(line, load_cells=cells)


def with_span_length(line: Any, span: str, length: float) -> Any:
    """A copy of ``line`` with span ``span`` of length ``length`` (m).

    Parameters
    ----------
    line : webtension.sim.Line
        The line.
    span : str
        Span name.
    length : float
        New length, m.

    Returns
    -------
    webtension.sim.Line
    """
    spans = tuple(dataclasses.replace(s, length=float(length)) if s.name == span else s
                  for s in line.spans)
    return dataclasses.replace(line, spans=spans)


@dataclass(frozen=True)
class EndlessNames:
    """The element names the endless-platform experiments need, read from the line.

    Parameters
    ----------
    passive : str
        The passive dancer (a dancer element without an actuator).
    active : str
        The active dancer (the ``[control]`` actuator).
    cell_a : str
        Load cell A (the one the controller does not read).
    cell_b : str
        Load cell B (the ``[control]`` sensor, after the active dancer).
    l1_span, l2_span : str
        The spans upstream and downstream of the active dancer.
    """

    passive: str
    active: str
    cell_a: str
    cell_b: str
    l1_span: str
    l2_span: str

    def column(self, cell: str) -> str:
        """The filtered-tension column of load cell ``cell`` ("a" or "b").

        Parameters
        ----------
        cell : str
            ``"a"`` or ``"b"``.

        Returns
        -------
        str
        """
        return f"{self.cell_a if cell == 'a' else self.cell_b}.filtered_N"


def endless_names(line: Any) -> EndlessNames:
    """Find the passive and active dancer, load cells A and B and the active dancer's spans.

    Parameters
    ----------
    line : webtension.sim.Line
        A line with one passive dancer, one controlled active dancer and two load cells (the
        built-in ``osu`` line).

    Returns
    -------
    EndlessNames
    """
    from webtension.errors import ParameterError

    control = line.control
    if control is None:
        raise ParameterError("line", line.name, "a line with a [control] table")
    passive = [e.name for e in line.elements
               if e.dancer is not None and e.dancer.actuator is None]
    others = [c.name for c in line.load_cells if c.name != control.sensor]
    if not passive or not others:
        raise ParameterError("line", line.name, "a passive dancer and a second load cell")
    index = [e.name for e in line.elements].index(control.actuator)
    return EndlessNames(passive[0], control.actuator, others[0], control.sensor,
                        line.spans[index - 1].name, line.spans[index].name)


def disturbance_circumference(line: Any) -> float:
    """Circumference of the line's out-of-round roller, m (fundamental = speed / this).

    Parameters
    ----------
    line : webtension.sim.Line
        The line (its element with a ``runout``).

    Returns
    -------
    float
    """
    for element in line.elements:
        if element.runout is not None:
            return float(2.0 * math.pi * element.radius)
    return math.nan


@dataclass
class Run:
    """A finished simulation and what went wrong in it.

    Parameters
    ----------
    result : webtension.sim.SimResult
        The recorded run.
    assessment : LoopAssessment
        The working-loop verdict (:func:`~webtension.analysis.working_loop.assess_loop`).
    """

    result: Any
    assessment: LoopAssessment

    @property
    def ok(self) -> bool:
        """Whether the run was a working loop."""
        return self.assessment.working

    @property
    def events(self) -> str:
        """The failed criteria in words ("" for a working loop)."""
        return self.assessment.summary()

    @property
    def event_list(self) -> list[str]:
        """Every failed criterion, one string each."""
        return list(self.assessment.events)

    def signal(self, column: str, *, start: float = 0.0) -> tuple[np.ndarray, np.ndarray, float]:
        """Time, values and sample rate of ``column`` from ``start`` on.

        Parameters
        ----------
        column : str
            Result column.
        start : float
            First time kept, s.

        Returns
        -------
        (ndarray, ndarray, float)
        """
        time = np.asarray(self.result.time, dtype=float)
        values = np.asarray(self.result[column], dtype=float)
        keep = time >= start
        fs = 1.0 / float(np.median(np.diff(time)))
        return time[keep], values[keep], fs


#: Recording stride of every run, plant steps (1 ms steps: 250 Hz records, Nyquist 125 Hz,
#: far above the 15.5 Hz highest disturbance and the 50 Hz load cells).
RECORD_EVERY = 4


def run_line(line: Any, controller: Any = None, *, duration: float, seed: int = 0,
             switch_on: float = 0.0, dt: float | None = None,
             record_every: int = RECORD_EVERY, speed_profile: Any = None) -> Run:
    """Simulate ``line``; divergence, slack and end stops are recorded instead of raised.

    Only the simulator's own :class:`~webtension.sim.SimulationWarning` (the events it
    reports) is silenced: they are judged by the working-loop definition and reported; any
    other warning reaches the caller.

    Parameters
    ----------
    line : webtension.sim.Line
        The line.
    controller : object, optional
        Outer controller (webtension.control).
    duration : float
        Simulated time, s.
    seed : int
        Noise seed.
    switch_on : float
        Time the controller is switched on, s.
    dt : float, optional
        Plant step (default the line's).
    record_every : int
        Record one sample every this many plant steps.
    speed_profile : object, optional
        Passed to :class:`~webtension.sim.SimOptions` (a speed ramp).

    Returns
    -------
    Run
    """
    extra = {} if speed_profile is None else {"speed_profile": speed_profile}
    options = SimOptions(seed=seed, switch_on_time=switch_on, on_divergence="warn", dt=dt,
                         record_every=record_every, **extra)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SimulationWarning)
        result = simulate(line, controller, duration=duration, options=options)
    control = getattr(line, "control", None)
    sensor = getattr(control, "sensor", None)
    # Criterion 7 compares the load cell before and after the switch-on: only meaningful when
    # the disturbance stays the same (no speed ramp) and a loop was switched on.
    measured = (f"{sensor}.filtered_N" if sensor and controller is not None
                and speed_profile is None else None)
    assessment = assess_loop(result, switch_on_s=switch_on if controller is not None else 0.0,
                             limits=actuator_limits(line), measured=measured)
    return Run(result, assessment)


def amplitude(values: np.ndarray, fs: float, freq_hz: float) -> float:
    """Peak amplitude of the sinusoid at ``freq_hz`` in ``values`` (H6's interpolated FFT).

    Parameters
    ----------
    values : ndarray
        Samples.
    fs : float
        Sample rate, Hz.
    freq_hz : float
        Frequency, Hz.

    Returns
    -------
    float
        Amplitude in the unit of ``values``.
    """
    return float(amplitude_at(values, fs, freq_hz))

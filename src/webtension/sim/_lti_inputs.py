"""The inputs of the LTI loop simulators: the plant, its signal names, per-sample signals.

Private to :mod:`webtension.sim`; :mod:`webtension.sim.lti` re-exports the public names, and
:mod:`webtension.sim.batch` shares them.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from webtension.core.types import FloatArray
from webtension.errors import ParameterError


@dataclass(frozen=True)
class LinearPlant:
    """A continuous LTI plant with named states, inputs and outputs.

    Parameters
    ----------
    a, b, c, d : ndarray
        State-space matrices, shapes (n, n), (n, m), (p, n), (p, m), SI.
    state_names, input_names, output_names : tuple of str
        Names of the states, inputs and outputs (``x0``, ``u0``, ``y0``... when not given).
    """

    a: FloatArray
    b: FloatArray
    c: FloatArray
    d: FloatArray
    state_names: tuple[str, ...]
    input_names: tuple[str, ...]
    output_names: tuple[str, ...]

    @property
    def n_states(self) -> int:
        """Number of states n."""
        return int(self.a.shape[0])

    @property
    def n_inputs(self) -> int:
        """Number of inputs m."""
        return int(self.b.shape[1])

    @property
    def n_outputs(self) -> int:
        """Number of outputs p."""
        return int(self.c.shape[0])

    def input_index(self, key: int | str) -> int:
        """Index of an input given by position or name."""
        return signal_index(key, self.input_names, "control_input")

    def output_index(self, key: int | str) -> int:
        """Index of an output given by position or name."""
        return signal_index(key, self.output_names, "measurement_output")


def signal_index(key: int | str, names: tuple[str, ...], field_name: str) -> int:
    """The index of a plant input or output given by index or by name.

    Parameters
    ----------
    key : int or str
        An index ``0..len(names)-1`` or one of ``names``.
    names : tuple of str
        The signal names, in order.
    field_name : str
        The option's name, for the error message.

    Returns
    -------
    int

    Raises
    ------
    ParameterError
        When ``key`` is neither.
    """
    if isinstance(key, str):
        if key not in names:
            raise ParameterError(field_name, key, f"one of {list(names)}")
        return names.index(key)
    if isinstance(key, int | np.integer) and 0 <= int(key) < len(names):
        return int(key)
    raise ParameterError(field_name, key, f"an index 0..{len(names) - 1} or one of {list(names)}")


def as_linear_plant(plant: Any) -> LinearPlant:
    """Turn a continuous ``control.StateSpace``, a :class:`LinearPlant` or ``(A, B, C, D)`` into a
    :class:`LinearPlant`.

    Parameters
    ----------
    plant : control.StateSpace, LinearPlant or tuple
        The continuous plant. A discrete-time StateSpace is refused.

    Returns
    -------
    LinearPlant
        Float64 matrices with checked shapes and names.

    Examples
    --------
    >>> p = as_linear_plant(([[-1.0]], [[1.0, 2.0]], [[1.0]], [[0.0, 0.0]]))
    >>> p.n_states, p.n_inputs, p.input_names
    (1, 2, ('u0', 'u1'))
    """
    if isinstance(plant, LinearPlant):
        return plant
    names: tuple[tuple[str, ...] | None, ...] = (None, None, None)
    if hasattr(plant, "A") and hasattr(plant, "B"):
        dt = getattr(plant, "dt", 0)
        if dt not in (0, None) and dt is not False:
            raise ParameterError("plant", f"discrete StateSpace (dt={dt})",
                                 "a continuous-time plant (dt = 0)")
        mats = (plant.A, plant.B, plant.C, plant.D)
        names = (tuple(getattr(plant, "state_labels", ()) or ()) or None,
                 tuple(getattr(plant, "input_labels", ()) or ()) or None,
                 tuple(getattr(plant, "output_labels", ()) or ()) or None)
    elif isinstance(plant, Sequence) and len(plant) == 4:
        mats = tuple(plant)
    else:
        raise ParameterError("plant", type(plant).__name__,
                             "a control.StateSpace, a LinearPlant or a tuple (A, B, C, D)")
    a, b, c, d = (np.atleast_2d(np.asarray(m, dtype=np.float64)) for m in mats)
    n = a.shape[0]
    if a.shape != (n, n) or b.shape[0] != n or c.shape[1] != n or d.shape != (c.shape[0],
                                                                             b.shape[1]):
        raise ParameterError("plant", f"shapes A{a.shape} B{b.shape} C{c.shape} D{d.shape}",
                             "A (n,n), B (n,m), C (p,n), D (p,m)")
    for label, mat in zip("ABCD", (a, b, c, d), strict=True):
        if not np.all(np.isfinite(mat)):
            raise ParameterError(f"plant.{label}", "non-finite entries", "finite numbers")
    state_names = names[0] or tuple(f"x{i}" for i in range(n))
    input_names = names[1] or tuple(f"u{i}" for i in range(b.shape[1]))
    output_names = names[2] or tuple(f"y{i}" for i in range(c.shape[0]))
    return LinearPlant(np.ascontiguousarray(a), np.ascontiguousarray(b),
                       np.ascontiguousarray(c), np.ascontiguousarray(d),
                       state_names, input_names, output_names)


def per_sample(spec: Any, times: FloatArray, field_name: str) -> FloatArray:
    values = spec(times) if callable(spec) else spec
    arr = np.asarray(values, dtype=np.float64)
    if arr.ndim == 0:
        return np.full(times.shape, float(arr))
    if arr.shape != times.shape:
        raise ParameterError(field_name, f"array of shape {arr.shape}",
                             f"a number or an array of shape {times.shape}")
    if not np.all(np.isfinite(arr)):
        raise ParameterError(field_name, "non-finite values", "finite numbers")
    return np.ascontiguousarray(arr)


def disturbance_samples(spec: Any, times: FloatArray, n_inputs: int) -> FloatArray:
    """The disturbance added to the plant inputs at each plant step, as an array.

    Parameters
    ----------
    spec : None, array_like or callable
        ``None`` (no disturbance), an array of shape ``(len(times), n_inputs)`` (or 1-D for a
        single input), or a function of ``times`` returning one.
    times : ndarray
        Times of the plant steps, s.
    n_inputs : int
        Number of plant inputs.

    Returns
    -------
    ndarray
        Shape ``(len(times), n_inputs)``, C-contiguous.

    Raises
    ------
    ParameterError
        On a wrong shape or non-finite values.
    """
    if spec is None:
        return np.zeros((times.size, n_inputs))
    values = spec(times) if callable(spec) else spec
    arr = np.asarray(values, dtype=np.float64)
    if arr.ndim == 1 and n_inputs == 1:
        arr = arr[:, None]
    if arr.shape != (times.size, n_inputs):
        raise ParameterError("disturbance", f"array of shape {arr.shape}",
                             f"shape (n_plant_steps, n_inputs) = {(times.size, n_inputs)}")
    if not np.all(np.isfinite(arr)):
        raise ParameterError("disturbance", "non-finite values", "finite numbers")
    return np.ascontiguousarray(arr)


def n_samples_of(duration: float, sample_period: float) -> int:
    """Number of controller samples in ``duration`` (rounded; at least 1).

    Parameters
    ----------
    duration : float
        Simulated time, s (> 0).
    sample_period : float
        Controller sample period, s.
    """
    if not (isinstance(duration, int | float) and math.isfinite(duration) and duration > 0):
        raise ParameterError("duration", duration, "a finite number of seconds > 0")
    return max(1, int(round(duration / sample_period)))

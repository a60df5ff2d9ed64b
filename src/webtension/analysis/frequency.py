"""Frequency responses (Bode data, frequencies in Hz) of the paper's dancer models.

The responses to T2 of the active dancer (U→T2, T0→T2, T3→T2, eq 9) and of the passive dancer
(T0→T2, T3→T2, eq 18, and the force path F→T2) come from the closed forms when the bearing
friction is zero, and from the state-space model with γ when it is not.

Examples
--------
>>> from webtension.model.presets import osu_section
>>> resp = active_responses(osu_section(), [0.74, 2.7])
>>> sorted(resp)
['T0_to_T2', 'T3_to_T2', 'U_to_T2']
>>> resp["U_to_T2"].unit
'N/(m/s)'
>>> list(resp["U_to_T2"].to_pandas().columns)
['magnitude', 'magnitude_db', 'phase_deg']
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import control
import numpy as np
from numpy.typing import ArrayLike, NDArray

from webtension.core.results import ResultProtocol, SignalTable
from webtension.errors import ParameterError
from webtension.model.paper_active import (
    active_state_space,
    active_transfer_polynomials,
    polynomial_response,
)
from webtension.model.paper_passive import passive_state_space, passive_transfer_polynomials
from webtension.model.params import DancerSection

if TYPE_CHECKING:
    import pandas as pd

__all__ = [
    "MODELS",
    "FrequencyResponse",
    "default_frequency_grid",
    "check_frequencies",
    "x_terms_of",
    "transfer_function_response",
    "state_space_response",
    "bode_data",
    "active_responses",
    "passive_responses",
    "responses_to_pandas",
]

#: Model variants: the paper's equations as published, or without the X terms (first principles).
MODELS: tuple[str, ...] = ("paper", "physical")


@dataclass(frozen=True, eq=False, repr=False)
class FrequencyResponse(ResultProtocol):
    """A complex frequency response of one input/output pair.

    Follows the result protocol (:class:`webtension.core.results.ResultProtocol`): over
    ``frequency`` (Hz), the signals ``magnitude`` (in ``unit``), ``magnitude_db`` (dB) and
    ``phase_deg`` (degree); ``plot()`` is the Bode plot.

    Attributes
    ----------
    name : str
        ``"U_to_T2"`` etc.
    freq_hz : ndarray
        Frequencies, Hz.
    response : ndarray of complex
        The transfer function at s = j2πf.
    unit : str
        Unit of the gain (``"N/N"``, ``"N/(m/s)"``).
    """

    name: str
    freq_hz: NDArray[np.float64]
    response: NDArray[np.complex128]
    unit: str = ""

    @property
    def magnitude(self) -> NDArray[np.float64]:
        """|G(j2πf)| in the gain's unit."""
        return np.asarray(np.abs(self.response), dtype=float)

    @property
    def magnitude_db(self) -> NDArray[np.float64]:
        """20 log10 |G|, dB."""
        with np.errstate(divide="ignore"):
            return np.asarray(20.0 * np.log10(self.magnitude), dtype=float)

    @property
    def phase_deg(self) -> NDArray[np.float64]:
        """Phase in degrees, unwrapped along the frequency grid."""
        return np.asarray(np.degrees(np.unwrap(np.angle(self.response))), dtype=float)

    @property
    def success(self) -> bool:
        """Whether the gain is finite at every frequency."""
        return bool(np.all(np.isfinite(self.response)))

    @property
    def message(self) -> str:
        """The peak gain and where it is."""
        if not self.freq_hz.size:
            return "no frequencies"
        k = int(np.nanargmax(self.magnitude)) if np.any(np.isfinite(self.magnitude)) else 0
        return (f"{self.name}: peak |G| = {self.magnitude[k]:.4g} {self.unit or '1'} at "
                f"{self.freq_hz[k]:.4g} Hz")

    def signal_table(self) -> SignalTable:
        """Magnitude, magnitude in dB and phase over frequency.

        Returns
        -------
        SignalTable
        """
        values = np.column_stack([self.magnitude, self.magnitude_db, self.phase_deg])
        return SignalTable("frequency", "Hz", self.freq_hz,
                           ("magnitude", "magnitude_db", "phase_deg"),
                           (self.unit or "1", "dB", "degree"), values,
                           attrs={"name": self.name}, title=f"frequency response {self.name}")

    def plot(self, signals: Iterable[str] | None = None, ax: Any = None) -> Any:
        """The Bode plot: magnitude (log-log) above, phase below.

        Parameters
        ----------
        signals : iterable of str, optional
            Ignored.
        ax : sequence of two matplotlib Axes, optional
            Where to draw (default: a new figure with two rows).

        Returns
        -------
        numpy.ndarray of matplotlib.axes.Axes
        """
        import matplotlib.pyplot as plt

        if ax is None:
            _, ax = plt.subplots(2, 1, figsize=(7.5, 5.5), sharex=True)
        top, bottom = ax
        top.loglog(self.freq_hz, self.magnitude)
        top.set_ylabel(f"|{self.name}| ({self.unit or '1'})")
        top.set_title(self.signal_table().title)
        bottom.semilogx(self.freq_hz, self.phase_deg)
        bottom.set_ylabel("phase (degree)")
        bottom.set_xlabel("frequency (Hz)")
        for axis in (top, bottom):
            axis.grid(True, which="both", alpha=0.3)
        return np.asarray([top, bottom], dtype=object)


def default_frequency_grid(n: int = 31, *, f_min: float = 0.05, f_max: float = 50.0
                           ) -> NDArray[np.float64]:
    """Logarithmic grid in Hz covering the paper's disturbances (0.74–15.5 Hz) with margin.

    Parameters
    ----------
    n : int
        Number of points.
    f_min, f_max : float
        First and last frequency, Hz.

    Examples
    --------
    >>> f = default_frequency_grid()
    >>> len(f), float(f[0]), float(f[-1])
    (31, 0.05, 50.0)
    """
    return np.asarray(np.logspace(np.log10(f_min), np.log10(f_max), n), dtype=float)


def check_frequencies(freq_hz: ArrayLike | Sequence[float] | None, field: str = "freq_hz"
                      ) -> NDArray[np.float64]:
    """Frequencies as a 1-D float array (the default grid for ``None``); each must be > 0.

    Parameters
    ----------
    freq_hz : array_like or None
        Frequencies, Hz; ``None`` gives the default grid.
    field : str
        Name used in error messages.

    Examples
    --------
    >>> check_frequencies([1, 2.5]).tolist()
    [1.0, 2.5]
    """
    if freq_hz is None:
        return default_frequency_grid()
    f = np.atleast_1d(np.asarray(freq_hz, dtype=float))
    if f.ndim != 1 or f.size == 0:
        raise ParameterError(field, freq_hz, "one or more frequencies in Hz")
    bad = f[~(np.isfinite(f) & (f > 0))]
    if bad.size:
        raise ParameterError(field, float(bad[0]), "a finite frequency > 0 Hz")
    return f


def x_terms_of(model: str) -> bool:
    """``True`` for ``"paper"`` (X terms kept), ``False`` for ``"physical"``.

    Parameters
    ----------
    model : {"paper", "physical"}
        The paper's equations as published, or without the X terms.

    Examples
    --------
    >>> x_terms_of("paper"), x_terms_of("physical")
    (True, False)
    """
    if model not in MODELS:
        raise ParameterError("model", model, "'paper' (eqs 1-6 as published) or 'physical' "
                             "(without the X terms)")
    return model == "paper"


def transfer_function_response(tf: control.TransferFunction, freq_hz: ArrayLike, *,
                               name: str | None = None, unit: str = "") -> FrequencyResponse:
    """Evaluate a SISO ``control.TransferFunction`` at j2πf.

    Parameters
    ----------
    tf : control.TransferFunction
        A single-input single-output transfer function.
    freq_hz : array_like
        Frequencies, Hz.
    name : str, optional
        Name of the response (default: the transfer function's).
    unit : str
        Unit of the gain.

    Examples
    --------
    >>> r = transfer_function_response(control.tf([1.0], [1.0, 1.0]), [1 / (2 * np.pi)])
    >>> round(float(r.magnitude_db[0]), 3)
    -3.01
    """
    if tf.ninputs != 1 or tf.noutputs != 1:
        raise ParameterError("tf", tf.name, "a single-input single-output transfer function")
    f = check_frequencies(freq_hz)
    num, den = np.ravel(tf.num[0][0]), np.ravel(tf.den[0][0])
    return FrequencyResponse(name=name or str(tf.name), freq_hz=f,
                             response=polynomial_response(num, den, f), unit=unit)


def state_space_response(sys: control.StateSpace, freq_hz: ArrayLike, *, input: str,
                         output: str, name: str | None = None, unit: str = ""
                         ) -> FrequencyResponse:
    """C (j2πf I − A)⁻¹ B + D of one named input/output pair, by direct linear solves.

    Parameters
    ----------
    sys : control.StateSpace
        A model with named inputs and outputs.
    freq_hz : array_like
        Frequencies, Hz.
    input, output : str
        Names of the input and the output.
    name : str, optional
        Name of the response (default ``<input>_to_<output>``).
    unit : str
        Unit of the gain.

    Examples
    --------
    >>> from webtension.model.presets import osu_section
    >>> from webtension.model.paper_active import active_state_space
    >>> sys = active_state_space(osu_section())
    >>> r = state_space_response(sys, [1.0], input="T3", output="T2")
    >>> r.name
    'T3_to_T2'
    """
    f = check_frequencies(freq_hz)
    try:
        i, o = sys.input_labels.index(input), sys.output_labels.index(output)
    except ValueError:
        raise ParameterError("input/output", (input, output),
                             f"one of inputs {sys.input_labels} and outputs "
                             f"{sys.output_labels}") from None
    A, B, C, D = (np.asarray(m, dtype=float) for m in (sys.A, sys.B, sys.C, sys.D))
    eye = np.eye(A.shape[0])
    values = np.empty(f.size, dtype=complex)
    for n, fk in enumerate(f):
        values[n] = C[o] @ np.linalg.solve(2j * np.pi * fk * eye - A, B[:, i]) + D[o, i]
    return FrequencyResponse(name=name or f"{input}_to_{output}", freq_hz=f, response=values,
                             unit=unit)


def bode_data(system: control.TransferFunction | control.StateSpace, freq_hz: ArrayLike, *,
              input: str | None = None, output: str | None = None) -> FrequencyResponse:
    """Bode data (magnitude, dB, phase) in Hz of a transfer function or of one named pair of a
    state-space model.

    Parameters
    ----------
    system : control.TransferFunction or control.StateSpace
        The model.
    freq_hz : array_like
        Frequencies, Hz.
    input, output : str, optional
        Names of the pair, required for a state-space model.

    Examples
    --------
    >>> from webtension.model.presets import osu_section
    >>> from webtension.model.simplified_passive import g_passive
    >>> df = bode_data(g_passive(osu_section()), [0.1, 1.0, 10.0]).to_pandas()
    >>> df.shape
    (3, 3)
    """
    if isinstance(system, control.StateSpace):
        if input is None or output is None:
            raise ParameterError("input/output", None, "both names for a state-space model")
        return state_space_response(system, freq_hz, input=input, output=output)
    return transfer_function_response(system, freq_hz)


_UNITS = {"U_to_T2": "N/(m/s)", "T0_to_T2": "N/N", "T3_to_T2": "N/N", "F_to_T2": "N/N"}


def active_responses(section: DancerSection, freq_hz: ArrayLike | None = None, *,
                     model: str = "paper") -> dict[str, FrequencyResponse]:
    """U→T2, T0→T2, T3→T2 of the active dancer (eq 9) at frequencies in Hz.

    Closed forms (10)–(13) when the bearing friction is zero, the state space (1)–(6) with γ
    otherwise. ``model="physical"`` drops the X terms.

    Parameters
    ----------
    section : DancerSection
        The dancer section (web, rollers, spans, speed).
    freq_hz : array_like, optional
        Frequencies, Hz (default :func:`default_frequency_grid`).
    model : {"paper", "physical"}
        The paper's equations as published, or without the X terms.

    Examples
    --------
    >>> from webtension.model.presets import osu_section
    >>> r = active_responses(osu_section(bearing_friction=0.001), [1.0])
    >>> r["T0_to_T2"].unit
    'N/N'
    """
    f = check_frequencies(freq_hz)
    x_terms = x_terms_of(model)
    keys = ("U_to_T2", "T0_to_T2", "T3_to_T2")
    if section.gamma > 0.0:
        sys = active_state_space(section, x_terms=x_terms)
        return {k: state_space_response(sys, f, input=k.split("_to_")[0], output="T2", name=k,
                                        unit=_UNITS[k]) for k in keys}
    polys = active_transfer_polynomials(section, x_terms=x_terms)
    return {k: FrequencyResponse(k, f, polynomial_response(*polys[k], f), _UNITS[k])
            for k in keys}


def passive_responses(section: DancerSection, freq_hz: ArrayLike | None = None, *,
                      model: str = "paper") -> dict[str, FrequencyResponse]:
    """T0→T2 and T3→T2 (eq 18) and the force path F→T2 of the passive dancer, in Hz.

    T0→T2 and T3→T2 come from the closed forms when the bearing friction is zero, from the state
    space (1)–(6), (14) with γ otherwise; F→T2 always from the state space.

    Parameters
    ----------
    section : DancerSection
        The dancer section (web, rollers, spans, speed, with its passive dancer).
    freq_hz : array_like, optional
        Frequencies, Hz (default :func:`default_frequency_grid`).
    model : {"paper", "physical"}
        The paper's equations as published, or without the X terms.

    Examples
    --------
    >>> from webtension.model.presets import osu_section
    >>> sorted(passive_responses(osu_section(), [1.0]))
    ['F_to_T2', 'T0_to_T2', 'T3_to_T2']
    """
    f = check_frequencies(freq_hz)
    x_terms = x_terms_of(model)
    sys = passive_state_space(section, x_terms=x_terms)
    out: dict[str, FrequencyResponse] = {}
    if section.gamma > 0.0:
        for k in ("T0_to_T2", "T3_to_T2"):
            out[k] = state_space_response(sys, f, input=k.split("_to_")[0], output="T2",
                                          name=k, unit=_UNITS[k])
    else:
        polys = passive_transfer_polynomials(section, x_terms=x_terms)
        for k in ("T0_to_T2", "T3_to_T2"):
            out[k] = FrequencyResponse(k, f, polynomial_response(*polys[k], f), _UNITS[k])
    out["F_to_T2"] = state_space_response(sys, f, input="F", output="T2", name="F_to_T2",
                                          unit=_UNITS["F_to_T2"])
    return out


def responses_to_pandas(responses: Mapping[str, FrequencyResponse]) -> pd.DataFrame:
    """One table: ``freq_hz`` and ``<name>_magnitude``, ``<name>_phase_deg`` per response.

    Parameters
    ----------
    responses : mapping of str to FrequencyResponse
        Responses on the same frequency grid.

    Examples
    --------
    >>> from webtension.model.presets import osu_section
    >>> df = responses_to_pandas(active_responses(osu_section(), [1.0, 2.0]))
    >>> df.columns[:3].tolist()
    ['freq_hz', 'U_to_T2_magnitude', 'U_to_T2_phase_deg']
    """
    import pandas as pd

    items = list(responses.values())
    if not items:
        return pd.DataFrame({"freq_hz": []})
    data: dict[str, NDArray[np.float64]] = {"freq_hz": items[0].freq_hz}
    for r in items:
        data[f"{r.name}_magnitude"] = r.magnitude
        data[f"{r.name}_phase_deg"] = r.phase_deg
    return pd.DataFrame(data)

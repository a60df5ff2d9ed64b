"""The loop analysis: sensitivity, margins, peak sensitivity, stability (:class:`LoopAnalysis`).

Private; the public names are re-exported by :mod:`webtension.analysis.closed_loop`.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import control
import numpy as np
from numpy.typing import ArrayLike

from webtension.core.contract import check_time_scale
from webtension.core.results import ResultProtocol, SignalTable
from webtension.core.types import ComplexArray, FloatArray
from webtension.errors import ParameterError

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.axes import Axes

from webtension.analysis._common import LTI, as_ss
from webtension.analysis._controllers import controller_tf
from webtension.analysis._modes import (
    loop_frequency_response,
)
from webtension.analysis._plant import ActuatorLag, discretize_plant
from webtension.analysis._settling import loop_settling


def reduction_percent(sensitivity: ArrayLike) -> FloatArray:
    """Disturbance reduction ``100 (1 − |S|)`` %, negative where the loop amplifies.

    Parameters
    ----------
    sensitivity : array_like
        ``|S|`` values.

    >>> reduction_percent([0.25, 1.0, 1.5]).tolist()
    [75.0, 0.0, -50.0]
    """
    return np.asarray(100.0 * (1.0 - np.abs(np.asarray(sensitivity, dtype=float))), dtype=float)


@dataclass(frozen=True, eq=False, repr=False)
class LoopAnalysis(ResultProtocol):
    """The result of :func:`analyze_loop`.

    Follows the result protocol (:class:`webtension.core.results.ResultProtocol`): over
    ``frequency`` (Hz), ``outputs["sensitivity"]``, ``"complementary"``, ``"reduction"`` (%),
    ``"loop_gain_abs"`` and ``"loop_phase"`` (degree); ``to_xarray()``; margins in ``attrs``.

    Attributes
    ----------
    freq_hz : ndarray
        Frequencies of the tables, Hz.
    loop_gain : ndarray of complex
        ``L(exp(jωT_s))``.
    sensitivity : ndarray
        ``|S|`` (0 where ``L`` is infinite: an internal model).
    complementary : ndarray
        ``|T| = |L/(1 + L)|``.
    reduction_percent : ndarray
        ``100 (1 − |S|)``: disturbance reduction at each frequency (negative: amplified).
    gain_margin_db, phase_margin_deg : float
        Margins of ``L`` (``inf`` when the Nyquist curve never crosses that axis). The gain
        margin is the *upper* one (the gain increase that destabilises); a conditionally stable
        loop's lower margin is not reported. Both come from ``control.stability_margins``,
        confirmed against the exact frequency response, else from the dense grid.
    gain_crossover_hz, phase_crossover_hz : float
        Frequencies of the margins (NaN when there is none).
    peak_sensitivity : float
        ``M_s = max |S|`` over a dense grid up to Nyquist.
    peak_sensitivity_hz : float
        Where the peak is.
    stable : bool
        All moved closed-loop poles strictly inside the unit circle and, when the line's time
        scale is known, the loop settles on it (the settling rule, ``docs/closed-loop.md``).
    spectral_radius : float
        Largest magnitude of the closed-loop poles the loop moves (hidden modes excluded).
    sample_period : float
        T_s, s.
    plant : str
        Where the plant came from (free text, for reports).
    grid_hz, grid_sensitivity : ndarray
        The dense grid (Hz) and ``|S|`` on it (for ``M_s`` and the plot).
    hidden_modes : ndarray of complex
        Closed-loop poles at open-loop plant poles the loop cannot, or practically does not,
        move (:func:`hidden_plant_modes`: not controllable from the command, not seen by the
        sensor, or coupled too weakly to matter above 0.05 Hz — a linearised line's roll angles
        and radii, the dancer position integrating a constant command). They do not enter
        ``stable``; one on or outside the unit circle means a slow drift the tension loop does
        not correct (see :meth:`hidden_drift`). Slow poles tolerated by the settling rule
        (they carry under 2 % of a step disturbance) are listed here too.
    time_scale_s : float or None
        The line's time scale the settling rule used, s (None: the unit circle alone).
    stability_note : str
        Why the loop is not stable, in words (empty when it is).
    """

    freq_hz: FloatArray
    loop_gain: ComplexArray
    sensitivity: FloatArray
    complementary: FloatArray
    reduction_percent: FloatArray
    gain_margin_db: float
    phase_margin_deg: float
    gain_crossover_hz: float
    phase_crossover_hz: float
    peak_sensitivity: float
    peak_sensitivity_hz: float
    stable: bool
    spectral_radius: float
    sample_period: float
    plant: str = ""
    grid_hz: FloatArray = field(default_factory=lambda: np.zeros(0), repr=False)
    grid_sensitivity: FloatArray = field(default_factory=lambda: np.zeros(0), repr=False)
    hidden_modes: ComplexArray = field(default_factory=lambda: np.zeros(0, dtype=complex),
                                       repr=False)
    time_scale_s: float | None = None
    stability_note: str = ""

    @property
    def success(self) -> bool:
        """Whether the closed loop is stable."""
        return bool(self.stable)

    @property
    def message(self) -> str:
        """The margins, or why the loop is not stable."""
        if not self.stable:
            return self.stability_note or "closed loop not stable"
        return (f"stable: Ms = {self.peak_sensitivity:.3g}, gain margin "
                f"{self.gain_margin_db:.3g} dB, phase margin {self.phase_margin_deg:.3g} degree")

    def hidden_drift(self) -> bool:
        """True when a hidden mode lies on or outside the unit circle (an uncorrected drift)."""
        return bool(self.hidden_modes.size and np.max(np.abs(self.hidden_modes)) >= 1 - 1e-9)

    def signal_table(self) -> SignalTable:
        """The tables at the requested frequencies as named signals with units.

        Returns
        -------
        SignalTable
        """
        with np.errstate(invalid="ignore"):
            phase = np.degrees(np.angle(self.loop_gain))
        values = np.column_stack([self.sensitivity, self.complementary, self.reduction_percent,
                                  np.abs(self.loop_gain), phase])
        return SignalTable("frequency", "Hz", self.freq_hz,
                           ("sensitivity", "complementary", "reduction", "loop_gain_abs",
                            "loop_phase"), ("1", "1", "%", "1", "degree"), values,
                           attrs=self.summary(), title=self.plant or "sampled tension loop")

    def _summary(self) -> list[tuple[str, Any]]:
        return [("stable", self.stable), ("Ms", self.peak_sensitivity),
                ("gain_margin_db", self.gain_margin_db),
                ("phase_margin_deg", self.phase_margin_deg),
                ("sample_period_s", self.sample_period), ("plant", self.plant or "-")]

    def summary(self) -> dict[str, float | bool | str]:
        """Scalar results (margins, peak sensitivity, stability)."""
        return {
            "gain_margin_db": self.gain_margin_db,
            "phase_margin_deg": self.phase_margin_deg,
            "gain_crossover_hz": self.gain_crossover_hz,
            "phase_crossover_hz": self.phase_crossover_hz,
            "peak_sensitivity": self.peak_sensitivity,
            "peak_sensitivity_hz": self.peak_sensitivity_hz,
            "stable": self.stable,
            "spectral_radius": self.spectral_radius,
            "sample_period": self.sample_period,
            "plant": self.plant,
        }

    def plot(self, ax: Axes | None = None) -> Axes:  # type: ignore[override]
        """Plot ``|S|`` (dB) against frequency (Hz, log axis); returns the axes.

        Parameters
        ----------
        ax : matplotlib Axes, optional
            Where to draw (default: a new figure).

        Returns
        -------
        matplotlib.axes.Axes
        """
        import matplotlib.pyplot as plt

        if ax is None:
            _, ax = plt.subplots(figsize=(7, 4))
        f, s = (self.grid_hz, self.grid_sensitivity) if self.grid_hz.size else (
            self.freq_hz, self.sensitivity)
        fpos = f > 0
        with np.errstate(divide="ignore"):
            ax.semilogx(f[fpos], 20 * np.log10(np.maximum(s[fpos], 1e-6)), label="|S|")
            mask = self.freq_hz > 0
            ax.semilogx(self.freq_hz[mask],
                        20 * np.log10(np.maximum(self.sensitivity[mask], 1e-6)), "o",
                        label="|S| at requested frequencies")
        ax.axhline(0.0, color="0.5", lw=0.8)
        ax.set_xlabel("frequency (Hz)")
        ax.set_ylabel("sensitivity |S| (dB)")
        gm = "inf" if math.isinf(self.gain_margin_db) else f"{self.gain_margin_db:.1f} dB"
        pm = "inf" if math.isinf(self.phase_margin_deg) else f"{self.phase_margin_deg:.1f}°"
        ax.set_title(f"GM {gm}, PM {pm}, Ms {self.peak_sensitivity:.2f}, "
                     f"{'stable' if self.stable else 'UNSTABLE'}")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend()
        return ax


def analyze_loop(controller: Any, plant: LTI, *, freq_hz: Sequence[float] | ArrayLike | None = None,
                 actuator: ActuatorLag | None = None, delay_samples: int = 0,
                 n_grid: int = 2000, plant_label: str = "",
                 line_speed: float | None = None,
                 time_scale_s: float | None = None) -> LoopAnalysis:
    """Analyse the sampled loop of ``controller`` around ``plant``.

    Parameters
    ----------
    controller : object
        Anything :func:`controller_tf` accepts (its sample period sets T_s).
    plant : control.TransferFunction or control.StateSpace
        Continuous SISO plant from the controller's command to the measured tension.
    freq_hz : sequence of float, optional
        Frequencies (Hz, ``0 <= f < Nyquist``) of the returned tables; default a log grid from
        0.05 Hz to 0.45/T_s.
    actuator : ActuatorLag, optional
        Actuator lag in front of the plant.
    delay_samples : int
        Pure delay in samples.
    n_grid : int
        Size of the dense log grid for ``M_s`` and the plot.
    plant_label : str
        Stored in the result (e.g. ``"paper U_to_T2, osu preset"``).
    line_speed : float, optional
        Web speed, m/s, for speed-dependent controllers (see :func:`controller_tf`).
    time_scale_s : float, optional
        The line's transport time through its longest span, s
        (:func:`webtension.sim.linearization.line_time_scale`, ``LinePlant.time_scale_s``): the
        loop must settle within 100 of them (the settling rule). None: the unit circle alone.

    Returns
    -------
    LoopAnalysis

    Raises
    ------
    ParameterError
        For a controller :func:`controller_tf` does not accept, a plant that is not SISO or
        not continuous, or a negative delay.

    See Also
    --------
    webtension.design.tuning.tune_pi : gains that meet a stated margin.
    webtension.sim.lti.simulate_loop : the same loop in the time domain.
    webtension.sim.linearization.line_plant : the plant of a simulator line.

    References
    ----------
    .. [1] Dwivedula, Zhu & Pagilla, "Characteristics of active and passive dancers: A
       comparative study", Control Eng. Practice 14 (2006) 409-423, Fig. 6 (the loop) and
       Fig. 15 (the reduction ``100 (1 − |S|)``).
    """
    ctf = controller_tf(controller, line_speed=line_speed)
    ts = float(ctf.dt)
    nyq = 0.5 / ts
    if freq_hz is None:
        freqs = np.geomspace(0.05, 0.9 * nyq, 200)
    else:
        freqs = np.atleast_1d(np.asarray(freq_hz, dtype=float))
        if freqs.ndim != 1 or freqs.size == 0 or not np.all(np.isfinite(freqs)):
            raise ParameterError("freq_hz", freq_hz, "a non-empty list of finite frequencies")
        if np.any(freqs < 0) or np.any(freqs >= nyq):
            raise ParameterError("freq_hz", freq_hz.tolist() if isinstance(freq_hz, np.ndarray)
                                 else freq_hz, f"within [0, {nyq:g}) Hz (Nyquist of T_s = "
                                 f"{ts:g} s)")
    if n_grid < 10:
        raise ParameterError("n_grid", n_grid, "an integer >= 10")
    plant_d = discretize_plant(plant, ts, actuator=actuator, delay_samples=delay_samples)
    time_scale_s = check_time_scale(time_scale_s)
    verdict, hidden = loop_settling(ctf, plant_d, time_scale_s=time_scale_s)
    stable, radius = verdict.stable, verdict.radius

    lg = _loop_response(ctf, plant_d, freqs)
    s_abs, t_abs = _sensitivities(lg)
    grid, lg_grid, s_grid = grid_sensitivity(ctf, plant_d, n_grid=int(n_grid))
    i_peak = int(np.argmax(s_grid))
    gm_db, pm_deg, wpc_hz, wgc_hz = _margins(ctf, plant_d, grid, lg_grid)
    return LoopAnalysis(
        freq_hz=freqs, loop_gain=lg, sensitivity=s_abs, complementary=t_abs,
        reduction_percent=reduction_percent(s_abs), gain_margin_db=gm_db,
        phase_margin_deg=pm_deg, gain_crossover_hz=wgc_hz, phase_crossover_hz=wpc_hz,
        peak_sensitivity=float(s_grid[i_peak]), peak_sensitivity_hz=float(grid[i_peak]),
        stable=stable, spectral_radius=radius, sample_period=ts, plant=plant_label,
        hidden_modes=hidden, time_scale_s=time_scale_s, stability_note=verdict.reason,
        grid_hz=grid, grid_sensitivity=s_grid)


def loop_stability(ctf: control.TransferFunction, plant_d: control.StateSpace, *,
                   time_scale_s: float | None = None, plant_hidden: ArrayLike | None = None
                   ) -> tuple[bool, float, ComplexArray]:
    """Closed-loop stability as :func:`analyze_loop` decides it.

    The plant's uncontrollable/unobservable modes and its slow drift modes are set aside (see
    :func:`webtension.analysis.closed_loop.split_hidden_modes`); the rest must lie strictly
    inside the unit circle and, given the line's time scale, settle within the horizon of the
    settling rule (:func:`webtension.analysis.closed_loop.settling`, ``docs/closed-loop.md``).

    Parameters
    ----------
    ctf : control.TransferFunction
        Discrete controller.
    plant_d : control.StateSpace
        Discrete plant (same ``dt``).
    time_scale_s : float, optional
        The line's transport time through its longest span, s; None: the unit circle only.
    plant_hidden : array_like of complex, optional
        The plant's hidden modes (``hidden_plant_modes(plant_d)``) when already computed.

    Returns
    -------
    stable : bool
        Every moved pole has ``|z| < 1 − 1e-9`` and the loop settles.
    radius : float
        Spectral radius of the moved poles.
    hidden : ndarray
        The poles set aside (hidden, drift, and slow poles tolerated by the settling rule).
    """
    verdict, hidden = loop_settling(ctf, plant_d, time_scale_s=time_scale_s,
                                    plant_hidden=plant_hidden)
    return verdict.stable, verdict.radius, hidden


def grid_sensitivity(ctf: control.TransferFunction, plant_d: control.StateSpace, *,
                     n_grid: int = 2000, plant_response: dict[bytes, ComplexArray] | None = None
                     ) -> tuple[FloatArray, ComplexArray, FloatArray]:
    """The loop gain and ``|S|`` on :func:`frequency_grid`'s dense grid.

    Parameters
    ----------
    ctf : control.TransferFunction
        Discrete controller.
    plant_d : control.StateSpace
        Discrete plant (same ``dt``).
    n_grid : int
        Points of the base log grid.
    plant_response : dict, optional
        A cache of the plant's response per grid (keyed by the grid's bytes): a search that
        only changes the controller's gains evaluates the plant once.

    Returns
    -------
    grid : ndarray
        Frequencies, Hz.
    loop_gain : ndarray
        ``L`` on the grid.
    sensitivity : ndarray
        ``|S|`` on the grid.
    """
    grid = frequency_grid(ctf, plant_d, n_grid=n_grid)
    if plant_response is None:
        lg_grid = _loop_response(ctf, plant_d, grid)
    else:
        key = grid.tobytes()
        if key not in plant_response:
            plant_response[key] = loop_frequency_response(plant_d, grid)
        lg_grid = _controller_times_plant(loop_frequency_response(ctf, grid),
                                          plant_response[key])
    s_grid, _ = _sensitivities(lg_grid)
    return grid, lg_grid, s_grid


def frequency_grid(controller: LTI, plant_d: control.StateSpace, *,
                   n_grid: int = 2000) -> FloatArray:
    """A log grid up to Nyquist, refined around the lightly damped poles of the loop.

    Span resonances of an undamped line (bearing friction 0) have damping ratios of 1e-4: a plain
    log grid misses their peaks, so ±20 half-bandwidths around each pole with ``|p| > 0.5`` are
    added on a fine linear grid.

    Parameters
    ----------
    controller : control.TransferFunction or control.StateSpace
        Discrete controller.
    plant_d : control.StateSpace
        Discrete plant (same ``dt``).
    n_grid : int
        Points of the base log grid.

    Returns
    -------
    ndarray
        Sorted frequencies, Hz, in ``(0, Nyquist)``.
    """
    ts = float(plant_d.dt)
    nyq = 0.5 / ts
    parts = [np.geomspace(min(1e-3, 0.01 * nyq), nyq * (1 - 1e-6), n_grid)]
    poles = np.concatenate([np.asarray(as_ss(controller, "controller").poles(), dtype=complex),
                            np.asarray(plant_d.poles(), dtype=complex)])
    for p in poles:
        r = abs(p)
        if not 0.5 < r < 1.0 + 1e-12:
            continue
        f0 = abs(np.angle(p)) / (2 * math.pi * ts)
        half = max((1.0 - min(r, 1.0)) / (2 * math.pi * ts), 1e-9 * nyq)
        if f0 <= 0.0:
            continue
        pts = f0 + half * np.linspace(-20.0, 20.0, 81)
        parts.append(pts[(pts > 0) & (pts < nyq)])
    grid = np.unique(np.concatenate(parts))
    return np.asarray(grid, dtype=float)


def _loop_response(ctf: control.TransferFunction, plant_d: control.StateSpace,
                   freqs: FloatArray) -> ComplexArray:
    return _controller_times_plant(loop_frequency_response(ctf, freqs),
                                   loop_frequency_response(plant_d, freqs))


def _controller_times_plant(c: ComplexArray, p: ComplexArray) -> ComplexArray:
    with np.errstate(invalid="ignore"):
        out = c * p
    # inf * 0 (internal model at a plant zero) -> leave as nan; inf * finite -> inf.
    return np.asarray(out, dtype=complex)


def _sensitivities(lg: ComplexArray) -> tuple[FloatArray, FloatArray]:
    inf = ~np.isfinite(lg)
    safe = np.where(inf, 0.0, lg)
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.abs(1.0 / (1.0 + safe))
        t = np.abs(safe / (1.0 + safe))
    s = np.where(inf, 0.0, s)
    t = np.where(inf, 1.0, t)
    return np.asarray(s, dtype=float), np.asarray(t, dtype=float)


def _margins(ctf: control.TransferFunction, plant_d: control.StateSpace, grid: FloatArray,
             lg_grid: ComplexArray) -> tuple[float, float, float, float]:
    """Gain/phase margins via ``control.stability_margins`` of ``L``, checked.

    python-control's root finding (and its 'frd' fallback) can report crossovers that are not
    there for stiff, high-order loops (a linearised line has two dozen states spanning seven
    decades); each reported crossover is therefore re-evaluated with the exact frequency
    response, and if ``|L| != 1`` at the gain crossover or ``L`` is not on the negative real
    axis at the phase crossover, the margins are taken from the dense grid instead.
    """
    ts = float(ctf.dt)
    try:
        loop = control.series(as_ss(ctf, "controller"), plant_d)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            gm, pm, _sm, wpc, wgc, _wms = control.stability_margins(loop)
        ok = all(np.isfinite(x) or np.isinf(x) for x in (gm, pm))
    except (ValueError, np.linalg.LinAlgError, ZeroDivisionError):
        ok = False
    if ok:
        gm_db = 20.0 * math.log10(gm) if gm > 0 and math.isfinite(gm) else math.inf
        pm_deg = float(pm) if math.isfinite(pm) else math.inf
        wpc_hz = float(wpc) / (2 * math.pi) if math.isfinite(wpc) else math.nan
        wgc_hz = float(wgc) / (2 * math.pi) if math.isfinite(wgc) else math.nan
        if math.isfinite(wpc_hz) and wpc_hz > 0.5 / ts:
            wpc_hz = math.nan
        ok = _confirmed(ctf, plant_d, wgc_hz, wpc_hz)
        if ok:
            if gm_db < 0:
                # A lower gain margin (conditionally stable loop): report the upper one.
                gm_db, _, wpc_hz, _ = _grid_margins(grid, lg_grid)
            return gm_db, pm_deg, wpc_hz, wgc_hz
    return _grid_margins(grid, lg_grid)


def _confirmed(ctf: control.TransferFunction, plant_d: control.StateSpace, wgc_hz: float,
               wpc_hz: float) -> bool:
    for f, kind in ((wgc_hz, "gain"), (wpc_hz, "phase")):
        if not (math.isfinite(f) and f > 0):
            continue
        resp = loop_frequency_response(ctf, [f]) * loop_frequency_response(plant_d, [f])
        val = complex(resp[0])
        if not np.isfinite(val):
            return False
        if kind == "gain" and abs(abs(val) - 1.0) > 0.02:
            return False
        if kind == "phase" and not (val.real < 0 and abs(val.imag) <= 0.02 * abs(val)):
            return False
    return True


def _grid_margins(grid: FloatArray, lg: ComplexArray) -> tuple[float, float, float, float]:
    """Margins from a dense grid, crossings located by linear interpolation."""
    fin = np.isfinite(lg)
    f, g = grid[fin], lg[fin]
    mag = np.abs(g)
    gm_db, wpc = math.inf, math.nan
    im, re = g.imag, g.real
    cross = np.nonzero((im[:-1] * im[1:] <= 0) & (re[:-1] + re[1:] < 0))[0]
    for i in cross:
        t = im[i] / (im[i] - im[i + 1]) if im[i] != im[i + 1] else 0.5
        x = re[i] + t * (re[i + 1] - re[i])
        if -1.0 < x < 0:  # upper gain margin only (|L| < 1 at the crossing)
            val = -20.0 * math.log10(-x)
            if val < gm_db:
                gm_db, wpc = val, float(f[i] + t * (f[i + 1] - f[i]))
    pm, wgc = math.inf, math.nan
    up = np.nonzero((mag[:-1] - 1.0) * (mag[1:] - 1.0) <= 0)[0]
    for i in up:
        t = (1.0 - mag[i]) / (mag[i + 1] - mag[i]) if mag[i + 1] != mag[i] else 0.5
        point = g[i] + t * (g[i + 1] - g[i])
        val = math.degrees(math.pi - abs(float(np.angle(point))))
        if val < pm:
            pm, wgc = val, float(f[i] + t * (f[i + 1] - f[i]))
    return gm_db, pm, wpc, wgc

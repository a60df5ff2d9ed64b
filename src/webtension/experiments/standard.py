"""One standard for every verdict: retune per configuration to Ms ≤ 1.6, estimate what a plant
would know, judge the nonlinear run with the one working-loop definition.

Every conclusion of the reproduction that compares controllers or hardware uses this module:

- :class:`LinearDesign` linearizes a line (or takes any continuous SISO plant), discretizes it
  once (ZOH, 1 ms) and evaluates candidate controllers fast: the plant's frequency response is
  computed once by modal decomposition, a candidate's loop response is a product of arrays,
  and its stability is checked by the closed-loop eigenvalues with the modes feedback cannot
  move set aside (:mod:`webtension.analysis.closed_loop`'s hidden/drift-mode rules);
- :meth:`LinearDesign.tune_pi` / :meth:`~LinearDesign.tune_imc` / :meth:`~LinearDesign.tune_stc`
  retune the paper's PI (eq. 24), IMC (eqs. 26-27) and STC (eqs. 28-32) to :data:`MS_MAX`;
- :func:`estimate_frequency` is what the IMC gets for its internal model: the fundamental read
  by the project's FFT from the first seconds of the measured tension, never the exact value;
- :func:`run_designed` runs a design in the nonlinear line and, when it is not a working loop,
  halves its gains (at most twice), as a commissioning engineer would.

Examples
--------
>>> import control
>>> design = LinearDesign(control.tf([50.0], [0.05, 1.0]))
>>> pi = design.tune_pi()
>>> pi.feasible and pi.peak_sensitivity <= MS_MAX + 1e-9
True
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

import control
import numpy as np

from webtension.analysis.closed_loop import (
    ActuatorLag,
    discretize_plant,
    frequency_grid,
    hidden_plant_modes,
    imc_matrices,
    line_plant,
    matrix_settling,
    pi_matrices,
    pi_transfer_function,
)
from webtension.analysis.spectrum import analyze
from webtension.control.imc import PaperIMC
from webtension.control.pi import PaperPI
from webtension.control.registry import make_controller
from webtension.design.tuning import geometric_bisection
from webtension.experiments import simtools

__all__ = [
    "MS_MAX",
    "SAMPLE_PERIOD",
    "Design",
    "LinearDesign",
    "build",
    "estimate_frequency",
    "run_designed",
]

#: The robustness bound every linear controller is retuned to: peak sensitivity.
MS_MAX = 1.6
#: Sample period of every outer loop, s.
SAMPLE_PERIOD = 1e-3
#: Ki/Kp ratios (1/s) the PI design chooses from (it keeps the largest feasible Ki).
PI_RATIOS: tuple[float, ...] = (0.3, 1.0, 3.0, 10.0, 30.0)
#: Kp of the IMC as fractions of the Ms-bounded P gain (it keeps the largest feasible |K_imc|).
IMC_KP_FRACTIONS: tuple[float, ...] = (0.25, 0.5)
#: Gain scales a failed nonlinear run is retried with.
RETRY_SCALES: tuple[float, ...] = (1.0, 0.5, 0.25)


@dataclass(frozen=True)
class Design:
    """A controller designed for one configuration.

    Parameters
    ----------
    kind : str
        ``"pi"``, ``"imc"`` or ``"stc"``.
    kp, ki, kimc : float
        Gains of eqs. (24) and (26) (0 when unused).
    frequency_hz : float
        IMC internal-model frequency (the estimate), Hz; STC: its A_m pole frequency, Hz.
    peak_sensitivity : float
        Ms of the linear loop (NaN for the STC, which is not linear).
    crossover_hz : float
        Gain-crossover frequency of the linear loop, Hz.
    feasible : bool
        Whether a design meeting the bound exists.
    reason : str
        Why not, when it does not.
    scale : float
        Gain scale applied after a failed nonlinear run (1: as designed).
    b0 : float
        STC: initial estimate of the process gain b0 (3 × a first-order fit of the plant at the
        crossover, so its first steps are small).
    """

    kind: str
    kp: float = 0.0
    ki: float = 0.0
    kimc: float = 0.0
    frequency_hz: float = math.nan
    peak_sensitivity: float = math.nan
    crossover_hz: float = math.nan
    feasible: bool = True
    reason: str = ""
    scale: float = 1.0
    b0: float = math.nan

    def describe(self) -> str:
        """The design in words (for tables)."""
        if not self.feasible:
            return f"{self.kind.upper()}: no design meets Ms <= {MS_MAX:g} ({self.reason})"
        scaled = "" if self.scale == 1.0 else f", gains × {self.scale:g} after a failed run"
        if self.kind == "pi":
            why = f"; {self.reason}" if self.reason else ""
            return (f"PI: Kp = {self.kp * self.scale:.3g}, Ki = {self.ki * self.scale:.3g} "
                    f"(Ms {self.peak_sensitivity:.2f}{scaled}{why})")
        if self.kind == "imc":
            return (f"IMC at {self.frequency_hz:.3f} Hz (estimated): Kp = "
                    f"{self.kp * self.scale:.3g}, K_imc = {self.kimc * self.scale:.3g} "
                    f"(Ms {self.peak_sensitivity:.2f}{scaled})")
        return (f"STC: A_m pole at {self.frequency_hz * self.scale:.3g} Hz, b0 = {self.b0:.3g} "
                f"(first-order process, λ = 0.995){scaled}")


class LinearDesign:
    """A continuous SISO plant, discretized once, and fast Ms-bounded designs on it.

    Parameters
    ----------
    plant : control.StateSpace or control.TransferFunction
        Continuous plant from the controller's command to the measured tension.
    sample_period : float
        T_s, s.
    actuator : ActuatorLag, optional
        Actuator lag in front of the plant (when the plant does not contain it).
    n_grid : int
        Base points of the frequency grid (refined near lightly damped poles).
    time_scale_s : float, optional
        The line's transport time through its longest span, s: designs must settle within
        100 of them (the settling rule, ``docs/closed-loop.md``).
    exhaustive : bool
        Check the stability at every step of the final bisection, as before the study
        engine's speed-up (the default checks it once, at the bisection's end, and falls back
        to this when that fails: the same gain wherever stability does not come back inside
        the last scan interval). For checking and the benchmark.
    """

    def __init__(self, plant: Any, *, sample_period: float = SAMPLE_PERIOD,
                 actuator: ActuatorLag | None = None, n_grid: int = 300,
                 time_scale_s: float | None = None, exhaustive: bool = False) -> None:
        self.ts = float(sample_period)
        self.time_scale_s = time_scale_s
        self.exhaustive = exhaustive
        self.plant_d = discretize_plant(plant, self.ts, actuator=actuator)
        self.grid = frequency_grid(pi_transfer_function(1.0, 1.0, self.ts), self.plant_d,
                                   n_grid=n_grid)
        self.z = np.exp(2j * np.pi * self.grid * self.ts)
        self.response = _modal_response(self.plant_d, self.z)
        self.open_poles = hidden_plant_modes(self.plant_d)
        # What every stability check of a search shares: the plant's matrices and its poles.
        self._plant_m = tuple(np.asarray(m, dtype=float) for m in (
            self.plant_d.A, self.plant_d.B, self.plant_d.C, self.plant_d.D))
        a = self._plant_m[0]
        self._plant_poles = np.linalg.eigvals(a) if a.size else np.zeros(0, dtype=complex)

    @classmethod
    def of_line(cls, line: Any, **kwargs: Any) -> LinearDesign:
        """The design problem of a simulator line's ``[control]`` loop (other dancers locked).

        Parameters
        ----------
        line : webtension.sim.Line
            The line at its operating point.
        **kwargs : Any
            Passed to :class:`LinearDesign`.

        Returns
        -------
        LinearDesign
        """
        plant = line_plant(line)
        kwargs.setdefault("time_scale_s", plant.time_scale_s)
        return cls(plant.system, sample_period=float(line.control.sample_period), **kwargs)

    # -- evaluation ---------------------------------------------------------------------------

    def _stable(self, ctrl: tuple[np.ndarray, ...]) -> bool:
        """:func:`loop_stability`'s verdict for a controller's ``(A, B, C, D)``."""
        verdict, _ = matrix_settling(self.plant_d, ctrl, time_scale_s=self.time_scale_s,
                                     plant_hidden=self.open_poles, plant=self._plant_m,
                                     open_poles=self._plant_poles)
        return bool(verdict.stable)

    def _ms(self, c: np.ndarray) -> float:
        with np.errstate(all="ignore"):
            s = np.abs(1.0 / (1.0 + c * self.response))
        s = s[np.isfinite(s)]
        return float(np.max(s)) if s.size else math.inf

    def _largest(self, response: Callable[[float], np.ndarray],
                 ctrl: Callable[[float], tuple[np.ndarray, ...]],
                 bounds: tuple[float, float] = (1e-8, 10.0)) -> float:
        """Largest scale g meeting the bound: a log scan on Ms alone (cheap), the stability of
        the largest Ms-feasible candidates checked by eigenvalues (walking down the scan while
        unstable), then a bisection on both towards the next scan point.

        The bisection runs on Ms alone first and checks the stability once, at its end: where
        the loop is stable there, and so (stability not coming back inside the interval) at
        every lower step, it took the same steps as a bisection checking both at each step,
        and returns the same gain. Otherwise that bisection is run."""
        scan = np.geomspace(bounds[0], bounds[1], 28)
        ok_ms = [self._ms(response(float(g))) <= MS_MAX for g in scan]
        candidates = [i for i, ok in enumerate(ok_ms) if ok]
        # The largest scan point that also is stable (a PI on an integrating plant is not
        # feasible at small gains: the Ms-feasible set need not start at 0).
        i = next((i for i in reversed(candidates) if self._stable(ctrl(float(scan[i])))), -1)
        if i < 0:
            return math.nan
        if i + 1 == len(scan):
            return float(scan[i])
        if not self.exhaustive:
            lo = geometric_bisection(float(scan[i]), float(scan[i + 1]),
                                     lambda g: self._ms(response(g)) <= MS_MAX, steps=7)
            if lo == float(scan[i]) or self._stable(ctrl(lo)):
                return lo
        return geometric_bisection(float(scan[i]), float(scan[i + 1]),
                                   lambda g: self._ms(response(g)) <= MS_MAX
                                   and self._stable(ctrl(g)), steps=7)

    def _largest_pi(self, kp_per_g: float, ki_per_g: float) -> float:
        """Largest g of the PI family Kp = kp_per_g·g, Ki = ki_per_g·g meeting the bound."""
        def response(g: float) -> np.ndarray:
            return self._pi_response(kp_per_g * g, ki_per_g * g)

        def ctrl(g: float) -> tuple[np.ndarray, ...]:
            # ki_per_g == 0: a P controller, no (cancelled) integrator pole at z = 1.
            return pi_matrices(kp_per_g * g, ki_per_g * g, self.ts)

        return self._largest(response, ctrl)

    def _largest_imc(self, kp: float, kimc_per_g: float, frequency_hz: float) -> float:
        """Largest g of the IMC family K_imc = kimc_per_g·g (Kp fixed) meeting the bound."""
        def response(g: float) -> np.ndarray:
            return self._imc_response(kp, kimc_per_g * g, frequency_hz)

        def ctrl(g: float) -> tuple[np.ndarray, ...]:
            return imc_matrices(kp, kimc_per_g * g, frequency_hz, self.ts)

        return self._largest(response, ctrl)

    def _pi_response(self, kp: float, ki: float) -> np.ndarray:
        with np.errstate(all="ignore"):
            return np.asarray(kp + ki * self.ts * self.z / (self.z - 1.0), dtype=complex)

    def _imc_response(self, kp: float, kimc: float, f: float) -> np.ndarray:
        wt = 2.0 * math.pi * f * self.ts
        zi = 1.0 / self.z
        with np.errstate(all="ignore"):
            return kp + kimc * math.sin(wt) * zi / (1.0 - 2.0 * math.cos(wt) * zi + zi * zi)

    def _crossover_hz(self, c: np.ndarray) -> float:
        with np.errstate(all="ignore"):
            gain = np.abs(c * self.response)
        above = np.flatnonzero(gain >= 1.0)
        return float(self.grid[above[-1]]) if above.size else math.nan

    def peak_sensitivity(self, design: Design) -> float:
        """Ms of a PI or IMC design on this plant.

        Parameters
        ----------
        design : Design
            A PI or IMC design.

        Returns
        -------
        float
        """
        return self._ms(self._controller_response(design))

    def _controller_response(self, d: Design) -> np.ndarray:
        if d.kind == "imc":
            return self._imc_response(d.kp * d.scale, d.kimc * d.scale, d.frequency_hz)
        return self._pi_response(d.kp * d.scale, d.ki * d.scale)

    def reduction_percent(self, design: Design, freq_hz: float) -> float:
        """100 (1 − |S|) of a PI or IMC design at ``freq_hz`` on this (linear) plant.

        Parameters
        ----------
        design : Design
            A PI or IMC design.
        freq_hz : float
            Frequency, Hz.

        Returns
        -------
        float
        """
        z = np.exp(2j * np.pi * np.array([freq_hz]) * self.ts)
        p = _modal_response(self.plant_d, z)
        saved, self.z = self.z, z
        try:
            c = self._controller_response(design)
        finally:
            self.z = saved
        return float(100.0 * (1.0 - abs(1.0 / (1.0 + c[0] * p[0]))))

    # -- designs ------------------------------------------------------------------------------

    def _sign(self) -> float:
        """The sign of the feedback that works (cached with the largest P gain)."""
        if not hasattr(self, "_p_gain"):
            self._p_gain = (math.nan, math.nan)
            for sign in (1.0, -1.0):
                g = self._largest_pi(sign, 0.0)
                if math.isfinite(g):
                    self._p_gain = (sign, g)
                    break
        return self._p_gain[0]

    def tune_pi(self) -> Design:
        """The PI with the largest Ki over :data:`PI_RATIOS` meeting Ms ≤ :data:`MS_MAX`.

        Returns
        -------
        Design
        """
        sign = self._sign()
        if not math.isfinite(sign):
            return Design("pi", feasible=False, reason="no proportional gain of either sign "
                          "gives a stable loop within the bound")
        best: Design | None = None
        worse = 0
        for ratio in PI_RATIOS:
            if worse >= 2:
                break  # Ki fell twice in a row along the ratio grid: the optimum is behind
            g = self._largest_pi(sign, sign * ratio)
            if not math.isfinite(g):
                continue
            c = self._pi_response(sign * g, sign * ratio * g)
            crossover = self._crossover_hz(c)
            if not crossover > 10.0 * self.grid[0]:
                continue  # its |S| peak would lie below the grid: not a verified design
            if best is not None and abs(ratio * g) <= abs(best.ki):
                worse += 1
                continue
            worse = 0
            if best is None or abs(ratio * g) > abs(best.ki):
                best = Design("pi", kp=sign * g, ki=sign * ratio * g,
                              peak_sensitivity=self._ms(c), crossover_hz=self._crossover_hz(c))
        if best is None:
            # No integral action is possible (a zero at or near s = 0): the PI of eq. (24) with
            # Ki = 0, i.e. a P controller, is the design that is left.
            g = self._p_gain[1]
            if not math.isfinite(g):
                return Design("pi", feasible=False, reason="no PI of the ratio grid nor a P "
                              "gain is stable within the bound")
            c = self._pi_response(sign * g, 0.0)
            return Design("pi", kp=sign * g, ki=0.0, peak_sensitivity=self._ms(c),
                          crossover_hz=self._crossover_hz(c),
                          reason="no integral action within the bound: Ki = 0")
        return best

    def tune_imc(self, frequency_hz: float) -> Design:
        """The IMC at ``frequency_hz`` with the largest |K_imc| meeting Ms ≤ :data:`MS_MAX`.

        Parameters
        ----------
        frequency_hz : float
            Internal-model frequency (an estimate), Hz.

        Returns
        -------
        Design
        """
        sign = self._sign()
        if not math.isfinite(sign) or not 0.0 < frequency_hz < 0.5 / self.ts:
            return Design("imc", frequency_hz=frequency_hz, feasible=False,
                          reason="no stable proportional part" if not math.isfinite(sign)
                          else "internal-model frequency outside (0, Nyquist)")
        p_max = self._p_gain[1]
        # The sensitivity peaks beside the notch the internal model digs: a dense grid there.
        extra = frequency_hz * np.geomspace(0.5, 2.0, 401)
        extra = extra[extra < 0.5 / self.ts]
        saved = (self.grid, self.z, self.response)
        z_extra = np.exp(2j * np.pi * extra * self.ts)
        self.grid = np.concatenate([self.grid, extra])
        self.z = np.concatenate([self.z, z_extra])
        self.response = np.concatenate([self.response, _modal_response(self.plant_d, z_extra)])
        try:
            best = self._best_imc(sign, p_max, frequency_hz)
        finally:
            self.grid, self.z, self.response = saved
        if best is None:
            return Design("imc", frequency_hz=frequency_hz, feasible=False,
                          reason=f"no internal-model gain at {frequency_hz:.3g} Hz is stable "
                                 "within the bound")
        return best

    def _best_imc(self, sign: float, p_max: float, frequency_hz: float) -> Design | None:
        best: Design | None = None
        for fraction in IMC_KP_FRACTIONS:
            kp = sign * fraction * p_max
            for k_sign in (1.0, -1.0):
                g = self._largest_imc(kp, k_sign, frequency_hz)
                if math.isfinite(g) and (best is None or g > abs(best.kimc)):
                    c = self._imc_response(kp, k_sign * g, frequency_hz)
                    best = Design("imc", kp=kp, kimc=k_sign * g, frequency_hz=frequency_hz,
                                  peak_sensitivity=self._ms(c),
                                  crossover_hz=self._crossover_hz(c))
        return best

    def tune_stc(self, pi: Design | None = None) -> Design:
        """The STC with its desired pole at the Ms-bounded PI's gain crossover.

        Parameters
        ----------
        pi : Design, optional
            The PI design of the same configuration (tuned when omitted).

        Returns
        -------
        Design
        """
        pi = pi if pi is not None else self.tune_pi()
        if not pi.feasible or not math.isfinite(pi.crossover_hz):
            return Design("stc", feasible=False, reason="no Ms-bounded PI to take the "
                          "closed-loop bandwidth from")
        fc = float(pi.crossover_hz)
        a1 = -math.exp(-2.0 * math.pi * fc * self.ts)
        zc = np.exp(2j * math.pi * fc * self.ts)
        gain = abs(_modal_response(self.plant_d, np.array([zc]))[0]) * abs(zc + a1)
        return Design("stc", frequency_hz=fc, crossover_hz=fc, b0=3.0 * float(gain)
                      * (1.0 if pi.kp >= 0 else -1.0))


def _modal_response(plant_d: control.StateSpace, z: np.ndarray) -> np.ndarray:
    """``C (zI − A)⁻¹ B + D`` at every ``z`` by modal decomposition (falls back to solves)."""
    a = np.asarray(plant_d.A, dtype=float)
    b = np.asarray(plant_d.B, dtype=float)[:, 0]
    c = np.asarray(plant_d.C, dtype=float)[0]
    d = float(np.asarray(plant_d.D, dtype=float)[0, 0])
    if a.size == 0:
        return np.full(z.shape, d, dtype=complex)
    lam, vec = np.linalg.eig(a)
    if np.linalg.cond(vec) < 1e10:
        residues = (c @ vec) * np.linalg.solve(vec, b)
        with np.errstate(all="ignore"):
            return d + (residues[None, :] / (z[:, None] - lam[None, :])).sum(axis=1)
    # Ill-conditioned eigenvectors (repeated modes): complex Schur form A = Q T Q^H and one
    # back-substitution vectorized over every z.
    from scipy.linalg import schur

    t, q = schur(a.astype(complex), output="complex")
    bq = q.conj().T @ b
    cq = c @ q
    n = a.shape[0]
    x = np.zeros((n, z.size), dtype=complex)
    with np.errstate(all="ignore"):
        for i in range(n - 1, -1, -1):
            acc = bq[i] + (t[i, i + 1:] @ x[i + 1:]) if i + 1 < n else bq[i]
            x[i] = acc / (z - t[i, i])
    return d + cq @ x


def estimate_frequency(values: np.ndarray, fs: float, *, seconds: float, start_s: float = 0.0,
                       time0: float = 0.0, fmin: float = 0.3) -> float:
    """The disturbance fundamental a plant would know: read from the first seconds of the log.

    Parameters
    ----------
    values : ndarray
        Measured tension samples.
    fs : float
        Sample rate, Hz.
    seconds : float
        Length of the window read, s.
    start_s : float
        Start of the window, s (in the log's own time).
    time0 : float
        Time of the first sample, s.
    fmin : float
        Lowest frequency searched, Hz.

    Returns
    -------
    float
        The fundamental found by :func:`webtension.analysis.spectrum.analyze`, Hz.
    """
    i0 = max(int(round((start_s - time0) * fs)), 0)
    part = np.asarray(values[i0:i0 + int(round(seconds * fs))], dtype=float)
    return float(analyze(part - part.mean(), fs, n_harmonics=1, fmin=fmin).fundamental_hz)


def build(design: Design) -> Any:
    """The webtension.control controller of a design (gains × ``design.scale``).

    Parameters
    ----------
    design : Design
        A feasible design.

    Returns
    -------
    object
    """
    g = design.scale
    if design.kind == "pi":
        return PaperPI(kp=design.kp * g, ki=design.ki * g, sample_period=SAMPLE_PERIOD)
    if design.kind == "imc":
        return PaperIMC(kp=design.kp * g, kimc=design.kimc * g, frequency=design.frequency_hz,
                        sample_period=SAMPLE_PERIOD)
    pole = math.exp(-2.0 * math.pi * design.frequency_hz * g * SAMPLE_PERIOD)
    return make_controller("stc", am=[1.0, -pole], bm=[1.0 - pole], sample_period=SAMPLE_PERIOD,
                           na=1, nb=0, delay=1, b0=design.b0, forgetting=0.995,
                           estimate_offset=True)


def run_designed(line: Any, design: Design, *, duration: float, seed: int,
                 switch_on: float = 0.0, **kwargs: Any) -> tuple[simtools.Run | None, Design]:
    """Run a design in the nonlinear line; halve its gains (at most twice) while it fails.

    Parameters
    ----------
    line : webtension.sim.Line
        The line.
    design : Design
        The design (an infeasible one is not run).
    duration : float
        Simulated time, s.
    seed : int
        Noise seed.
    switch_on : float
        Switch-on time, s.
    **kwargs : Any
        Passed to :func:`webtension.experiments.simtools.run_line`.

    Returns
    -------
    (simtools.Run or None, Design)
        The last run (None for an infeasible design) and the design with the scale used.
    """
    if not design.feasible:
        return None, design
    run: simtools.Run | None = None
    for scale in RETRY_SCALES:
        design = replace(design, scale=scale)
        run = simtools.run_line(line, build(design), duration=duration, seed=seed,
                                switch_on=switch_on, **kwargs)
        if run.ok:
            break
    return run, design

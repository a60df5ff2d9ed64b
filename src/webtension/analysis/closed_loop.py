"""Closed-loop analysis of a sampled tension loop: sensitivity, margins, stability.

The loop is the outer (tension) loop of the paper's Fig. 6: a discrete controller ``C(z)``
running at its sample period ``T_s`` drives the dancer velocity command ``U`` through a
zero-order hold, an actuator lag and the continuous plant ``P(s)`` (U → T2, the load-cell
tension). The measured tension is fed back with negative sign, ``E = reference − T2``::

    d ──────────────────────────┐
    r ─(+)─ C(z) ─ ZOH ─ A(s) ─ P(s) ─(+)─ T2
        │-                              │
        └───────── z^-n_d ──────────────┘

The plant and actuator are discretised together (exact ZOH at ``T_s``); an optional pure delay of
``n_d`` samples models computation or load-cell latency. With ``L(z) = C(z) P_d(z)``:

- sensitivity ``S = 1/(1 + L)``: the ratio of the closed-loop to the open-loop response of T2
  to a disturbance entering at the tension (T0 or T3 through the span dynamics, an out-of-round
  roller). ``|S| < 1`` attenuates, ``|S| > 1`` amplifies; the *reduction* at a frequency is
  ``100 (1 − |S|)`` %, the number the paper reports (Fig. 15);
- complementary sensitivity ``T = L/(1 + L)``;
- gain and phase margins of ``L`` (``control.stability_margins``) and the peak ``M_s = max |S|``
  (``1/M_s`` is the distance of the Nyquist curve from −1);
- closed-loop stability: every pole of the closed loop strictly inside the unit circle.

Examples
--------
A proportional controller on the first-order plant ``P(s) = 1/(s + 1)``: the ZOH equivalent is
``P_d(z) = (1 − a)/(z − a)`` with ``a = exp(−T_s)`` and ``S = (z − a)/(z − a + K (1 − a))``.

>>> import control
>>> loop = analyze_loop(control.tf([2.0], [1.0], dt=0.1), control.tf([1.0], [1.0, 1.0]),
...                     freq_hz=[0.0])
>>> round(float(loop.sensitivity[0]), 6)  # |S(1)| = 1 / (1 + K)
0.333333
>>> loop.stable
True
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, TypeAlias

import control
import numpy as np
from numpy.typing import ArrayLike

from webtension.core.contract import check_sample_period
from webtension.core.discretize import zoh_discretize
from webtension.core.types import ComplexArray, FloatArray
from webtension.errors import ParameterError
from webtension.sim.linearize import LinePlant, line_plant

if TYPE_CHECKING:  # pragma: no cover
    import pandas as pd
    from matplotlib.axes import Axes

__all__ = [
    "ActuatorLag",
    "LoopAnalysis",
    "analyze_loop",
    "closed_loop_matrix",
    "closed_loop_poles",
    "controller_tf",
    "discretize_plant",
    "frequency_grid",
    "imc_transfer_function",
    "loop_frequency_response",
    "pi_transfer_function",
    "reduction_percent",
    "split_hidden_modes",
    "hidden_plant_modes",
    "slow_drift_modes",
    "LinePlant",
    "line_plant",
]

LTI: TypeAlias = control.TransferFunction | control.StateSpace


# --------------------------------------------------------------------------------------------
# Controllers as discrete transfer functions
# --------------------------------------------------------------------------------------------


def pi_transfer_function(kp: float, ki: float, sample_period: float) -> control.TransferFunction:
    """The paper's PI, eq. (24), as ``C(z) = Kp + Ki T_s z/(z − 1)``.

    Eq. (24) sums the error up to and including the current sample, so the integral term is
    ``Ki T_s E(z)/(1 − z⁻¹)``.

    Parameters
    ----------
    kp, ki : float
        Proportional and integral gains of eq. (24).
    sample_period : float
        T_s, s.

    Examples
    --------
    >>> c = pi_transfer_function(2.0, 10.0, 0.01)
    >>> [round(float(x), 6) for x in c.num[0][0]], [round(float(x), 6) for x in c.den[0][0]]
    ([2.1, -2.0], [1.0, -1.0])
    """
    ts = _sample_period(sample_period)
    kp, ki = _finite("kp", kp), _finite("ki", ki)
    return control.tf([kp + ki * ts, -kp], [1.0, -1.0], dt=ts)


def imc_transfer_function(kp: float, kimc: float, frequency_hz: float,
                          sample_period: float) -> control.TransferFunction:
    """The paper's IMC, eq. (26): ``Kp + K_imc sin(ϖT_s) z⁻¹ / (1 − 2 cos(ϖT_s) z⁻¹ + z⁻²)``.

    ``ϖ = 2π·frequency_hz``; the denominator vanishes at ``z = exp(±jϖT_s)``, so the loop has
    infinite gain (and ``S = 0``) at the disturbance frequency.

    Parameters
    ----------
    kp, kimc : float
        Proportional gain and internal-model gain K_imc of eq. (26).
    frequency_hz : float
        ϖ/2π, Hz (below the Nyquist frequency).
    sample_period : float
        T_s, s.

    Examples
    --------
    >>> c = imc_transfer_function(0.0, 1.0, 5.0, 0.01)
    >>> np.round(c.den[0][0], 6)
    array([ 1.      , -1.902113,  1.      ])
    """
    ts = _sample_period(sample_period)
    kp, kimc = _finite("kp", kp), _finite("kimc", kimc)
    f = _finite("frequency_hz", frequency_hz)
    if not 0.0 < f < 0.5 / ts:
        raise ParameterError("frequency_hz", frequency_hz,
                             f"between 0 and the Nyquist frequency {0.5 / ts:g} Hz")
    wt = 2.0 * math.pi * f * ts
    c, s = math.cos(wt), math.sin(wt)
    # Kp (z² − 2c z + 1) + K s z, over z² − 2c z + 1.
    num = [kp, -2.0 * c * kp + kimc * s, kp]
    return control.tf(num, [1.0, -2.0 * c, 1.0], dt=ts)


def controller_tf(controller: Any, *, line_speed: float | None = None
                  ) -> control.TransferFunction:
    """The linear part of a discrete controller as a ``control.TransferFunction`` with ``dt``.

    Accepted, in this order:

    - a discrete ``control.TransferFunction`` or ``StateSpace`` (``dt`` > 0), returned as a
      transfer function;
    - any object with a ``transfer_function()`` method (controllers that know their own
      linear part: the paper's PI and IMC, repetitive, harmonic IMC);
    - an object with ``kp``, ``kimc`` (or ``k_imc``), a frequency (``frequency_hz`` or
      ``imc_freq_hz``) and ``sample_period``: the IMC of eq. (26).

    Output limits and anti-windup are not part of the linear part (they act only when the
    output saturates).

    Parameters
    ----------
    controller : object
        The controller or its transfer function.
    line_speed : float, optional
        Web speed, m/s, for controllers whose linear part depends on it (the speed-following
        harmonic IMC: ``transfer_function(line_speed)``).

    Returns
    -------
    control.TransferFunction
        Discrete, with ``dt`` equal to the controller's sample period.

    Raises
    ------
    ParameterError
        For anything else, or a continuous-time system.
    """
    if isinstance(controller, control.StateSpace | control.TransferFunction):
        dt = controller.dt
        if dt is None or dt is True or not dt or dt <= 0:
            raise ParameterError("controller", controller,
                                 "a discrete-time system with a numeric dt > 0 (the controller's "
                                 "sample period)")
        tf = control.tf(controller) if isinstance(controller, control.StateSpace) else controller
        if tf.ninputs != 1 or tf.noutputs != 1:
            raise ParameterError("controller", controller, "a single-input single-output system")
        return tf
    method = getattr(controller, "transfer_function", None)
    if callable(method):
        import inspect

        try:
            needs_speed = "line_speed" in inspect.signature(method).parameters
        except (TypeError, ValueError):  # pragma: no cover - builtins
            needs_speed = False
        if needs_speed:
            if line_speed is None:
                raise ParameterError("line_speed", None, f"a web speed (m/s): the linear part "
                                     f"of {type(controller).__name__} depends on it")
            return controller_tf(method(line_speed=line_speed))
        return controller_tf(method())
    kimc = getattr(controller, "kimc", getattr(controller, "k_imc", None))
    freq = getattr(controller, "frequency_hz", getattr(controller, "imc_freq_hz", None))
    if kimc is not None and freq is not None and hasattr(controller, "kp"):
        return imc_transfer_function(controller.kp, kimc, freq, controller.sample_period)
    raise ParameterError("controller", type(controller).__name__,
                         "a discrete control.TransferFunction, an object with "
                         "transfer_function(), or an IMC with kp/kimc/frequency_hz")


# --------------------------------------------------------------------------------------------
# Plant: actuator lag, ZOH discretisation
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class ActuatorLag:
    """The actuator between the velocity command and the dancer velocity, seen as a lag.

    Parameters
    ----------
    bandwidth_hz : float
        -3 dB bandwidth of the first-order lag ``ω_B/(s + ω_B)``, or the natural frequency of
        the second-order lag ``ω_B²/(s² + 2ζω_B s + ω_B²)``, Hz.
    order : int
        1 or 2.
    damping : float
        ζ of the second-order lag (ignored for order 1).

    Examples
    --------
    >>> lag = ActuatorLag(bandwidth_hz=7.0)
    >>> round(float(abs(lag.transfer_function()(2j * np.pi * 7.0))), 4)  # -3 dB at the bandwidth
    0.7071
    """

    bandwidth_hz: float
    order: int = 1
    damping: float = 0.7

    def __post_init__(self) -> None:
        if not (math.isfinite(self.bandwidth_hz) and self.bandwidth_hz > 0):
            raise ParameterError("actuator bandwidth_hz", self.bandwidth_hz, "a number > 0 Hz")
        if self.order not in (1, 2):
            raise ParameterError("actuator order", self.order, "1 or 2")
        if not (math.isfinite(self.damping) and self.damping > 0):
            raise ParameterError("actuator damping", self.damping, "a number > 0")

    def transfer_function(self) -> control.TransferFunction:
        """The continuous lag as a transfer function (unit DC gain)."""
        w = 2.0 * math.pi * self.bandwidth_hz
        if self.order == 1:
            return control.tf([w], [1.0, w])
        return control.tf([w * w], [1.0, 2.0 * self.damping * w, w * w])


def discretize_plant(plant: LTI, sample_period: float, *, actuator: ActuatorLag | None = None,
                     delay_samples: int = 0) -> control.StateSpace:
    """ZOH-equivalent of ``actuator · plant`` at ``sample_period``, with an optional delay.

    The product is formed as a state space (balanced, to keep stiff span models accurate) and
    sampled exactly; ``delay_samples`` appends ``z^-n_d``.

    Parameters
    ----------
    plant : control.TransferFunction or control.StateSpace
        Continuous SISO plant (``dt = 0``), e.g. the paper's U → T2, or already discrete with
        ``dt == sample_period`` (then ``actuator`` must be None).
    sample_period : float
        T_s, s.
    actuator : ActuatorLag, optional
        Lag placed in front of the plant.
    delay_samples : int
        Pure delay in samples (≥ 0).

    Returns
    -------
    control.StateSpace
        Discrete plant with ``dt = sample_period``.
    """
    ts = _sample_period(sample_period)
    if not isinstance(delay_samples, int | np.integer) or delay_samples < 0:
        raise ParameterError("delay_samples", delay_samples, "an integer >= 0")
    sys = _as_ss(plant, "plant")
    if sys.ninputs != 1 or sys.noutputs != 1:
        raise ParameterError("plant", plant, "a single-input single-output system")
    if sys.isdtime(strict=True):
        if not math.isclose(float(sys.dt), ts, rel_tol=1e-9):
            raise ParameterError("plant dt", sys.dt, f"equal to the sample period {ts:g} s")
        if actuator is not None:
            raise ParameterError("actuator", actuator, "None for an already discrete plant")
        disc = sys
    else:
        if actuator is not None:
            sys = control.series(control.ss(actuator.transfer_function()), sys)
        disc = _c2d_zoh(sys, ts)
    if delay_samples:
        delay = control.ss(control.tf([1.0], [1.0] + [0.0] * int(delay_samples), dt=ts))
        disc = control.series(delay, disc)
    return disc


def _c2d_zoh(sys: control.StateSpace, ts: float) -> control.StateSpace:
    """Exact ZOH sampling (:func:`webtension.core.discretize.zoh_discretize`)."""
    a, b, c, d = (np.asarray(m, dtype=float) for m in (sys.A, sys.B, sys.C, sys.D))
    if a.shape[0] == 0:
        return control.ss([], [], [], d, dt=ts)
    ad, bd = zoh_discretize(a, b, ts)
    return control.ss(ad, bd, c, d, dt=ts)


# --------------------------------------------------------------------------------------------
# The loop
# --------------------------------------------------------------------------------------------


def loop_frequency_response(system: LTI, freq_hz: ArrayLike) -> ComplexArray:
    """``G(exp(jωT_s))`` (discrete) or ``G(jω)`` (continuous) at ``freq_hz``, vectorised.

    Poles exactly on the evaluation point give ``inf`` (e.g. the IMC's internal model).

    Parameters
    ----------
    system : control.TransferFunction or control.StateSpace
        SISO system, continuous or discrete.
    freq_hz : array_like
        Frequencies, Hz.

    Returns
    -------
    ndarray of complex
        """
    f = np.atleast_1d(np.asarray(freq_hz, dtype=float))
    w = 2.0 * math.pi * f
    if isinstance(system, control.TransferFunction):
        z = np.exp(1j * w * system.dt) if system.isdtime(strict=True) else 1j * w
        num = np.polyval(system.num[0][0], z)
        den = np.polyval(system.den[0][0], z)
        with np.errstate(divide="ignore", invalid="ignore"):
            out = num / den
        small = np.abs(den) <= 1e-12 * np.maximum(1.0, np.abs(np.polyval(
            np.abs(system.den[0][0]), np.abs(z))))
        out = np.where(small, complex(np.inf, 0.0), out)
        return np.asarray(out, dtype=complex)
    sys = system
    z = np.exp(1j * w * sys.dt) if sys.isdtime(strict=True) else 1j * w
    a = np.asarray(sys.A, dtype=complex)
    b = np.asarray(sys.B, dtype=complex)[:, :1]
    c = np.asarray(sys.C, dtype=complex)[:1, :]
    d = complex(np.asarray(sys.D)[0, 0])
    if a.shape[0] == 0:
        return np.full(f.shape, d, dtype=complex)
    eye = np.eye(a.shape[0])
    mats = z[:, None, None] * eye[None, :, :] - a[None, :, :]
    rhs = np.broadcast_to(b, (len(z), *b.shape))
    out = np.empty(len(z), dtype=complex)
    for i in range(len(z)):
        try:
            x = np.linalg.solve(mats[i], rhs[i])
            out[i] = (c @ x)[0, 0] + d
        except np.linalg.LinAlgError:
            out[i] = complex(np.inf, 0.0)
    return out


def closed_loop_poles(controller: LTI, plant_d: control.StateSpace) -> ComplexArray:
    """Poles of the negative-feedback loop of ``controller`` and a discrete plant.

    Formed from the state-space matrices directly (``u = C_c x_c + D_c e``,
    ``e = −y``), which stays accurate for high-order controllers and stiff plants.

    Parameters
    ----------
    controller : control.TransferFunction or control.StateSpace
        Discrete controller.
    plant_d : control.StateSpace
        Discrete plant with the same ``dt``.

    Returns
    -------
    ndarray of complex
    """
    ctrl = _as_ss(controller, "controller")
    plant_m = tuple(np.asarray(m, dtype=float) for m in (plant_d.A, plant_d.B, plant_d.C,
                                                          plant_d.D))
    ctrl_m = tuple(np.asarray(m, dtype=float) for m in (ctrl.A, ctrl.B, ctrl.C, ctrl.D))
    acl = closed_loop_matrix(plant_m, ctrl_m)
    if acl.size == 0:
        return np.zeros(0, dtype=complex)
    return np.asarray(np.linalg.eigvals(acl), dtype=complex)


def hidden_plant_modes(plant_d: control.StateSpace, *, tol: float = 1e-8,
                       band_hz: float = 0.05, weak: float = 1e-4) -> ComplexArray:
    """Poles of a SISO plant that the loop cannot (or practically does not) move.

    Two tests per eigenvalue λ of the discrete plant:

    - Popov–Belevitch–Hautus: the mode is uncontrollable when ``σ_min([λI − A, B])``, or
      unobservable when ``σ_min([λI − A; C])``, is below ``tol · ‖[A B; C 0]‖``;
    - weak coupling: its modal residue ``r = (C v)(w B)`` contributes less than ``weak`` of the
      plant's median response at every frequency above ``band_hz``
      (``|r| / |e^{jωT_s} − λ| < weak · median |P|``). A linearised line has such modes: roll
      radii, brake pressures, an endless web's total length — drifts of minutes to hours that
      the line's own slow loops handle, far below any tension disturbance.

    Parameters
    ----------
    plant_d : control.StateSpace
        The (discrete) plant.
    tol : float
        Relative tolerance of the rank test.
    band_hz : float
        Lowest frequency of interest, Hz.
    weak : float
        Relative contribution below which a mode counts as outside the loop.

    Returns
    -------
    ndarray of complex
        The hidden poles (with multiplicity).

    Examples
    --------
    >>> import control
    >>> sys = control.ss([[0.5, 0.0], [0.0, 0.9]], [[1.0], [0.0]], [[1.0, 1.0]], [[0.0]], dt=1)
    >>> hidden_plant_modes(sys).tolist()
    [(0.9+0j)]
    """
    a = np.asarray(plant_d.A, dtype=float)
    n = a.shape[0]
    if n == 0:
        return np.zeros(0, dtype=complex)
    b = np.asarray(plant_d.B, dtype=float)[:, :1]
    c = np.asarray(plant_d.C, dtype=float)[:1, :]
    scale = max(1.0, float(np.linalg.norm(np.block([[a, b], [c, np.zeros((1, 1))]]), 2)))
    eye = np.eye(n)
    lams, vecs = np.linalg.eig(a)
    residues = np.full(n, np.nan)
    ts = float(plant_d.dt) if plant_d.isdtime(strict=True) else math.nan
    if math.isfinite(ts) and np.linalg.cond(vecs) < 1e10:
        left = np.linalg.inv(vecs)
        residues = np.abs((c @ vecs).ravel() * (left @ b).ravel())
        grid = np.geomspace(band_hz, 0.45 / ts, 200)
        median = float(np.median(np.abs(loop_frequency_response(plant_d, grid))))
        z = np.exp(2j * math.pi * grid * ts)
    hidden = []
    for i, lam in enumerate(lams):
        m = lam * eye - a
        ctrb = np.linalg.svd(np.hstack([m, b]), compute_uv=False)[-1]
        obsv = np.linalg.svd(np.vstack([m, c]), compute_uv=False)[-1]
        if min(ctrb, obsv) <= tol * scale:
            hidden.append(complex(lam))
        elif np.isfinite(residues[i]) and median > 0 and float(
                np.max(residues[i] / np.abs(z - lam))) < weak * median:
            hidden.append(complex(lam))
    return np.asarray(hidden, dtype=complex)


#: Growth rate (1/s) below which a barely moved open-loop pole counts as a slow drift
#: (1 %/s: a doubling time of more than a minute, far slower than any tension transient).
DRIFT_RATE = 1e-2


def slow_drift_modes(moved: ArrayLike, plant_d: control.StateSpace, *,
                     rate: float = DRIFT_RATE, rtol: float = 1e-5
                     ) -> tuple[ComplexArray, ComplexArray]:
    """Separate closed-loop poles that are an open-loop plant's ultra-slow drift, barely moved.

    A linearised line has modes that should be exactly marginal (an endless web's total length,
    an unwinder's brake pressure) and come out of the central differences at ``|z|`` a hair
    above 1, with growth times of minutes; the tension loop leaves them (almost) where they
    are. They are reported (``LoopAnalysis.hidden_modes``, ``hidden_drift()``), not counted as
    instability of the tension loop.
    A closed-loop pole counts as such a drift when its growth rate ``ln|z| / T_s`` is below
    ``rate`` (1/s) and it lies within ``rtol`` of an open-loop pole.

    Parameters
    ----------
    moved : array_like of complex
        Closed-loop poles (after :func:`split_hidden_modes`).
    plant_d : control.StateSpace
        The discrete plant.
    rate : float
        Largest growth rate of a drift, 1/s.
    rtol : float
        Distance to an open-loop pole, relative.

    Returns
    -------
    (ndarray, ndarray)
        The remaining poles and the drift poles.
    """
    poles = np.asarray(moved, dtype=complex).ravel()
    ts = float(plant_d.dt)
    a = np.asarray(plant_d.A, dtype=float)
    open_poles = np.asarray(np.linalg.eigvals(a), dtype=complex) if a.size else np.zeros(0)
    keep, drift = [], []
    for p in poles:
        r = abs(p)
        if (open_poles.size and r >= 1.0 - 1e-9 and math.log(max(r, 1e-300)) / ts < rate
                and float(np.min(np.abs(open_poles - p))) <= rtol * max(1.0, r)):
            drift.append(complex(p))
        else:
            keep.append(complex(p))
    return np.asarray(keep, dtype=complex), np.asarray(drift, dtype=complex)


def split_hidden_modes(closed: ArrayLike, open_loop: ArrayLike, *, rtol: float = 1e-7
                       ) -> tuple[ComplexArray, ComplexArray]:
    """Split closed-loop poles into those the loop moves and the hidden ones.

    Feedback cannot move a mode that the command does not reach or the sensor does not see
    (:func:`hidden_plant_modes`), so such a closed-loop pole equals that open-loop pole. Each
    hidden pole is matched at most once (repeated poles need repeated matches).

    Parameters
    ----------
    closed : array_like of complex
        Closed-loop poles.
    open_loop : array_like of complex
        Hidden open-loop poles of the (discrete) plant.
    rtol : float
        Match tolerance relative to ``max(1, |p|)``.

    Returns
    -------
    (ndarray, ndarray)
        Moved poles and hidden poles.

    Examples
    --------
    >>> moved, hidden = split_hidden_modes([0.5, 1.0, 0.2 + 0.1j], [1.0, 0.9])
    >>> moved.tolist(), hidden.tolist()
    ([(0.5+0j), (0.2+0.1j)], [(1+0j)])
    """
    cl = np.asarray(closed, dtype=complex).ravel()
    ol = list(np.asarray(open_loop, dtype=complex).ravel())
    moved: list[complex] = []
    hidden: list[complex] = []
    for p in cl:
        if ol:
            dist = np.abs(np.asarray(ol) - p)
            j = int(np.argmin(dist))
            if dist[j] <= rtol * max(1.0, abs(p)):
                hidden.append(complex(p))
                ol.pop(j)
                continue
        moved.append(complex(p))
    return np.asarray(moved, dtype=complex), np.asarray(hidden, dtype=complex)


def closed_loop_matrix(plant: tuple[FloatArray, ...], ctrl: tuple[FloatArray, ...]
                        ) -> FloatArray:
    """State matrix of the negative-feedback loop of two SISO state-space systems.

    Parameters
    ----------
    plant, ctrl : tuple of ndarray
        ``(A, B, C, D)`` of the (discrete) plant and of the controller, each SISO.

    Returns
    -------
    ndarray
        ``A_cl`` over the stacked state ``[x_plant; x_controller]`` for ``e = −y``; its
        eigenvalues are the closed-loop poles.

    Raises
    ------
    ParameterError
        When the loop is not well posed (``1 + D_c D_p = 0``).
    """
    ap, bp, cp, dp = plant
    ac, bc, cc, dc = ctrl
    # y = Cp xp + Dp u ; u = Cc xc + Dc e ; e = -y  =>  u = (Cc xc - Dc Cp xp) / (1 + Dc Dp)
    d_c = float(dc.reshape(-1)[0]) if dc.size else 0.0
    d_p = float(dp.reshape(-1)[0]) if dp.size else 0.0
    denom = 1.0 + d_c * d_p
    if abs(denom) < 1e-14:
        raise ParameterError("loop", "1 + Dc Dp = 0", "a well-posed feedback loop")
    np_, nc = ap.shape[0], ac.shape[0]
    kx = np.zeros((1, np_ + nc))  # u = kx @ [xp; xc]
    if np_:
        kx[:, :np_] = -d_c * cp.reshape(1, -1) / denom
    if nc:
        kx[:, np_:] = cc.reshape(1, -1) / denom
    ky = np.zeros((1, np_ + nc))  # y = ky @ [xp; xc]
    if np_:
        ky[:, :np_] = cp.reshape(1, -1)
    ky = ky + d_p * kx
    acl = np.zeros((np_ + nc, np_ + nc))
    if np_:
        acl[:np_, :np_] = ap
        acl[:np_, :] += bp.reshape(-1, 1) @ kx
    if nc:
        acl[np_:, np_:] = ac
        acl[np_:, :] += -bc.reshape(-1, 1) @ ky
    return acl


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


@dataclass(frozen=True, eq=False)
class LoopAnalysis:
    """The result of :func:`analyze_loop`.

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
        All closed-loop poles strictly inside the unit circle.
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
        not correct (see :meth:`hidden_drift`).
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

    def hidden_drift(self) -> bool:
        """True when a hidden mode lies on or outside the unit circle (an uncorrected drift)."""
        return bool(self.hidden_modes.size and np.max(np.abs(self.hidden_modes)) >= 1 - 1e-9)

    def to_pandas(self) -> pd.DataFrame:
        """One row per frequency: ``freq_hz, sensitivity, complementary, reduction_percent,
        loop_gain_abs, loop_phase_deg``; margins and stability in ``DataFrame.attrs``."""
        import pandas as pd

        with np.errstate(invalid="ignore"):
            phase = np.degrees(np.angle(self.loop_gain))
        df = pd.DataFrame({
            "freq_hz": self.freq_hz,
            "sensitivity": self.sensitivity,
            "complementary": self.complementary,
            "reduction_percent": self.reduction_percent,
            "loop_gain_abs": np.abs(self.loop_gain),
            "loop_phase_deg": phase,
        })
        df.attrs.update(self.summary())
        return df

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

    def plot(self, ax: Axes | None = None) -> Axes:
        """Plot ``|S|`` and ``|T|`` (dB) against frequency (Hz, log axis); returns the axes."""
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
                 line_speed: float | None = None) -> LoopAnalysis:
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

    Returns
    -------
    LoopAnalysis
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
    poles = closed_loop_poles(ctf, plant_d)
    moved, hidden = split_hidden_modes(poles, hidden_plant_modes(plant_d))
    moved, drift = slow_drift_modes(moved, plant_d)
    hidden = np.concatenate([hidden, drift])
    radius = float(np.max(np.abs(moved))) if moved.size else 0.0
    stable = bool(radius < 1.0 - 1e-9)

    lg = _loop_response(ctf, plant_d, freqs)
    s_abs, t_abs = _sensitivities(lg)
    grid = frequency_grid(ctf, plant_d, n_grid=int(n_grid))
    lg_grid = _loop_response(ctf, plant_d, grid)
    s_grid, _ = _sensitivities(lg_grid)
    i_peak = int(np.argmax(s_grid))
    gm_db, pm_deg, wpc_hz, wgc_hz = _margins(ctf, plant_d, grid, lg_grid)
    return LoopAnalysis(
        freq_hz=freqs, loop_gain=lg, sensitivity=s_abs, complementary=t_abs,
        reduction_percent=reduction_percent(s_abs), gain_margin_db=gm_db,
        phase_margin_deg=pm_deg, gain_crossover_hz=wgc_hz, phase_crossover_hz=wpc_hz,
        peak_sensitivity=float(s_grid[i_peak]), peak_sensitivity_hz=float(grid[i_peak]),
        stable=stable, spectral_radius=radius, sample_period=ts, plant=plant_label,
        hidden_modes=hidden,
        grid_hz=grid, grid_sensitivity=s_grid)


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
    poles = np.concatenate([np.asarray(_as_ss(controller, "controller").poles(), dtype=complex),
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
    c = loop_frequency_response(ctf, freqs)
    p = loop_frequency_response(plant_d, freqs)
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
        loop = control.series(_as_ss(ctf, "controller"), plant_d)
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


def _as_ss(system: Any, name: str) -> control.StateSpace:
    if isinstance(system, control.StateSpace):
        return system
    if isinstance(system, control.TransferFunction):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # scipy's BadCoefficients on leading zeros
            return control.ss(system)
    raise ParameterError(name, type(system).__name__,
                         "a control.TransferFunction or control.StateSpace")


def _sample_period(value: float) -> float:
    return check_sample_period(value)


def _finite(name: str, value: float) -> float:
    if not isinstance(value, int | float | np.floating | np.integer) or not math.isfinite(value):
        raise ParameterError(name, value, "a finite number")
    return float(value)

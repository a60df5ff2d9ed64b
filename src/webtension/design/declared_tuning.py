"""Tune any registered controller by the tuning its class declares (``Capabilities.tuning``).

``analyze loop`` and the page (``webtension app``) tune gains left out through
:func:`tune_declared`, so neither knows a controller by name: the declared tuning picks the
search.

- ``"pi"``: ``kp`` and ``ki`` from :func:`~webtension.design.tuning.tune_pi`;
- ``"imc"``: ``kimc`` (and ``kp`` unless fixed) from :func:`~webtension.design.tuning.tune_imc`
  at the disturbance frequency, which the controller takes in the form it declares
  (:meth:`~webtension.control.capabilities.Capabilities.disturbance_options`);
- ``"harmonic"``: a resonator bank on harmonics 1–3 below :data:`RESONATOR_LIMIT` of the sample
  rate, built from the plant (``cls.from_plant``), its common adaptation gain from
  :func:`~webtension.design.tuning.tune_gain_scale`; its proportional part is the auto-tuned
  PI's ``kp`` unless fixed (a P-free bank cannot hold a line whose tension integrates the
  dancer velocity).

Examples
--------
>>> import control
>>> plant = control.tf([400.0], [0.1, 1.0])
>>> tuned = tune_declared("pi", plant, sample_period=0.01)
>>> tuned.tuning, sorted(tuned.gains), type(tuned.controller).__name__
('pi', ['ki', 'kp'], 'PaperPI')
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from webtension.analysis.closed_loop import ActuatorLag
from webtension.control.registry import capabilities, controller_class, make_controller
from webtension.design.tuning import MarginSpec, tune_gain_scale, tune_imc, tune_pi
from webtension.errors import ParameterError

__all__ = ["HARMONIC_GAIN_BOUNDS", "RESONATOR_LIMIT", "DeclaredTuning", "tune_declared"]

#: Highest resonator frequency of a harmonic bank, as a fraction of the sample rate (90 % of
#: Nyquist: a resonator closer to it has too few samples per period to track its phase).
RESONATOR_LIMIT = 0.45
#: Range searched for the harmonic bank's common adaptation gain.
HARMONIC_GAIN_BOUNDS = (1e-7, 1.0)


@dataclass(frozen=True)
class DeclaredTuning:
    """A controller tuned by its declared tuning, and the gains found.

    Attributes
    ----------
    controller : object
        The tuned controller (an instance of the registered class).
    gains : dict
        ``kp``/``ki`` (pi), ``kp``/``kimc``/``imc_freq_hz`` (imc), ``kp``/``gain``/
        ``harmonics``/``fundamental_hz`` (harmonic).
    tuning : str
        The declared tuning that found them.
    """

    controller: Any
    gains: dict[str, float] = field(default_factory=dict)
    tuning: str = ""


def tune_declared(name: str, plant: Any, *, sample_period: float,
                  margins: MarginSpec = MarginSpec(), actuator: ActuatorLag | None = None,
                  frequency_hz: float = math.nan, line_speed: float = math.nan,
                  kp: float | None = None, time_scale_s: float | None = None) -> DeclaredTuning:
    """Tune the controller registered as ``name`` for ``margins`` on ``plant``.

    Parameters
    ----------
    name : str
        A registered controller whose ``Capabilities.tuning`` is set.
    plant : control.TransferFunction or control.StateSpace
        Continuous SISO plant (command to measurement).
    sample_period : float
        T_s, s.
    margins : MarginSpec
        The stated robustness bound.
    actuator : ActuatorLag, optional
        Actuator lag in series with the plant.
    frequency_hz : float
        The disturbance frequency the imc and harmonic tunings reject, Hz.
    line_speed : float
        Web speed, m/s (a controller that takes a circumference: speed / frequency).
    kp : float, optional
        A fixed proportional gain (imc, harmonic); the pi tuning finds both gains.
    time_scale_s : float, optional
        The line's time scale for the settling rule (None: poles inside the unit circle).

    Returns
    -------
    DeclaredTuning

    Raises
    ------
    ParameterError
        When ``name`` declares no tuning.

    See Also
    --------
    webtension.design.tuning.tune_pi, webtension.design.tuning.tune_imc
    """
    caps = capabilities(name)
    ts = sample_period
    if caps.tuning == "pi":
        res = tune_pi(plant, sample_period=ts, margins=margins, actuator=actuator,
                      time_scale_s=time_scale_s)
        return DeclaredTuning(make_controller(name, kp=res.kp, ki=res.ki, sample_period=ts),
                              {"kp": res.kp, "ki": res.ki}, "pi")
    if caps.tuning == "imc":
        res = tune_imc(plant, sample_period=ts, frequency_hz=frequency_hz, margins=margins,
                       kp=kp, actuator=actuator, time_scale_s=time_scale_s)
        ctrl = make_controller(name, kp=res.kp, kimc=res.kimc, sample_period=ts,
                               **caps.disturbance_options(frequency_hz, line_speed))
        return DeclaredTuning(ctrl, {"kp": res.kp, "kimc": res.kimc,
                                     "imc_freq_hz": frequency_hz}, "imc")
    if caps.tuning == "harmonic":
        return _tune_harmonic(name, plant, ts, margins, actuator, frequency_hz, line_speed, kp,
                              time_scale_s)
    raise ParameterError("controller", name, "a controller that declares a tuning "
                         f"(Capabilities.tuning; {name} declares none)")


def _tune_harmonic(name: str, plant: Any, ts: float, margins: MarginSpec,
                   actuator: ActuatorLag | None, f0: float, line_speed: float,
                   kp: float | None, time_scale_s: float | None) -> DeclaredTuning:
    """A resonator bank from the plant, its common adaptation gain tuned."""
    caps = capabilities(name)
    kp0 = tune_pi(plant, sample_period=ts, margins=margins, actuator=actuator,
                  time_scale_s=time_scale_s).kp if kp is None else kp
    harmonics = tuple(h for h in (1, 2, 3) if h * f0 < RESONATOR_LIMIT / ts)
    options: dict[str, Any] = {
        "kp": kp0, **caps.disturbance_options(f0, line_speed), "harmonics": harmonics,
        "sample_period": ts,
        "freq_range": (0.5 * f0, min(RESONATOR_LIMIT / ts, (harmonics[-1] + 0.5) * f0))}
    bank: Any = controller_class(name)
    with_actuator = _with_actuator(plant, actuator)

    def build(g: float) -> Any:
        ctrl = bank.from_plant(with_actuator, gains=[g] * len(harmonics), **options)
        return ctrl.transfer_function(line_speed=line_speed)

    g, _ = tune_gain_scale(build, plant, sample_period=ts, margins=margins, actuator=actuator,
                           bounds=HARMONIC_GAIN_BOUNDS, time_scale_s=time_scale_s)
    ctrl = bank.from_plant(with_actuator, gains=[g] * len(harmonics), **options)
    return DeclaredTuning(ctrl, {"kp": kp0, "gain": g, "harmonics": len(harmonics),
                                 "fundamental_hz": f0}, "harmonic")


def _with_actuator(plant: Any, actuator: ActuatorLag | None) -> Any:
    import control

    if actuator is None:
        return plant
    return control.series(actuator.transfer_function(), plant)

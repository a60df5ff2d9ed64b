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
- closed-loop stability: every pole the loop moves strictly inside the unit circle and, given
  the line's time scale ``τ_line`` (transport time of its longest span), settled within
  ``100 τ_line`` unless the slower modes carry under 2 % of a step disturbance (the settling
  rule, :func:`settling`).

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

from webtension.analysis._common import LTI
from webtension.analysis._controllers import (
    controller_tf,
    imc_matrices,
    imc_transfer_function,
    pi_matrices,
    pi_transfer_function,
)
from webtension.analysis._loop import (
    LoopAnalysis,
    analyze_loop,
    frequency_grid,
    grid_sensitivity,
    loop_stability,
    reduction_percent,
)
from webtension.analysis._modes import (
    closed_loop_matrix,
    closed_loop_poles,
    hidden_plant_modes,
    loop_frequency_response,
    slow_drift_modes,
    split_hidden_modes,
)
from webtension.analysis._plant import ActuatorLag, discretize_plant
from webtension.analysis._settling import (
    SETTLE_BAND,
    SETTLE_SPANS,
    UNIT_CIRCLE_MARGIN,
    Settling,
    disturbance_channel,
    loop_settling,
    matrix_settling,
    settling,
    slow_share,
)
from webtension.sim.linearization import LinePlant, line_plant

__all__ = [
    "SETTLE_BAND",
    "SETTLE_SPANS",
    "UNIT_CIRCLE_MARGIN",
    "Settling",
    "disturbance_channel",
    "loop_settling",
    "matrix_settling",
    "settling",
    "slow_share",
    "LTI",
    "ActuatorLag",
    "LinePlant",
    "LoopAnalysis",
    "analyze_loop",
    "closed_loop_matrix",
    "closed_loop_poles",
    "controller_tf",
    "discretize_plant",
    "frequency_grid",
    "grid_sensitivity",
    "loop_stability",
    "hidden_plant_modes",
    "imc_matrices",
    "imc_transfer_function",
    "line_plant",
    "loop_frequency_response",
    "pi_matrices",
    "pi_transfer_function",
    "reduction_percent",
    "slow_drift_modes",
    "split_hidden_modes",
]

# The objects are documented (and pickled) under this public name, as numpy's set_module does.
for _name in __all__:
    _obj = globals()[_name]
    if getattr(_obj, "__module__", "").startswith("webtension.analysis._"):
        _obj.__module__ = __name__
del _name, _obj

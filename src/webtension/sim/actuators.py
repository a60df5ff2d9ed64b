"""Actuators of active dancers: electro-mechanical and electro-hydraulic, as numba kernels.

Both take the outer loop's dancer VELOCITY command ``U`` (m/s, the plant input of the paper's
eq. 9) and integrate it into a position reference ``x_ref`` (``dx_ref/dt = U``) that their
inner position loop follows. Each kernel writes the derivatives of its own states into ``dx``
and returns the force it applies to the dancer roller along +x (N).

Electro-mechanical (motor, screw, carriage; parameters at ``p[AEM_*]``), states
``[x_ref, x_c]``:

- the carriage is a position servo of bandwidth ``w_B`` with a velocity limit:
  ``dx_c/dt = clip(w_B (x_ref - x_c), -v_max, v_max)``;
- the carriage drives the dancer through a coupling of stiffness ``k_c`` and damping ``b_c``
  with a backlash gap ``2 h`` (dead zone ``|x_c - x| <= h`` transmits nothing);
- the force is limited to ``+-F_max``. (Coulomb friction of the guide is a dancer parameter.)

Electro-hydraulic (servo valve and cylinder, Fig. 6; parameters at ``p[AEH_*]``), states
``[x_ref, p_L, z, x_s]``:

- ram-position sensor of bandwidth ``w_s`` (``w_s = 0``: ideal sensor, ``x_s = x``);
- inner PI on the sensed ram position, valve opening ``i = clip(kp e + z, -1, 1)``,
  ``e = x_ref - x_s``, ``dz/dt = ki e`` (frozen while the valve is saturated and the error
  would drive it further);
- load flow ``Q = q_max i``; load pressure ``dp_L/dt = c_h (Q - A dx/dt - C_l p_L)``,
  ``c_h = 4 beta_e / V_t``, clamped to ``|p_L| <= p_s``; force ``A p_L``.
"""

from __future__ import annotations

import numpy as np

from webtension._jit import inline_always
from webtension.core.types import FloatArray

# electro-mechanical parameter columns (relative to PE_ACT)
AEM_OMEGA = 0  #: servo bandwidth (rad/s)
AEM_VMAX = 1  #: velocity limit (m/s)
AEM_KC = 2  #: coupling stiffness (N/m)
AEM_BC = 3  #: coupling damping (N s/m)
AEM_BACKLASH = 4  #: half of the backlash gap (m)
AEM_FMAX = 5  #: force limit (N)
N_AEM_STATES = 2

# electro-hydraulic parameter columns (relative to PE_ACT)
AEH_AREA = 0  #: piston area (m^2)
AEH_CH = 1  #: 4 beta_e / V_t (Pa/m^3)
AEH_QMAX = 2  #: valve flow at full opening (m^3/s)
AEH_LEAK = 3  #: leakage coefficient (m^3/(s Pa))
AEH_PS = 4  #: supply pressure (Pa)
AEH_KP = 5  #: inner PI proportional gain (1/m)
AEH_KI = 6  #: inner PI integral gain (1/(m s))
AEH_OMEGA_S = 7  #: ram-position sensor bandwidth (rad/s), 0 for an ideal sensor
N_AEH_STATES = 4

N_ACT_PARAMS = 12


@inline_always
def electro_mechanical_kernel(x: FloatArray, u: FloatArray, k0: int, k_input: int,
                              pe: np.ndarray, e: int, o: int, pos: float, vel: float,
                              dx: FloatArray) -> float:
    """Derivatives of the electro-mechanical actuator's states; returns its force (N).

    Its parameters are ``pe[e, o + AEM_*]``; its states start at ``x[k0]``.
    """
    command = 0.0
    if k_input >= 0:
        command = u[k_input]
    x_ref = x[k0]
    x_c = x[k0 + 1]
    dx[k0] = command
    v_c = pe[e, o + AEM_OMEGA] * (x_ref - x_c)
    if v_c > pe[e, o + AEM_VMAX]:
        v_c = pe[e, o + AEM_VMAX]
    elif v_c < -pe[e, o + AEM_VMAX]:
        v_c = -pe[e, o + AEM_VMAX]
    dx[k0 + 1] = v_c
    gap = x_c - pos
    h = pe[e, o + AEM_BACKLASH]
    force = 0.0
    if gap > h:
        force = pe[e, o + AEM_KC] * (gap - h) + pe[e, o + AEM_BC] * (v_c - vel)
        if force < 0.0:
            force = 0.0
    elif gap < -h:
        force = pe[e, o + AEM_KC] * (gap + h) + pe[e, o + AEM_BC] * (v_c - vel)
        if force > 0.0:
            force = 0.0
    f_max = pe[e, o + AEM_FMAX]
    if force > f_max:
        force = f_max
    elif force < -f_max:
        force = -f_max
    return force


@inline_always
def electro_hydraulic_kernel(x: FloatArray, u: FloatArray, k0: int, k_input: int,
                             pe: np.ndarray, e: int, o: int, pos: float, vel: float,
                             dx: FloatArray) -> float:
    """Derivatives of the electro-hydraulic actuator's states; returns its force (N).

    Its parameters are ``pe[e, o + AEH_*]``; its states start at ``x[k0]``.
    """
    command = 0.0
    if k_input >= 0:
        command = u[k_input]
    x_ref = x[k0]
    pressure = x[k0 + 1]
    integral = x[k0 + 2]
    dx[k0] = command
    if pe[e, o + AEH_OMEGA_S] > 0.0:
        sensed = x[k0 + 3]
        dx[k0 + 3] = pe[e, o + AEH_OMEGA_S] * (pos - sensed)
    else:
        sensed = pos
        dx[k0 + 3] = 0.0
    err = x_ref - sensed
    opening = pe[e, o + AEH_KP] * err + integral
    if opening > 1.0:
        opening = 1.0
        dx[k0 + 2] = pe[e, o + AEH_KI] * err if err < 0.0 else 0.0
    elif opening < -1.0:
        opening = -1.0
        dx[k0 + 2] = pe[e, o + AEH_KI] * err if err > 0.0 else 0.0
    else:
        dx[k0 + 2] = pe[e, o + AEH_KI] * err
    area = pe[e, o + AEH_AREA]
    supply = pe[e, o + AEH_PS]
    dp = pe[e, o + AEH_CH] * (pe[e, o + AEH_QMAX] * opening - area * vel
                              - pe[e, o + AEH_LEAK] * pressure)
    if (pressure >= supply and dp > 0.0) or (pressure <= -supply and dp < 0.0):
        dp = 0.0
    dx[k0 + 1] = dp
    return area * pressure


def actuator_state_count(kind: int) -> int:
    """Number of states of an actuator of type ``kind`` (1 electro-mechanical, 2 hydraulic).

    Parameters
    ----------
    kind : int
        ``ACT_ELECTRO_MECHANICAL`` (1) or ``ACT_ELECTRO_HYDRAULIC`` (2).
    """
    return {1: N_AEM_STATES, 2: N_AEH_STATES}[kind]


def empty_actuator_params() -> FloatArray:
    """A zeroed actuator parameter block (``N_ACT_PARAMS`` floats)."""
    return np.zeros(N_ACT_PARAMS)

"""Right-hand side of a nonlinear web line, written once as a numba kernel.

The line is compiled (:meth:`webtension.sim.line.Line.compile`) into flat integer and float
tables; :func:`line_rhs_kernel` evaluates ``dx/dt`` of the whole line from them, and fills an
auxiliary vector with the quantities the result reports (span tensions, web speeds, span
lengths, drive torques, actuator forces). The derivation and every assumption are in
``docs/physics.md``; in short:

- span i (from element ``up`` to element ``dn``) conserves mass exactly:
  ``d/dt [L/(1+e)] = v_up/(1+e_up) - v_dn/(1+e)``, with ``e_up`` the strain of the web on the
  upstream roller (the strain of the span entering it) and ``L(t)`` the span length, which
  moves with dancers and with the runout of an out-of-round roller. The state is the elastic
  tension ``s = EA e`` (N); the tension is ``t = max(0, s + c de/dt)`` (Kelvin-Voigt web,
  ``c = eta_v A``; a slack web carries no tension);
- every roller: ``J dw/dt = R (t_out - t_in) + tau_drive - B_f w + tau_f`` (no slip on any
  roller), ``tau_f`` the stick-slip bearing friction (:mod:`webtension.sim.friction`);
- a dancer roller also translates: ``M x'' = F_act + F_air + F_g - k x - b x' - w (t_in + t_out)
  + F_stop + F_f``, ``w`` the wrap factor (each adjacent span lengthens by ``w x``), ``F_f`` the
  stick-slip (Karnopp) friction of guide, seals and gearing;
- unwind/rewind rolls: ``dR/dt = -/+ h w / (2 pi)``, ``J = J_core + pi/2 rho W (R^4 - R_core^4)``.

Table layouts are the module constants ``IE_*`` (integer columns per element), ``PE_*`` (float
columns per element), ``IS_*``/``PS_*`` (spans), ``ILC_*``/``PLC_*`` (load cells) and
``G_*`` (whole line).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from webtension._jit import drop_stale_cache, inline_always, njit, python_function
from webtension.core.types import FloatArray
from webtension.sim import actuators, disturbances, friction, slip, splice
from webtension.sim.actuators import electro_hydraulic_kernel, electro_mechanical_kernel
from webtension.sim.disturbances import drift_value, held_noise
from webtension.sim.friction import karnopp_friction

# ---------------------------------------------------------------- element kinds
KIND_IDLER = 0
KIND_DRIVEN = 1
KIND_UNWIND = 2
KIND_REWIND = 3
KIND_DANCER = 4

DRIVE_NONE = 0
DRIVE_SPEED = 1
DRIVE_TORQUE = 2
DRIVE_TENSION = 3

ACT_NONE = 0
ACT_ELECTRO_MECHANICAL = 1
ACT_ELECTRO_HYDRAULIC = 2

# ---------------------------------------------------------------- integer element columns
IE_KIND = 0
IE_OMEGA = 1  #: state index of the angular speed
IE_THETA = 2  #: state index of the angle (out-of-round roller) or -1
IE_RADIUS = 3  #: state index of the roll radius (unwind/rewind) or -1
IE_DRIVE = 4  #: DRIVE_* mode
IE_DRIVE_INT = 5  #: state index of the drive's PI integral or -1
IE_DRIVE_LC = 6  #: load cell the tension loop reads, or -1
IE_DRIVE_INPUT = 7  #: input index of the speed trim, or -1
IE_SPAN_IN = 8  #: span entering the element, or -1
IE_SPAN_OUT = 9  #: span leaving the element, or -1
IE_X = 10  #: state index of the dancer position, or -1
IE_V = 11  #: state index of the dancer velocity, or -1
IE_LOCKED = 12  #: 1 when the dancer is locked
IE_ACT = 13  #: ACT_* actuator type
IE_ACT_STATE = 14  #: first actuator state index
IE_ACT_INPUT = 15  #: input index of the actuator's velocity command, or -1
IE_NHARM = 16  #: number of runout harmonics (0 = round roller)
IE_SIMPLE = 17  #: 1 for a plain idler (round, undriven, fixed axis): the fast path
IE_STICK_V = 18  #: state index of a dancer velocity under stick-slip friction, or -1
IE_STICK_W = 19  #: state index of a roller speed under stick-slip bearing friction, or -1
IE_NRIPPLE = 20  #: number of speed-ripple terms of a speed drive (0: none)
#: then slip.IE_SLIP = 21: state index of a slip roller's slip distance, or -1
N_IE = slip.N_IE_SLIP
assert slip.IE_SLIP == 21

# ---------------------------------------------------------------- float element columns
PE_R = 0  #: radius (m); for rolls the core radius
PE_J = 1  #: inertia (kg m^2); for rolls the core inertia
PE_B = 2  #: bearing friction (N m s)
PE_VREF = 3  #: speed reference of a speed loop (web speed, m/s)
PE_KP = 4  #: drive PI proportional gain
PE_KI = 5  #: drive PI integral gain
PE_TMAX = 6  #: drive torque limit (N m), inf when none
PE_TORQUE = 7  #: constant torque (N m) of a torque drive
PE_TENSION = 8  #: tension setpoint (N) of a tension loop or of a clutch (torque = sign t R)
PE_SIGN = 9  #: +1 pulls the web forward, -1 holds it back (tension loop / clutch)
PE_BRAKE = 10  #: 1 when the torque may only oppose rotation (a brake)
PE_THICK = 11  #: web thickness wound on a roll (m)
PE_RHOW = 12  #: web density times width (kg/m^2) for the roll inertia
PE_ROLLDIR = 13  #: -1 unwind, +1 rewind
PE_EPS_IN = 14  #: strain of the web on an unwind roll (wound-in strain)
PE_RUNOUT = 15  #: fraction of the runout that lengthens each adjacent span
PE_HARM = 16  #: 4 x (order, amplitude m, phase rad) from here (12 columns)
PE_M = 28  #: dancer moving mass (kg)
PE_K = 29  #: dancer spring (N/m)
PE_BD = 30  #: dancer viscous damping (N s/m)
PE_WRAP = 31  #: wrap factor w
PE_FAIR = 32  #: constant (air-cylinder) load (N), pushing +x
PE_FG = 33  #: gravity component along +x (N)
PE_XMIN = 34  #: stroke lower end (m)
PE_XMAX = 35  #: stroke upper end (m)
PE_KSTOP = 36  #: end-stop contact stiffness (N/m)
PE_BSTOP = 37  #: end-stop contact damping (N s/m)
PE_FCOUL = 38  #: kinetic Coulomb friction of the dancer guide, seals and gearing (N)
PE_VSTICK = 39  #: stick band of the dancer's friction (m/s), a tolerance (friction.py)
PE_ACT = 40  #: actuator parameters from here (12 columns, see actuators.py)
PE_INVJ = 52  #: 1 / J for a roller of constant inertia
PE_WSTICK = 53  #: stick band of the bearing friction (rad/s), a tolerance
PE_FSTAT = 54  #: static friction level of the dancer (N), >= PE_FCOUL
PE_VSTRIB = 55  #: Stribeck velocity of the dancer's friction (m/s), 0: none
PE_TCOUL = 56  #: kinetic Coulomb torque of the bearings (N m)
PE_TSTAT = 57  #: static friction torque of the bearings (N m), >= PE_TCOUL
PE_WSTRIB = 58  #: Stribeck speed of the bearing friction (rad/s), 0: none
PE_RIPPLE = 59  #: 4 x (angular frequency rad/s, amplitude m/s, phase rad) of a drive's ripple
PE_DRIFT = 71  #: rms of a speed drive's random drift (m/s), 0: none
PE_DRIFT_T = 72  #: spacing of the drift's knots (s)
PE_VLIN = 73  #: velocity amplitude of the dancer's friction in linear models (m/s)
#: then the slip's columns (slip.PE_SLIP_*, from slip.PE_BASE = 74)
N_PE = slip.N_PE_SLIP
assert slip.PE_BASE == 74
N_RIPPLE_MAX = 4
N_HARM_MAX = 4

# ---------------------------------------------------------------- spans
IS_UP = 0
IS_DN = 1
IS_MOVING = 2  #: 1 when the span's length changes (dancer or runout at an end)
N_IS = 3
PS_L = 0
PS_INVL = 1  #: 1 / L
PS_NOISE = 2  #: rms of the span's broadband tension noise (N), 0: none
PS_NOISE_HOLD = 3  #: hold interval of that noise, 1 / (2 bandwidth) (s)
#: the paper's X terms ([line] x_terms, :mod:`webtension.sim.xterms`): strain rate per m of
#: travel of the dancer at the span's exit / entry (1/(m s)), 0: none; that dancer's x at
#: the operating point (m)
PS_X_DN = 4
PS_X_UP = 5
PS_X0_DN = 6
PS_X0_UP = 7
N_PS = 8

# ---------------------------------------------------------------- load cells
ILC_SPAN = 0
ILC_STATE = 1
N_ILC = 2
PLC_OMEGA = 0  #: bandwidth (rad/s)
PLC_NOISE = 1  #: noise rms (N)
PLC_RES = 2  #: resolution (N), 0 for none
N_PLC = 3

# ---------------------------------------------------------------- whole line
G_EA = 0
G_VISC = 1  #: c = eta_v * A (N s)
G_INV_EA = 2  #: 1 / EA
G_STICK = 3  #: 1 when some element has stick-slip friction (the loop's capture step runs)
G_SEED = 4  #: seed of the line's random disturbances (drift, tension noise)
G_NOISE = 5  #: 1 when some span has tension noise
G_DRIVE_DIST = 6  #: 1 when some speed drive has ripple or drift
#: then the splice's slots (webtension.sim.splice.G_SPL_*, from splice.G_BASE = 7) and
#: slip.G_SLIP (1 when some roller may slip)
N_G = slip.N_G_SLIP
assert splice.G_BASE == 7

#: Scratch floats per element the kernels need (``work``): radius, runout, its rate, mass
#: flow, the two friction directions, whether the web on it is a splice's new web, the web's
#: flow over a slip roller, and (per span) the rate of the span's length.
N_WORK = 9



class LineTables(NamedTuple):
    """The compiled line as flat tables (``CompiledLine.tables``), laid out by the constants
    above; a NamedTuple, so numba takes it as one struct and ``ie, pe, ... = tables`` unpacks.

    Parameters
    ----------
    ie : ndarray
        Int64 (elements, N_IE): IE_* columns.
    pe : ndarray
        Float (elements, N_PE): PE_* columns.
    isp : ndarray
        Int64 (spans, N_IS): IS_* columns.
    psp : ndarray
        Float (spans, N_PS): PS_* columns.
    ilc : ndarray
        Int64 (load cells, N_ILC): ILC_* columns.
    plc : ndarray
        Float (load cells, N_PLC): PLC_* columns.
    g : ndarray
        Float (N_G,): G_* entries of the whole line.
    """

    ie: np.ndarray  #: int64 (elements, N_IE): IE_* columns
    pe: np.ndarray  #: float (elements, N_PE): PE_* columns
    isp: np.ndarray  #: int64 (spans, N_IS): IS_* columns
    psp: np.ndarray  #: float (spans, N_PS): PS_* columns
    ilc: np.ndarray  #: int64 (load cells, N_ILC): ILC_* columns
    plc: np.ndarray  #: float (load cells, N_PLC): PLC_* columns
    g: np.ndarray  #: float (N_G,): G_* entries of the whole line


# ---------------------------------------------------------------- auxiliary outputs
# aux = [tension (n_spans), web speed (n_el), span length (n_spans), torque (n_el),
#        actuator force (n_el)]


# The right-hand side in five parts, called one after the other (in this order) by
# line_rhs_kernel and by the compiled loop, each compiled on its own and inlined by LLVM
# (webtension._jit.inline_always): numba's compile passes grow faster than the size of a
# function. Each part reads what the parts before it wrote to aux and work; each element's
# and span's derivatives are written by exactly one part.


@inline_always
def web_speed_kernel(x: FloatArray, ie: np.ndarray, pe: np.ndarray, isp: np.ndarray,
                     g: FloatArray, dx: FloatArray, aux: FloatArray, work: FloatArray) -> None:
    """Web speed and mass flow (v / (1 + strain on the roller)) of every element: the speeds
    into ``aux``, radius, runout, runout rate and mass flow into ``work``, the angle rates of
    out-of-round rollers into ``dx``."""
    n_el = ie.shape[0]
    n_sp = isp.shape[0]
    inv_ea = g[G_INV_EA]
    o_speed = n_sp
    # scratch: work[e] radius, work[n_el + e] runout, work[2 n_el + e] its rate,
    # work[3 n_el + e] mass flow leaving element e (no slices: they cost reference counting)
    o_ro = n_el
    o_rr = 2 * n_el
    o_fl = 3 * n_el
    for e in range(n_el):
        omega = x[ie[e, IE_OMEGA]]
        s_in = ie[e, IE_SPAN_IN]
        strain_on = x[s_in] * inv_ea if s_in >= 0 else pe[e, PE_EPS_IN]
        if ie[e, IE_SIMPLE] == 1:
            r_eff = pe[e, PE_R]
            work[e] = r_eff
            work[o_ro + e] = 0.0
            work[o_rr + e] = 0.0
        else:
            # (written inline: a call here costs more than the whole element)
            kr = ie[e, IE_RADIUS]
            r_eff = x[kr] if kr >= 0 else pe[e, PE_R]
            ro = 0.0
            rr = 0.0
            nh = ie[e, IE_NHARM]
            if nh > 0:
                theta = x[ie[e, IE_THETA]]
                dx[ie[e, IE_THETA]] = omega
                for h in range(nh):
                    c = PE_HARM + 3 * h
                    arg = pe[e, c] * theta + pe[e, c + 2]
                    ro += pe[e, c + 1] * math.sin(arg)
                    rr += pe[e, c + 1] * pe[e, c] * math.cos(arg) * omega
                r_eff += ro
            work[e] = r_eff
            work[o_ro + e] = pe[e, PE_RUNOUT] * ro
            work[o_rr + e] = pe[e, PE_RUNOUT] * rr
        v = r_eff * omega
        aux[o_speed + e] = v
        work[o_fl + e] = v / (1.0 + strain_on)


@inline_always
def _span_length(i: int, x: FloatArray, ie: np.ndarray, pe: np.ndarray, isp: np.ndarray,
                 psp: np.ndarray, work: FloatArray, o_ro: int) -> float:
    """Length of moving span ``i``: dancers at its ends and the rollers' runout."""
    up = isp[i, IS_UP]
    dn = isp[i, IS_DN]
    length = psp[i, PS_L]
    if ie[up, IE_X] >= 0:
        length += pe[up, PE_WRAP] * x[ie[up, IE_X]]
    if ie[dn, IE_X] >= 0:
        length += pe[dn, PE_WRAP] * x[ie[dn, IE_X]]
    return length + (work[o_ro + up] + work[o_ro + dn])


@inline_always
def _span_rate(i: int, x: FloatArray, ie: np.ndarray, pe: np.ndarray, isp: np.ndarray,
               work: FloatArray, o_rr: int) -> float:
    """Rate of change of span ``i``'s length, m/s."""
    up = isp[i, IS_UP]
    dn = isp[i, IS_DN]
    rate = 0.0
    if ie[up, IE_X] >= 0:
        rate += pe[up, PE_WRAP] * x[ie[up, IE_V]]
    if ie[dn, IE_X] >= 0:
        rate += pe[dn, PE_WRAP] * x[ie[dn, IE_V]]
    return rate + (work[o_rr + up] + work[o_rr + dn])


@inline_always
def span_kernel(t: float, x: FloatArray, ie: np.ndarray, pe: np.ndarray, isp: np.ndarray,
                psp: np.ndarray, g: FloatArray, dx: FloatArray, aux: FloatArray,
                work: FloatArray) -> None:
    """Spans: conservation of mass with a moving length; tensions (with their broadband
    noise, :mod:`webtension.sim.disturbances`) and lengths into ``aux`` (after
    :func:`web_speed_kernel`)."""
    n_el = ie.shape[0]
    n_sp = isp.shape[0]
    ea = g[G_EA]
    inv_ea = g[G_INV_EA]
    visc = g[G_VISC]
    o_speed = n_sp
    o_len = n_sp + n_el
    o_ro = n_el
    o_rr = 2 * n_el
    o_fl = 3 * n_el
    noisy = g[G_NOISE] > 0.5  # one test per call, not one per span (the hot loop)
    # a splice (splice.py): the spans in path order (an open line), the content before each
    # summed on the way; without one every factor is exactly 1 and the sums are not made
    mixed = g[splice.G_SPLICE] > 0.5
    paid = 0.0
    before = 0.0
    q_carry = 0.0
    if mixed:
        paid = x[int(g[splice.G_SPL_STATE])]
        q_carry = work[o_fl + isp[0, IS_UP]]
        if t >= g[splice.G_SPL_T]:  # the new web leaves the unwind with its wound strain
            q_carry = aux[o_speed + isp[0, IS_UP]] / (1.0 + g[splice.G_SPL_EPS_W])
            dx[int(g[splice.G_SPL_STATE])] = q_carry
        else:
            dx[int(g[splice.G_SPL_STATE])] = 0.0
    # roller slip (slip.py): the web's flow over each slip roller, from the lengths and
    # rates of the spans around it
    slipping = g[slip.G_SLIP] > 0.5
    o_q = 7 * n_el
    o_rate = 8 * n_el
    if slipping:
        for i in range(n_sp):
            aux[o_len + i] = _span_length(i, x, ie, pe, isp, psp, work, o_ro)
            work[o_rate + i] = _span_rate(i, x, ie, pe, isp, work, o_rr)
        slip.slip_pass_kernel(x, ie, pe, isp, ea, inv_ea, aux, work, dx, IE_SPAN_IN,
                              IE_SPAN_OUT, IS_DN, o_speed, o_len, o_rate, o_fl, o_q)
    for i in range(n_sp):
        up = isp[i, IS_UP]
        dn = isp[i, IS_DN]
        one_e = 1.0 + x[i] * inv_ea
        if isp[i, IS_MOVING] == 1:
            length = _span_length(i, x, ie, pe, isp, psp, work, o_ro)
            rate = _span_rate(i, x, ie, pe, isp, work, o_rr)
        else:
            length = psp[i, PS_L]
            rate = 0.0
        # without a splice or slip these are the plain expressions, no factor of 1 on the way
        q_up = work[o_fl + up]
        v_out = aux[o_speed + dn]  # (1 + e) times the flow leaving the span
        elastic = x[i]
        if mixed:
            m = length / one_e
            new = min(max(paid - before, 0.0), m)
            before += m
            elastic = x[i] * splice.series_factor(new, m, g[splice.G_SPL_RATIO])
            # the web leaves with the strain of the web at the exit: new once the span is full
            one_exit = 1.0 + elastic * (g[splice.G_SPL_INV_EA] if new >= m else inv_ea)
            v_out = aux[o_speed + dn] * (one_e / one_exit)
            q_up = q_carry
            q_carry = aux[o_speed + dn] / one_exit
            work[6 * n_el + dn] = 1.0 if new >= m else 0.0
        if slipping and ie[dn, slip.IE_SLIP] >= 0:
            v_out = one_e * work[o_q + dn]
        if isp[i, IS_MOVING] == 1:
            dstrain = one_e * ((rate + v_out) - one_e * q_up) / length
            if psp[i, PS_X_DN] != 0.0:  # the paper's X terms (xterms.py); 0 by default
                dstrain += psp[i, PS_X_DN] * (x[ie[dn, IE_X]] - psp[i, PS_X0_DN])
            if psp[i, PS_X_UP] != 0.0:
                dstrain += psp[i, PS_X_UP] * (x[ie[up, IE_X]] - psp[i, PS_X0_UP])
        else:
            dstrain = one_e * (v_out - one_e * q_up) * psp[i, PS_INVL]
        dx[i] = ea * dstrain
        tension = 0.0
        if x[i] > 0.0:
            tension = elastic + visc * dstrain
            if noisy and psp[i, PS_NOISE] > 0.0:
                tension += held_noise(t, psp[i, PS_NOISE], psp[i, PS_NOISE_HOLD],
                                      int(g[G_SEED]), 1000 + i)
            if tension < 0.0:
                tension = 0.0
        aux[i] = tension
        aux[o_len + i] = length


@inline_always
def load_cell_kernel(x: FloatArray, ilc: np.ndarray, plc: np.ndarray, dx: FloatArray,
                     aux: FloatArray) -> None:
    """Load cells: first-order filters of their span's tension (after :func:`span_kernel`)."""
    for c in range(ilc.shape[0]):
        k = ilc[c, ILC_STATE]
        dx[k] = plc[c, PLC_OMEGA] * (aux[ilc[c, ILC_SPAN]] - x[k])


@inline_always
def roller_kernel(t: float, x: FloatArray, u: FloatArray, ie: np.ndarray, pe: np.ndarray,
                  isp: np.ndarray, ilc: np.ndarray, g: FloatArray, dx: FloatArray,
                  aux: FloatArray, work: FloatArray) -> None:
    """Rollers, drives and rolls: torques into ``aux``, every actuator force zeroed (after
    :func:`span_kernel`). ``work[4 n_el + 2 e + 1]`` holds the direction of roller ``e``'s
    stick-slip bearing friction. A speed drive's reference carries its ripple and drift
    (:mod:`webtension.sim.disturbances`)."""
    n_el = ie.shape[0]
    n_sp = isp.shape[0]
    o_torque = 2 * n_sp + n_el
    o_force = 2 * n_sp + 2 * n_el
    disturbed = g[G_DRIVE_DIST] > 0.5
    for e in range(n_el):
        kw = ie[e, IE_OMEGA]
        omega = x[kw]
        s_in = ie[e, IE_SPAN_IN]
        s_out = ie[e, IE_SPAN_OUT]
        t_in = aux[s_in] if s_in >= 0 else 0.0
        t_out = aux[s_out] if s_out >= 0 else 0.0
        if ie[e, IE_SIMPLE] == 1:
            aux[o_torque + e] = 0.0
            aux[o_force + e] = 0.0
            dx[kw] = (pe[e, PE_R] * (t_out - t_in) - pe[e, PE_B] * omega) * pe[e, PE_INVJ]
            continue
        r_eff = work[e]
        kr = ie[e, IE_RADIUS]
        if kr >= 0:
            r_core = pe[e, PE_R]
            j_core = pe[e, PE_J]
            rhow = pe[e, PE_RHOW]
            thick = pe[e, PE_THICK]
            if g[splice.G_SPLICE] > 0.5:
                # after a splice the unwind holds the new web (a new roll if flying); the
                # rewind winds it once the front reaches it (its inertia: the old web's)
                if pe[e, PE_ROLLDIR] < 0.0 and t >= g[splice.G_SPL_T]:
                    r_core = g[splice.G_SPL_CORE_R]
                    j_core = g[splice.G_SPL_CORE_J]
                    rhow = g[splice.G_SPL_RHOW]
                    thick = g[splice.G_SPL_THICK]
                elif pe[e, PE_ROLLDIR] > 0.0 and work[6 * n_el + e] > 0.5:
                    thick = g[splice.G_SPL_THICK]
            r2 = r_eff * r_eff
            c2 = r_core * r_core
            inv_j = 1.0 / (j_core + 0.5 * math.pi * rhow * (r2 * r2 - c2 * c2))
            d_r = pe[e, PE_ROLLDIR] * thick * omega / (2.0 * math.pi)
            if pe[e, PE_ROLLDIR] < 0.0 and r_eff <= r_core and d_r < 0.0:
                d_r = 0.0
            dx[kr] = d_r
        else:
            inv_j = pe[e, PE_INVJ]

        # drive torque
        torque = 0.0
        mode = ie[e, IE_DRIVE]
        if mode == DRIVE_SPEED:
            v_ref = pe[e, PE_VREF]
            if ie[e, IE_DRIVE_INPUT] >= 0:
                v_ref += u[ie[e, IE_DRIVE_INPUT]]
            if disturbed:
                for h in range(ie[e, IE_NRIPPLE]):
                    c = PE_RIPPLE + 3 * h
                    v_ref += pe[e, c + 1] * math.sin(pe[e, c] * t + pe[e, c + 2])
                if pe[e, PE_DRIFT] > 0.0:
                    v_ref += drift_value(t, pe[e, PE_DRIFT], pe[e, PE_DRIFT_T],
                                         int(g[G_SEED]), e)
            err = v_ref / r_eff - omega
            ki_ = ie[e, IE_DRIVE_INT]
            unclipped = pe[e, PE_KP] * err + x[ki_]
            torque = unclipped
            tmax = pe[e, PE_TMAX]
            if torque > tmax:
                torque = tmax
            elif torque < -tmax:
                torque = -tmax
            if torque == unclipped or (unclipped > tmax and err < 0.0) or (
                    unclipped < -tmax and err > 0.0):
                dx[ki_] = pe[e, PE_KI] * err
            else:
                dx[ki_] = 0.0
        elif mode == DRIVE_TORQUE:
            torque = pe[e, PE_TORQUE] + pe[e, PE_SIGN] * pe[e, PE_TENSION] * r_eff
        elif mode == DRIVE_TENSION:
            lc = ie[e, IE_DRIVE_LC]
            err = pe[e, PE_TENSION] - x[ilc[lc, ILC_STATE]]
            ki_ = ie[e, IE_DRIVE_INT]
            unclipped = pe[e, PE_SIGN] * (pe[e, PE_TENSION] * r_eff + pe[e, PE_KP] * err
                                          + x[ki_])
            torque = unclipped
            tmax = pe[e, PE_TMAX]
            if torque > tmax:
                torque = tmax
            elif torque < -tmax:
                torque = -tmax
            if pe[e, PE_BRAKE] > 0.5 and torque * pe[e, PE_SIGN] < 0.0:
                torque = 0.0
            dx[ki_] = pe[e, PE_KI] * err if torque == unclipped else 0.0
        if pe[e, PE_BRAKE] > 0.5 and mode != DRIVE_TENSION:
            # a brake only opposes the rotation
            if torque * omega > 0.0:
                torque = 0.0
        aux[o_torque + e] = torque
        t_other = r_eff * (t_out - t_in) + torque - pe[e, PE_B] * omega
        if ie[e, IE_STICK_W] >= 0:
            t_other += karnopp_friction(t_other, omega, work[4 * n_el + 2 * e + 1],
                                        pe[e, PE_TCOUL], pe[e, PE_TSTAT], pe[e, PE_WSTRIB],
                                        pe[e, PE_WSTICK])
        dx[kw] = t_other * inv_j

        aux[o_force + e] = 0.0


@inline_always
def dancer_kernel(x: FloatArray, u: FloatArray, ie: np.ndarray, pe: np.ndarray,
                  isp: np.ndarray, dx: FloatArray, aux: FloatArray, work: FloatArray) -> None:
    """Dancers: translation and actuators; their forces into ``aux`` (after
    :func:`roller_kernel`, which zeroes every element's). ``work[4 n_el + 2 e]`` holds the
    direction of dancer ``e``'s stick-slip friction (:mod:`webtension.sim.friction`)."""
    n_el = ie.shape[0]
    n_sp = isp.shape[0]
    o_force = 2 * n_sp + 2 * n_el
    for e in range(n_el):
        kx = ie[e, IE_X]
        if kx < 0:
            continue
        s_in = ie[e, IE_SPAN_IN]
        s_out = ie[e, IE_SPAN_OUT]
        t_in = aux[s_in] if s_in >= 0 else 0.0
        t_out = aux[s_out] if s_out >= 0 else 0.0
        kv = ie[e, IE_V]
        pos = x[kx]
        vel = x[kv]
        force_act = 0.0
        act = ie[e, IE_ACT]
        if act == ACT_ELECTRO_MECHANICAL:
            force_act = electro_mechanical_kernel(x, u, ie[e, IE_ACT_STATE],
                                                  ie[e, IE_ACT_INPUT], pe, e,
                                                  PE_ACT, pos, vel, dx)
        elif act == ACT_ELECTRO_HYDRAULIC:
            force_act = electro_hydraulic_kernel(x, u, ie[e, IE_ACT_STATE],
                                                 ie[e, IE_ACT_INPUT], pe, e,
                                                 PE_ACT, pos, vel, dx)
        aux[o_force + e] = force_act
        if ie[e, IE_LOCKED] == 1:
            dx[kx] = 0.0
            dx[kv] = 0.0
            continue
        force = (force_act + pe[e, PE_FAIR] + pe[e, PE_FG] - pe[e, PE_K] * pos
                 - pe[e, PE_BD] * vel - pe[e, PE_WRAP] * (t_in + t_out))
        if pos > pe[e, PE_XMAX]:
            stop = -pe[e, PE_KSTOP] * (pos - pe[e, PE_XMAX]) - pe[e, PE_BSTOP] * vel
            if stop < 0.0:
                force += stop
        elif pos < pe[e, PE_XMIN]:
            stop = -pe[e, PE_KSTOP] * (pos - pe[e, PE_XMIN]) - pe[e, PE_BSTOP] * vel
            if stop > 0.0:
                force += stop
        if ie[e, IE_STICK_V] >= 0:
            # the end stop is one of the forces friction balances while stuck
            force += karnopp_friction(force, vel, work[4 * n_el + 2 * e], pe[e, PE_FCOUL],
                                      pe[e, PE_FSTAT], pe[e, PE_VSTRIB], pe[e, PE_VSTICK])
        dx[kx] = vel
        dx[kv] = force / pe[e, PE_M]


@njit
def line_rhs_kernel(t: float, x: FloatArray, u: FloatArray, ie: np.ndarray, pe: np.ndarray,
                    isp: np.ndarray, psp: np.ndarray, ilc: np.ndarray, plc: np.ndarray,
                    g: FloatArray, dx: FloatArray, aux: FloatArray, work: FloatArray) -> None:
    """Fill ``dx`` with dx/dt of the line at ``(t, x, u)`` and ``aux`` with its outputs.

    ``work`` is scratch space of at least ``N_WORK n_elements`` floats. (The compiled loop
    calls the five parts itself, see above, and sets the friction directions once per step.)
    """
    if g[G_STICK] > 0.5:
        friction.slip_direction_kernel(x, ie, pe, IE_STICK_V, PE_VSTICK, PE_WSTICK, work,
                                       4 * ie.shape[0])
    web_speed_kernel(x, ie, pe, isp, g, dx, aux, work)
    span_kernel(t, x, ie, pe, isp, psp, g, dx, aux, work)
    load_cell_kernel(x, ilc, plc, dx, aux)
    roller_kernel(t, x, u, ie, pe, isp, ilc, g, dx, aux, work)
    dancer_kernel(x, u, ie, pe, isp, dx, aux, work)


# numba caches this kernel keyed on this file only; it inlines the actuators' kernels (the
# parts themselves are not cached on their own: webtension._jit.inline_always)
drop_stale_cache(python_function(line_rhs_kernel), "physics.line_rhs_kernel",
                 (actuators.__file__, disturbances.__file__, friction.__file__,
                  splice.__file__, slip.__file__))


def line_rhs_python(t: float, x: FloatArray, u: FloatArray, tables: tuple[np.ndarray, ...]
                    ) -> tuple[FloatArray, FloatArray]:
    """Evaluate the right-hand side once from Python; returns ``(dx, aux)``.

    Parameters
    ----------
    t : float
        Time, s.
    x : ndarray
        State vector.
    u : ndarray
        Input vector.
    tables : tuple of ndarray
        ``(ie, pe, isp, psp, ilc, plc, g)`` from :meth:`CompiledLine.tables`.
    """
    ie, pe, isp, psp, ilc, plc, g = tables
    dx = np.zeros_like(x)
    aux = np.zeros(2 * isp.shape[0] + 3 * ie.shape[0])
    work = np.zeros(N_WORK * ie.shape[0])
    line_rhs_kernel(t, x, u, ie, pe, isp, psp, ilc, plc, g, dx, aux, work)
    return dx, aux

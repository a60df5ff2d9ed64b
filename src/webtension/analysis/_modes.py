"""Frequency responses, closed-loop poles and the plant modes the loop cannot move.

Private; the public names are re-exported by :mod:`webtension.analysis.closed_loop`.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import control
import numpy as np
from numpy.typing import ArrayLike

from webtension.core.types import ComplexArray, FloatArray
from webtension.errors import ParameterError

if TYPE_CHECKING:  # pragma: no cover
    pass

from webtension.analysis._common import LTI, as_ss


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
    # Named apart from the transfer-function branch's ``out``: mypy types a name by its first
    # assignment in the function, and that one is real.
    values: ComplexArray = np.empty(len(z), dtype=np.complex128)
    try:
        # One batched LAPACK call (the same gesv per frequency as the loop below).
        x_all = np.linalg.solve(mats, rhs)
    except np.linalg.LinAlgError:
        pass  # a pole on the evaluation point: frequency by frequency, inf there
    else:
        values[:] = (c[None, :, :] @ x_all)[:, 0, 0] + d
        return values
    for i in range(len(z)):
        try:
            x = np.linalg.solve(mats[i], rhs[i])
            values[i] = (c @ x)[0, 0] + d
        except np.linalg.LinAlgError:
            values[i] = complex(np.inf, 0.0)
    return values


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
    ctrl = as_ss(controller, "controller")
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
                     rate: float = DRIFT_RATE, rtol: float = 1e-5,
                     open_poles: ArrayLike | None = None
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
    open_poles : array_like of complex, optional
        The eigenvalues of ``plant_d.A``, when the caller has them already (a gain search
        asks for the same plant hundreds of times).

    Returns
    -------
    (ndarray, ndarray)
        The remaining poles and the drift poles.
    """
    poles = np.asarray(moved, dtype=complex).ravel()
    ts = float(plant_d.dt)
    if open_poles is None:
        a = np.asarray(plant_d.A, dtype=float)
        open_poles = np.linalg.eigvals(a) if a.size else np.zeros(0)
    ol = np.asarray(open_poles, dtype=complex).ravel()
    r = np.abs(poles)
    with np.errstate(divide="ignore"):
        candidate = (r >= 1.0 - 1e-9) & (np.log(np.maximum(r, 1e-300)) / ts < rate)
    is_drift = np.zeros(poles.size, dtype=bool)
    if ol.size:
        for i in np.flatnonzero(candidate):  # only the poles on or outside the unit circle
            is_drift[i] = float(np.min(np.abs(ol - poles[i]))) <= rtol * max(1.0, r[i])
    return poles[~is_drift].astype(complex), poles[is_drift].astype(complex)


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
    ol = np.asarray(open_loop, dtype=complex).ravel()
    is_hidden = np.zeros(cl.size, dtype=bool)
    if ol.size and cl.size:
        # Greedy, in the order of the closed-loop poles, each open-loop pole used once: the
        # nearest unused one (an argmin over the distances with the used ones masked out).
        dist = np.abs(cl[:, None] - ol[None, :])
        tol = rtol * np.maximum(1.0, np.abs(cl))
        used = np.zeros(ol.size, dtype=bool)
        for i in np.flatnonzero(np.min(dist, axis=1) <= tol):
            row = np.where(used, np.inf, dist[i])
            j = int(np.argmin(row))
            if row[j] <= tol[i]:
                is_hidden[i], used[j] = True, True
    return cl[~is_hidden].astype(complex), cl[is_hidden].astype(complex)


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

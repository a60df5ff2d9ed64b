"""Numerical stability of a fixed step: the line's Jacobian and the method's amplification.

>>> from webtension.sim import load_line
>>> plant = load_line("osu").compile()
>>> check_step(plant, 1e-3) > 1e-3
True
"""

from __future__ import annotations

import hashlib
import math

import numpy as np

from webtension.core.types import FloatArray
from webtension.errors import ParameterError
from webtension.sim.compiled import CompiledLine

__all__ = ["amplification", "check_step", "jacobian"]


def jacobian(plant: CompiledLine, x: FloatArray | None = None, u: FloatArray | None = None,
             *, t: float = 0.0) -> FloatArray:
    """Finite-difference Jacobian d(dx/dt)/dx of the line (central differences).

    Parameters
    ----------
    plant : CompiledLine
        The compiled line.
    x, u : ndarray, optional
        Where (default: the operating point).
    t : float
        Time, s.
    """
    x = plant.x0 if x is None else np.asarray(x, dtype=float)
    u = plant.u0 if u is None else np.asarray(u, dtype=float)
    plant = plant.without_dancer_friction()  # at rest, stick-slip has no small-signal slope
    n = x.shape[0]
    jac = np.zeros((n, n))
    for i in range(n):
        h = 1e-6 * max(1.0, abs(x[i]))
        xp = x.copy()
        xm = x.copy()
        xp[i] += h
        xm[i] -= h
        jac[:, i] = (plant.rhs(t, xp, u)[0] - plant.rhs(t, xm, u)[0]) / (2 * h)
    return jac


def amplification(z: complex | np.ndarray, method: str = "rk4") -> np.ndarray:
    """Stability function |R(z)| of the method for ``z = lambda dt``.

    Parameters
    ----------
    z : complex or ndarray
        Eigenvalue times step.
    method : str
        ``"rk4"`` or ``"euler"``.

    Examples
    --------
    >>> float(amplification(-1.0, "euler"))
    0.0
    >>> bool(amplification(2.0j, "rk4") < 1.0)
    True
    """
    z = np.asarray(z, dtype=complex)
    if method == "euler":
        return np.abs(1.0 + z)
    return np.abs(1.0 + z + z ** 2 / 2.0 + z ** 3 / 6.0 + z ** 4 / 24.0)


_EIGENVALUES: dict[bytes, np.ndarray] = {}


def _eigenvalues(plant: CompiledLine) -> np.ndarray:
    """Eigenvalues of the Jacobian at the operating point, remembered per line in this process
    (a sweep or a study simulates the same line many times; each Jacobian costs 2n rhs calls)."""
    digest = hashlib.sha256()
    for array in (*plant.tables, plant.x0, plant.u0):
        digest.update(np.ascontiguousarray(array).tobytes())
    key = digest.digest()
    if key not in _EIGENVALUES:
        if len(_EIGENVALUES) > 256:
            _EIGENVALUES.clear()
        jac = jacobian(plant)
        if not np.all(np.isfinite(jac)):
            # Every value passed its own range yet their combination overflows (or divides by
            # ~0) at the operating point: say so instead of numpy's LinAlgError.
            rows = sorted({plant.state_names[i] for i in np.nonzero(~np.isfinite(jac))[0]})
            where = f" (the derivatives of {', '.join(rows[:4])})"
            raise ParameterError("line", "its values",
                                 f"a line whose dynamics at its operating point are finite"
                                 f"{where}: check the web, roller and dancer values")
        _EIGENVALUES[key] = np.linalg.eigvals(jac)
    return _EIGENVALUES[key]


def check_step(plant: CompiledLine, dt: float, method: str = "rk4") -> float:
    """Check that every mode of the line at its operating point is stable with step ``dt``.

    A mode ``lambda`` is accepted when the method's amplification ``|R(lambda dt)|`` does not
    exceed the exact one ``|exp(lambda dt)|`` (or 1) by more than 1e-6.

    Parameters
    ----------
    plant : CompiledLine
        The compiled line.
    dt : float
        Plant step, s.
    method : str
        Integration method.

    Returns
    -------
    float
        The largest step that passes (bisection), s.
    """
    eig = _eigenvalues(plant)

    def ok(step: float) -> bool:
        z = eig * step
        bound = np.maximum(1.0, np.abs(np.exp(z))) + 1e-6
        return bool(np.all(amplification(z, method) <= bound))

    lo, hi = 0.0, 1.0
    if ok(hi):
        lo = hi
    else:
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            if ok(mid):
                lo = mid
            else:
                hi = mid
    if not ok(dt):
        z = eig * dt
        worst = int(np.argmax(amplification(z, method) - np.maximum(1.0, np.abs(np.exp(z)))))
        raise ParameterError("dt", dt, f"<= {lo:.3g} s: the line's mode at "
                             f"{abs(eig[worst]) / (2 * math.pi):.4g} Hz is unstable with "
                             f"{method} at this step")
    return lo

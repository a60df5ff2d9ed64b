"""The one exact zero-order-hold discretization, on a balanced matrix exponential.

``x(t+h) = A_d x(t) + B_d u`` for ``u`` held constant over the step, with
``[[A_d, B_d], [0, I]] = expm(h [[A, B], [0, 0]])``. The augmented matrix is balanced first
(a diagonal similarity of powers of two, LAPACK ``gebal``, exact in floating point): plants with
inputs in very different units (N and m/s) otherwise give an augmented matrix of huge norm and a
slow, less accurate scaling-and-squaring. The LTI loop simulator, the batch simulator and the
closed-loop analysis all discretize here.

Examples
--------
>>> import numpy as np
>>> ad, bd = zoh_discretize([[-1.0]], [[1.0]], 0.5)
>>> bool(np.isclose(ad[0, 0], np.exp(-0.5))), bool(np.isclose(bd[0, 0], 1 - np.exp(-0.5)))
(True, True)
"""

from __future__ import annotations

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike

from webtension.core.types import FloatArray

__all__ = ["balanced_expm", "zoh_discretize"]


def balanced_expm(matrix: FloatArray) -> FloatArray:
    """``expm(matrix)`` computed on a balanced similar matrix.

    A diagonal similarity ``D`` of powers of two (LAPACK ``gebal``, so applying it is exact in
    floating point) makes rows and columns of comparable norm: ``expm(M) = D expm(D⁻¹ M D)
    D⁻¹``.

    Parameters
    ----------
    matrix : ndarray
        Square matrix (n, n), or a stack of them (P, n, n), each balanced on its own.

    Returns
    -------
    ndarray
        Its matrix exponential, same shape.

    See Also
    --------
    zoh_discretize : the discretization built on it.

    Examples
    --------
    >>> m = np.array([[0.0, 1e9], [0.0, -1.0]])
    >>> bool(np.allclose(balanced_expm(m), scipy.linalg.expm(m), rtol=1e-12))
    True
    """
    mats = np.asarray(matrix, dtype=np.float64)
    if mats.ndim == 2:
        balanced, (scale, _) = scipy.linalg.matrix_balance(mats, permute=False, separate=True)
        phi = scipy.linalg.expm(balanced)
        return np.asarray(phi * scale[:, None] / scale[None, :], dtype=np.float64)
    stack = mats.copy()
    scales = np.ones(stack.shape[:2])
    for p in range(stack.shape[0]):
        stack[p], (scales[p], _) = scipy.linalg.matrix_balance(stack[p], permute=False,
                                                               separate=True)
    phi = scipy.linalg.expm(stack)  # one batched call for the whole stack
    return np.asarray(phi * scales[:, :, None] / scales[:, None, :], dtype=np.float64)


def zoh_discretize(a: ArrayLike, b: ArrayLike, h: float) -> tuple[FloatArray, FloatArray]:
    """Exact zero-order-hold discretization over a step ``h``.

    Parameters
    ----------
    a, b : array_like
        Continuous ``A`` (n, n) and ``B`` (n, m), or stacks of them, shapes (P, n, n) and
        (P, n, m), discretized in one batched matrix exponential.
    h : float
        Step, s.

    Returns
    -------
    ad, bd : ndarray
        ``x(t+h) = ad x(t) + bd u`` for ``u`` constant over the step (C-contiguous; stacked
        when the input was).

    See Also
    --------
    balanced_expm : the matrix exponential used.
    webtension.sim.lti.simulate_loop : the loop simulator that steps ``ad, bd``.

    References
    ----------
    .. [1] C. F. Van Loan, "Computing integrals involving the matrix exponential", IEEE Trans.
       Automatic Control 23 (1978) 395-404.

    Examples
    --------
    Two first-order plants at once:

    >>> ad, bd = zoh_discretize(np.array([[[-1.0]], [[-2.0]]]), np.ones((2, 1, 1)), 0.5)
    >>> np.round(ad[:, 0, 0], 6).tolist()
    [0.606531, 0.367879]
    """
    a_arr = np.asarray(a, dtype=np.float64)
    b_arr = np.asarray(b, dtype=np.float64)
    if a_arr.ndim < 3:
        a_arr = np.atleast_2d(a_arr)[None]
        b_arr = np.atleast_2d(b_arr)[None]
        stacked = False
    else:
        stacked = True
    n_sets, n, _ = a_arr.shape
    m = b_arr.shape[2]
    aug = np.zeros((n_sets, n + m, n + m))
    aug[:, :n, :n] = a_arr * h
    aug[:, :n, n:] = b_arr * h
    phi = balanced_expm(aug if stacked else aug[0])
    if not stacked:
        phi = phi[None]
    ad = np.ascontiguousarray(phi[:, :n, :n])
    bd = np.ascontiguousarray(phi[:, :n, n:])
    return (ad, bd) if stacked else (ad[0], bd[0])

"""A disturbance spectrum given to the design tools: (frequency, amplitude) lines, validated."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from webtension.errors import ParameterError


def spectrum_lines(spectrum: Any) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Frequencies (Hz) and amplitudes of a disturbance spectrum.

    Parameters
    ----------
    spectrum : array_like
        ``(freq_hz, amplitude)`` pairs: frequencies > 0 Hz, amplitudes >= 0, not all zero.

    Returns
    -------
    freq_hz, amplitude : ndarray
        Copies of the two columns.

    Examples
    --------
    >>> spectrum_lines([(0.74, 2.0), (1.48, 0.5)])[0]
    array([0.74, 1.48])
    """
    pairs = np.asarray(spectrum, dtype=float)
    if pairs.ndim != 2 or pairs.shape[1] != 2 or pairs.shape[0] == 0:
        raise ParameterError("spectrum", spectrum, "a list of (freq_hz, amplitude) pairs")
    if np.any(pairs[:, 0] <= 0) or np.any(pairs[:, 1] < 0) or not np.all(np.isfinite(pairs)):
        raise ParameterError("spectrum", spectrum, "frequencies > 0 Hz and amplitudes >= 0")
    if not pairs[:, 1].sum() > 0:
        raise ParameterError("spectrum", spectrum, "at least one amplitude > 0")
    return pairs[:, 0].copy(), pairs[:, 1].copy()

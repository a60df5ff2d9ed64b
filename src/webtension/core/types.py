"""Array aliases shared by every module (each alias is defined here and nowhere else).

Examples
--------
>>> import numpy as np
>>> from webtension.core.types import FloatArray
>>> x: FloatArray = np.zeros(3)
>>> x.dtype
dtype('float64')
"""

from __future__ import annotations

from typing import TypeAlias

import numpy as np
from numpy.typing import NDArray

__all__ = ["BoolArray", "ComplexArray", "FloatArray", "IntArray"]

FloatArray: TypeAlias = NDArray[np.float64]  #: float64 array of any shape
ComplexArray: TypeAlias = NDArray[np.complex128]  #: complex128 array of any shape
IntArray: TypeAlias = NDArray[np.int64]  #: int64 array of any shape
BoolArray: TypeAlias = NDArray[np.bool_]  #: boolean array of any shape

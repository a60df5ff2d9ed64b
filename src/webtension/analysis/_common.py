"""Helpers shared by the closed-loop modules (private to :mod:`webtension.analysis`)."""

from __future__ import annotations

import math
import warnings
from typing import TYPE_CHECKING, Any, TypeAlias

import control
import numpy as np

from webtension.core.contract import check_sample_period
from webtension.errors import ParameterError

if TYPE_CHECKING:  # pragma: no cover
    pass


LTI: TypeAlias = control.TransferFunction | control.StateSpace


def as_ss(system: Any, name: str) -> control.StateSpace:
    if isinstance(system, control.StateSpace):
        return system
    if isinstance(system, control.TransferFunction):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # scipy's BadCoefficients on leading zeros
            return control.ss(system)
    raise ParameterError(name, type(system).__name__,
                         "a control.TransferFunction or control.StateSpace")


def sample_period_of(value: float) -> float:
    return check_sample_period(value)


def finite(name: str, value: float) -> float:
    if not isinstance(value, int | float | np.floating | np.integer) or not math.isfinite(value):
        raise ParameterError(name, value, "a finite number")
    return float(value)

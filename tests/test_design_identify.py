"""Identification of EA, M, b, k from a log with known excitation, with confidence intervals."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import signal

from webtension.design.identify import identify_passive
from webtension.errors import ParameterError

L1, L2 = 1.0, 1.0
TRUE = {"EA": 2000.0, "mass": 2.0, "damping": 15.0, "spring": 800.0}  # a soft web: k ~ K/5


def _log(noise: float, seed: int, n: int = 6000, fs: float = 400.0
         ) -> tuple[np.ndarray, ...]:
    t = np.arange(n) / fs
    rng = np.random.default_rng(seed)
    w = sum(np.sin(2 * np.pi * f * t + rng.uniform(0, 6)) for f in (1.1, 3.7, 6.9, 11.3, 17.0))
    K = TRUE["EA"] * (1 / L1 + 1 / L2)
    sys = signal.lti([-1.0], [TRUE["mass"], TRUE["damping"], TRUE["spring"] + K])
    _, x, _ = signal.lsim(sys, w, t)
    e = K * x + w
    x_meas = x + noise * np.std(x) * rng.standard_normal(n)
    e_meas = e + noise * np.std(e) * rng.standard_normal(n)
    return t, w, x_meas, e_meas


def test_noise_free_log_recovers_the_parameters() -> None:
    t, w, x, e = _log(0.0, 1)
    fit = identify_passive(t, w, x, e, L1=L1, L2=L2)
    assert fit.success
    for name, value in TRUE.items():
        assert fit.values[name] == pytest.approx(value, rel=5e-3)


@pytest.mark.parametrize("seed", [2, 3, 4])
def test_noisy_log_true_values_inside_the_confidence_intervals(seed: int) -> None:
    t, w, x, e = _log(0.05, seed)
    fit = identify_passive(t, w, x, e, L1=L1, L2=L2)
    for name, value in TRUE.items():
        lo, hi = fit.ci95[name]
        # 95 % intervals: allow a little beyond (3 sigma) so the test is not flaky.
        assert abs(fit.values[name] - value) <= 1.53 * (hi - lo), name
        assert fit.std[name] > 0
        assert fit.values[name] == pytest.approx(value, rel=0.05)
    assert fit.residual_rms["position_m"] == pytest.approx(0.05 * np.std(x), rel=0.2)


def test_more_noise_gives_wider_intervals() -> None:
    quiet = identify_passive(*_log(0.01, 5), L1=L1, L2=L2)
    loud = identify_passive(*_log(0.1, 5), L1=L1, L2=L2)
    for name in TRUE:
        assert loud.std[name] > 3 * quiet.std[name]


def test_without_tension_only_k_plus_K_is_identified() -> None:
    t, w, x, _ = _log(0.0, 6)
    fit = identify_passive(t, w, x, L1=L1, L2=L2)
    assert math.isnan(fit.values["EA"]) and math.isnan(fit.std["EA"])
    K = TRUE["EA"] * (1 / L1 + 1 / L2)
    assert fit.values["spring"] == pytest.approx(TRUE["spring"] + K, rel=5e-3)
    assert fit.values["mass"] == pytest.approx(TRUE["mass"], rel=5e-3)
    assert fit.as_dict()["values"]["EA"] is None  # type: ignore[index]


@pytest.mark.parametrize(("kwargs", "field"), [
    ({"t": np.arange(10.0)}, "excitation"),
    ({"excitation": np.zeros(200)}, "excitation"),
    ({"t": np.r_[np.arange(199.0), 500.0]}, "t"),
    ({"L1": -1.0}, "L1/L2"),
])
def test_bad_input(kwargs: dict[str, object], field: str) -> None:
    base: dict[str, object] = {"t": np.arange(200) / 100.0,
                               "excitation": np.sin(np.arange(200.0)),
                               "position": np.sin(np.arange(200.0)), "L1": 1.0, "L2": 1.0}
    base.update(kwargs)
    with pytest.raises(ParameterError) as info:
        identify_passive(**base)  # type: ignore[arg-type]
    assert info.value.field == field

"""The gain search's short cuts decide exactly as the full verdict (design/_tuning_search.py).

The search asks for thousands of closed-loop verdicts: ``matrix_settling(verdict_only=True)``
refuses a loop at once when a pole outside the unit circle is neither a hidden mode nor a slow
drift, and ``_VERDICTS`` remembers each gain pair's radius and settling verdict per discrete
plant, shared by the bounds of a ladder and by the search without the settling rule. Each
short cut must give the answer the full computation gives: checked on random plants with
hidden and drifting modes, and on the tuners' results with the cache cold and warm.
"""

from __future__ import annotations

import control
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from webtension.analysis.closed_loop import (
    UNIT_CIRCLE_MARGIN,
    ActuatorLag,
    hidden_plant_modes,
    matrix_settling,
)
from webtension.design import _tuning_search
from webtension.design.tuning import MarginSpec, tune_imc, tune_pi
from webtension.errors import UnstableDesignError
from webtension.model.paper_active import active_transfer_functions
from webtension.model.presets import osu_section

TS = 1e-3


def _plant(seed: int) -> control.StateSpace:
    """A random discrete plant with an uncontrollable mode and a mode just outside |z| = 1."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(2, 6))
    radii = rng.uniform(0.3, 0.999, n)
    a = np.diag(radii)
    a[0, 0] = 1.0 + rng.choice([0.0, 1e-7, 1e-3])  # marginal, a slow drift or unstable
    hidden = rng.uniform(0.5, 1.002)  # a mode the command does not reach
    a_full = np.zeros((n + 1, n + 1))
    a_full[:n, :n] = a
    a_full[n, n] = hidden
    b = np.concatenate([rng.uniform(0.1, 1.0, n), [0.0]]).reshape(-1, 1)
    c = rng.uniform(-1.0, 1.0, (1, n + 1))
    return control.ss(a_full, b, c, [[0.0]], dt=TS)


@settings(max_examples=200, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), kp=st.floats(-5.0, 5.0), ki=st.floats(-50.0, 50.0),
       scale=st.sampled_from([None, 0.05, 5.0]))
def test_the_verdict_only_refusal_is_the_full_verdict(seed: int, kp: float, ki: float,
                                                      scale: float | None) -> None:
    plant = _plant(seed)
    pm = tuple(np.asarray(m, dtype=float) for m in (plant.A, plant.B, plant.C, plant.D))
    ctrl = (np.array([[1.0]]), np.array([[1.0]]), np.array([[ki * TS]]),
            np.array([[kp + ki * TS]]))
    hidden = hidden_plant_modes(plant)
    full, _ = matrix_settling(plant, ctrl, time_scale_s=scale, plant_hidden=hidden, plant=pm)
    fast, _ = matrix_settling(plant, ctrl, time_scale_s=scale, plant_hidden=hidden, plant=pm,
                              open_poles=np.linalg.eigvals(pm[0]), verdict_only=True)
    assert fast.stable == full.stable
    if fast.radius != full.radius:  # only a refusal may report a lower bound of the radius
        assert not fast.stable
        assert 1.0 - UNIT_CIRCLE_MARGIN <= fast.radius <= full.radius


def _paper_plant() -> control.TransferFunction:
    return active_transfer_functions(osu_section())["U_to_T2"]


def _gains(kind: str, ms: float, time_scale: float | None) -> tuple[float, float] | str:
    plant = _paper_plant()
    try:
        if kind == "pi":
            res = tune_pi(plant, sample_period=TS, margins=MarginSpec(max_sensitivity=ms),
                          actuator=ActuatorLag(7.0), time_scale_s=time_scale)
            return res.kp, res.ki
        res = tune_imc(plant, frequency_hz=2.0, sample_period=TS,
                       margins=MarginSpec(max_sensitivity=ms), actuator=ActuatorLag(7.0),
                       time_scale_s=time_scale)
        return res.kp, res.kimc
    except UnstableDesignError as exc:
        return str(exc)


@pytest.mark.parametrize("kind", ["pi", "imc"])
def test_a_warm_cache_gives_the_cold_result(kind: str) -> None:
    time_scale = 4.23
    ladder = [(1.6, time_scale), (2.0, time_scale), (1.6, None)]
    cold = []
    for ms, scale in ladder:
        _tuning_search._VERDICTS.clear()
        cold.append(_gains(kind, ms, scale))
    _tuning_search._VERDICTS.clear()
    warm = [_gains(kind, ms, scale) for ms, scale in ladder]
    assert warm == cold
    # The warm ladder filled the cache (the short cut was exercised, not bypassed).
    assert any(radii for radii, _ in _tuning_search._VERDICTS.values())

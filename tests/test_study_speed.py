"""The study engine's design speed-ups change no design (issue 18, item 7).

Each shortcut is checked against the computation it replaces: the vectorised mode matching
against the greedy loop it replaced, the numpy realizations against python-control's transfer
functions, the once-checked bisection against the bisection checking at every step.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from webtension.analysis.closed_loop import (
    discretize_plant,
    imc_matrices,
    imc_transfer_function,
    loop_stability,
    matrix_settling,
    pi_matrices,
    pi_transfer_function,
    slow_drift_modes,
    split_hidden_modes,
)
from webtension.experiments import standard
from webtension.experiments.ensemble_fife import point_line
from webtension.experiments.ensemble_lines import FIFE_PRIORS, OSU_PRIORS, nominal, osu_sample


def _greedy_reference(closed: np.ndarray, open_loop: np.ndarray, rtol: float = 1e-7
                      ) -> tuple[list[complex], list[complex]]:
    """split_hidden_modes as it was written before the speed-up (a list and pops)."""
    ol = list(open_loop)
    moved, hidden = [], []
    for p in closed:
        if ol:
            dist = np.abs(np.asarray(ol) - p)
            j = int(np.argmin(dist))
            if dist[j] <= rtol * max(1.0, abs(p)):
                hidden.append(complex(p))
                ol.pop(j)
                continue
        moved.append(complex(p))
    return moved, hidden


_pole = st.tuples(st.floats(-1.2, 1.2), st.floats(-1.2, 1.2))


@settings(max_examples=200, deadline=None)
@given(st.lists(_pole, min_size=0, max_size=12), st.lists(st.integers(0, 11), max_size=8),
       st.lists(_pole, min_size=0, max_size=4), st.floats(0.0, 2e-7))
def test_mode_matching_is_the_greedy_loop(open_parts: list[tuple[float, float]],
                                          reuse: list[int],
                                          extra: list[tuple[float, float]],
                                          shift: float) -> None:
    ol = np.array([complex(a, b) for a, b in open_parts], dtype=complex)
    # Closed-loop poles: some repeat open-loop ones (shifted by up to 2 rtol), some do not.
    chosen = [ol[i % ol.size] + shift for i in reuse] if ol.size else []
    cl = np.array(chosen + [complex(a, b) for a, b in extra], dtype=complex)
    moved, hidden = split_hidden_modes(cl, ol)
    ref_moved, ref_hidden = _greedy_reference(cl, ol)
    assert moved.tolist() == ref_moved and hidden.tolist() == ref_hidden


def _osu_plant() -> tuple[object, float]:
    line = osu_sample(nominal(OSU_PRIORS), speed=0.284)
    from webtension.analysis.closed_loop import line_plant

    plant = line_plant(line)
    return discretize_plant(plant.system, 1e-3), plant.time_scale_s


def test_drift_modes_with_the_open_poles_given_are_the_same() -> None:
    plant_d, _ = _osu_plant()
    poles = np.linalg.eigvals(np.asarray(plant_d.A, dtype=float))
    closed = np.concatenate([poles[:5] * (1 + 1e-7), [1.0000001, 0.5, 1.2]])
    a = slow_drift_modes(closed, plant_d)
    b = slow_drift_modes(closed, plant_d, open_poles=poles)
    assert all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))


@pytest.mark.parametrize("kind", ["pi", "p", "imc"])
def test_numpy_realizations_are_the_transfer_functions(kind: str) -> None:
    ts, f = 1e-3, 5.5
    kp, k2 = 3e-4, 2e-3
    if kind == "imc":
        m, tf = imc_matrices(kp, k2, f, ts), imc_transfer_function(kp, k2, f, ts)
    else:
        k2 = k2 if kind == "pi" else 0.0
        m, tf = pi_matrices(kp, k2, ts), pi_transfer_function(kp, k2, ts)
    a, b, c, d = m
    for zk in np.exp(2j * np.pi * np.array([0.3, 2.0, 40.0]) * ts):
        direct = d[0, 0] + (c @ np.linalg.solve(zk * np.eye(a.shape[0]) - a, b))[0, 0] \
            if a.size else d[0, 0]
        assert direct == pytest.approx(complex(tf(zk)), rel=1e-9)
    plant_d, scale = _osu_plant()
    for g in np.geomspace(1e-6, 1.0, 9):
        gm = (imc_matrices(kp, k2 * g, f, ts) if kind == "imc"
              else pi_matrices(kp * g, k2 * g, ts))
        gt = (imc_transfer_function(kp, k2 * g, f, ts) if kind == "imc"
              else pi_transfer_function(kp * g, k2 * g, ts))
        fast, _ = matrix_settling(plant_d, gm, time_scale_s=scale)
        slow = loop_stability(gt, plant_d, time_scale_s=scale)[0]
        assert fast.stable == slow


def _designs(line: object, frequency_hz: float, exhaustive: bool) -> list[tuple[float, ...]]:
    d = standard.LinearDesign.of_line(line, exhaustive=exhaustive)
    pi = d.tune_pi()
    imc = d.tune_imc(frequency_hz)
    stc = d.tune_stc(pi)
    return [(x.kp, x.ki, x.kimc, x.frequency_hz, float(x.feasible)) for x in (pi, imc, stc)]


@pytest.mark.parametrize("draw", range(4))
def test_the_once_checked_bisection_gives_the_same_designs(draw: int) -> None:
    rng = np.random.default_rng(draw)
    params = {p.name: (p.a + (p.b - p.a) * rng.uniform()) for p in FIFE_PRIORS}
    for point, f in (("300fpm", 5.5), ("700fpm-paper-7.5Hz", 7.5)):
        line = point_line(params, point, draw)
        fast, slow = _designs(line, f, False), _designs(line, f, True)
        assert fast == slow
        assert all(math.isfinite(v) for v in fast[0][:2])  # a PI was found: not vacuous

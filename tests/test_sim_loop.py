"""The compiled loop on named state: its right-hand side mode and chunk boundaries."""

from __future__ import annotations

import warnings

import numpy as np

from webtension.control.pi import PaperPI
from webtension.sim import SimOptions, load_line, simulate
from webtension.sim import physics as ph
from webtension.sim.loop import evaluate_rhs


def test_rhs_mode_equals_the_standalone_kernel() -> None:
    plant = load_line("fife").compile()
    rng = np.random.default_rng(2)
    for _ in range(3):
        x = plant.x0 * (1 + 1e-3 * rng.standard_normal(plant.n_states))
        u = 1e-3 * rng.standard_normal(plant.u0.shape[0])
        dx, aux = evaluate_rhs(0.37, x, u, plant.tables)
        dx_ref, aux_ref = ph.line_rhs_python(0.37, x, u, plant.tables)
        assert np.array_equal(dx, dx_ref) and np.array_equal(aux, aux_ref)
        assert np.array_equal(plant.rhs(0.37, x, u)[0], dx_ref)
    bad = plant.x0.copy()
    bad[0] = np.nan  # the loop stops on a non-finite state: the reference path answers
    got, ref = plant.rhs(0.0, bad, plant.u0), ph.line_rhs_python(0.0, bad, plant.u0, plant.tables)
    assert all(np.array_equal(a, b, equal_nan=True) for a, b in zip(got, ref, strict=True))


def test_held_measurement_is_recorded_across_chunk_boundaries() -> None:
    # 3 ms samples do not divide the 20 000-step chunks: the steps after a chunk boundary
    # record the measurement held since the last sample (it was 0 N before the named state)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        result = simulate(load_line("fife"), PaperPI(kp=3e-3, ki=3e-2, sample_period=3e-3),
                          duration=41.0, options=SimOptions(record_every=1))
    meas = result["control.measurement_N"]
    assert np.all(meas > 60.0)
    for k in (20000, 40000):  # held from the samples at 19998 and 39999
        assert meas[k] == meas[k - 2 if k == 20000 else k - 1]

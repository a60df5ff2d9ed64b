"""The compiled loop on named state: its right-hand side mode and chunk boundaries."""

from __future__ import annotations

import platform
import sys
import warnings

import numpy as np
import pytest

from webtension._jit import HAVE_NUMBA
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
    for k in (0, 5, plant.n_states - 1):  # the loop stops on a non-finite state (any of them:
        bad = plant.x0.copy()  # it once looked at the first only): the reference path answers
        bad[k] = np.nan
        got = plant.rhs(0.0, bad, plant.u0)
        ref = ph.line_rhs_python(0.0, bad, plant.u0, plant.tables)
        assert np.isnan(got[0]).any()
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


def _digest(*arrays: np.ndarray) -> str:
    import hashlib

    h = hashlib.sha256()
    for a in arrays:
        h.update(np.ascontiguousarray(a, dtype=float).tobytes())
    return h.hexdigest()[:16]


def _pinned_runs() -> dict[str, str]:
    from webtension.control.registry import make_controller
    from webtension.sim.stability import jacobian

    fife, osu = load_line("fife"), load_line("osu")
    pi = make_controller("pi", kp=0.002, ki=0.02, sample_period=1e-3)
    out = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        r = simulate(fife, duration=1.0)
        out["fife"] = _digest(r.time, r.data)
        r = simulate(osu, pi, duration=2.0, options=SimOptions(switch_on_time=0.5, seed=4))
        out["osu_pi"] = _digest(r.time, r.data)
        r = simulate(osu, duration=1.0, options=SimOptions(
            speed_profile=((0.2, 0.28), (0.6, 1.0)), seed=2))
        out["osu_profile"] = _digest(r.time, r.data)
        r = simulate(fife, duration=0.02, options=SimOptions(method="euler", dt=2e-6,
                                                             record_every=7))
        out["fife_euler"] = _digest(r.time, r.data)
    plant = fife.compile()
    out["fife_rhs_jacobian"] = _digest(*plant.rhs(0.1, plant.x0, plant.u0), jacobian(plant))
    return out


#: sha256 (first 16 hex digits) of the float64 bytes of each run's records, as computed by
#: numba on x86-64 Linux. They pin the engine's results bit for bit: a change meant only to
#: speed up or restructure the loop must leave them as they are. A change of the physics or
#: of the loop's arithmetic changes them on purpose: then update them, saying so.
PINNED = {
    "fife": "a2deda9f96deccf3",
    "osu_pi": "ed8852fbf63c3237",
    "osu_profile": "f02cd52364f9c746",
    "fife_euler": "e20017db6b108214",
    "fife_rhs_jacobian": "22cf768aa2c48da2",
}


def test_engine_results_are_pinned_bit_for_bit() -> None:
    if not (HAVE_NUMBA and sys.platform == "linux" and platform.machine() == "x86_64"):
        pytest.skip("digests pinned for numba on x86-64 Linux (libm and code generation vary)")
    assert _pinned_runs() == PINNED

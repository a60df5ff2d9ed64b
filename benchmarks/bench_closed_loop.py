"""Benchmark: the paper's active dancer loop (eq. 9) under a saturating PI at 1 kHz.

The plant is eq. (9) of Dwivedula, Zhu & Pagilla (2006) on the OSU preset: T2 = D_ad/C_ad U +
A_ad/C_ad T0 (from ``webtension.model.paper_active.active_transfer_functions``), realized as one
4-state system with inputs (T0, U). The outer loop is PaperPI (eq. 24) with output limits (the
dancer velocity command saturates at the peaks), sampled at 1 kHz, with zero-order
hold. Disturbance: T0 = 5 N sin(2π 0.74 t) (the OSU out-of-round roller at 0.284 m/s);
reference: 0 N (regulation). The same loop is run by

- webtension (``webtension.sim.lti.simulate_loop``, one numba kernel),
- python-control (``control.input_output_response`` on an ``interconnect`` of the ZOH plant and
  a discrete nonlinear PI system; python-control cannot mix continuous and discrete systems),
- a plain numpy loop (one matrix-vector product per step, the PI in Python),
- ``scipy.signal.dlsim`` on the analytically closed *linear* loop (dlsim cannot saturate, so it
  is compared with webtension run without limits).

All use the same exact-ZOH matrices. Numba compile time is excluded (every runner is warmed up
first); times are the best of ``repeat`` runs.

Run ``python benchmarks/bench_closed_loop.py`` (``--help`` for options).
"""

from __future__ import annotations

import argparse
import math
import time
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import _single_thread  # noqa: F401  (before numpy: single-threaded BLAS)
import control
import numpy as np
import scipy.linalg
import scipy.signal

from webtension._jit import python_function
from webtension.control.pi import PaperPI, pi_step
from webtension.model.paper_active import active_transfer_functions
from webtension.model.presets import osu_section
from webtension.sim.lti import LinearPlant, LoopOptions, simulate_loop, zoh_discretize

SAMPLE_PERIOD = 1e-3
KP = 0.01  # m/s per N
KI = 3.0  # m/s per N s: |S| = 0.25 at 0.74 Hz (a 75 % reduction, as in the paper's Fig. 11)
U_LIMIT = 0.2  # m/s: the PI's output limits (the dancer velocity command saturates at peaks)
DIST_AMPLITUDE = 5.0  # N
DIST_FREQ = 0.74  # Hz


def paper_active_plant(section: Any = None) -> LinearPlant:
    """Eq. (9) on ``section`` (default OSU) as a 4-state plant with inputs (T0, U), output T2.

    Parameters
    ----------
    section : DancerSection, optional
        Defaults to ``webtension.model.presets.osu_section()``.
    """
    section = osu_section() if section is None else section
    tfs = active_transfer_functions(section)
    den = np.asarray(tfs["U_to_T2"].den[0][0], dtype=float)
    nums = np.zeros((2, den.size))
    for row, key in enumerate(("T0_to_T2", "U_to_T2")):
        num = np.asarray(tfs[key].num[0][0], dtype=float)
        if not np.allclose(tfs[key].den[0][0], den, rtol=1e-12, atol=0):
            raise ValueError("eq. (9) has one denominator C_ad")
        nums[row, den.size - num.size:] = num
    # Observable canonical form of the 2-input, 1-output system: the dual of the 1-input,
    # 2-output controllable form scipy builds; then a diagonal similarity (matrix balancing)
    # so that the matrix exponential of the ZOH step is well conditioned.
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", scipy.signal.BadCoefficients)
        a, b, c, d = scipy.signal.tf2ss(nums / den[0], den / den[0])
    a, b, c, d = a.T, c.T, b.T, d.T
    a_bal, (scale, _) = scipy.linalg.matrix_balance(a, permute=False, separate=True)
    return LinearPlant(a_bal, b / scale[:, None], c * scale[None, :], d,
                       tuple(f"z{i}" for i in range(4)),
                       ("T0", "U"), ("T2",))


def reference_signal(times: np.ndarray) -> np.ndarray:
    """The reference of the tension deviation T2: zero (regulation against T0).

    An active dancer cannot hold a steady tension offset (eq. 9 has a small DC gain), so the
    loop regulates: the reference is 0 N.

    Parameters
    ----------
    times : ndarray
        Sample times, s.
    """
    return np.zeros(times.size)


def disturbance_signal(times: np.ndarray) -> np.ndarray:
    """Plant inputs (T0, U) at the plant steps: T0 = 5 N sin(2π 0.74 t), U disturbance 0.

    Parameters
    ----------
    times : ndarray
        Plant-step start times, s.
    """
    out = np.zeros((times.size, 2))
    out[:, 0] = DIST_AMPLITUDE * np.sin(2 * np.pi * DIST_FREQ * times)
    return out


@dataclass(frozen=True)
class Case:
    """The benchmark loop: plant, ZOH matrices, signals, controller."""

    plant: LinearPlant
    ad: np.ndarray
    bd: np.ndarray
    times: np.ndarray
    reference: np.ndarray
    disturbance: np.ndarray
    limits: tuple[float, float]

    def controller(self) -> PaperPI:
        """A fresh saturating PaperPI."""
        return PaperPI(kp=KP, ki=KI, sample_period=SAMPLE_PERIOD, output_limits=self.limits)


def make_case(duration: float, *, saturating: bool = True) -> Case:
    """The benchmark loop over ``duration`` seconds.

    Parameters
    ----------
    duration : float
        Simulated time, s.
    saturating : bool
        PI output limits ±0.2 m/s (default) or none (the linear loop).
    """
    plant = paper_active_plant()
    n = int(round(duration / SAMPLE_PERIOD))
    times = np.arange(n) * SAMPLE_PERIOD
    ad, bd = zoh_discretize(plant.a, plant.b, SAMPLE_PERIOD)
    limits = (-U_LIMIT, U_LIMIT) if saturating else (-math.inf, math.inf)
    return Case(plant, ad, bd, times, reference_signal(times), disturbance_signal(times), limits)


def run_webtension(case: Case) -> tuple[np.ndarray, np.ndarray]:
    """T2 and U by ``webtension.sim.lti.simulate_loop``.

    Parameters
    ----------
    case : Case
        The loop.
    """
    result = simulate_loop(case.plant, case.controller(), duration=case.times.size * SAMPLE_PERIOD,
                           options=LoopOptions(control_input="U", measurement_output="T2",
                                               reference=case.reference,
                                               disturbance=case.disturbance))
    return result.measurement, result.command


def run_numpy_loop(case: Case) -> tuple[np.ndarray, np.ndarray]:
    """T2 and U by a plain numpy per-step loop (PI: the same kernel, as Python).

    Parameters
    ----------
    case : Case
        The loop.
    """
    ad, bd, c = case.ad, case.bd, case.plant.c[0]
    step = python_function(pi_step)
    pi = case.controller().kernel()
    state = pi.initial_state.copy()
    signals = np.zeros(7)
    signals[6] = 1.0
    x = np.zeros(4)
    n = case.times.size
    y = np.zeros(n)
    u = np.zeros(n)
    for k in range(n):
        y[k] = c @ x
        signals[0] = y[k]
        signals[1] = case.reference[k]
        signals[4] = case.times[k]
        u[k] = step(state, pi.params, signals)
        x = ad @ x + bd @ np.array([case.disturbance[k, 0], u[k]])
    return y, u


def run_python_control(case: Case) -> tuple[np.ndarray, np.ndarray]:
    """T2 and U by ``control.input_output_response`` on an interconnect.

    Parameters
    ----------
    case : Case
        The loop.
    """
    ts = SAMPLE_PERIOD
    plant = control.ss(case.ad, case.bd, case.plant.c, case.plant.d, ts, inputs=["T0", "U"],
                       outputs=["T2"], name="plant")
    kernel = case.controller().kernel()
    step = python_function(pi_step)
    params = kernel.params

    def _pi(x: np.ndarray, u: np.ndarray) -> tuple[float, float]:
        state = np.array([0.0, x[0], 0.0])
        signals = np.zeros(7)
        signals[0] = u[1]
        signals[1] = u[0]
        signals[6] = 1.0
        command = step(state, params, signals)
        return command, state[1]

    def updfcn(t: float, x: np.ndarray, u: np.ndarray, params: Any) -> np.ndarray:
        return np.array([_pi(x, u)[1]])

    def outfcn(t: float, x: np.ndarray, u: np.ndarray, params: Any) -> np.ndarray:
        return np.array([_pi(x, u)[0]])

    pi_sys = control.nlsys(updfcn, outfcn, inputs=["r", "T2"], outputs=["U"], states=1,
                           dt=ts, name="pi")
    loop = control.interconnect([plant, pi_sys], inplist=["r", "T0"], inputs=["r", "T0"],
                                outlist=["T2", "U"], outputs=["T2", "U"], dt=ts)
    response = control.input_output_response(
        loop, case.times, np.vstack([case.reference, case.disturbance[:, 0]]))
    outputs = np.asarray(response.outputs)
    return outputs[0], outputs[1]


def run_dlsim(case: Case) -> tuple[np.ndarray, np.ndarray]:
    """T2 and U by ``scipy.signal.dlsim`` of the analytically closed linear loop (no limits).

    Parameters
    ----------
    case : Case
        The loop (its limits are ignored: dlsim is linear).
    """
    ad, bd, c = case.ad, case.bd, case.plant.c
    bc, bdist = bd[:, 1:2], bd[:, 0:1]
    g = KP + KI * SAMPLE_PERIOD
    n = ad.shape[0]
    acl = np.zeros((n + 1, n + 1))
    acl[:n, :n] = ad - g * bc @ c
    acl[:n, n:] = bc
    acl[n:, :n] = -KI * SAMPLE_PERIOD * c
    acl[n, n] = 1.0
    bcl = np.zeros((n + 1, 2))
    bcl[:n, 0:1] = g * bc
    bcl[:n, 1:2] = bdist
    bcl[n, 0] = KI * SAMPLE_PERIOD
    ccl = np.zeros((2, n + 1))
    ccl[0, :n] = c[0]
    ccl[1, :n] = -g * c[0]
    ccl[1, n] = 1.0
    dcl = np.array([[0.0, 0.0], [g, 0.0]])
    _, y, _ = scipy.signal.dlsim((acl, bcl, ccl, dcl, SAMPLE_PERIOD),
                                 np.column_stack([case.reference, case.disturbance[:, 0]]))
    return y[:, 0], y[:, 1]


CLOCKS: dict[str, Callable[[], float]] = {"cpu": time.process_time, "wall": time.perf_counter}


def best_time(func: Callable[[], Any], repeat: int, clock: str = "cpu") -> tuple[float, Any]:
    """Best time of ``repeat`` calls of ``func`` and its last result.

    Parameters
    ----------
    func : callable
        Called without arguments.
    repeat : int
        Number of timed calls.
    clock : {"cpu", "wall"}
        ``"cpu"``: CPU time of this process (``time.process_time``; fair on a shared machine,
        for single-threaded code); ``"wall"``: elapsed time (``time.perf_counter``).
    """
    now = CLOCKS[clock]
    best = math.inf
    result: Any = None
    for _ in range(max(1, repeat)):
        start = now()
        result = func()
        best = min(best, now() - start)
    return best, result


def run(duration: float = 60.0, *, pc_duration: float | None = 5.0,
        numpy_duration: float | None = None, repeat: int = 3,
        clock: str = "cpu") -> dict[str, Any]:
    """Time every implementation; returns a dict of rows and differences.

    Parameters
    ----------
    duration : float
        Simulated time of the loop, s (60 s in the issue).
    pc_duration : float or None
        python-control is timed over this shorter run and scaled linearly to ``duration``
        (None: the full duration).
    numpy_duration : float or None
        The same for the numpy loop (None: the full duration).
    repeat : int
        Timed runs per implementation (best is kept); the slow Python runners are timed once.
    clock : {"cpu", "wall"}
        What is timed (see :func:`best_time`); every runner here is single-threaded.
    """
    case = make_case(duration)
    linear = make_case(duration, saturating=False)
    pc_dur = duration if pc_duration is None else min(pc_duration, duration)
    np_dur = duration if numpy_duration is None else min(numpy_duration, duration)
    pc_case = make_case(pc_dur)
    np_case = make_case(np_dur)

    run_webtension(make_case(0.01))  # warm-up: numba compilation excluded from the timings
    t_wt, (y_wt, u_wt) = best_time(lambda: run_webtension(case), 4 * repeat, clock)
    t_wt_lin, (y_wt_lin, u_wt_lin) = best_time(lambda: run_webtension(linear), 4 * repeat,
                                               clock)
    t_np, (y_np, u_np) = best_time(lambda: run_numpy_loop(np_case), 1, clock)
    t_pc, (y_pc, u_pc) = best_time(lambda: run_python_control(pc_case), 1, clock)
    t_dl, (y_dl, u_dl) = best_time(lambda: run_dlsim(linear), repeat, clock)

    n_pc, n_np = y_pc.size, y_np.size
    saturated = float(np.mean(np.abs(u_wt) >= U_LIMIT * (1 - 1e-12)))
    scale_pc = duration / pc_dur
    scale_np = duration / np_dur
    rows = [
        ("webtension (numba, saturating)", t_wt, 1.0, 0.0, "reference"),
        ("plain numpy loop", t_np * scale_np, t_np * scale_np / t_wt,
         float(np.max(np.abs(y_np - y_wt[:n_np]))),
         "" if scale_np == 1 else f"timed over {np_dur:g} s, scaled x{scale_np:g}"),
        ("python-control input_output_response", t_pc * scale_pc, t_pc * scale_pc / t_wt,
         float(np.max(np.abs(y_pc - y_wt[:n_pc]))),
         "" if scale_pc == 1 else f"timed over {pc_dur:g} s, scaled x{scale_pc:g}"),
        ("webtension (numba, no limits)", t_wt_lin, t_wt_lin / t_wt, 0.0, "linear loop"),
        ("scipy.signal.dlsim (closed linear loop)", t_dl, t_dl / t_wt_lin,
         float(np.max(np.abs(y_dl - y_wt_lin))), "vs webtension without limits"),
    ]
    return {
        "duration": duration,
        "clock": clock,
        "rows": rows,
        "saturated_fraction": saturated,
        "max_abs_t2": float(np.max(np.abs(y_wt))),
        "max_command_diff": max(float(np.max(np.abs(u_np - u_wt[:n_np]))),
                                float(np.max(np.abs(u_pc - u_wt[:n_pc]))),
                                float(np.max(np.abs(u_dl - u_wt_lin)))),
    }


def format_report(report: dict[str, Any]) -> str:
    """A plain-text table of :func:`run`'s result.

    Parameters
    ----------
    report : dict
        What :func:`run` returned.
    """
    lines = [
        f"Closed loop: paper eq. (9) active dancer (OSU preset), PaperPI at 1 kHz, "
        f"{report['duration']:g} s simulated ({int(report['duration'] * 1000)} samples), "
        f"{report['clock']} time, best of several runs",
        f"  PI output saturated in {100 * report['saturated_fraction']:.1f} % of the samples; "
        f"max |T2| = {report['max_abs_t2']:.3g} N; numba compile time excluded (warm-up run)",
        f"  {'implementation':42s} {'time [s]':>10s} {'ratio':>10s} {'max |dT2| [N]':>14s}  note",
    ]
    for name, seconds, ratio, diff, note in report["rows"]:
        lines.append(f"  {name:42s} {seconds:10.4g} {ratio:9.1f}x {diff:14.2e}  {note}")
    lines.append(f"  max |dU| over all comparisons: {report['max_command_diff']:.2e} m/s")
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> dict[str, Any]:
    """Command line: print the table.

    Parameters
    ----------
    argv : sequence of str, optional
        Arguments (default: ``sys.argv``).
    """
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--duration", type=float, default=60.0)
    parser.add_argument("--pc-duration", type=float, default=5.0,
                        help="python-control run length, scaled to --duration (0: full)")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--clock", choices=sorted(CLOCKS), default="cpu")
    args = parser.parse_args(argv)
    report = run(args.duration, pc_duration=args.pc_duration or None, repeat=args.repeat,
                 clock=args.clock)
    print(format_report(report))
    return report


if __name__ == "__main__":
    main()

"""Soak (issue 11 item 8): an hour of simulated line time, streamed, with flat memory.

An endless loop with an out-of-round roller (runout) and an air-loaded dancer holds a fixed
amount of web, so its unstretched length sum(L_i / (1 + T_i / EA)) is an invariant of the
physics: over an hour it must stay constant to the integrator's tolerance (RK4, dt = 1 ms;
the 5 s check in test_sim_physics.py holds it to 1e-9 against solve_ivp at rtol 1e-11). The
records are streamed through the engine's sink (nothing of the hour is kept but the running
extremes), and the process's resident memory is compared before and after. Then the Fife line
runs an hour through the same sink, with its dancer loop closed: finite throughout, memory
flat, and no slack web while the unwind roll still holds web (it empties after ~15 min).
"""

from __future__ import annotations

import gc
import math

import numpy as np
import psutil
import pytest

from webtension.sim import SimOptions, load_line, parse_line, simulate

#: One hour of line time, s.
HOUR_S = 3600.0
#: Resident-memory growth allowed over an hour of streaming (records of the hour kept in
#: memory would be far more: ~3.6 M steps x columns).
MAX_GROWTH_B = 40e6
EA_N = 30000.0

LOOP = """
[line]
name = "soak-loop"
topology = "endless"
speed = "1 m/s"
tension = "50 N"

[web]
ea = "30000 N"

[[element]]
name = "master"
type = "driven"
radius = "0.05 m"
inertia = "2e-3 kg*m^2"
[element.drive]
mode = "speed"
master = true
bandwidth = "5 Hz"

[[element]]
name = "idler"
type = "idler"
radius = "0.05 m"
inertia = "2e-3 kg*m^2"
[element.runout]
eccentricity = "0.5 mm"
length_factor = 1.0

[[element]]
name = "dancer"
type = "dancer"
radius = "0.05 m"
inertia = "2e-3 kg*m^2"
[element.dancer]
mass = "2 kg"
damping = "40 N*s/m"
stroke = "20 cm"
bore = "5 cm"
pressure = "{pressure} Pa"

[[span]]
name = "a"
length = "1 m"
[[span]]
name = "b"
length = "0.8 m"
[[span]]
name = "c"
length = "1.5 m"
"""
BORE_AREA = math.pi * 0.05**2 / 4
SPANS = ("a", "b", "c")


class MassSink:
    """Keeps the extremes of the web's unstretched length (and of every column) per chunk."""

    def __init__(self) -> None:
        self.columns: tuple[str, ...] = ()
        self.first = math.nan
        self.low, self.high = math.inf, -math.inf
        self.samples = 0
        self.finite = True
        self.t_end = 0.0
        self.column_ptp: dict[str, tuple[float, float]] = {}
        self.first_slack: tuple[float, float] | None = None  # (time, unwind radius then)

    def begin(self, columns: tuple[str, ...]) -> None:
        self.columns = tuple(columns)

    def write(self, time: np.ndarray, data: np.ndarray) -> None:
        col = {name: data[i] for i, name in enumerate(self.columns)}
        self.finite &= bool(np.all(np.isfinite(data)))
        if all(f"{s}.length_m" in col for s in SPANS):
            mass = sum(col[f"{s}.length_m"] / (1.0 + col[f"{s}.tension_N"] / EA_N)
                       for s in SPANS)
            if math.isnan(self.first):
                self.first = float(mass[0])
            self.low, self.high = min(self.low, float(mass.min())), max(self.high,
                                                                         float(mass.max()))
        for name, values in col.items():
            lo, hi = self.column_ptp.get(name, (math.inf, -math.inf))
            self.column_ptp[name] = (min(lo, float(values.min())), max(hi, float(values.max())))
        tensions = [values for name, values in col.items() if name.endswith(".tension_N")]
        if self.first_slack is None and tensions and "unwind.radius_m" in col:
            slack = np.flatnonzero(np.min(tensions, axis=0) <= 0.0)
            if slack.size:
                k = int(slack[0])
                self.first_slack = (float(time[k]), float(col["unwind.radius_m"][k]))
        self.samples += time.size
        self.t_end = float(time[-1])


def _rss() -> int:
    gc.collect()
    return int(psutil.Process().memory_info().rss)


@pytest.mark.slow
def test_an_hour_of_the_dancer_loop_conserves_web_mass_with_flat_memory() -> None:
    line = parse_line(LOOP.format(pressure=2 * 45 / BORE_AREA))
    signals = tuple(f"{s}.{q}" for s in SPANS for q in ("tension_N", "length_m")) + (
        "dancer.position_m",)
    simulate(line, duration=1.0)  # compile first: memory is compared on the warm process
    before = _rss()
    sink = MassSink()
    simulate(line, duration=HOUR_S, sink=sink,
             options=SimOptions(record_every=100, signals=signals))
    growth = _rss() - before
    assert sink.finite and sink.t_end == pytest.approx(HOUR_S, abs=1.0)
    assert sink.samples > 30_000
    drift = max(sink.high - sink.first, sink.first - sink.low) / sink.first
    print(f"soak loop: {sink.samples} samples, web length {sink.first:.9f} m, max relative "
          f"drift {drift:.3g}, RSS growth {growth / 1e6:.1f} MB")
    assert drift < 1e-9  # the integrator's tolerance, as over 5 s in test_sim_physics.py
    lo, hi = sink.column_ptp["dancer.position_m"]
    assert hi - lo > 2e-4  # the dancer really moved (runout drives it) all along
    assert growth < MAX_GROWTH_B


@pytest.mark.slow
def test_an_hour_of_the_fife_line_streams_with_flat_memory() -> None:
    # At 300 fpm the Fife unwind roll (0.15 m) is empty after ~15 min: from then on the web
    # hangs slack. So the hour checks finiteness and memory throughout, and that the first
    # slack comes only once the unwind is down to its core (no slack while there is web).
    line = load_line("fife")
    simulate(line, duration=1.0)
    before = _rss()
    sink = MassSink()
    with pytest.warns(Warning, match="slack"):
        simulate(line, duration=HOUR_S, sink=sink,
                 options=SimOptions(record_every=1000,
                                    signals=("*.tension_N", "unwind.radius_m")))
    growth = _rss() - before
    core = sink.column_ptp["unwind.radius_m"][0]
    print(f"soak fife: {sink.samples} samples, RSS growth {growth / 1e6:.1f} MB, first slack "
          f"{sink.first_slack} (t s, unwind radius m), unwind core {core:.4g} m")
    assert sink.finite and sink.t_end == pytest.approx(HOUR_S, abs=2.0)
    assert sink.first_slack is not None and sink.first_slack[0] > 600.0
    assert sink.first_slack[1] <= core + 1e-6  # slack only with an empty unwind roll
    assert growth < MAX_GROWTH_B

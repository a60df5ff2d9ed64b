"""The disturbance keys of a line file: a speed drive's ``ripple``, ``drift`` and
``drift_time`` (``[element.drive]``) and the ``[disturbance]`` table (seed, broadband tension
noise); see ``docs/line-schema.md``. Every value is range-checked against the line's speed and
step, naming file, line and key.
"""

from __future__ import annotations

from typing import Any

from webtension.sim._schema_table import Table
from webtension.sim.elements import Disturbance

__all__ = ["MAX_SEED", "DriveDisturbance", "parse_disturbance", "parse_drive_disturbance"]

#: Largest seed accepted.
MAX_SEED = 2**31 - 1
#: Fewest plant steps per ripple period / noise hold / drift knot at the line's dt.
_STEPS_PER_PERIOD = 10


DriveDisturbance = tuple[tuple[tuple[float, float, float], ...], float, float]


def parse_drive_disturbance(t: Table, mode: str, speed: float, dt: float) -> DriveDisturbance:
    """``(ripple terms, drift rms, drift knot time)`` of a drive table.

    Parameters
    ----------
    t : Table
        The ``[element.drive]`` table.
    mode : str
        The drive's mode (ripple and drift need ``"speed"``).
    speed : float
        The line's speed, m/s (the reference must stay positive).
    dt : float
        The line's plant step, s.

    Returns
    -------
    tuple
        ``(((frequency Hz, amplitude m/s, phase rad), ...), drift m/s, drift_time s)``.
    """
    from webtension.sim.physics import N_RIPPLE_MAX

    for key in ("ripple", "drift", "drift_time"):
        if t.has(key) and mode != "speed":
            raise t.error(key, t.data[key], "given only on a drive with mode = 'speed'")
    raw = t.raw("ripple", [])
    if not isinstance(raw, list):
        raise t.error("ripple", raw, "a list of {frequency, amplitude, phase} tables")
    if len(raw) > N_RIPPLE_MAX:
        raise t.error("ripple", f"{len(raw)} terms", f"at most {N_RIPPLE_MAX} terms")
    terms = []
    f_max = 1.0 / (_STEPS_PER_PERIOD * dt)
    for k, item in enumerate(raw):
        rt = Table(item, (*t.path, "ripple", k), f"{t.label}.ripple[{k}]", t.filename, t.map)
        freq = rt.quantity("frequency", "frequency", minimum=0.0, strict=True)
        if freq > f_max:
            raise rt.error("frequency", rt.data["frequency"], f"<= {f_max:g} Hz (at least "
                           f"{_STEPS_PER_PERIOD} steps of the line's dt = {dt:g} s per period)")
        terms.append((freq, rt.quantity("amplitude", "speed", minimum=0.0),
                      rt.quantity("phase", "angle", 0.0)))
        rt.finish()
    drift = t.quantity("drift", "speed", 0.0, minimum=0.0)
    drift_time = t.quantity("drift_time", "time", 10.0, minimum=0.0, strict=True)
    if drift_time < _STEPS_PER_PERIOD * dt:
        raise t.error("drift_time", t.data["drift_time"], f">= {_STEPS_PER_PERIOD * dt:g} s "
                      f"({_STEPS_PER_PERIOD} steps of the line's dt)")
    excursion = sum(a for _, a, _ in terms) + 4.0 * drift
    if excursion >= speed:
        key = "drift" if drift > 0 else "ripple"
        raise t.error(key, t.data[key], f"ripple amplitudes + 4 x drift < the line speed "
                      f"{speed:g} m/s (the speed reference stays positive; got "
                      f"{excursion:g} m/s)")
    return tuple(terms), drift, drift_time


def parse_disturbance(t: Table | None, span_names: list[str], dt: float) -> Disturbance:
    """The ``[disturbance]`` table (absent: no noise, seed 0).

    Parameters
    ----------
    t : Table or None
        The table.
    span_names : list of str
        The line's spans.
    dt : float
        The line's plant step, s.

    Returns
    -------
    Disturbance
        Seed and tension noise.
    """
    if t is None:
        return Disturbance()
    seed: Any = t.raw("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed <= MAX_SEED:
        raise t.error("seed", seed, f"a whole number in [0, {MAX_SEED}]")
    noise = t.quantity("tension_noise", "force", 0.0, minimum=0.0)
    bandwidth = t.quantity("noise_bandwidth", "frequency", 50.0, minimum=0.0, strict=True)
    b_max = 1.0 / (2.0 * dt)
    if bandwidth > b_max:
        raise t.error("noise_bandwidth", t.data["noise_bandwidth"], f"<= {b_max:g} Hz (a new "
                      f"value at most every step of the line's dt = {dt:g} s)")
    spans_raw = t.raw("spans", [])
    if not isinstance(spans_raw, list) or not all(isinstance(s, str) for s in spans_raw):
        raise t.error("spans", spans_raw, "a list of span names")
    for name in spans_raw:
        if name not in span_names:
            raise t.error("spans", name, f"names of spans of the line ({span_names})")
    t.finish()
    return Disturbance(seed=int(seed), tension_noise=noise, noise_bandwidth=bandwidth,
                       spans=tuple(spans_raw))

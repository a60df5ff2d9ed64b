"""TOML pieces of small test lines (tests/test_sim_splice.py, tests/test_sim_slip.py):
a PET-like web 0.15 m x 50 um (EA = 30 kN), clutch-driven rolls and speed-driven rollers."""

from __future__ import annotations


def head(name: str, topology: str, speed: float) -> str:
    """``[line]`` at 50 N and dt = 1 ms, and the web."""
    return f'''
[line]
name = "{name}"
topology = "{topology}"
speed = "{speed} m/s"
tension = "50 N"
dt = "1 ms"

[web]
modulus = "4 GPa"
width = "0.15 m"
thickness = "50 um"
density = "1390 kg/m^3"
'''


def roll(name: str, kind: str, radius: float) -> str:
    """An unwind or rewind of core 0.04 m whose clutch holds 50 N."""
    return f'''
[[element]]
name = "{name}"
type = "{kind}"
[element.roll]
core_radius = "0.04 m"
core_inertia = "0.02 kg*m^2"
radius = "{radius} m"
[element.drive]
mode = "torque"
tension = "50 N"
'''


def driven(name: str, *, master: bool = False, extra: str = "") -> str:
    """A speed-driven roller (R 0.05 m, 30 Hz speed loop), then ``extra`` (its sub-tables)."""
    flag = "master = true\n" if master else ""
    return f'''
[[element]]
name = "{name}"
type = "driven"
radius = "0.05 m"
inertia = "0.002 kg*m^2"
[element.drive]
mode = "speed"
{flag}bandwidth = "30 Hz"
{extra}'''


def spans(*rows: tuple[str, float, float | None]) -> str:
    """``[[span]]`` tables of ``(name, length m, tension N or None)``."""
    out = []
    for name, length, tension in rows:
        text = f'[[span]]\nname = "{name}"\nlength = "{length} m"\n'
        if tension is not None:
            text += f'tension = "{tension} N"\n'
        out.append(text)
    return "".join(out)


def key_line(text: str, header: str, key: str) -> int | None:
    """Line number (1-based) of the first ``key = ...`` after the line ``header``."""
    lines = text.splitlines()
    start = lines.index(header)
    found = [i for i, ln in enumerate(lines, 1) if i > start and ln.startswith(key)]
    return found[0] if found else None

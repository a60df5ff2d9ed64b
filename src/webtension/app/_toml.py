"""A design from the page written as a line TOML that ``webtension simulate`` reads."""

from __future__ import annotations

import math

from webtension.app._design import Design, loop_gains

__all__ = ["design_to_toml"]


def _q(value: float, unit: str) -> str:
    return f'"{value:.6g} {unit}"'


def design_to_toml(design: Design) -> str:
    """The design as a line description (TOML) that ``webtension simulate`` reads.

    The line is an endless loop: a master speed roller with a nip, the out-of-round roller
    (circumference = speed / f0), the roller before the dancer, the dancer between spans L1 and
    L2, and the roller carrying the load cell on span L2. The designer's disturbance is an
    amplitude of T0; the file's runout eccentricity is the quasi-static estimate
    e = A·L/EA for the span after the out-of-round roller (stated in the file).

    Parameters
    ----------
    design : Design
        From :func:`parse_design`.

    Returns
    -------
    str
        TOML text (schema: ``docs/line-schema.md``).

    Examples
    --------
    >>> from webtension.app._design import parse_design
    >>> text = design_to_toml(parse_design({"dancer": "active"}))
    >>> "[control]" in text and 'type = "electro-mechanical"' in text
    True
    """
    s, dist, loop = design.section, design.disturbance, design.loop
    assert s.actuator is not None and s.dancer is not None
    circumference = dist.circumference or s.speed / dist.fundamental_hz
    ecc_radius = circumference / (2 * math.pi)
    feed_span = 1.0
    ecc = dist.amplitude * feed_span / s.EA
    r, j = s.roller.radius, s.roller.inertia
    lines = [
        "# A line written by the webtension dancer designer (`webtension app`).",
        f"# Model in the designer: {'paper (with X terms)' if design.x_terms else 'physical'};"
        f" dancer: {design.kind}.",
        f"# Disturbance: T0 amplitude {dist.amplitude:.6g} N at f0 = "
        f"{dist.fundamental_hz:.6g} Hz, {dist.harmonics} harmonic(s).",
        "# ASSUMPTION: the runout eccentricity below is the quasi-static estimate "
        "e = A * L / EA",
        f"# (A = {dist.amplitude:.6g} N, L = {feed_span:g} m, EA = {s.EA:.6g} N); "
        "check the simulated amplitude.",
    ]
    command = f"webtension simulate design.toml --duration {loop.duration:g}"
    if design.kind == "active":
        gains = loop_gains(loop)
        command += f" --controller {loop.controller}" + "".join(
            f" --param {key}={value:.6g}" for key, value in gains.items())
    lines.append(f"# Run it: {command}")
    lines += [
        "",
        "[line]",
        'name = "designer"',
        'description = "Dancer section designed in the webtension designer"',
        'topology = "endless"',
        f"speed = {_q(s.speed, 'm/s')}",
        f"tension = {_q(s.tension, 'N')}",
        f"dt = {_q(loop.sample_period, 's')}",
        "",
        "[web]",
    ]
    web = s.web
    if web.modulus is not None and web.width is not None and web.thickness is not None:
        lines += [f"modulus = {_q(web.modulus, 'Pa')}", f"width = {_q(web.width, 'm')}",
                  f"thickness = {_q(web.thickness, 'm')}"]
    else:
        lines.append(f"ea = {_q(s.EA, 'N')}")
    idler = ['type = "idler"', f"radius = {_q(r, 'm')}", f"inertia = {_q(j, 'kg*m^2')}"]
    lines += [
        "", "[[element]]", 'name = "master"', 'type = "driven"', f"radius = {_q(r, 'm')}",
        f"inertia = {_q(j, 'kg*m^2')}", "nip = true", "[element.drive]", 'mode = "speed"',
        "master = true", 'bandwidth = "5 Hz"',
        "", "[[element]]", 'name = "ecc"', 'type = "idler"',
        f"radius = {_q(ecc_radius, 'm')}", f"inertia = {_q(j, 'kg*m^2')}",
        "[element.runout]", f"eccentricity = {_q(ecc, 'm')}",
    ]
    if dist.harmonics > 1:
        terms = ", ".join(f'{{ order = {h}, amplitude = "{ecc / h:.6g} m" }}'
                          for h in range(2, dist.harmonics + 1))
        lines.append(f"harmonics = [{terms}]")
    lines += ["", "[[element]]", 'name = "roller0"', *idler,
              "", "[[element]]", 'name = "dancer"', 'type = "dancer"',
              f"radius = {_q(r, 'm')}", f"inertia = {_q(j, 'kg*m^2')}", "[element.dancer]",
              f"mass = {_q(s.dancer.mass, 'kg')}"]
    if design.kind == "passive":
        lines += [f"stiffness = {_q(s.dancer.spring, 'N/m')}",
                  f"damping = {_q(s.dancer.damping, 'N*s/m')}"]
    lines += ['wrap_angle = "180 deg"', f"stroke = {_q(s.actuator.stroke, 'm')}"]
    if design.kind == "active":
        lines += ["[element.actuator]", 'type = "electro-mechanical"',
                  f"bandwidth = {_q(s.actuator.bandwidth_hz, 'Hz')}",
                  f"max_velocity = {_q(s.actuator.max_velocity, 'm/s')}"]
    lines += ["", "[[element]]", 'name = "roller2"', *idler]
    for name, length in (("feed", feed_span), ("approach", 1.0), ("L1", s.L1), ("L2", s.L2),
                         ("return", 1.5)):
        lines += ["", "[[span]]", f'name = "{name}"', f"length = {_q(length, 'm')}"]
    lines += ["", "[[load_cell]]", 'name = "lc"', 'span = "L2"', 'roller = "roller2"',
              'bandwidth = "50 Hz"']
    if design.kind == "active":
        lines += ["", "[control]", 'sensor = "lc"', 'actuator = "dancer"',
                  f"reference = {_q(s.tension, 'N')}",
                  f"sample_period = {_q(loop.sample_period, 's')}"]
    return "\n".join(lines) + "\n"

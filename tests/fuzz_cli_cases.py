"""Hypothesis strategies for argument sets of every ``webtension`` command robust owns.

Each command has a base argument list that runs quickly (0.1 s simulated at most) and a table
of options with values to draw from: sensible ones, extremes (0, negative, 1e-300, 1e300,
inf, nan), wrong types and wrong units. A case takes the base and sets one to four options.
``fft``, ``app``, ``export`` and ``opcua`` are fuzzed by their owners' tests.
"""

from __future__ import annotations

from hypothesis import strategies as st

#: Values any numeric option may get: the extremes of issue 11 and wrong kinds.
EXTREME = ["0", "-1", "-0", "1e-300", "1e300", "1e23", "inf", "-inf", "nan", "abc", "",
           "1e6", "3 kg", "1 fpm", "2 mil", "1e-9", "100000000000000000000000"]
INTS = ["0", "-1", "1", "2", "3", "1e23", "100000000000000000000000", "x", "1.5"]

LENGTH = ["0.5", "1.5 m", "36 in", "1 mm", "1e-6", "1e4", *EXTREME]
SPEED = ["1.016", "200 fpm", "56 fpm", "0.01", "30", "1000 fpm", "100", *EXTREME]
TENSION = ["36.5", "8.2 lbf", "100", "1", "1 pli", *EXTREME]
FREQ = ["0.5", "2.7", "10", "100", "1e-3", "1e5", *EXTREME]
POSITIVE = ["0.5", "1", "2", "10", "1e-3", "1e3", *EXTREME]

PASSIVE_OPTIONS: dict[str, list[str]] = {
    "--EA": ["2.8e5", "30968", "1e7", "1 N", *EXTREME], "--L1": LENGTH, "--L2": LENGTH,
    "--speed": SPEED, "--inertia": ["0.01", "1e-4", "10", *EXTREME], "--radius": LENGTH,
    "--bearing-friction": ["0", "1e-3", *EXTREME], "--mass": ["5", "0.1", "100", *EXTREME],
    "--spring": ["0", "1000", "1e5", *EXTREME], "--damping": ["0", "50", "1e4", *EXTREME],
    "--tension": TENSION, "--freq": FREQ, "--model": ["paper", "simplified", "bogus", ""],
}
ACTIVE_OPTIONS = {k: v for k, v in PASSIVE_OPTIONS.items()
                  if k not in ("--mass", "--spring", "--damping")}
LOOP_OPTIONS: dict[str, list[str]] = {
    # (fife is left out: its linearisation alone takes 15 s of CPU; tests/test_cli_analyze_loop)
    "--line": ["osu", "nope"], "--controller": ["pi", "imc", "bogus"],
    "--kp": ["1e-3", "0", "1", *EXTREME], "--ki": ["1e-2", "0", "10", *EXTREME],
    "--kimc": ["1", "0.1", *EXTREME], "--imc-freq": FREQ, "--freq": FREQ,
    "--model": ["line", "paper", "bogus"], "--speed": SPEED,
    "--sample-period": ["1e-3", "1e-4", "0.01", *EXTREME],
    "--actuator-bandwidth": FREQ, "--actuator-order": INTS,
    "--max-sensitivity": ["1.6", "1.2", "2", "1", *EXTREME],
}
SIMULATE_OPTIONS: dict[str, list[str]] = {
    "--duration": ["0.05", "0.1", "0", "-1", "1e-300", "1e300", "inf", "nan", "abc", ""],
    "--dt": ["1e-4", "1e-3", "5e-4", "1e-300", "1e300", "0", "-1", "inf", "nan", "x", "1e-7"],
    "--seed": ["0", "1", "-1", "1e23", "100000000000000000000000", "x"],
    "--record-every": INTS,
    "--switch-on": ["0", "0.05", "1e300", "-1", "nan", "inf", "x"],
    "--speed": SPEED, "--speed-profile": ["0.02:56 fpm,0.05:200 fpm", "2", "a:b", "0:-1",
                                          "0.05:1e300", "nan:1", "0.1:1,0.05:2", ""],
    "--controller": ["pi", "imc", "stc", "bogus", ""],
    "--param": ["kp=1e-3", "ki=1e-2", "kp=nan", "kp=inf", "kp=1e300", "bogus=1", "kp",
                "=1", "sample_period=1e-300", "sample_period=0", "kp=abc"],
    "--lock": ["passive", "active", "nope", ""], "--format": ["csv", "parquet", "xls", ""],
    "--signals": ["span6.tension_N", "*.tension_N", "nope", "", "*"],
}
LOADING_OPTIONS: dict[str, list[str]] = {
    "--bore": ["5.84 cm", "0.05", *EXTREME], "--cylinders": INTS,
    "--cylinder-arm": LENGTH, "--roll-arm": LENGTH, "--wrap-angle": ["180", "90", "0", "360",
                                                                    *EXTREME],
    "--dancer-weight": ["0", "10", "5 lbf", *EXTREME],
    "--arm-angle": ["0", "30", "90", "-90", *EXTREME],
    "--pressure": ["40 psi", "2 bar", "1e5", *EXTREME], "--tension": TENSION,
}
DESIGN_PASSIVE_OPTIONS: dict[str, list[str]] = {
    "--preset": ["osu", "fife", "bogus"], "--ea": PASSIVE_OPTIONS["--EA"], "--L1": LENGTH,
    "--L2": LENGTH, "--tension": TENSION, "--speed": SPEED,
    "--band": ["0.5 5", "5 0.5", "0 1", "nan 1", "1e300 1e301", "-1 1"],
    "--line": ["2.7:1", "0.74:0.5", "x:1", "1:nan", "1e300:1", "0:1", "-1:1"],
    "--amplitude": POSITIVE, "--resonance-margin": POSITIVE,
    "--min-damping-ratio": ["0.05", "0", "1", "10", *EXTREME], "--mass-min": POSITIVE,
    "--mass-max": ["50", "1", "1e4", *EXTREME], "--spring-max": ["2e4", "1e3", *EXTREME],
    "--stroke": ["0.0457", "0.1", "2 in", *EXTREME], "--bore": ["5.84 cm", *EXTREME],
    "--cylinders": INTS, "--wrap-angle": ["180", "90", *EXTREME],
    "--max-pressure": ["6 bar", "90 psi", *EXTREME],
}
DESIGN_ACTIVE_OPTIONS: dict[str, list[str]] = {
    "--tolerance": ["1", "0.5", "1 lbf", *EXTREME], "--preset": ["osu", "fife", "bogus"],
    "--L1": LENGTH, "--L2": LENGTH,
    "--ea": PASSIVE_OPTIONS["--EA"], "--tension": TENSION,
    "--speed": SPEED, "--line": DESIGN_PASSIVE_OPTIONS["--line"],
    "--sample-period": ["1e-3", "1e-4", *EXTREME], "--max-sensitivity": ["1.6", "2", *EXTREME],
    "--frequency-tolerance": ["0.05", "0", "0.5", *EXTREME],
    "--moving-mass": ["5", "50", *EXTREME], "--safety-factor": ["1.5", "1", "3", *EXTREME],
    "--bandwidth-factor": ["3", "1", "10", *EXTREME],
}
#: Only values ``reproduce`` must refuse (each alone is refused before any experiment runs):
#: a real reproduction takes minutes, so every drawn set exercises the parser and the checks.
REPRODUCE_OPTIONS: dict[str, list[str]] = {
    "--seed": ["-1", "1e23", "x", "-100000000000000000000000", "18446744073709551616",
               "9223372036854775808", "1.5"],
    "--samples": ["0", "-1", "x", "1e23", "1.5"],
    "--prior": ["bogus=uniform(0,1)", "web_modulus=uniform(1,0)", "web_modulus=normal(0,-1)",
                "web_modulus=uniform(0,nan)", "9**9**9", "=uniform(0,1)"],
    "--scheduler": ["tcp://127.0.0.1:1", "garbage", "inproc://x"],
    "--out": ["/dev/null"],
}

#: Command -> (base arguments, option table, whether the base needs a line argument).
COMMANDS: dict[str, tuple[list[str], dict[str, list[str]]]] = {
    "analyze passive": (["analyze", "passive"], PASSIVE_OPTIONS),
    "analyze active": (["analyze", "active"], ACTIVE_OPTIONS),
    "analyze loop": (["analyze", "loop"], LOOP_OPTIONS),
    "simulate": (["simulate", "osu", "--duration", "0.1", "--no-progress"], SIMULATE_OPTIONS),
    "design loading": (["design", "loading", "--bore", "5.84 cm", "--pressure", "40 psi"],
                       LOADING_OPTIONS),
    "design passive": (["design", "passive", "--band", "0.5", "5"], DESIGN_PASSIVE_OPTIONS),
    "design active": (["design", "active", "--tolerance", "1", "--line", "2.7:1"],
                      DESIGN_ACTIVE_OPTIONS),
    "reproduce": (["reproduce", "--quick"], REPRODUCE_OPTIONS),
}


@st.composite
def argument_sets(draw: st.DrawFn, command: str) -> list[str]:
    """Arguments for ``command``: its base plus one to four drawn options.

    Parameters
    ----------
    draw : callable
        Hypothesis' draw.
    command : str
        A key of :data:`COMMANDS`.

    Returns
    -------
    list of str
    """
    base, table = COMMANDS[command]
    names = draw(st.lists(st.sampled_from(sorted(table)), min_size=1, max_size=4, unique=True))
    argv = list(base)
    for name in names:
        if name in ("--band",):
            values = draw(st.sampled_from(table[name])).split()
            argv = _drop(argv, name, 2)
            argv += [name, *values]
            continue
        value = draw(st.sampled_from(table[name]))
        argv = _drop(argv, name, 1)
        argv += [name, value]
    if "--controller" not in argv and "simulate" in argv and "--param" in argv:
        if draw(st.booleans()):
            argv += ["--controller", "pi"]
    return argv


def _drop(argv: list[str], name: str, n_values: int) -> list[str]:
    if name not in argv:
        return argv
    i = argv.index(name)
    return argv[:i] + argv[i + 1 + n_values:]


def draw_distinct(command: str, n: int, start_seed: int) -> list[list[str]]:
    """``n`` distinct argument sets for ``command`` (the same ones in every run).

    Hypothesis draws repeats (a command with few options has few combinations); the draws go on
    with further seeds until ``n`` distinct sets are collected or the command has no more.

    Parameters
    ----------
    command : str
        A key of :data:`COMMANDS`.
    n : int
        How many.
    start_seed : int
        The first seed.

    Returns
    -------
    list of list of str
    """
    from hypothesis import HealthCheck, given, seed, settings

    found: dict[tuple[str, ...], list[str]] = {}
    for attempt in range(8):
        @settings(max_examples=max(n, 20), deadline=None, database=None,
                  suppress_health_check=list(HealthCheck))
        @given(argv=argument_sets(command))
        def collect(argv: list[str]) -> None:
            if len(found) < n:
                found.setdefault(tuple(argv), argv)

        seed(start_seed + attempt)(collect)()
        if len(found) >= n:
            break
    return list(found.values())

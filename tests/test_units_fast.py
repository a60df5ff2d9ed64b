"""The pint-free fast path of units gives pint's own floats, bit for bit."""

from __future__ import annotations

import numpy as np
import pytest

import webtension.units as units
from webtension.sim import load_line


def _values() -> list[str]:
    rng = np.random.default_rng(7)
    return ([f"{v:.6g}" for v in rng.uniform(0, 1000, 200)]
            + [f"{v:.3g}" for v in rng.uniform(-10, 10, 200)]
            + ["1", "0.5", "2.5", "1e-3", "66.7", "-3.5", "2e-12", ".5", "1E6"])


@pytest.mark.parametrize("unit", sorted(units.FAST_UNITS))
def test_fast_units_equal_pint(unit: str) -> None:
    target, _ = units.FAST_UNITS[unit]
    ureg = units.registry()
    pint_unit = "thou" if unit in ("mil", "mils") else unit
    for v in _values():
        expected = float(ureg.Quantity(f"{v} {pint_unit}").to(target).magnitude)
        assert units.convert(f"{v} {unit}", target) == expected, (v, unit)


@pytest.mark.parametrize("dimension", [d for d, u in units.SI_UNITS.items() if u])
def test_si_spelling_and_bare_numbers_equal_pint(dimension: str) -> None:
    target = units.SI_UNITS[dimension]
    for v in _values()[:50]:
        expected = float(units.registry().Quantity(f"{v} {target}").to(target).magnitude)
        assert units.to_si(f"{v} {target}", dimension, "x") == expected
        assert units.to_si(f"{v} {target.replace('**', '^')}", dimension, "x") == expected
        assert units.to_si(v, dimension, "x") == float(v)


def test_unknown_or_mismatched_units_still_go_to_pint() -> None:
    assert units._fast("3 furlong", "m") is None
    assert units._fast("3 ms", "m") is None  # a time given for a length: pint says why
    with pytest.raises(units.ParameterError, match="length"):
        units.to_si("3 ms", "length", "L1")
    assert units.to_si("1 yard", "length", "L1") == pytest.approx(0.9144)


@pytest.mark.parametrize("name", ["osu", "fife"])
def test_builtin_lines_compile_identically_without_the_fast_path(
        name: str, monkeypatch: pytest.MonkeyPatch) -> None:
    fast = load_line(name)
    monkeypatch.setattr(units, "_fast", lambda text, target: None)
    slow = load_line(name)
    assert slow == fast
    a, b = slow.compile(), fast.compile()
    assert all(np.array_equal(x, y) for x, y in zip(a.tables, b.tables, strict=True))
    assert np.array_equal(a.x0, b.x0)

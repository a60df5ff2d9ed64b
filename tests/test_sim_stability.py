"""The step check of sim/stability.py: a non-finite Jacobian is a named error, not LinAlgError."""

from __future__ import annotations

import numpy as np
import pytest

import webtension.sim.stability as stability
from webtension.errors import ParameterError
from webtension.sim import load_line


def test_a_non_finite_jacobian_names_the_states(monkeypatch: pytest.MonkeyPatch) -> None:
    plant = load_line("osu").compile()
    bad = np.zeros((len(plant.x0), len(plant.x0)))
    bad[2, 0] = np.inf
    monkeypatch.setattr(stability, "jacobian", lambda p: bad)
    monkeypatch.setattr(stability, "_EIGENVALUES", {})
    with pytest.raises(ParameterError, match="operating point are finite") as info:
        stability.check_step(plant, 1e-3)
    assert plant.state_names[2] in str(info.value)


def test_the_step_check_passes_the_builtin_lines_at_their_dt() -> None:
    for name in ("osu", "fife"):
        line = load_line(name)
        assert stability.check_step(line.compile(), line.settings.dt) >= line.settings.dt

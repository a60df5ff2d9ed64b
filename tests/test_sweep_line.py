"""The ``line`` sweep model on H2's nonlinear simulator."""

from __future__ import annotations

import numpy as np
import pytest

from webtension.errors import ParameterError
from webtension.sweep import parse_spec, run_sweep
from webtension.sweep.line_model import apply_line_parameter


def test_line_parameters_are_set_by_path() -> None:
    from webtension.sim import load_line

    line = load_line("osu")
    changed = apply_line_parameter(line, "line.element.passive.dancer.mass", 5.0)
    assert changed.element("passive").dancer.mass == 5.0
    assert line.element("passive").dancer.mass != 5.0  # the original is untouched
    locked = apply_line_parameter(line, "line.element.passive.dancer.locked", 1)
    assert locked.element("passive").dancer.locked is True
    spans = apply_line_parameter(line, "line.span.span4.length", 2.0)
    assert [s.length for s in spans.spans if s.name == "span4"] == [2.0]
    faster = apply_line_parameter(line, "line.settings.speed", 1.016)
    assert faster.settings.speed == 1.016


@pytest.mark.parametrize("name", [
    "line.element.nope.dancer.mass",
    "line.element.passive.dancer.colour",
    "line.span.span4",
    "line.element.idler1.dancer.mass",
    "line.element.passive.dancer.locked",
])
def test_bad_line_paths_name_the_problem(name: str) -> None:
    from webtension.sim import load_line

    value = 0.5 if name.endswith("locked") else 1.0
    with pytest.raises(ParameterError):
        apply_line_parameter(load_line("osu"), name, value)


def test_passive_dancer_reduction_on_the_nonlinear_line() -> None:
    # Passive dancer only (active locked), no controller: the paper's run (b) against run (a).
    spec = parse_spec({
        "sweep": {"model": "line", "line": "osu", "duration": 8.0, "settle_time": 4.0,
                  "measure": "lcA.filtered_N"},
        "base": {"line.element.active.dancer.locked": 1},
        "axes": {"line.element.passive.dancer.damping": [60.0, 600.0]},
    })
    ds = run_sweep(spec).dataset
    assert ds["stable"].values.tolist() == [1.0, 1.0]
    assert np.all(ds["baseline_amplitude"].values > 0)
    assert ds["fundamental_hz"].values == pytest.approx(np.full(2, 0.284 / 0.38), rel=0.01)
    red = ds["reduction_percent"].values
    assert np.all(np.isfinite(red))
    # The reduction is the amplitude ratio at the baseline's fundamental, as the paper computes.
    np.testing.assert_allclose(red, 100 * (1 - ds["amplitude"] / ds["baseline_amplitude"]))


def test_line_model_rejects_parameters_of_other_models() -> None:
    with pytest.raises(ParameterError, match="sweep.model"):
        parse_spec({"sweep": {"model": "passive"},
                    "axes": {"line.element.passive.dancer.mass": [1.0]}})

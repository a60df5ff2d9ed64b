"""One number per experiment: the presets, `webtension analyze` and the report agree."""

from __future__ import annotations

import json

import pytest

from webtension.errors import ParameterError
from webtension.experiments import presets


def test_every_paper_experiment_has_a_preset() -> None:
    from webtension.experiments.definitions import FIFE_RUNS

    assert {"osu-56fpm-passive", "osu-56fpm-active-pi", "osu-200fpm-passive",
            "osu-200fpm-active-pi"} <= set(presets.PRESETS)
    assert all(f"{run.key}-{c}" in presets.PRESETS for run in FIFE_RUNS
               for c in ("pi", "imc", "stc"))
    with pytest.raises(ParameterError):
        presets.experiment_number("no-such-experiment")


@pytest.mark.parametrize("key", ["osu-56fpm-passive", "osu-56fpm-active-pi",
                                 "osu-200fpm-passive"])
def test_simulator_and_linear_model_agree_within_5_points(key: str) -> None:
    number = presets.experiment_number(key)
    assert number.working
    assert abs(number.simulated_percent - number.linear_percent) <= 5.0, number
    if isinstance(number.paper, float):  # a calibrated experiment: the fit's target
        assert abs(number.simulated_percent - number.paper) <= 5.0


def test_webtension_analyze_gives_the_presets_number(capsys: pytest.CaptureFixture[str]
                                                     ) -> None:
    from webtension.cli.main import run

    passive = presets.preset_parameters("osu-56fpm-passive")
    number = presets.experiment_number("osu-56fpm-passive")
    assert run(["analyze", "passive", "--damping", str(passive["damping_eq22_N_s_m"]),
                "--freq", "0.74", "--json"]) == 0
    r = json.loads(capsys.readouterr().out)["simplified_attenuation"][0]
    assert abs(100.0 * (1.0 - r) - number.simulated_percent) <= 5.0
    active = presets.preset_parameters("osu-56fpm-active-pi")
    pi = presets.experiment_number("osu-56fpm-active-pi")
    assert run(["analyze", "loop", "--line", "osu", "--kp", str(active["kp"]), "--ki",
                str(active["ki"]), "--freq", "0.747", "--json"]) == 0
    reduction = json.loads(capsys.readouterr().out)["reduction_percent"][0]
    assert abs(reduction - pi.simulated_percent) <= 5.0

"""The designer's loop views, the speed sweep, the line's section and its stable step.

Checked against python-control on the same sampled loop built here, and against the simulator's
own step-stability rule (``webtension.sim.stability.check_step``).
"""

from __future__ import annotations

from typing import Any

import control
import numpy as np
import pytest

from webtension.analysis.closed_loop import (
    ActuatorLag,
    analyze_loop,
    controller_tf,
    discretize_plant,
)
from webtension.app import compute, line_view, loop_views
from webtension.errors import ParameterError
from webtension.model.paper_active import active_transfer_functions
from webtension.sim.stability import check_step

IMC = {**compute.DEFAULTS, "dancer": "active", "controller": "imc"}


def _loop(values: dict[str, str]) -> tuple[compute.Design, control.StateSpace]:
    design = compute.parse_design(values)
    s = design.section
    assert s.actuator is not None
    plant = active_transfer_functions(s, x_terms=design.x_terms)["U_to_T2"]
    ctf = controller_tf(loop_views.loop_controller_of(design.loop))
    plant_d = discretize_plant(plant, design.loop.sample_period,
                               actuator=ActuatorLag(s.actuator.bandwidth_hz))
    return design, control.series(control.ss(ctf), plant_d)


def test_active_views_agree_with_python_control() -> None:
    design, open_loop = _loop(IMC)
    views = loop_views.loop_views(design)
    closed = control.feedback(open_loop, 1)
    poles = np.asarray(control.poles(closed))
    # The slowest mode is the closed-loop pole nearest the unit circle.
    assert views["pz"]["slowest"]["radius"] == pytest.approx(np.max(np.abs(poles)), rel=1e-9)
    assert len(views["pz"]["poles"]) == poles.size
    # Reference step: its final value tends to T(1) = L(1)/(1 + L(1)) (stable loop).
    ref = [s for s in views["steps"]["series"] if s["name"].startswith("reference")][0]
    n = int(min(design.loop.duration / design.loop.sample_period, loop_views.MAX_STEP_SAMPLES))
    t = np.arange(n) * design.loop.sample_period
    expected = np.ravel(control.forced_response(closed, T=t, U=np.ones(n)).outputs)
    step = max(1, int(np.ceil(n / loop_views.STEP_POINTS)))
    assert ref["values"] == pytest.approx(expected[::step].tolist(), rel=1e-5, abs=1e-9)
    # The Bode magnitude is |L| on the grid, and the margins are analyze_loop's.
    freq = np.asarray(views["bode"]["x"])
    lg = np.array([complex(open_loop(np.exp(2j * np.pi * f * design.loop.sample_period)))
                   for f in freq[::25]])
    mag = np.asarray(views["bode"]["series"][0]["values"])[::25]
    assert mag == pytest.approx(20 * np.log10(np.abs(lg)), abs=1e-4)
    s = design.section
    assert s.actuator is not None
    ref_loop = analyze_loop(loop_views.loop_controller_of(design.loop),
                            active_transfer_functions(s)["U_to_T2"], freq_hz=[1.0],
                            actuator=ActuatorLag(s.actuator.bandwidth_hz), n_grid=500,
                            time_scale_s=s.time_scale_s)
    assert views["bode"]["margins"]["gain_margin_db"] == pytest.approx(ref_loop.gain_margin_db)


def test_sweep_at_the_design_speed_is_the_loop_reduction() -> None:
    design, open_loop = _loop(IMC)
    sweep = loop_views.reduction_sweep(design)
    i = int(np.argmin(np.abs(np.asarray(sweep["x"]) - design.section.speed)))
    assert sweep["x"][i] == pytest.approx(design.section.speed, rel=1e-5)
    f0 = design.disturbance.fundamental_hz
    lg = complex(open_loop(np.exp(2j * np.pi * f0 * design.loop.sample_period)))
    assert sweep["series"][0]["values"][i] == pytest.approx(
        100 * (1 - 1 / abs(1 + lg)), rel=1e-4, abs=1e-3)
    # Passive: the full model's reduction at f0, the same number as the page's comparison.
    passive = compute.parse_design(compute.DEFAULTS)
    sw = loop_views.reduction_sweep(passive)
    j = int(np.argmin(np.abs(np.asarray(sw["x"]) - passive.section.speed)))
    rows = compute.evaluate(passive)["comparison"]["rows"]
    assert f"{sw['series'][0]['values'][j]:.3g} % reduction" in rows[1]["reading"]


def test_passive_views_have_no_loop() -> None:
    views = loop_views.loop_views(compute.parse_design(compute.DEFAULTS))
    assert views["bode"]["margins"] is None and views["pz"]["slowest"]["tau_s"] > 0
    assert [s["name"] for s in views["steps"]["series"]][1].endswith("dancer locked")


def test_a_stiff_dancer_gets_a_stable_plant_step() -> None:
    # A damping this high puts a mode of the line beyond rk4's reach at dt = 1 ms.
    design = compute.parse_design({**compute.DEFAULTS, "damping": "20000"})
    raw = compute.design_line_toml(design)
    with pytest.raises(ParameterError, match=r"\[line\] dt"):
        from webtension.sim import simulate

        simulate(line_view.load_text(raw, "design.toml"), None, duration=0.01)
    text = compute.design_to_toml(design)
    assert text.startswith("# NOTE: plant step [line] dt = ")
    line = line_view.load_text(text, "design.toml")
    assert line.settings.dt < 1e-3
    check_step(line.compile(), line.settings.dt)  # passes
    # the controller period is a whole number of plant steps
    ratio = design.loop.sample_period / line.settings.dt
    assert ratio == pytest.approx(round(ratio), rel=1e-6)


def test_schema_errors_name_the_file_not_a_temporary_folder() -> None:
    text = line_view.builtin_text("osu").replace('dt = "1 ms"', 'dt = "-1 ms"', 1)
    text = text if text != line_view.builtin_text("osu") else text.replace(
        "[line]", '[line]\ndt = "-1 s"', 1)
    with pytest.raises(ParameterError) as info:
        line_view.load_text(text, "mine.toml")
    message = str(info.value)
    assert "mine.toml" in message and "webtension-line-" not in message and "/tmp" not in message


def test_the_section_of_a_builtin_line() -> None:
    view = line_view.describe_line(line_view.builtin_text("osu"), "osu.toml")
    section = view["design_fields"]
    # osu: the controlled (active) dancer sits between span5 (1.2 m) and span6 (1 m), lcB.
    assert section["dancer"] == "active" and section["sensor"] == "lcB"
    assert section["keys"]["L1"]["name"] == "span5" and section["values"]["L1"] == "1.2"
    assert section["values"]["dancer"] == "active" and section["values"]["bandwidth_hz"] == "7"
    compute.parse_design({**compute.DEFAULTS, **section["values"]})  # a valid design


def _finish(job: Any) -> None:
    import time

    deadline = time.monotonic() + 240
    while job.state in ("queued", "running") and time.monotonic() < deadline:
        time.sleep(0.2)


def test_runs_on_the_drawn_line_and_a_slack_web_fails() -> None:
    from webtension.app.jobs import JobManager

    jobs = JobManager()
    try:
        # The IMC of the active default slackens the nonlinear line within a second: failed,
        # with the simulator's events, never a reduction.
        slack = jobs.start(IMC, "9")
        # The drawn (built-in osu) line runs instead of the design's own, with its own load
        # cell and dancer names, and is the design.toml of the run.
        section = line_view.describe_line(line_view.builtin_text("osu"), "osu.toml")
        values = {**compute.DEFAULTS, **section["design_fields"]["values"]}
        drawn = jobs.start(values, "9", {"text": line_view.builtin_text("osu"),
                                         "filename": "osu.toml"})
        assert drawn.signals == ("lcB.filtered_N", "active.position_m")
        _finish(slack)
        _finish(drawn)
        assert slack.state == "failed" and "slack" in slack.message, slack.message
        assert slack.result is None and "/tmp" not in slack.message
        assert drawn.state in ("done", "failed"), drawn.state
        if drawn.state == "done":
            assert drawn.folder is not None
            assert (drawn.folder / "design.toml").read_text() == line_view.builtin_text("osu")
        else:
            assert "/tmp" not in drawn.message
    finally:
        jobs.close()

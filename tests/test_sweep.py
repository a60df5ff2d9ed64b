"""Sweeps: spec parsing, the passive and active models against closed forms and loop analysis."""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np
import pytest

from webtension.errors import ParameterError
from webtension.sweep import load_spec, parse_spec, run_sweep
from webtension.sweep.output import heat_map, tidy_frame, write_netcdf, write_tidy_csv
from webtension.sweep.runner import chunk_indices, evaluate_chunk


def _passive_spec(**sweep: object) -> dict[str, object]:
    return {"sweep": {"model": "passive", **sweep},
            "base": {"section.speed": "56 fpm"},
            "axes": {"dancer.mass": {"start": 1.0, "stop": 4.0, "num": 4},
                     "dancer.spring": [0.0, 400.0, "2 kN/m"]}}


def test_spec_grid_and_units() -> None:
    spec = parse_spec(_passive_spec())
    assert spec.shape == (4, 3) and spec.n_points == 12
    assert spec.axes["dancer.spring"] == (0.0, 400.0, 2000.0)
    assert spec.base["section.speed"] == pytest.approx(0.28448)
    points = spec.points()
    assert [spec.point(i) for i in range(12)] == points
    assert points[5] == {"section.speed": spec.base["section.speed"], "dancer.mass": 2.0,
                         "dancer.spring": 2000.0}
    log_axis = parse_spec({"sweep": {"model": "passive"},
                           "axes": {"dancer.mass": {"start": 1, "stop": 100, "num": 3,
                                                    "log": True}}})
    assert log_axis.axes["dancer.mass"] == pytest.approx((1.0, 10.0, 100.0))


@pytest.mark.parametrize(("data", "field"), [
    ({"sweep": {"model": "nonlinear"}, "axes": {"dancer.mass": [1.0]}}, "sweep.model"),
    ({"sweep": {"model": "passive"}}, "axes"),
    ({"sweep": {"model": "passive"}, "axes": {"dancer.colour": [1.0]}}, "parameter"),
    ({"sweep": {"model": "passive"}, "axes": {"dancer.mass": []}}, "axes.dancer.mass"),
    ({"sweep": {"model": "passive"}, "axes": {"dancer.mass": {"start": 1}}}, "axes.dancer.mass"),
    ({"sweep": {"model": "passive"}, "axes": {"dancer.mass": ["3 m"]}}, "dancer.mass"),
    ({"sweep": {"model": "active"}, "axes": {"controller.kp": [1.0]}}, "controller.name"),
    ({"sweep": {"model": "passive", "colour": 1}, "axes": {"dancer.mass": [1.0]}},
     "sweep.colour"),
    ({"sweep": {"model": "active", "duration": 1.0, "settle_time": 2.0},
      "controller": {"name": "pi"}, "axes": {"controller.kp": [1.0]}}, "sweep.settle_time"),
    ({"sweep": {"model": "passive"}, "axes": {"dancer.mass": [1.0]}, "extra": {}}, "table"),
])
def test_bad_specs_name_the_field(data: dict[str, object], field: str) -> None:
    with pytest.raises(ParameterError) as info:
        parse_spec(data)  # type: ignore[arg-type]
    assert info.value.field == field


def test_load_spec_reports_bad_toml(tmp_path: Path) -> None:
    path = tmp_path / "bad.toml"
    path.write_text("[sweep\nmodel = 1\n")
    with pytest.raises(ParameterError, match="valid TOML"):
        load_spec(path)
    with pytest.raises(ParameterError, match="readable"):
        load_spec(tmp_path / "missing.toml")


def test_passive_sweep_matches_closed_form() -> None:
    spec = parse_spec(_passive_spec())
    start = time.perf_counter()
    ds = run_sweep(spec).dataset
    elapsed = time.perf_counter() - start
    from webtension.model.presets import osu_section

    ea = osu_section().EA
    K = ea / 1.2 + ea / 1.0
    f = spec.base["section.speed"] / 0.38
    s = 2j * math.pi * f
    M, k = np.meshgrid([1.0, 2.0, 3.0, 4.0], [0.0, 400.0, 2000.0], indexing="ij")
    b = 60.0
    r = np.abs((M * s**2 + b * s + k) / (M * s**2 + b * s + k + K))
    np.testing.assert_allclose(ds["attenuation_ratio"].values, r, rtol=1e-12)
    np.testing.assert_allclose(ds["reduction_percent"].values, 100 * (1 - r), rtol=1e-12)
    np.testing.assert_allclose(ds["resonance_hz"].values, np.sqrt((k + K) / M) / (2 * math.pi))
    np.testing.assert_allclose(ds["equilibrium_tension_sum"].values, K * M * 9.80665 / (k + K))
    assert ds["frequency_hz"].values == pytest.approx(np.full((4, 3), f))
    # the rate is the grid's 12 points over a time no longer than the call's
    assert ds.attrs["points_per_s"] == pytest.approx(12 / ds.attrs["elapsed_s"], rel=1e-12)
    assert 0 < ds.attrs["elapsed_s"] <= elapsed


def test_chunks_cover_every_point_once() -> None:
    chunks = chunk_indices(10, 3)
    assert chunks == [[0, 1, 2], [3, 4, 5], [6, 7, 8], [9]]
    spec = parse_spec(_passive_spec())
    whole = run_sweep(spec, chunk_size=100).dataset
    pieces = run_sweep(spec, chunk_size=5).dataset
    assert whole.equals(pieces.assign_attrs(whole.attrs))


def test_progress_is_reported() -> None:
    seen: list[tuple[int, int]] = []
    run_sweep(parse_spec(_passive_spec()), chunk_size=5,
              progress=lambda done, total: seen.append((done, total)))
    assert seen == [(5, 12), (10, 12), (12, 12)]


IMC_SPEC = {
    "sweep": {"model": "active", "duration": 40.0, "settle_time": 25.0, "compiled": False},
    "controller": {"name": "imc", "frequency": 1.0, "kp": 0.0007},
    "axes": {"controller.kimc": [0.001, 0.003]},
}


def test_active_sweep_agrees_with_the_sampled_loop_analysis() -> None:
    from webtension.analysis.closed_loop import ActuatorLag, analyze_loop
    from webtension.control.imc import PaperIMC
    from webtension.model.paper_active import active_transfer_functions
    from webtension.model.presets import osu_section

    ds = run_sweep(parse_spec(IMC_SPEC)).dataset
    plant = active_transfer_functions(osu_section())["U_to_T2"]
    f = 0.284 / 0.38
    expected = [analyze_loop(PaperIMC(kp=0.0007, kimc=k, frequency=1.0, sample_period=1e-3),
                             plant, freq_hz=[f], actuator=ActuatorLag(bandwidth_hz=7.0)
                             ).reduction_percent[0] for k in (0.001, 0.003)]
    np.testing.assert_allclose(ds["reduction_percent"].values, expected, atol=0.5)
    assert ds["reduction_percent"].values[1] > 75
    assert ds["stable"].values.tolist() == [1.0, 1.0]
    assert ds["constraint_ok"].values.tolist() == [1.0, 1.0]
    # open loop amplitude is the plant's |T0 -> T2| at f (python-control on the same model)
    import control

    from webtension.model.paper_active import active_state_space

    sys = active_state_space(osu_section())
    gain = abs(control.evalfr(sys[1, 0], 2j * math.pi * f))
    assert ds["open_loop_amplitude"].values == pytest.approx(np.full(2, gain), rel=1e-9)


def test_active_compiled_and_python_paths_agree_and_l2_constraint_flag() -> None:
    data = {"sweep": {"model": "active", "duration": 3.0, "settle_time": 1.0},
            "controller": {"name": "pi", "kp": 0.0003, "ki": 0.002},
            "axes": {"section.L2": [1.0, 3.0]}}
    start = time.perf_counter()
    compiled = run_sweep(parse_spec(data))
    elapsed = time.perf_counter() - start
    data["sweep"]["compiled"] = False  # type: ignore[index]
    python = run_sweep(parse_spec(data))
    for name in ("rms_error", "peak_error"):
        np.testing.assert_allclose(compiled.dataset[name].values, python.dataset[name].values,
                                   rtol=1e-9)
    assert compiled.dataset["constraint_ok"].values.tolist() == [1.0, 0.0]
    assert 0 < compiled.warmup_s < elapsed and 0 < compiled.elapsed_s <= elapsed
    # two points of 3 s at the controller's sample period, over the sweep's own time
    period = parse_spec(data).sample_period
    assert compiled.steps_per_s == pytest.approx(2 * round(3.0 / period) / compiled.elapsed_s,
                                                 rel=1e-12)


def test_unstable_points_are_flagged_not_raised(monkeypatch: pytest.MonkeyPatch) -> None:
    data = {"sweep": {"model": "active", "duration": 10.0, "settle_time": 5.0,
                      "compiled": False, "linear": True},
            "controller": {"name": "imc", "kp": 0.0007, "frequency": 1.0},
            "axes": {"controller.kimc": [0.003, 2.0]}}
    ds = run_sweep(parse_spec(data)).dataset
    # The velocity limit holds the unstable loop in a limit cycle: it amplifies, hugely.
    assert ds["loop_stable"].values.tolist() == [1.0, 0.0]
    assert ds["reduction_percent"].values[1] < -1000
    assert ds["predicted_reduction_percent"].values[0] == pytest.approx(80.5, abs=0.5)
    # With a (practically) unlimited actuator the same loop diverges: flagged, not raised.
    from webtension.model import presets
    from webtension.model.params import Actuator

    original = presets.osu_section
    monkeypatch.setattr(presets, "osu_section", lambda **kw: original(**kw).replace(
        actuator=Actuator(bandwidth_hz=7.0, stroke=0.05, max_velocity=1e12, max_force=1e12)))
    data["sweep"]["linear"] = False  # type: ignore[index]
    data["axes"] = {"controller.kimc": [2.0]}
    out = run_sweep(parse_spec(data)).dataset
    assert out["stable"].values.tolist() == [0.0]
    assert math.isnan(float(out["rms_error"].values[0]))


def test_evaluate_chunk_is_what_workers_run() -> None:
    spec = parse_spec(_passive_spec())
    values = evaluate_chunk(spec, [11, 0])
    ds = run_sweep(spec).dataset
    assert values["resonance_hz"].tolist() == [ds["resonance_hz"].values[3, 2],
                                               ds["resonance_hz"].values[0, 0]]


def test_outputs_tidy_csv_netcdf_and_heat_map(tmp_path: Path) -> None:
    import pandas as pd
    import xarray as xr

    ds = run_sweep(parse_spec(_passive_spec())).dataset
    frame = tidy_frame(ds)
    assert len(frame) == 12 and list(frame.columns[:2]) == ["dancer.mass", "dancer.spring"]
    write_tidy_csv(ds, tmp_path / "out.csv")
    back = pd.read_csv(tmp_path / "out.csv")
    np.testing.assert_allclose(back["attenuation_ratio"], frame["attenuation_ratio"], rtol=1e-9)
    write_netcdf(ds, tmp_path / "out.nc")
    with xr.open_dataset(tmp_path / "out.nc", engine="scipy") as loaded:
        np.testing.assert_allclose(loaded["resonance_hz"].values, ds["resonance_hz"].values)
    heat_map(ds, tmp_path / "map.png", metric="reduction_percent")
    one_axis = run_sweep(parse_spec({"sweep": {"model": "passive"},
                                     "axes": {"dancer.mass": [1.0, 2.0]}})).dataset
    heat_map(one_axis, tmp_path / "line.png", metric="resonance_hz")
    assert (tmp_path / "map.png").stat().st_size > 1000
    assert (tmp_path / "line.png").stat().st_size > 1000
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]
    with pytest.raises(ParameterError, match="metric"):
        heat_map(ds, tmp_path / "x.png", metric="nope")


def test_the_documented_spec_parses_and_runs() -> None:
    import re
    import tomllib

    text = (Path(__file__).resolve().parents[1] / "docs" / "sweeps.md").read_text()
    block = re.search(r"```toml\n(.*?)```", text, flags=re.DOTALL)
    assert block is not None
    data = tomllib.loads(block.group(1))
    spec = parse_spec(data)
    assert spec.shape == (20, 20) and spec.controller["name"] == "imc"
    data["sweep"].update(duration=0.5, settle_time=0.1, compiled=False)
    data["axes"] = {"controller.kp": [0.0005], "controller.kimc": [0.001]}
    ds = run_sweep(parse_spec(data)).dataset
    assert ds["stable"].values.tolist() == [[1.0]]


def test_passive_parameters_are_validated_on_the_grid() -> None:
    # Refused at the edge now (parse_spec checks every axis value's range), still by name.
    with pytest.raises(ParameterError, match="dancer.mass"):
        run_sweep(parse_spec({"sweep": {"model": "passive"},
                              "axes": {"dancer.mass": [1.0, -2.0]}}))

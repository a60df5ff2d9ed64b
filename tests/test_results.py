"""The result protocol (webtension.core.results) on every result type.

Each result offers signals by name (``result.outputs[name]``, the same numbers as its arrays),
units as metadata (``result.units``, CF ``units`` attributes in ``to_xarray()`` that survive a
NetCDF file), ``to_pandas()`` with ``attrs["units"]``, a ``plot()`` with labelled axes, a
one-line ``repr`` and an HTML table; ``on_divergence`` has one vocabulary.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path
from typing import Any

import control
import matplotlib
import numpy as np
import pytest
import xarray as xr

from webtension.analysis.closed_loop import analyze_loop
from webtension.control.pi import PaperPI
from webtension.core.results import ON_DIVERGENCE, NamedSignal, ResultProtocol, split_unit
from webtension.design.tuning import MarginSpec, tune_pi
from webtension.errors import ParameterError
from webtension.sim import SimOptions, load_line, simulate
from webtension.sim.batch import BatchOptions, simulate_batch
from webtension.sim.lti import LoopOptions, simulate_loop
from webtension.sim.result import SimulationWarning
from webtension.sweep import parse_spec, run_sweep

matplotlib.use("Agg")

PLANT = ([[-2.0]], [[4.0]], [[1.0]], [[0.0]])


@pytest.fixture(scope="module")
def results() -> dict[str, ResultProtocol]:
    pi = PaperPI(kp=0.0, ki=2.0, sample_period=0.01)
    loop_plant = control.tf([1.0], [0.5, 1.0])
    spec = parse_spec({"sweep": {"model": "passive"}, "base": {"section.speed": "56 fpm"},
                       "axes": {"dancer.mass": [1.0, 2.0], "dancer.spring": [0.0, 400.0]}})
    return {
        "sim": simulate(load_line("osu"), duration=0.2, options=SimOptions(seed=1)),
        "loop": simulate_loop(PLANT, pi, duration=1.0, options=LoopOptions(reference=1.0)),
        "batch": simulate_batch([PLANT, PLANT], pi, duration=0.5,
                                options=BatchOptions(reference=1.0, record_every=5)),
        "analysis": analyze_loop(pi, loop_plant, freq_hz=[0.1, 1.0, 10.0]),
        "tuning": tune_pi(loop_plant, sample_period=0.01,
                          margins=MarginSpec(max_sensitivity=1.6)),
        "sweep": run_sweep(spec),
    }


KINDS = ["sim", "loop", "batch", "analysis", "tuning", "sweep"]


def test_signals_by_name_are_the_result_arrays(results: dict[str, Any]) -> None:
    sim, loop, batch = results["sim"], results["loop"], results["batch"]
    np.testing.assert_array_equal(sim.outputs["span6.tension"], sim["span6.tension_N"])
    assert sim.units["span6.tension"] == "N" and sim.units["master.speed"] == "m/s"
    np.testing.assert_array_equal(loop.outputs["y0"], np.asarray(loop.outputs)[:, 0])
    np.testing.assert_array_equal(loop.signals["command"], loop.command)
    np.testing.assert_array_equal(batch.outputs["rms_error"], batch.rms_error)
    analysis = results["analysis"]
    np.testing.assert_array_equal(analysis.outputs["sensitivity"], analysis.sensitivity)
    assert analysis.units["reduction"] == "%"
    tuning = results["tuning"]
    np.testing.assert_array_equal(tuning.outputs["sensitivity"], tuning.analysis.sensitivity)
    sweep = results["sweep"]
    # one value per grid point (C order), the rows of to_pandas(); grid() in the grid's shape
    assert sweep.outputs["attenuation_ratio"].shape == (4,)
    np.testing.assert_array_equal(sweep.outputs["attenuation_ratio"],
                                  sweep.dataset["attenuation_ratio"].values.reshape(-1))
    np.testing.assert_array_equal(sweep.grid("attenuation_ratio"),
                                  sweep.dataset["attenuation_ratio"].values)
    frame = sweep.to_pandas()
    name = sweep.outputs.signal_names[0]
    np.testing.assert_array_equal(frame[name].to_numpy(), sweep.outputs[name])


def test_unknown_signal_is_a_clear_error(results: dict[str, Any]) -> None:
    with pytest.raises(ParameterError, match="signal = 'span99.tension'"):
        results["sim"].outputs["span99.tension"]


@pytest.mark.parametrize("kind", KINDS)
def test_xarray_units_survive_netcdf(results: dict[str, Any], kind: str, tmp_path: Path) -> None:
    result = results[kind]
    ds = result.to_xarray()
    assert ds.data_vars
    name, unit = next(iter(result.units.items()))
    assert ds[name].attrs["units"] == unit
    path = tmp_path / f"{kind}.nc"
    ds.to_netcdf(path)
    with xr.open_dataset(path) as back:
        assert back[name].attrs["units"] == unit
        np.testing.assert_allclose(back[name].values, ds[name].values, equal_nan=True)
        for coord in ds.coords:
            assert back[coord].attrs.get("units") == ds[coord].attrs.get("units")


@pytest.mark.parametrize("kind", KINDS)
def test_pandas_carries_units(results: dict[str, Any], kind: str) -> None:
    frame = results[kind].to_pandas()
    assert len(frame) > 0
    units = frame.attrs["units"]
    assert set(units) >= {c for c in frame.columns if isinstance(c, str)} - {"freq_hz"}


@pytest.mark.parametrize("kind", ["sim", "loop", "batch", "analysis", "tuning"])
def test_plot_labels_both_axes(results: dict[str, Any], kind: str) -> None:
    import matplotlib.pyplot as plt

    ax = results[kind].plot()
    try:
        assert "(" in ax.get_xlabel() and "(" in ax.get_ylabel(), (ax.get_xlabel(),
                                                                   ax.get_ylabel())
        assert ax.lines
    finally:
        plt.close(ax.figure)


@pytest.mark.parametrize("kind", KINDS)
def test_repr_is_one_short_line_and_html_is_a_table(results: dict[str, Any], kind: str) -> None:
    text = repr(results[kind])
    assert "\n" not in text and len(text) < 300 and text.startswith("<")
    page = results[kind]._repr_html_()
    assert "<table>" in page and "</table>" in page


def test_named_signal_keeps_numpy_indexing() -> None:
    sig = NamedSignal(np.arange(6.0).reshape(3, 2), ("a", "b"), ("N", "m"))
    assert sig["b"].tolist() == [1.0, 3.0, 5.0]
    assert sig[1].tolist() == [2.0, 3.0] and type(sig[1]) is np.ndarray
    assert type(sig + 1.0) is np.ndarray and float(np.sum(sig)) == 15.0
    with pytest.raises(ParameterError):
        NamedSignal(np.zeros((3, 2)), ("a",))


def test_unit_suffixes_map_to_udunits() -> None:
    assert split_unit("roll.omega_rad_s") == ("roll.omega", "rad/s")
    assert split_unit("unwind.torque_Nm") == ("unwind.torque", "N m")
    assert split_unit("dancer.position_m") == ("dancer.position", "m")
    assert split_unit("span1.slack") == ("span1.slack", "1")


def test_one_on_divergence_vocabulary() -> None:
    assert ON_DIVERGENCE == ("raise", "warn", "flag")
    for value in ON_DIVERGENCE:
        SimOptions(on_divergence=value)
        LoopOptions(on_divergence=value)  # type: ignore[arg-type]
    for make in (SimOptions, LoopOptions):
        with pytest.raises(ParameterError, match="on_divergence"):
            make(on_divergence="ignore")  # type: ignore[arg-type]


def test_lti_warn_and_flag_truncate_alike() -> None:
    unstable = ([[1.0]], [[1.0]], [[1.0]], [[0.0]])
    pi = PaperPI(kp=0.0, ki=0.0, sample_period=0.01)
    runs = {}
    for mode in ("warn", "flag"):
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            runs[mode] = simulate_loop(unstable, pi, duration=50.0, options=LoopOptions(
                on_divergence=mode, divergence_limit=1e3, x0=[1.0]))
        assert any(issubclass(w.category, SimulationWarning) for w in caught) == (mode == "warn")
    assert runs["warn"].diverged_time is not None
    assert runs["warn"].diverged_time == runs["flag"].diverged_time
    assert math.isclose(runs["warn"].diverged_time, math.log(1e3), abs_tol=0.02)


def test_a_sweep_of_two_parameters_plots_a_heat_map(results: dict[str, Any]) -> None:
    from matplotlib.collections import QuadMesh

    sweep = results["sweep"]
    ax = sweep.plot(["attenuation_ratio"])
    meshes = [c for c in ax.collections if isinstance(c, QuadMesh)]
    assert len(meshes) == 1
    # rows: the first axis (mass, on y), columns: the second (spring, on x)
    np.testing.assert_array_equal(np.asarray(meshes[0].get_array()).reshape(2, 2),
                                  sweep.grid("attenuation_ratio"))
    assert (ax.get_ylabel(), ax.get_xlabel()) == ("dancer.mass", "dancer.spring")
    with pytest.raises(ParameterError, match="metric = 'nope'"):
        sweep.grid("nope")


def test_spectra_follow_the_protocol() -> None:
    from webtension.analysis.spectrum import analyze

    fs = 100.0
    t = np.arange(2000) / fs
    x = 36.5 + 2.0 * np.sin(2 * np.pi * 0.7437 * t) + 0.5 * np.sin(2 * np.pi * 1.4874 * t)
    res = analyze(x, fs, n_harmonics=2, unit="N")
    assert isinstance(res, ResultProtocol) and isinstance(res.spectrum, ResultProtocol)
    np.testing.assert_array_equal(res.outputs["amplitude"], res.spectrum.amplitude)
    assert res.units == {"amplitude": "N"}
    frame = res.to_pandas()
    np.testing.assert_array_equal(frame["amplitude"].to_numpy(), res.spectrum.amplitude)
    assert frame.index.name == "frequency" and frame.attrs["units"]["amplitude"] == "N"
    ds = res.to_xarray()
    assert ds["amplitude"].attrs["units"] == "N" and ds["frequency"].attrs["units"] == "Hz"
    np.testing.assert_allclose(ds["harmonic_amplitude"].values, [2.0, 0.5], atol=1e-3)
    assert ds.attrs["fundamental_hz"] == pytest.approx(0.7437, abs=1e-4)
    assert res.success and "0.7437" in res.message and " N," in res.message
    ax = res.plot()
    assert ax.get_xlabel() == "frequency (Hz)" and "(N)" in ax.get_ylabel()
    assert len(ax.lines) == 2  # the spectrum and the harmonics' markers


def test_success_and_message_of_a_simulation(results: dict[str, Any]) -> None:
    sim = results["sim"]
    assert sim.success is (sim.diverged is None) and sim.message == ""
    assert all(r.success for r in results.values())  # none of the fixture's runs failed

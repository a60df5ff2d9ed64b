"""Open for extension: a toy controller and a toy log format, added in fixtures, are taken by
every command that asks the registries, with no other edit.

- the controllers' registry (:mod:`webtension.control.registry`): the sweep fills in the
  disturbance option the toy declares, ``analyze loop`` takes it by its declared linearity and
  tuning and checks its declared ranges, ``export plc`` lists it among the laws of its actuator
  and renders it with the block it declares (or refuses it, naming the block it declares), the
  page (``webtension app``) runs and tunes it by its declared tuning (or refuses it), and
  ``simulate --controller`` runs it;
- the log-format table (:mod:`webtension.io._formats`): ``read_log`` detects the toy by its
  signature, reads it through its reader, ``webtension fft`` analyses it, and the messages that
  list the formats read name it.
"""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from test_cli_analyze import run as _cli
from webtension.control.capabilities import Capabilities
from webtension.control.imc import PaperIMC
from webtension.control.pi import PaperPI
from webtension.control.registry import (
    capabilities,
    controller_names,
    plc_controllers,
    register_controller,
    unregister_controller,
)
from webtension.errors import ParameterError
from webtension.io.logs import (
    Log,
    LogFormat,
    log_formats,
    read_log,
    register_log_format,
    unregister_log_format,
)


class ToyPI(PaperPI):
    """The paper's PI under another name, with its own (narrower) declared ranges."""

    CAPABILITIES = Capabilities(linear=True, tuning="pi", ranges={"kp": (0.0, 10.0),
                                                                  "ki": (0.0, 100.0)})


class ToyIMC(PaperIMC):
    """The paper's IMC under another name: needs the disturbance frequency; rendered on a PLC
    by the IMC block."""

    CAPABILITIES = Capabilities(disturbance="frequency", linear=True, tuning="imc",
                                plc_block="imc", ranges={"kp": (0.0, 1e3)})


class ToyUnrendered(PaperIMC):
    """Declares a PLC block that export plc cannot generate, and a tuning the page lacks."""

    CAPABILITIES = Capabilities(disturbance="frequency", linear=True, tuning="harmonic",
                                plc_block="toy-block")


@pytest.fixture
def toys() -> Iterator[None]:
    register_controller("toy-pi", lambda: ToyPI)
    register_controller("toy-imc", lambda: ToyIMC)
    register_controller("toy-unrendered", lambda: ToyUnrendered)
    try:
        yield
    finally:
        unregister_controller("toy-pi")
        unregister_controller("toy-imc")
        unregister_controller("toy-unrendered")


def test_the_registry_reads_what_the_toys_declare(toys: None) -> None:
    assert controller_names()[-3:] == ("toy-pi", "toy-imc", "toy-unrendered")
    assert capabilities("toy-imc").disturbance_options(2.0, 1.0) == {"frequency": 2.0}
    assert capabilities("toy-pi").ranges["kp"] == (0.0, 10.0)
    assert "toy-imc" in plc_controllers("dancer")
    assert "toy-imc" not in plc_controllers("roller")


def test_the_toys_are_gone_after_the_fixture() -> None:
    assert "toy-pi" not in controller_names()
    with pytest.raises(ParameterError, match="controller = 'toy-pi'"):
        capabilities("toy-pi")


def test_analyze_loop_takes_a_toy_controller(toys: None,
                                             capsys: pytest.CaptureFixture[str]) -> None:
    base = ["analyze", "loop", "--line", "fife", "--model", "paper", "--kp", "1e-4", "--ki",
            "2e-3", "--freq", "5.5", "--json"]
    code, out, err = _cli(capsys, *base, "--controller", "toy-pi")
    assert code == 0, err
    code_pi, out_pi, _ = _cli(capsys, *base, "--controller", "pi")
    toy, pi = json.loads(out), json.loads(out_pi)
    assert toy.pop("controller") == "toy-pi" and pi.pop("controller") == "pi"
    assert toy == pi  # the same law, found through what it declares, not its name


def test_analyze_loop_checks_the_toys_declared_ranges(toys: None,
                                                      capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = _cli(capsys, "analyze", "loop", "--line", "fife", "--model", "paper",
                        "--controller", "toy-pi", "--kp", "20", "--ki", "1")
    assert code == 2
    assert "--kp" in err and "20" in err and "10" in err  # the toy's range, not the PI's 1e3
    code, _, _ = _cli(capsys, "analyze", "loop", "--line", "fife", "--model", "paper",
                      "--controller", "pi", "--kp", "20", "--ki", "1", "--json")
    assert code == 0


def test_analyze_loop_refuses_a_toy_without_a_linear_part(capsys: pytest.CaptureFixture[str]
                                                          ) -> None:
    class Opaque(PaperPI):
        CAPABILITIES = Capabilities()

    register_controller("toy-opaque", lambda: Opaque)
    try:
        code, _, err = _cli(capsys, "analyze", "loop", "--controller", "toy-opaque")
    finally:
        unregister_controller("toy-opaque")
    assert code == 2 and "toy-opaque has no fixed linear part" in err


def test_the_sweep_fills_in_the_toys_disturbance_frequency(toys: None) -> None:
    from webtension.sweep import parse_spec, run_sweep

    def spec(name: str) -> dict[str, object]:
        return {"sweep": {"model": "active", "duration": 1.0, "settle_time": 0.5,
                          "compiled": False},
                "controller": {"name": name, "kp": 0.0, "kimc": 1e-4},
                "axes": {"section.speed": [0.25, 0.3]}}

    toy, imc = run_sweep(parse_spec(spec("toy-imc"))), run_sweep(parse_spec(spec("imc")))
    for metric in ("rms_error", "peak_error", "frequency_hz"):
        np.testing.assert_array_equal(toy.dataset[metric].values, imc.dataset[metric].values)


def test_export_plc_lists_the_toys(toys: None, capsys: pytest.CaptureFixture[str]) -> None:
    # the laws of an active dancer are what the registered controllers declare
    code, _, err = _cli(capsys, "export", "plc", "--from-line", "fife", "--controller",
                        "dancer-trim", "--out", "unused")
    assert code == 2 and "toy-imc" in err and "harmonic-imc" in err


IMC_PARAMS = ["--param", "kp=0.005", "--param", "kimc=0.02", "--param", "frequency=2.7",
              "--param", "output_min=-0.05", "--param", "output_max=0.05"]


def test_export_plc_renders_a_toy_with_the_block_it_declares(
        toys: None, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    written = {}
    for name in ("toy-imc", "imc"):
        out = tmp_path / name
        code, _, err = _cli(capsys, "export", "plc", "--controller", name, *IMC_PARAMS,
                            "--sample-period", "0.001", "--out", str(out))
        assert code == 0, err
        written[name] = {p.name: p.read_text(encoding="utf-8") for p in out.glob("*.st")}
    assert written["toy-imc"] and written["toy-imc"] == written["imc"]  # the same IMC block


def test_export_plc_refuses_a_toy_whose_block_it_cannot_generate(
        toys: None, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = _cli(capsys, "export", "plc", "--controller", "toy-unrendered",
                        *IMC_PARAMS, "--out", str(tmp_path / "out"))
    assert code == 2 and len(err.strip().splitlines()) == 1
    assert "toy-unrendered declares 'toy-block'" in err and "harmonic-imc" in err
    assert not (tmp_path / "out").exists()


def test_simulate_runs_a_toy_controller(toys: None, tmp_path: Path,
                                        capsys: pytest.CaptureFixture[str]) -> None:
    import pandas as pd

    frames = {}
    for name in ("toy-pi", "pi"):
        code, _, err = _cli(capsys, "simulate", "osu", "--duration", "0.3", "--out",
                            str(tmp_path / name), "--format", "csv", "--lock", "passive",
                            "--controller", name, "--param", "kp=2e-3", "--param", "ki=6e-3",
                            "--no-progress")
        assert code == 0, err
        frames[name] = pd.read_csv(tmp_path / name / "result.csv", index_col="time_s")
    pd.testing.assert_frame_equal(frames["toy-pi"], frames["pi"])  # the same law, by name


def _page_design(controller: str) -> object:
    from webtension.app.compute import DEFAULTS, parse_design

    return parse_design({**DEFAULTS, "dancer": "active", "controller": controller})


def test_the_page_tunes_and_runs_a_toy_by_its_declared_tuning(toys: None) -> None:
    from webtension.app.compute import tune_gains
    from webtension.app.loop_views import loop_controller_of

    toy, pi = _page_design("toy-pi"), _page_design("pi")
    # stability alone (settle=False): the default design's PI does not meet the settling rule
    assert tune_gains(toy, settle=False) == tune_gains(pi, settle=False)  # type: ignore[arg-type]
    assert isinstance(loop_controller_of(toy.loop), ToyPI)  # type: ignore[attr-defined]
    toy_imc = _page_design("toy-imc")
    assert isinstance(loop_controller_of(toy_imc.loop), ToyIMC)  # type: ignore[attr-defined]
    assert tune_gains(toy_imc, settle=False) == tune_gains(  # type: ignore[arg-type]
        _page_design("imc"), settle=False)  # type: ignore[arg-type]


def test_the_page_refuses_a_toy_it_has_no_gain_fields_for(toys: None) -> None:
    with pytest.raises(ParameterError, match="controller = 'toy-unrendered'") as info:
        _page_design("toy-unrendered")
    assert "toy-pi" in str(info.value) and "toy-imc" in str(info.value)


# --------------------------------------------------------------------------- a toy log format

TOY_SIGNATURE = b"TOYLOG\x00"


def _read_toy(path: str, columns: object) -> Log:
    raw = Path(path).read_bytes()[len(TOY_SIGNATURE):]
    values = np.frombuffer(raw, dtype="<f8").copy()
    rows = np.arange(1, values.size + 1, dtype=np.int64)
    return Log(path, ("tension",), {"tension": "N"}, {"tension": values}, rows, "", "",
               format="toy")


@pytest.fixture
def toy_format() -> Iterator[None]:
    register_log_format(LogFormat("toy", ".toy", _read_toy, signatures=(TOY_SIGNATURE,)))
    try:
        yield
    finally:
        unregister_log_format("toy")


def _toy_file(path: Path) -> Path:
    t = np.arange(4000) / 100.0
    x = 36.5 + 2.0 * np.sin(2 * np.pi * 0.7437 * t)
    path.write_bytes(TOY_SIGNATURE + x.astype("<f8").tobytes())
    return path


def test_read_log_detects_and_reads_the_toy_format(toy_format: None, tmp_path: Path) -> None:
    assert [f.name for f in log_formats()][-1] == "toy"
    log = read_log(_toy_file(tmp_path / "run.bin"))  # by its signature, not its name
    assert log.format == "toy" and log.units["tension"] == "N"
    assert log.column("tension").size == 4000


def test_fft_takes_the_toy_format(toy_format: None, tmp_path: Path,
                                  capsys: pytest.CaptureFixture[str]) -> None:
    path = _toy_file(tmp_path / "run.bin")
    code, out, err = _cli(capsys, "fft", str(path), "--column", "tension", "--fs", "100",
                          "--json")
    assert code == 0, err
    data = json.loads(out)
    assert data["fundamental_hz"] == pytest.approx(0.7437, abs=0.01)


def test_the_messages_list_the_toy_format(toy_format: None, tmp_path: Path) -> None:
    binary = tmp_path / "junk.dat"
    binary.write_bytes(b"\x00\x01\x02 not a log")
    with pytest.raises(ParameterError, match=r"\.parquet, \.xlsx or \.toy file"):
        read_log(binary)


def test_without_the_toy_the_messages_are_as_before(tmp_path: Path) -> None:
    binary = tmp_path / "junk.dat"
    binary.write_bytes(b"\x00\x01\x02 not a log")
    with pytest.raises(ParameterError, match=r"or a \.tdms, \.mat, \.parquet or \.xlsx file; "
                                             r"found binary data"):
        read_log(binary)

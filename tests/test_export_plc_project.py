"""PLCopen XML project (TC6 v2.01) and ``export plc --from-line``."""

from __future__ import annotations

import numpy as np
import pytest

from webtension.cli.main import main
from webtension.export.plc import PLC_BLOCKS, block_for, make_exported
from webtension.export.plc.lines import blocks_from_line
from webtension.export.plc.plcopen import (
    PlcOpenError,
    check_plcopen,
    plcopen_project,
    st_from_plcopen,
)
from webtension.export.plc.verify import run_block, run_kernel, signal_vectors
from webtension.sim import load_line

TOL = 1e-9


def run(args: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    code = 0
    try:
        main(args)
    except SystemExit as exc:
        code = int(exc.code or 0)
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture(scope="module")
def every_block() -> list:
    from test_export_plc_blocks import CASES

    return [block_for(make_exported(n, CASES[n], sample_period=0.001)) for n in PLC_BLOCKS]


def test_project_of_every_block_reads_against_tc6(every_block: list) -> None:
    xml = plcopen_project(every_block, name="all")
    project = check_plcopen(xml)
    pous = project.types.pous.pou
    assert [p.name for p in pous] == [b.name for b in every_block]
    assert all(p.pou_type.value == "functionBlock" for p in pous)
    pi = pous[0]
    names = [v.name for v in pi.interface.input_vars[0].variable]
    assert names[:4] == ["Enable", "Measurement", "TensionReference", "Feedforward"]
    kp = next(v for v in pi.interface.input_vars[0].variable if v.name == "Kp")
    assert kp.initial_value.simple_value.value == "0.01"
    assert kp.type.lreal is not None
    harmonic = next(p for p in pous if p.name == "WT_HarmonicIMC")
    gains = next(v for v in harmonic.interface.input_vars[0].variable if v.name == "Gains")
    assert gains.type.array.dimension[0].upper == "1"
    assert len(gains.initial_value.array_value.value) == 2


@pytest.mark.parametrize("edit", [
    ('pouType="functionBlock"', 'pouType="functionBlock" colour="red"'),
    ("<dataTypes />", "<dataTypes /><bogus />"),
    (' name="all"', ""),
    ('pouType="functionBlock"', 'pouType="fb"'),
    ("<LREAL />", "<DOUBLE />"),
])
def test_check_rejects_what_tc6_does_not_define(every_block: list, edit: tuple[str, str]) -> None:
    xml = plcopen_project(every_block[:1], name="all")
    assert edit[0] in xml
    with pytest.raises(PlcOpenError):
        check_plcopen(xml.replace(*edit, 1))


def test_st_rebuilt_from_the_xml_runs_like_the_kernel() -> None:
    """What the XML holds (interface + body) executes like the kernel, not only the .st."""
    obj = make_exported("pi", {"kp": 0.01, "ki": 0.5, "output_min": -0.02,
                               "output_max": 0.02}, sample_period=0.001)
    text = st_from_plcopen(check_plcopen(plcopen_project([block_for(obj)])))
    vectors = signal_vectors(n=1000, seed=5)
    ours, flags = run_block(text, "WT_PaperPI", vectors)
    ref, ref_flags = run_kernel(obj, vectors)
    assert np.max(np.abs(ours - ref)) <= TOL and np.array_equal(flags, ref_flags)


def test_from_line_exports_the_loop_and_the_rolls(tmp_path, capsys) -> None:
    code, out, err = run(["export", "plc", "--from-line", "fife", "--controller", "pi",
                          "--param", "kp=0.002", "--param", "ki=0.02", "--param",
                          "output_min=-0.986", "--param", "output_max=0.986",
                          "--out", str(tmp_path)], capsys)
    assert code == 0, err
    files = sorted(p.name for p in tmp_path.iterdir())
    assert files == ["WT_DiameterCalc_rewind.st", "WT_DiameterCalc_unwind.st", "WT_PaperPI.st",
                     "fife.xml"]
    pi_text = (tmp_path / "WT_PaperPI.st").read_text()
    assert "TensionReference : LREAL := 66.7;" in pi_text  # [control] reference of fife
    assert "SamplePeriod : LREAL := 0.001;" in pi_text
    project = check_plcopen((tmp_path / "fife.xml").read_text())
    assert len(project.types.pous.pou) == 3
    # The written roll blocks run like the diameter kernel with the roll's geometry.
    line = load_line("fife")
    exported = blocks_from_line(line, None, {})
    vectors = signal_vectors(n=600, seed=4)
    for item in exported:
        text = (tmp_path / f"{item.block.name}.st").read_text()
        ours, _ = run_block(text, item.block.name, vectors)
        ref, _ = run_kernel(item.obj, vectors)
        assert np.max(np.abs(ours - ref)) <= TOL
    unwind = next(e for e in exported if e.block.name.endswith("unwind"))
    assert unwind.obj.spec.core_diameter == pytest.approx(2 * 0.0381)
    assert unwind.obj.spec.max_diameter == pytest.approx(0.3) and not unwind.obj.spec.winding


@pytest.mark.parametrize("args, needle", [
    (["--from-line", "osu"], "nothing to export"),
    (["--from-line", "osu", "--controller", "dancer-trim", "--param", "kp=1",
      "--param", "ki=0", "--param", "kd=0"], "active dancer"),
    (["--from-line", "nope.toml"], "line"),
    (["--from-line", "fife", "--param", "kp=1"], "--controller"),
])
def test_from_line_errors_are_one_line(tmp_path, capsys, args, needle) -> None:
    code, _, err = run(["export", "plc", *args, "--out", str(tmp_path / "o")], capsys)
    assert code == 2 and len(err.strip().splitlines()) == 1 and needle in err
    assert not (tmp_path / "o").exists()


def test_the_calling_example_of_the_docs_parses_with_the_block() -> None:
    import re
    from pathlib import Path

    from webtension.export.plc import st_source
    from webtension.export.plc.evaluate import parse_st

    doc = (Path(__file__).resolve().parents[1] / "docs" / "plc-export.md").read_text()
    program = re.search(r"```st\n(.*?)```", doc, flags=re.DOTALL)
    assert program is not None
    imc = make_exported("imc", {"kp": 0.002, "kimc": 0.002, "frequency": 2.7},
                        sample_period=0.001)
    tree = parse_st(st_source(imc) + program.group(1))
    kinds = [type(item).__name__ for item in tree.items]
    assert kinds == ["FunctionBlock", "Program"]


def test_xhtml_wrapping_reads_against_tc6_both_ways(every_block: list) -> None:
    """CODESYS-style ``<xhtml xmlns=...>`` bodies and the default ``<xhtml:p>`` both validate
    and give the same Structured Text back; a wrapper outside XHTML's namespace does not."""
    plain = plcopen_project(every_block, name="all")
    wrapped = plcopen_project(every_block, name="all", xhtml=True)
    assert "<xhtml:p>" in plain and "<xhtml xmlns=" not in plain
    assert "<xhtml:p>" not in wrapped
    bodies = wrapped.count('<ST>\n            <xhtml xmlns="http://www.w3.org/1999/xhtml">')
    assert bodies == len(every_block)
    text = st_from_plcopen(check_plcopen(wrapped))
    assert text == st_from_plcopen(check_plcopen(plain))
    vectors = signal_vectors(n=600, seed=5)
    from plc_cases import CASES

    obj = make_exported("pi-industrial", CASES["pi-industrial"], sample_period=0.001)
    ours, flags = run_block(text, "WT_IndustrialPI", vectors)
    ref, ref_flags = run_kernel(obj, vectors)
    assert np.max(np.abs(ours - ref)) <= TOL and np.array_equal(flags, ref_flags)
    foreign = wrapped.replace('<xhtml xmlns="http://www.w3.org/1999/xhtml">',
                              '<xhtml xmlns="urn:not-xhtml">')
    with pytest.raises(PlcOpenError):
        check_plcopen(foreign)


def test_cli_xhtml_option_writes_the_codesys_form(tmp_path, capsys) -> None:
    code, out, err = run(["export", "plc", "--controller", "pi", "--param", "kp=0.01",
                          "--param", "ki=0.5", "--param", "output_min=-0.02", "--param",
                          "output_max=0.02", "--sample-period", "1 ms", "--xhtml", "--verify",
                          "--out", str(tmp_path)], capsys)
    assert code == 0, err
    xml = (tmp_path / "webtension_pi.xml").read_text()
    assert '<xhtml xmlns="http://www.w3.org/1999/xhtml">' in xml and "<xhtml:p>" not in xml
    assert [p.name for p in check_plcopen(xml).types.pous.pou] == ["WT_PaperPI"]
    assert "largest difference is 0 m/s" in out

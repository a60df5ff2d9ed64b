"""Every result a public function returns implements the result protocol (a meta-test).

Modelled on python-control's ``tests/kwargs_test.py``: the test walks the package instead of
listing what it checks, so a new result class is checked the day it is added. A class *looks
like a result* when it derives from :class:`webtension.core.results.ResultProtocol`, has a
``to_pandas``/``to_xarray`` of its own, or is named ``*Result``, ``*Outcome``, ``*Analysis`` or
``*Fit``; a public function named ``analyze*`` outside the CLI and the app returns one. Every
such class

- derives from ``ResultProtocol`` and defines ``success`` and ``message`` itself (the
  protocol's defaults say nothing);
- has an example in :data:`EXAMPLES` (built by the public function that returns it), on which
  ``success`` is a bool, ``message`` a str, ``units`` names exactly the signals,
  ``to_pandas()``'s columns and ``to_xarray()``'s variables are the signal names, and
  ``plot()`` returns matplotlib axes (or a figure, or an array of axes).

The checker is shown failing on a synthetic module with a non-conforming result
(:func:`test_the_checker_fails_on_an_injected_non_conforming_result`).
"""

from __future__ import annotations

import ast
import importlib
import importlib.util
import inspect
import pkgutil
import re
import sys
from collections.abc import Callable, Iterator
from pathlib import Path
from types import ModuleType
from typing import Any

import matplotlib
import numpy as np
import pytest

import webtension
from webtension.core.results import ResultProtocol

matplotlib.use("Agg")

#: Class names that say "I am what a computation returns".
RESULT_NAME = re.compile(r"(Result|Outcome|Analysis|Fit)$")
#: Public functions that compute an analysis (their return must be a result).
ANALYSIS_FUNCTION = re.compile(r"^analy[sz]e")
#: Layers that only serialise results (they may build dicts for JSON).
SERIALISING = ("webtension.cli", "webtension.app")

#: Classes that match the pattern but are not results, and why.
NOT_RESULTS: dict[str, str] = {
    "webtension.design.study.SampleOutcome":
        "what a user's model returns to the study engine for one sample (an input of "
        "run_study, gathered into StudyResult.samples)",
}


def _modules() -> Iterator[ModuleType]:
    for info in pkgutil.walk_packages(webtension.__path__, "webtension."):
        if info.name.startswith(("webtension.app.static", "webtension.__main__")):
            continue
        yield importlib.import_module(info.name)


def looks_like_result(cls: type) -> bool:
    """A class a computation returns: on the protocol, with its own tables, or so named."""
    if cls is ResultProtocol:
        return False
    if issubclass(cls, ResultProtocol):
        return True
    own = {name for klass in cls.__mro__[:-1] for name in vars(klass)}
    return bool(RESULT_NAME.search(cls.__name__)) or bool(own & {"to_pandas", "to_xarray"})


def result_classes(modules: Iterator[ModuleType] | list[ModuleType]) -> dict[str, type]:
    """Public classes defined in ``modules`` that look like results, by qualified name."""
    found: dict[str, type] = {}
    for module in modules:
        for name, obj in vars(module).items():
            if (inspect.isclass(obj) and obj.__module__ == module.__name__
                    and not name.startswith("_") and looks_like_result(obj)):
                qualified = f"{module.__name__}.{name}"
                if qualified not in NOT_RESULTS:
                    found[qualified] = obj
    return found


def _defines(cls: type, attribute: str) -> bool:
    """Whether a class below ResultProtocol in the MRO defines ``attribute``."""
    for klass in cls.__mro__:
        if klass is ResultProtocol:
            return False
        if attribute in vars(klass):
            return True
    return False


def class_problems(cls: type) -> list[str]:
    """What keeps a result class off the protocol (empty: it is on it)."""
    if not issubclass(cls, ResultProtocol):
        return [f"{cls.__name__} does not derive from ResultProtocol"]
    return [f"{cls.__name__} does not define {attr}" for attr in ("success", "message")
            if not _defines(cls, attr)]


def analysis_function_problems(module: ModuleType) -> list[str]:
    """Public ``analyze*`` functions of a computing layer that return no protocol result."""
    if module.__name__.startswith(SERIALISING):
        return []
    problems = []
    for name, func in vars(module).items():
        if not (inspect.isfunction(func) and func.__module__ == module.__name__
                and ANALYSIS_FUNCTION.match(name)):
            continue
        annotation = func.__annotations__.get("return")
        returned = module.__dict__.get(str(annotation)) if annotation is not None else None
        if not (inspect.isclass(returned) and issubclass(returned, ResultProtocol)):
            problems.append(f"{module.__name__}.{name} returns {annotation!r}, not a result")
    return problems


def _is_axes(obj: Any) -> bool:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    if isinstance(obj, Axes | Figure):
        return True
    return isinstance(obj, np.ndarray | list | tuple) and len(obj) > 0 and all(
        isinstance(a, Axes) for a in np.ravel(np.asarray(obj, dtype=object)))


def instance_problems(result: Any) -> list[str]:
    """What an instance of a result does wrong (empty: it conforms)."""
    import matplotlib.pyplot as plt

    kind = type(result).__name__
    problems = class_problems(type(result))
    if problems:
        return problems
    if not isinstance(result.success, bool | np.bool_):
        problems.append(f"{kind}.success is {type(result.success).__name__}, not bool")
    if not isinstance(result.message, str):
        problems.append(f"{kind}.message is {type(result.message).__name__}, not str")
    names = list(result.signals.signal_names)
    if not names:
        problems.append(f"{kind} has no signals")
    if list(result.units) != names:
        problems.append(f"{kind}.units names {list(result.units)[:5]}, signals {names[:5]}")
    columns = [str(c) for c in result.to_pandas().columns]
    if columns != names:
        problems.append(f"{kind}.to_pandas() columns {columns[:5]} != signals {names[:5]}")
    variables = set(map(str, result.to_xarray().data_vars))
    if not set(names) <= variables:
        problems.append(f"{kind}.to_xarray() lacks {sorted(set(names) - variables)[:5]}")
    if names and names[0] in columns and not np.array_equal(np.asarray(result.outputs[names[0]]),
                                    result.to_pandas()[names[0]].to_numpy(), equal_nan=True):
        problems.append(f"{kind}.outputs[{names[0]!r}] differs from its to_pandas() column")
    drawn = result.plot()
    try:
        if not _is_axes(drawn):
            problems.append(f"{kind}.plot() returned {type(drawn).__name__}, not axes")
    finally:
        plt.close("all")
    return problems


# -- examples: each result class built by the public function that returns it ----------------

def _sim() -> Any:
    from webtension.sim import SimOptions, load_line, simulate

    return simulate(load_line("osu"), duration=0.05, options=SimOptions(seed=1))


def _loop() -> Any:
    from webtension.control.pi import PaperPI
    from webtension.sim.lti import LoopOptions, simulate_loop

    return simulate_loop(([[-2.0]], [[4.0]], [[1.0]], [[0.0]]),
                         PaperPI(kp=0.0, ki=2.0, sample_period=0.01), duration=0.5,
                         options=LoopOptions(reference=1.0))


def _batch() -> Any:
    from webtension.control.pi import PaperPI
    from webtension.sim.batch import BatchOptions, simulate_batch

    plant = ([[-2.0]], [[4.0]], [[1.0]], [[0.0]])
    return simulate_batch([plant, plant], PaperPI(kp=0.0, ki=2.0, sample_period=0.01),
                          duration=0.2, options=BatchOptions(reference=1.0, record_every=5))


def _loop_analysis() -> Any:
    import control

    from webtension.analysis.closed_loop import analyze_loop
    from webtension.control.pi import PaperPI

    return analyze_loop(PaperPI(kp=0.0, ki=2.0, sample_period=0.01),
                        control.tf([1.0], [0.5, 1.0]), freq_hz=[0.1, 1.0, 10.0])


def _tuning() -> Any:
    import control

    from webtension.design.tuning import MarginSpec, tune_pi

    return tune_pi(control.tf([1.0], [0.5, 1.0]), sample_period=0.01,
                   margins=MarginSpec(max_sensitivity=1.6))


def _sweep() -> Any:
    from webtension.sweep import parse_spec, run_sweep

    return run_sweep(parse_spec({"sweep": {"model": "passive"},
                                 "base": {"section.speed": "56 fpm"},
                                 "axes": {"dancer.mass": [1.0, 2.0],
                                          "dancer.spring": [0.0, 400.0]}}))


def _tone() -> tuple[Any, float]:
    fs = 100.0
    t = np.arange(1000) / fs
    return 36.5 + 2.0 * np.sin(2 * np.pi * 0.74 * t), fs


def _spectrum() -> Any:
    from webtension.analysis.spectrum import amplitude_spectrum

    return amplitude_spectrum(*_tone(), unit="N")


def _spectrum_analysis() -> Any:
    from webtension.analysis.spectrum import analyze

    return analyze(*_tone(), n_harmonics=2)


def _harmonic_fit() -> Any:
    from webtension.analysis.spectrum import fit_harmonics

    return fit_harmonics(*_tone(), 0.74, n_harmonics=2, unit="N")


def _study() -> Any:
    from webtension.design.study import Prior, SampleOutcome, run_study

    def model(params: dict[str, float], noise_seed: int) -> SampleOutcome:
        return SampleOutcome(margins={"t": params["x"] - 0.3})

    prior = Prior("x", "uniform", 0.0, 1.0, (0.0, 1.0), "test")
    return run_study(model, [prior], ["t"], n=16, seed=0, variants=False)


def _web_break() -> Any:
    from webtension.control.web_break import WebBreakOptions, detect_web_break

    x = np.r_[np.zeros(50), np.full(50, 0.024)]
    return detect_web_break(0.01, dancer_position=x,
                            options=WebBreakOptions(stroke=0.05, hold_time=0.1))


def _experiment() -> Any:
    from webtension.experiments.definitions import paper_number
    from webtension.experiments.results import Comparison, ExperimentResult

    rows = [Comparison.against(paper_number("endless-56fpm", "passive reduction"), 26.5,
                               model="nonlinear simulator"),
            Comparison("endless-56fpm", "a range", "30-60", None, "%")]
    return ExperimentResult("endless", "Endless platform", comparisons=rows)


def _reproduce() -> Any:
    from webtension.experiments.reproduce import ReproduceOutcome
    from webtension.experiments.results import Verdict

    return ReproduceOutcome({}, [_experiment()], [Verdict("passive dancers attenuate", True,
                                                          "26.5 % at 56 fpm")])


def _section() -> Any:
    from webtension.model.presets import osu_section

    return osu_section()


def _frequency_response() -> Any:
    from webtension.analysis.frequency import active_responses

    return active_responses(_section(), [0.74, 2.7])["U_to_T2"]


def _attenuation() -> Any:
    from webtension.analysis.attenuation import passive_attenuation

    return passive_attenuation(_section(), [0.74, 2.7])


def _constraint() -> Any:
    from webtension.analysis.constraint import check_active_constraint

    return check_active_constraint(_section().replace(L1=0.4))


def _passive() -> Any:
    from webtension.analysis.dancer_analysis import analyze_passive

    return analyze_passive(_section(), [0.74, 2.7])


def _active() -> Any:
    from webtension.analysis.dancer_analysis import analyze_active

    return analyze_active(_section(), [0.74, 2.7])


#: Qualified class name -> a small example built through the public API.
EXAMPLES: dict[str, Callable[[], Any]] = {
    "webtension.sim.result.SimResult": _sim,
    "webtension.sim.lti.LoopResult": _loop,
    "webtension.sim.batch.BatchResult": _batch,
    "webtension.analysis.closed_loop.LoopAnalysis": _loop_analysis,
    "webtension.design.tuning.TuningResult": _tuning,
    "webtension.sweep.runner.SweepResult": _sweep,
    "webtension.analysis.spectrum.Spectrum": _spectrum,
    "webtension.analysis.spectrum.SpectrumAnalysis": _spectrum_analysis,
    "webtension.analysis._spectrum_fit.HarmonicFit": _harmonic_fit,
    "webtension.design.study.StudyResult": _study,
    "webtension.control.web_break.WebBreakResult": _web_break,
    "webtension.experiments.results.ExperimentResult": _experiment,
    "webtension.experiments.reproduce.ReproduceOutcome": _reproduce,
    "webtension.analysis.frequency.FrequencyResponse": _frequency_response,
    "webtension.analysis.attenuation.PassiveAttenuation": _attenuation,
    "webtension.analysis.constraint.ConstraintCheck": _constraint,
    "webtension.analysis.dancer_analysis.PassiveAnalysis": _passive,
    "webtension.analysis.dancer_analysis.ActiveAnalysis": _active,
}


@pytest.fixture(scope="module")
def package_results() -> dict[str, type]:
    return result_classes(list(_modules()))


def test_every_result_class_is_on_the_protocol(package_results: dict[str, type]) -> None:
    problems = [p for cls in package_results.values() for p in class_problems(cls)]
    assert not problems, problems


def test_every_analysis_function_returns_a_result() -> None:
    problems = [p for module in _modules() for p in analysis_function_problems(module)]
    assert not problems, problems


def test_every_result_class_has_an_example(package_results: dict[str, type]) -> None:
    assert set(package_results) == set(EXAMPLES), (
        "add an example for", sorted(set(package_results) - set(EXAMPLES)),
        "drop the example of", sorted(set(EXAMPLES) - set(package_results)))


@pytest.mark.parametrize("name", sorted(EXAMPLES))
def test_each_result_conforms(name: str) -> None:
    result = EXAMPLES[name]()
    assert f"{type(result).__module__}.{type(result).__name__}" == name
    assert instance_problems(result) == []


# -- the checker on injected violations -----------------------------------------------------

SYNTHETIC = '''
from __future__ import annotations

from dataclasses import dataclass
import numpy as np
from webtension.core.results import ResultProtocol, SignalTable


@dataclass
class FooResult:                      # a result class off the protocol
    value: float


class Renamed(ResultProtocol):        # on it, but renames its columns and says nothing
    def signal_table(self):
        return SignalTable("time", "s", np.arange(3.0), ("a",), ("N",), np.ones((3, 1)))

    def to_pandas(self):
        return super().to_pandas().rename(columns={"a": "a_N"})


class Conforming(ResultProtocol):
    success = True
    message = ""

    def signal_table(self):
        return SignalTable("time", "s", np.arange(3.0), ("a",), ("N",), np.ones((3, 1)))


def analyze_foo(x) -> dict:           # an analysis that returns a dict
    return {"x": x}
'''


def _synthetic(tmp_path: Path, source: str) -> ModuleType:
    path = tmp_path / "synthetic_results.py"
    path.write_text(source, encoding="utf-8")
    spec = importlib.util.spec_from_file_location("synthetic_results", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules["synthetic_results"] = module
    try:
        spec.loader.exec_module(module)
    finally:
        del sys.modules["synthetic_results"]
    return module


def test_the_checker_fails_on_an_injected_non_conforming_result(tmp_path: Path) -> None:
    module = _synthetic(tmp_path, SYNTHETIC)
    found = result_classes([module])
    assert set(found) == {"synthetic_results.FooResult", "synthetic_results.Renamed",
                          "synthetic_results.Conforming"}
    assert class_problems(found["synthetic_results.FooResult"]) == [
        "FooResult does not derive from ResultProtocol"]
    assert class_problems(found["synthetic_results.Renamed"]) == [
        "Renamed does not define success", "Renamed does not define message"]
    assert class_problems(found["synthetic_results.Conforming"]) == []
    assert instance_problems(module.Conforming()) == []
    renamed = type("RenamedSaying", (module.Renamed,), {"success": True, "message": ""})()
    assert instance_problems(renamed) == [
        "RenamedSaying.to_pandas() columns ['a_N'] != signals ['a']"]
    assert analysis_function_problems(module) == [
        "synthetic_results.analyze_foo returns 'dict', not a result"]


def test_the_checker_sees_a_plot_that_returns_nothing(tmp_path: Path) -> None:
    module = _synthetic(tmp_path, SYNTHETIC + '''

class Silent(Conforming):
    def plot(self, signals=None, ax=None):
        super().plot()
'''
    )
    assert instance_problems(module.Silent()) == ["Silent.plot() returned NoneType, not axes"]


def test_the_cli_only_serialises_the_dancer_analyses() -> None:
    # ``analyze passive/active`` compute nothing themselves: they print or serialise the
    # analysis layer's result (the frequency module only parses --freq and --model).
    source = Path(importlib.import_module("webtension.cli.analyze_dancer").__file__ or ""
                  ).read_text(encoding="utf-8")
    imported = {node.module for node in ast.walk(ast.parse(source))
                if isinstance(node, ast.ImportFrom) and node.module
                and node.module.startswith("webtension.analysis")}
    assert imported == {"webtension.analysis.dancer_analysis", "webtension.analysis.frequency"}
    for computation in ("passive_attenuation", "passive_responses", "active_responses",
                        "check_active_constraint", "required_mass", "equilibrium_tension_sum"):
        assert f"{computation}(" not in source, computation

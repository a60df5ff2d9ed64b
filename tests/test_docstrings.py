"""Meta-test (as python-control does): every public callable documents each of its arguments.

Walks every module of the package; for each public function, and each public class's
``__init__``, the numpydoc ``Parameters`` section must name every argument. Each public method
of a public class (properties aside) must also name its arguments, and have a ``Returns`` (or
``Yields``) section when it is annotated to return something; the checkers are shown failing
on a class written to break each rule.
"""

from __future__ import annotations

import enum
import importlib
import inspect
import pkgutil
import re

import pytest

import webtension

SKIP_MODULE_PREFIXES = ("webtension.cli", "webtension.app.static")

#: Public methods whose docstring still lacks a parameter or a ``Returns`` section, by
#: owner. The list only shrinks: a fixed entry fails ``test_known_methods_are_current``.
KNOWN_METHODS: dict[str, str] = {
    "webtension.analysis.closed_loop.LoopAnalysis.hidden_drift": "ext",
    "webtension.analysis.closed_loop.LoopAnalysis.summary": "ext",
    "webtension.analysis.closed_loop.ActuatorLag.transfer_function": "ext",
    "webtension.analysis.constraint.ConstraintCheck.zeros_as_pairs": "ext",
    "webtension.analysis.working_loop.WorkingLoopThresholds.describe": "ext",
    "webtension.analysis.working_loop.LoopAssessment.as_dict": "ext",
    "webtension.control.dancer_control.LoadCellTensionPI.transfer_function": "ext",
    "webtension.control.diameter.DiameterOptions.params": "ext",
    "webtension.control.gain_schedule.GainSchedule.scale": "ext",
    "webtension.control.gain_schedule.GainSchedule.gains": "ext",
    "webtension.control.harmonic_imc.HarmonicIMC.from_plant": "ext",
    "webtension.control.harmonic_imc.HarmonicIMC.frequencies": "ext",
    "webtension.control.harmonic_imc.HarmonicIMC.transfer_function": "ext",
    "webtension.control.imc.PaperIMC.transfer_coefficients": "ext",
    "webtension.control.imc.PaperIMC.transfer_function": "ext",
    "webtension.control.industrial_pi.IndustrialPI.transfer_coefficients": "ext",
    "webtension.control.industrial_pi.IndustrialPI.transfer_function": "ext",
    "webtension.control.repetitive.RepetitiveController.from_roller": "ext",
    "webtension.control.repetitive.RepetitiveController.frequency_response": "ext",
    "webtension.control.repetitive.RepetitiveController.transfer_coefficients": "ext",
    "webtension.control.repetitive.RepetitiveController.transfer_function": "ext",
    "webtension.control.repetitive.RepetitiveController.contraction": "ext",
    "webtension.control.robust.Safeguards.common_params": "ext",
    "webtension.control.stc.DirectSTR.controller_polynomials": "ext",
    "webtension.control.stc.DirectSTR.transfer_function": "ext",
    "webtension.control.web_break.WebBreakOptions.params": "ext",
    "webtension.control.web_break.WebBreakDetector.update": "ext",
    "webtension.design.active.ActiveDesign.as_dict": "ext",
    "webtension.design.identify.Identification.as_dict": "ext",
    "webtension.design.passive.PassiveDesign.as_dict": "ext",
    "webtension.design.tuning.MarginSpec.implied_gain_margin_db": "ext",
    "webtension.design.tuning.MarginSpec.met_by": "ext",
    "webtension.design.tuning.MarginSpec.describe": "ext",
    "webtension.design.tuning.TuningResult.gains": "ext",
    "webtension.design.tuning.TuningResult.transfer_function": "ext",
    "webtension.model.paper_active.ActivePolynomials.zeros": "ext",
    "webtension.model.paper_passive.PassivePolynomials.poles": "ext",
    "webtension.model.params.DancerSection.replace": "ext",
    "webtension.app.experiments.ExperimentPresets.status": "page",
    "webtension.app.jobs.Job.status": "page",
    "webtension.app.jobs.JobManager.start": "page",
    "webtension.app.jobs.JobManager.get": "page",
    "webtension.app.jobs.JobManager.cancel": "page",
    "webtension.app.server.DesignerServer.warm_up": "page",
    "webtension.sim.compiled.CompiledLine.rhs": "physics",
    "webtension.sim.compiled.CompiledLine.derivative": "physics",
    "webtension.sim.compiled.CompiledLine.index": "physics",
    "webtension.sim.compiled.CompiledLine.input_index": "physics",
    "webtension.sim.compiled.CompiledLine.aux_index": "physics",
    "webtension.sim.line.Line.element": "physics",
    "webtension.sim.line.Line.span_tension": "physics",
    "webtension.sim.line.Line.with_locked": "physics",
    "webtension.sim.line.Line.with_settings": "physics",
    "webtension.sim.line.Line.to_toml": "physics",
    "webtension.sim.linearization.DancerSubsystem.state_space": "physics",
    "webtension.sim.lti.LinearPlant.input_index": "physics",
    "webtension.sim.lti.LinearPlant.output_index": "physics",
    "webtension.sim.result_files.ResultWriter.close": "physics",
    "webtension.sim.stepper.LineStepper.line_speed_at": "physics",
    "webtension.sim.stepper.LineStepper.value": "physics",
    "webtension.sim.stepper.LineStepper.events": "physics",
    "webtension.export.plc.evaluate.BlockDefinition.instance": "plant",
    "webtension.experiments.fife.Point.working": "study",
    "webtension.experiments.fife.Point.events": "study",
    "webtension.experiments.results.Comparison.as_dict": "study",
    "webtension.experiments.results.Verdict.as_dict": "study",
    "webtension.experiments.results.Calibration.as_dict": "study",
    "webtension.experiments.standard.Design.describe": "study",
}


def _modules() -> list[str]:
    names = []
    for info in pkgutil.walk_packages(webtension.__path__, "webtension."):
        if info.name.startswith(SKIP_MODULE_PREFIXES) or "._" in info.name:
            continue
        names.append(info.name)
    return sorted(names)


def _documented(doc: str) -> set[str]:
    found: set[str] = set()
    for match in re.finditer(r"^\s*([\w*, ]+?)\s*:(?!:)", doc, flags=re.MULTILINE):
        for name in match.group(1).split(","):
            found.add(name.strip().lstrip("*"))
    return found


def _undocumented(obj: object, doc: str | None) -> list[str]:
    try:
        signature = inspect.signature(obj)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return []
    params = [p for p in signature.parameters.values() if p.name not in ("self", "cls")
              and not p.name.startswith("_")]
    if not params:
        return []
    if not doc:
        return [p.name for p in params]
    documented = _documented(doc)
    return [p.name for p in params if p.name not in documented]


def _public_callables() -> list[tuple[str, object, str | None]]:
    items = []
    for module_name in _modules():
        module = importlib.import_module(module_name)
        for name, obj in vars(module).items():
            if name.startswith("_") or getattr(obj, "__module__", None) != module_name:
                continue
            if inspect.isclass(obj) and getattr(obj, "_is_protocol", False):
                continue  # typing.Protocol: its methods are documented on the implementations
            if inspect.isclass(obj) and issubclass(obj, enum.Enum):
                continue  # an enum: its "constructor" is the lookup of a member by value
            if inspect.isclass(obj):
                doc = (obj.__doc__ or "") + "\n" + (obj.__init__.__doc__ or "")
                items.append((f"{module_name}.{name}", obj, doc))
            elif hasattr(obj, "py_func"):  # a numba dispatcher: check the Python function
                obj = obj.py_func
            if inspect.isfunction(obj) and not inspect.isclass(obj):
                if obj.__name__.endswith("_step") or obj.__name__.endswith("_kernel"):
                    continue  # compiled kernels: documented by their module's contract
                items.append((f"{module_name}.{name}", obj, obj.__doc__))
    return items


@pytest.mark.parametrize(("qualname", "obj", "doc"), _public_callables(),
                         ids=lambda v: v if isinstance(v, str) and v.startswith("webtension")
                         else "")
def test_every_argument_is_documented(qualname: str, obj: object, doc: str | None) -> None:
    missing = _undocumented(obj, doc)
    assert not missing, f"{qualname}: arguments not in its docstring: {missing}"


_RETURNS = re.compile(r"^\s*(Returns|Yields)\s*\n\s*-{3,}", re.MULTILINE)


def method_problems(method: object) -> list[str]:
    """What a public method's docstring lacks: undocumented arguments, a ``Returns`` section."""
    func = method.__func__ if isinstance(method, staticmethod | classmethod) else method
    if not inspect.isfunction(func):
        return []
    doc = inspect.getdoc(func) or ""  # an override without a docstring inherits its base's
    problems = [f"argument {name!r} not documented" for name in _undocumented(func, doc)]
    returns = inspect.signature(func).return_annotation
    if returns not in (inspect.Signature.empty, None, "None") \
            and not _RETURNS.search(doc):
        problems.append(f"no Returns section (returns {returns})")
    return problems


def _public_methods() -> list[tuple[str, object]]:
    items = []
    for qualname, obj, _ in _public_callables():
        if not inspect.isclass(obj):
            continue
        for name, member in vars(obj).items():
            if not name.startswith("_"):
                items.append((f"{qualname}.{name}", member))
    return items


METHODS = _public_methods()


@pytest.mark.parametrize(("qualname", "method"), METHODS, ids=[q for q, _ in METHODS])
def test_every_method_documents_its_parameters_and_returns(qualname: str,
                                                          method: object) -> None:
    if qualname in KNOWN_METHODS:
        return
    problems = method_problems(method)
    assert not problems, f"{qualname}: {'; '.join(problems)}"


def test_known_methods_are_current() -> None:
    failing = {q for q, m in METHODS if method_problems(m)}
    fixed = sorted(set(KNOWN_METHODS) - failing)
    assert not fixed, f"fixed, remove from KNOWN_METHODS: {fixed}"


class _Injected:
    def step(self, state: int, signals: int) -> float:
        """One step.

        Parameters
        ----------
        state : int
            The state.
        """
        return 0.0

    def fine(self, state: int) -> float:
        """One step.

        Parameters
        ----------
        state : int
            The state.

        Returns
        -------
        float
            Nothing much.
        """
        return 0.0


def test_the_method_checker_fails_on_an_injected_class() -> None:
    assert method_problems(vars(_Injected)["step"]) == [
        "argument 'signals' not documented", "no Returns section (returns float)"]
    assert method_problems(vars(_Injected)["fine"]) == []

"""The paper's five conclusions, each decided from the numbers the experiments computed.

Every experiment publishes named numbers in ``ExperimentResult.metrics``; here they are read as
``"<experiment key>.<name>"``. A conclusion holds only when the numbers it needs were computed
*and* they support it; when a number is missing (a piece of the project that has not landed, or
a failed run) the conclusion is reported as not holding, and the evidence says what is missing.

Examples
--------
>>> from webtension.experiments.results import ExperimentResult
>>> endless = ExperimentResult("endless", "Endless", metrics={
...     "passive_56": 28.0, "passive_200": 2.0, "active_56": 75.0, "active_200": 30.0})
>>> maps = ExperimentResult("frequency_maps", "Maps", metrics={"r_min_above_resonance": 0.97})
>>> verdict = evaluate_conclusions([endless, maps])[0]
>>> verdict.holds, verdict.key
(True, 'passive-low-frequency')
>>> evaluate_conclusions([])[0].holds  # nothing computed: not supported
False
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

from webtension.experiments.definitions import CONCLUSIONS, PaperConclusion
from webtension.experiments.results import ExperimentResult, Verdict

__all__ = ["evaluate_conclusions", "gather_evidence", "gather_metrics"]

Metrics = dict[str, float]


def gather_metrics(results: Sequence[ExperimentResult]) -> Metrics:
    """All experiments' metrics in one mapping, keyed ``"<experiment>.<name>"``.

    Parameters
    ----------
    results : sequence of ExperimentResult
        The experiments' results.

    Returns
    -------
    dict
        Only finite values are kept.
    """
    merged: Metrics = {}
    for result in results:
        for name, value in result.metrics.items():
            if value is not None and math.isfinite(value):
                merged[f"{result.key}.{name}"] = float(value)
    return merged


def gather_evidence(results: Sequence[ExperimentResult]) -> dict[str, str]:
    """All experiments' evidence texts (``ExperimentResult.evidence``) in one mapping.

    Parameters
    ----------
    results : sequence of ExperimentResult
        The experiments' results.

    Returns
    -------
    dict
        Keyed ``"<experiment>.<name>"``, like :func:`gather_metrics`.
    """
    return {f"{r.key}.{name}": text for r in results for name, text in r.evidence.items()}


class _Missing(Exception):
    pass


@dataclass(frozen=True)
class _Evidence:
    """What the rules read: the experiments' numbers and their verdict texts (in words)."""

    metrics: Mapping[str, float]
    texts: Mapping[str, str]


def _get(m: _Evidence, key: str) -> float:
    if key not in m.metrics:
        raise _Missing(key)
    return m.metrics[key]


def _text(m: _Evidence, key: str) -> str:
    return m.texts.get(key, "")


def _passive(m: _Evidence) -> tuple[bool, str]:
    p56, p200 = _get(m, "endless.passive_56"), _get(m, "endless.passive_200")
    r_high = _get(m, "frequency_maps.r_min_above_resonance")
    holds = p56 - p200 >= 10.0 and p200 < 10.0 and r_high >= 0.9
    return holds, (f"simulated passive reduction {p56:.1f} % at 0.74 Hz vs {p200:.1f} % at "
                   f"2.7 Hz; smallest r(ω) of the dancer at and above its resonance "
                   f"{r_high:.2f} (>= 0.9 means no attenuation there)")


def _active(m: _Evidence) -> tuple[bool, str]:
    """Conclusion 2: the test of docs/reproduction.md, decided in experiments.fig15."""
    holds = _get(m, "fig15.conclusion_holds") > 0.5
    a200, p200 = _get(m, "endless.active_200"), _get(m, "endless.passive_200")
    return holds, (f"{_text(m, 'fig15.conclusion')}. For reference, the OSU active dancer "
                   f"(7 Hz actuator, PI calibrated at 0.74 Hz) gives {a200:.1f} % at 2.7 Hz vs "
                   f"passive {p200:.1f} %")


def _span(m: _Evidence) -> tuple[bool, str]:
    """Conclusion 3: the test of docs/reproduction.md, judged in the nonlinear simulator."""
    holds = _get(m, "frequency_maps.span_simulator_shows") > 0.5
    return holds, _text(m, "frequency_maps.span")


def _bandwidth(m: _Evidence) -> tuple[bool, str]:
    """Conclusion 4: the test of docs/reproduction.md, decided in experiments.hardware."""
    bandwidth = _get(m, "hardware.actuator_bandwidth_holds") > 0.5
    capacity = _get(m, "hardware.actuator_capacity_holds") > 0.5
    parts = (f"bandwidth part {'holds' if bandwidth else 'does not hold'}, capacity part "
             f"{'holds' if capacity else 'does not hold'}")
    return bandwidth and capacity, f"{parts}: {_text(m, 'hardware.actuator')}"


def _load_cell(m: _Evidence) -> tuple[bool, str]:
    """Conclusion 5: the test of docs/reproduction.md, decided in experiments.hardware."""
    holds = _get(m, "hardware.load_cell_holds") > 0.5
    return holds, _text(m, "hardware.load_cell")


_RULES: dict[str, Callable[[_Evidence], tuple[bool, str]]] = {
    "passive-low-frequency": _passive,
    "active-wider-band": _active,
    "span-constraint": _span,
    "actuator-bandwidth": _bandwidth,
    "load-cell": _load_cell,
}


def _verdict(conclusion: PaperConclusion, evidence_in: _Evidence) -> Verdict:
    try:
        holds, evidence = _RULES[conclusion.key](evidence_in)
    except _Missing as exc:
        return Verdict(conclusion.text, False,
                       f"not supported: the number '{exc.args[0]}' could not be computed in "
                       f"this run (see 'missing'). Test: {conclusion.test}.", conclusion.key)
    return Verdict(conclusion.text, bool(holds), f"{evidence}. Test: {conclusion.test}.",
                   conclusion.key)


def evaluate_conclusions(results: Sequence[ExperimentResult]) -> list[Verdict]:
    """Decide each of the paper's conclusions from the experiments' metrics.

    Parameters
    ----------
    results : sequence of ExperimentResult
        The experiments' results.

    Returns
    -------
    list of Verdict
        One per conclusion, in the paper's order.
    """
    evidence = _Evidence(gather_metrics(results), gather_evidence(results))
    return [_verdict(conclusion, evidence) for conclusion in CONCLUSIONS]

"""The paper's five conclusions decided across the lines it could have meant.

:func:`run_ensemble` runs the study engine (:mod:`webtension.design.study`) twice — the OSU
platform (conclusions 1, 3, 4, 5 and the consistency stage) and the Fife line (conclusion 2,
whose passive dancers are the kept OSU samples') — and :func:`conclusion_fields` turns each
test into the ``summary.json`` keys of ``docs/reproduction.md`` (``verdict``, ``probability``,
``interval``, ``n_samples``, ``n_untestable``, ``deciding_assumptions``, ``boundary``,
``prior_variants``). :func:`ensemble_result` is the report's section: every sample in CSV, and
figures that show the spread over the samples, not one line.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd

from webtension.design.study import (
    DEFAULT_SAMPLES,
    QUICK_SAMPLES,
    Prior,
    StudyResult,
    TestSummary,
    run_study,
)
from webtension.experiments import ensemble_fife, ensemble_osu
from webtension.experiments.ensemble_lines import FIFE_PRIORS, OSU_PRIORS, PASSIVE_NAMES, nominal
from webtension.experiments.results import ExperimentResult, FigureOutput
from webtension.report.figures import figure_png, new_figure

__all__ = [
    "ALL_PRIORS",
    "CONCLUSION_TESTS",
    "Ensemble",
    "EnsembleSettings",
    "conclusion_fields",
    "ensemble_result",
    "run_ensemble",
]

#: Conclusion key -> the engine's tests deciding it (two readings for conclusion 2).
CONCLUSION_TESTS: dict[str, tuple[str, ...]] = {
    "passive-low-frequency": ("passive-low-frequency",),
    "active-wider-band": ensemble_fife.FIFE_TESTS,
    "span-constraint": ("span-constraint",),
    "actuator-bandwidth": ("actuator-bandwidth",),
    "load-cell": ("load-cell",),
}
#: Every prior by name (the names ``--prior`` accepts).
ALL_PRIORS: dict[str, Prior] = {p.name: p for p in (*OSU_PRIORS, *FIFE_PRIORS)}
#: The Fife study's kept samples by default: its per-sample cost is about four times the OSU
#: study's, so the 10-minute budget cannot hold 128 (docs/reproduction.md, changelog).
FIFE_SAMPLES = 24
#: ``--quick``: Fife samples.
FIFE_QUICK_SAMPLES = 2


@dataclass
class EnsembleSettings:
    """How large the ensemble is and where it runs.

    Parameters
    ----------
    n_osu, n_fife : int, optional
        Kept samples aimed at (default 128 and :data:`FIFE_SAMPLES`; quick 16 and 2).
    quick : bool
        Shorter runs, fewer samples; every verdict "indicative".
    workers : int
        Local processes.
    scheduler : str, optional
        Dask scheduler address instead.
    priors : dict
        Name -> Prior replacing the pre-registered one (``--prior``).
    """

    n_osu: int | None = None
    n_fife: int | None = None
    quick: bool = False
    workers: int = 2
    scheduler: Any = None
    priors: dict[str, Prior] = field(default_factory=dict)

    def sizes(self) -> tuple[int, int]:
        """(OSU, Fife) kept samples aimed at; ``--samples N`` scales the Fife study with it.

        Returns
        -------
        (int, int)
        """
        osu = self.n_osu or (QUICK_SAMPLES if self.quick else DEFAULT_SAMPLES)
        default = FIFE_QUICK_SAMPLES if self.quick else FIFE_SAMPLES
        scaled = max(2, round(FIFE_SAMPLES * self.n_osu / DEFAULT_SAMPLES)) if self.n_osu else 0
        return osu, self.n_fife or scaled or default


@dataclass
class Ensemble:
    """The two studies.

    Parameters
    ----------
    osu, fife : StudyResult
        The OSU and Fife studies.
    settings : EnsembleSettings
        What was run.
    """

    osu: StudyResult
    fife: StudyResult
    settings: EnsembleSettings


def _priors(base: tuple[Prior, ...], overrides: Mapping[str, Prior]) -> list[Prior]:
    return [overrides.get(p.name, p) for p in base]


def run_ensemble(settings: EnsembleSettings, *, seed: int = 0,
                 progress: Callable[[str, int, int], None] | None = None) -> Ensemble:
    """Run the OSU and the Fife studies.

    Parameters
    ----------
    settings : EnsembleSettings
        Sizes, priors, where to run.
    seed : int
        Master seed.
    progress : callable, optional
        ``progress(study, done, total)``.

    Returns
    -------
    Ensemble
    """
    n_osu, n_fife = settings.sizes()
    osu_priors = _priors(OSU_PRIORS, settings.priors)
    fife_priors = _priors(FIFE_PRIORS, settings.priors)

    def tick(name: str) -> Callable[[int, int], None] | None:
        return None if progress is None else functools.partial(progress, name)

    nominal_gains = ensemble_osu.nominal_pi(nominal(osu_priors))
    quick = settings.quick
    osu = run_study(functools.partial(ensemble_osu.evaluate, quick=quick, nominal=nominal_gains),
                    osu_priors, ensemble_osu.OSU_TESTS, n=n_osu, seed=seed, quick=quick,
                    n_variant=max(4, n_osu // 4) if quick else max(12, n_osu // 8),
                    n_floor=min(4 if quick else 16, max(2, n_osu // 2)),
                    workers=settings.workers, scheduler=settings.scheduler,
                    progress=tick("OSU platform"))
    kept = osu.samples[osu.samples["kept"]]
    passive = [{k: float(row[k]) for k in PASSIVE_NAMES} for _, row in kept.iterrows()]
    fife = run_study(functools.partial(ensemble_fife.evaluate, passive=passive, quick=quick),
                     fife_priors, ensemble_fife.FIFE_TESTS, n=n_fife, seed=seed + 1,
                     quick=quick, variants=not quick, n_variant=min(12, max(4, n_fife)),
                     n_floor=1 if quick else min(4, max(1, n_fife // 2)),
                     workers=settings.workers,
                     scheduler=settings.scheduler, progress=tick("Fife line"))
    return Ensemble(osu, fife, settings)


def _summary(ensemble: Ensemble, test: str) -> tuple[TestSummary, StudyResult]:
    study = ensemble.osu if test in ensemble.osu.tests else ensemble.fife
    return study.tests[test], study


def _interval(s: TestSummary) -> str:
    low, high = s.interval
    return (f"P = {s.probability:.2f}, 90 % interval [{low:.2f}, {high:.2f}]"
            if math.isfinite(s.probability) else "no testable sample")


def _medians(study: StudyResult, names: tuple[tuple[str, str], ...]) -> str:
    parts = []
    for column, label in names:
        med, lo, hi = study.metric(column)
        if math.isfinite(med):
            parts.append(f"{label} {med:.1f} % (90 % of samples {lo:.1f} to {hi:.1f})")
    return "; ".join(parts)


_MEDIANS: dict[str, tuple[tuple[str, str], ...]] = {
    "passive-low-frequency": (("passive_56_percent", "passive at 0.74 Hz"),
                              ("passive_200_percent", "passive at 2.7 Hz")),
    "span-constraint": (("active_56_ratio1_percent", "PI at L2/L1 = 1"),
                        ("active_56_ratio3_percent", "PI at L2/L1 = 3"),
                        ("active_56_ratio1_xterms_percent", "PI at L2/L1 = 1, X terms on"),
                        ("active_56_ratio3_xterms_percent", "PI at L2/L1 = 3, X terms on")),
    "actuator-bandwidth": (("actuator_3hz_2F_p2p_percent", "p2p with 3 Hz, 2F"),
                           ("actuator_30hz_2F_p2p_percent", "p2p with 30 Hz, 2F"),
                           ("actuator_30hz_0.5F_p2p_percent", "p2p with 30 Hz, 0.5F")),
    "load-cell": (("active_56_cell2hz_percent", "PI with a 2 Hz cell"),
                  ("active_56_cell50hz_percent", "PI with a 50 Hz cell"),
                  ("active_56_nominal_design_percent", "PI designed on the nominal line")),
}


def _fields(s: TestSummary) -> dict[str, Any]:
    return s.as_dict()


def _metric_fields(study: StudyResult, names: tuple[tuple[str, str], ...]
                   ) -> dict[str, dict[str, Any]]:
    """Each metric's median and 90 % range over the kept samples, for ``summary.json``."""
    out: dict[str, dict[str, Any]] = {}
    kept = study.samples[study.samples["kept"]]
    for column, label in names:
        med, lo, hi = study.metric(column)
        finite = (int(np.isfinite(kept[column].to_numpy(dtype=float)).sum())
                  if column in kept else 0)
        out[column] = {"label": label, "unit": "%",
                       "median": med if math.isfinite(med) else None,
                       "interval": [lo, hi] if math.isfinite(med) else None,
                       "n_samples": finite}
    return out


def conclusion_fields(ensemble: Ensemble) -> dict[str, dict[str, Any]]:
    """Each conclusion's ensemble keys for ``summary.json``, by conclusion key.

    Parameters
    ----------
    ensemble : Ensemble
        The two studies.

    Returns
    -------
    dict
        Conclusion key -> ``verdict``, ``probability``, ``interval``, ``n_samples``,
        ``n_untestable``, ``deciding_assumptions``, ``boundary``, ``prior_variants``,
        ``robust``, ``noise_floor``, ``indicative``, ``ensemble_evidence``, ``metrics``
        (metric -> ``label``, ``unit``, ``median``, ``interval`` [5th, 95th percentile over
        the kept samples], ``n_samples``: the numbers the page's presets show) and, for
        conclusion 2, ``readings``: the same keys per reading of the 700 fpm point.
    """
    out: dict[str, dict[str, Any]] = {}
    for key, tests in CONCLUSION_TESTS.items():
        summaries = [_summary(ensemble, t) for t in tests]
        first, study = summaries[0]
        entry = _fields(first)
        entry["metrics"] = _metric_fields(study, _MEDIANS.get(key, ()))
        drawn = f"{study.n_kept} kept of {study.n_drawn} drawn"
        if len(tests) > 1:
            readings = {t.split("[", 1)[1].rstrip("]"): _fields(s) for t, (s, _) in
                        zip(tests, summaries, strict=True)}
            verdicts = {r["verdict"] for r in readings.values()}
            entry["readings"] = readings
            if len(verdicts) > 1:
                entry["verdict"] = "depends on unknowns"
                entry["boundary"] = ("depends on the reading of the paper's 700 fpm point: "
                                     + "; ".join(f"{v['verdict']} with the {r}"
                                                 for r, v in readings.items()))
            text = " | ".join(f"{r}: {v['verdict']}, {_interval(s)}" for (r, v), (s, _)
                              in zip(readings.items(), summaries, strict=True))
        else:
            text = f"{first.verdict}: {_interval(first)}"
            medians = _medians(study, _MEDIANS.get(key, ()))
            if medians:
                text += f"; medians {medians}"
        deciding = ", ".join(entry["deciding_assumptions"]) or "none beats the dummy"
        variants = (", ".join(f"{k} {v}" for k, v in first.prior_variants.items())
                    + ("." if first.robust else " (not robust).")
                    if first.prior_variants else "not run in a --quick run of this study.")
        extra = (f" Samples: {drawn} (OSU consistency stage: passive 28 ± 8 % at 0.74 Hz)"
                 + (f"; {entry['n_untestable']} untestable" if entry["n_untestable"] else "")
                 + f". Deciding: {deciding}"
                 + (f". Boundary: {entry['boundary']}" if entry["boundary"] else "")
                 + ". Prior variants: " + variants)
        if key in MODEL_COMPANIONS:
            extra += _model_reading(ensemble, entry, first, MODEL_COMPANIONS[key])
        if first.indicative:
            text = "indicative (--quick) — " + text
        entry["ensemble_evidence"] = text + "." + extra
        out[key] = entry
    return out


#: Conclusion key -> (companion test, the modelling terms it switches on): the verdict is
#: "model disagreement" iff the companion holds and the deciding test does not
#: (docs/reproduction.md, the verdict rule).
MODEL_COMPANIONS: dict[str, tuple[str, str]] = {
    "span-constraint": ("span-constraint-x-terms", "the paper's X terms (eqs. 2, 4)"),
}


def _model_reading(ensemble: Ensemble, entry: dict[str, Any], first: TestSummary,
                   companion: tuple[str, str]) -> str:
    """Apply the model-disagreement rule to ``entry`` in place; the evidence's sentence."""
    test, terms = companion
    if test not in ensemble.osu.tests and test not in ensemble.fife.tests:
        return f" The test with {terms} switched on was not run: no model disagreement stated."
    with_terms, _ = _summary(ensemble, test)
    stated = entry["verdict"]
    entry["model_readings"] = {"mass_balance": _fields(first), "x_terms": _fields(with_terms)}
    if with_terms.verdict == "holds" and stated != "holds":
        entry["verdict"] = "model disagreement"
        return (f" Model disagreement: with {terms} switched on in the simulator the test "
                f"holds ({_interval(with_terms)}); with conservation of mass alone it is "
                f"'{stated}'.")
    return (f" With {terms} switched on in the simulator: {with_terms.verdict} "
            f"({_interval(with_terms)}), so no model disagreement.")


def _margin_figure(ensemble: Ensemble) -> FigureOutput:
    tests = [t for ts in CONCLUSION_TESTS.values() for t in ts]
    fig, axes = new_figure(len(tests), 1, width=8.0, height=1.7 * len(tests))
    rows = []
    for ax, test in zip(np.atleast_1d(axes), tests, strict=True):
        s, study = _summary(ensemble, test)
        kept = study.samples[study.samples["kept"] & ~study.samples[f"untestable_{test}"]]
        m = kept[f"margin_{test}"].to_numpy(dtype=float)
        h = kept[f"holds_{test}"].to_numpy(dtype=bool)
        jitter = np.random.default_rng(0).uniform(-0.3, 0.3, m.size)
        ax.scatter(m[h], jitter[h], s=10, color="C2", label="holds")
        ax.scatter(m[~h], jitter[~h], s=10, color="C3", label="does not hold")
        ax.axvline(s.noise_floor, color="0.4", lw=0.8, ls=":")
        ax.set_yticks([])
        ax.set_title(f"{test}: {s.verdict}{' (indicative)' if s.indicative else ''}, "
                     f"{_interval(s)} — {m.size} samples", fontsize=8)
        ax.grid(True, alpha=0.3)
        rows += [{"test": test, "margin": float(a), "holds": bool(b)} for a, b in
                 zip(m, h, strict=True)]
    np.atleast_1d(axes)[-1].set_xlabel("margin of the test on each sample (> noise floor, "
                                       "dotted: holds)")
    np.atleast_1d(axes)[0].legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    return FigureOutput("ensemble_margins", "Each test's margin on every sample",
                        "One dot per kept, testable sample (jittered vertically); green holds, "
                        "red does not; the dotted line is the second-seed noise floor. The "
                        "spread is the point: a verdict is the share of samples on the right.",
                        figure_png(fig), pd.DataFrame(rows))


def _reduction_figure(ensemble: Ensemble) -> FigureOutput:
    study = ensemble.fife
    kept = study.samples[study.samples["kept"]]
    short = {"300fpm": "300 fpm", "700fpm-single-roller": "700 fpm\n1 roller",
             "700fpm-paper-7.5Hz": "700 fpm\n7.5 Hz"}
    series = [(f"{p}_{c}_percent", f"{short.get(p, p)}\n{c.upper()}")
              for p in ensemble_fife.POINTS for c in ("passive", "pi", "imc", "stc")]
    present = [(c, label) for c, label in series if c in kept]
    fig, ax = new_figure(1, 1, width=10.0, height=4.2)
    data = [kept[c].to_numpy(dtype=float) for c, _ in present]
    if present:
        ax.boxplot(data, whis=(5, 95), showfliers=True)
        ax.set_xticks(range(1, len(present) + 1), [label for _, label in present], fontsize=6)
    ax.set_ylim(-100, 105)
    ax.set_ylabel("reduction (%)")
    ax.set_title(f"Fife line, 15 lbf: reduction over {len(kept)} samples (boxes 25-75 %, "
                 "whiskers 5-95 %); 700 fpm under both readings", fontsize=8)
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    frame = kept[[c for c, _ in present]].reset_index(drop=True)
    return FigureOutput("ensemble_fife_reductions", "Fife line: reductions over the samples",
                        "Each box is one controller at one point over every Fife sample "
                        "(failed loops count 0 %); '700fpm-single-roller' is the line's one "
                        "0.276 m roller (12.9 Hz), '700fpm-paper-7.5Hz' the paper's 7.5 Hz "
                        "through a second 0.467 m roller.", figure_png(fig), frame)


def ensemble_result(ensemble: Ensemble) -> ExperimentResult:
    """The report's section: the verdict table, the samples and the spread figures.

    Parameters
    ----------
    ensemble : Ensemble
        The two studies.

    Returns
    -------
    ExperimentResult
        Key ``ensemble``; tables ``ensemble_verdicts``, ``ensemble_osu_samples``,
        ``ensemble_fife_samples``, ``ensemble_sensitivity``.
    """
    fields = conclusion_fields(ensemble)
    verdicts = pd.DataFrame([{"conclusion": k, "verdict": v["verdict"],
                              "probability": v["probability"], "interval": v["interval"],
                              "n_samples": v["n_samples"], "n_untestable": v["n_untestable"],
                              "deciding": ", ".join(v["deciding_assumptions"]),
                              "boundary": v["boundary"], "robust": v["robust"]}
                             for k, v in fields.items()])
    sens = pd.DataFrame([{"test": t, **row} for study in (ensemble.osu, ensemble.fife)
                         for t, s in study.tests.items() for row in s.sensitivity])
    osu_n, fife_n = ensemble.settings.sizes()
    description = (
        f"The conclusions decided across the lines the paper could have meant "
        f"(docs/reproduction.md, 'Pre-registration'): OSU platform {ensemble.osu.n_kept} kept "
        f"of {ensemble.osu.n_drawn} drawn (aimed at {osu_n}), Fife line "
        f"{ensemble.fife.n_kept} of {ensemble.fife.n_drawn} (aimed at {fife_n}); scrambled "
        "Sobol' draws of the priors, every controller designed once per sample to Ms ≤ 1.6, "
        "failed loops counted 0 %, Jeffreys 90 % intervals, the verdict rule, prior variants "
        "and a dummy input for the sensitivity."
        + (" A --quick run: every verdict is indicative." if ensemble.settings.quick else ""))
    return ExperimentResult(
        key="ensemble", title="The conclusions across the unknowns (the study engine)",
        description=description, figures=[_margin_figure(ensemble),
                                           _reduction_figure(ensemble)],
        tables={"ensemble_verdicts": verdicts, "ensemble_osu_samples": ensemble.osu.samples,
                "ensemble_fife_samples": ensemble.fife.samples, "ensemble_sensitivity": sens},
        metrics={f"{k}.probability": float(v["probability"] or math.nan)
                 for k, v in fields.items()})

"""The study engine: a verdict across the lines a description could mean.

Given priors for what is not known (:class:`Prior`, each with its source) and a per-sample
evaluation, :func:`run_study` draws N plausible lines (seeded, scrambled Sobol'), keeps those
consistent with what was measured, evaluates every test on each and decides each test by the
pre-registered rule of ``docs/reproduction.md``: the probability that it holds with its
Jeffreys 90 % interval, "holds" / "does not hold" / "depends on unknowns" (with its boundary) /
"untestable", the verdict under every prior variant, and the unknowns that decide it (rank
correlation and KS against a dummy input, bootstrapped).

The evaluation is the caller's: ``evaluate(params, noise_seed) -> SampleOutcome``, where
``params`` maps each prior's name to a sampled SI value. The engine knows nothing about lines;
``webtension.experiments.ensemble`` holds the paper's tests, ``webtension compare`` the user's.

Examples
--------
A synthetic test that holds when x > 0.3 (probability 0.7):

>>> priors = [Prior("x", "uniform", 0.0, 1.0, (0.0, 1.0), "test")]
>>> def evaluate(params, noise_seed):
...     return SampleOutcome(margins={"t": params["x"] - 0.3})
>>> result = run_study(evaluate, priors, ["t"], n=64, seed=1, variants=False)
>>> summary = result.tests["t"]
>>> summary.verdict, round(summary.probability, 1)
('depends on unknowns', 0.7)
>>> summary.deciding_assumptions, summary.boundary.startswith("holds iff x > 0.")
(['x'], True)
"""

from __future__ import annotations

import hashlib
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd

from webtension.core.results import ResultProtocol, SignalTable
from webtension.design._study_pool import SamplePool, map_samples
from webtension.design._study_priors import (
    Prior,
    check_prior,
    draw_unit,
    parse_prior,
    prior_variants,
)
from webtension.design._study_stats import boundary, decide, jeffreys_interval, sensitivity

__all__ = [
    "DEFAULT_SAMPLES",
    "QUICK_SAMPLES",
    "Prior",
    "SampleOutcome",
    "StudyResult",
    "TestSummary",
    "check_prior",
    "decide",
    "jeffreys_interval",
    "parse_prior",
    "prior_variants",
    "run_study",
]

#: Kept samples aimed at: a 90 % Jeffreys interval of width 0.145 at p = 0.5.
DEFAULT_SAMPLES = 128
#: ``--quick``: every verdict is "indicative".
QUICK_SAMPLES = 16
#: Samples of the noise floor (the test repeated with a second noise seed).
FLOOR_SAMPLES = 16
#: At most this many blocks of N are drawn to reach N kept samples.
MAX_BLOCKS = 4


@dataclass
class SampleOutcome:
    """What one sample's evaluation returns.

    Parameters
    ----------
    kept : bool
        Whether the sample reproduces the measured numbers (the consistency stage).
    margins : dict
        Test -> continuous margin (> 0: holds on this sample). NaN: not evaluated.
    untestable : dict
        Test -> True when the line fails the working band before any controller acts.
    metrics : dict
        Further numbers (reductions, designs), reported with medians and intervals.
    """

    kept: bool = True
    margins: dict[str, float] = field(default_factory=dict)
    untestable: dict[str, bool] = field(default_factory=dict)
    metrics: dict[str, float] = field(default_factory=dict)


@dataclass
class TestSummary:
    """One test decided across the samples.

    Parameters
    ----------
    name : str
        The test.
    verdict : str
        One of :data:`webtension.design._study_stats.VERDICTS`.
    probability : float
        Holding samples / testable samples.
    interval : tuple of float
        Jeffreys 90 % interval of the probability.
    n_samples : int
        Kept samples.
    n_untestable : int
        Samples failing the working band before any controller acts.
    deciding_assumptions : list of str
        Unknowns beating the dummy, ranked.
    boundary : str
        Where the verdict depends on unknowns: the one-threshold rule, else "".
    prior_variants : dict
        Variant -> verdict.
    robust : bool
        All variants agree with this verdict.
    noise_floor : float
        Median |margin change| under a second noise seed.
    indicative : bool
        A quick run: fewer samples than pre-registered.
    sensitivity : list of dict
        Per unknown: ``name``, ``abs_rank_correlation``, ``ks``, ``beats_dummy``.
    """

    __test__ = False  # not a pytest class

    name: str
    verdict: str
    probability: float
    interval: tuple[float, float]
    n_samples: int
    n_untestable: int
    deciding_assumptions: list[str]
    boundary: str
    prior_variants: dict[str, str]
    robust: bool
    noise_floor: float
    indicative: bool
    sensitivity: list[dict[str, Any]]

    def as_dict(self) -> dict[str, Any]:
        """The summary.json form.

        Returns
        -------
        dict
            The keys of ``docs/reproduction.md``; non-finite numbers as None.
        """
        def num(x: float) -> float | None:
            return None if not math.isfinite(x) else round(float(x), 4)
        return {"verdict": self.verdict, "probability": num(self.probability),
                "interval": [num(self.interval[0]), num(self.interval[1])],
                "n_samples": self.n_samples, "n_untestable": self.n_untestable,
                "deciding_assumptions": list(self.deciding_assumptions),
                "boundary": self.boundary, "prior_variants": dict(self.prior_variants),
                "robust": self.robust, "noise_floor": num(self.noise_floor),
                "indicative": self.indicative}


@dataclass(repr=False)
class StudyResult(ResultProtocol):
    """Every sample of a study and every test decided.

    Parameters
    ----------
    samples : pandas.DataFrame
        One row per drawn sample: the unknowns (SI), ``dummy``, ``kept``, per test
        ``margin_<t>``, ``holds_<t>``, ``untestable_<t>``, and every metric.
    tests : dict
        Test -> :class:`TestSummary`.
    priors : list of Prior
        The nominal priors.
    n_drawn, n_kept : int
        Samples drawn and kept by the consistency stage.
    seed : int
        Master seed.
    elapsed_s : float
        Wall time, s.
    """

    samples: pd.DataFrame
    tests: dict[str, TestSummary]
    priors: list[Prior]
    n_drawn: int
    n_kept: int
    seed: int
    elapsed_s: float = 0.0

    def signal_table(self) -> SignalTable:
        """The kept samples: unknowns and margins over the sample number.

        Returns
        -------
        SignalTable
        """
        kept = self.samples[self.samples["kept"]]
        cols = [p.name for p in self.priors] + [c for c in kept.columns
                                                 if c.startswith("margin_")]
        units = tuple([p.unit or "1" for p in self.priors] + ["1"] * (len(cols) - len(
            self.priors)))
        return SignalTable("sample", "1", kept.index.to_numpy(dtype=float), tuple(cols), units,
                           kept[cols].to_numpy(dtype=float),
                           attrs={"n_drawn": self.n_drawn, "n_kept": self.n_kept,
                                  "seed": self.seed}, title="study samples")

    @property
    def success(self) -> bool:
        """Whether some samples were kept (a test can then be decided)."""
        return self.n_kept > 0

    @property
    def message(self) -> str:
        """Samples kept and each test's verdict."""
        verdicts = ", ".join(f"{name}: {t.verdict}" for name, t in self.tests.items())
        return f"{self.n_kept} of {self.n_drawn} samples kept" + (f"; {verdicts}"
                                                                  if verdicts else "")

    def _summary(self) -> list[tuple[str, Any]]:
        return [("samples", f"{self.n_kept} kept of {self.n_drawn} drawn")] + [
            (name, f"{t.verdict} (p = {t.probability:.2f})") for name, t in self.tests.items()]

    def metric(self, name: str) -> tuple[float, float, float]:
        """Median and 90 % range (5th, 95th percentile) of a metric over the kept samples.

        Parameters
        ----------
        name : str
            A metric column.

        Returns
        -------
        (float, float, float)
            Median, 5th and 95th percentile (NaN when no finite value).
        """
        kept = self.samples[self.samples["kept"]]
        v = kept[name].to_numpy(dtype=float) if name in kept else np.array([])
        v = v[np.isfinite(v)]
        if not v.size:
            return math.nan, math.nan, math.nan
        return (float(np.median(v)), float(np.percentile(v, 5)), float(np.percentile(v, 95)))


def _seed_of(*parts: Any) -> int:
    digest = hashlib.sha256(repr(parts).encode("utf-8")).digest()
    return int.from_bytes(digest[:4], "little") & 0x7FFFFFFF


def _draw(priors: Sequence[Prior], n: int, seed: int, skip: int) -> tuple[np.ndarray, list[dict]]:
    unit = draw_unit(len(priors) + 1, n, seed, skip=skip)
    values = np.column_stack([p.ppf(unit[:, j]) for j, p in enumerate(priors)]
                             + [unit[:, -1]])
    params = [{p.name: float(values[i, j]) for j, p in enumerate(priors)} for i in range(n)]
    return unit, params


def _collect(evaluate: Callable[..., SampleOutcome], priors: Sequence[Prior], n: int, seed: int,
             *, run: Callable[..., list[SampleOutcome]], blocks: int
             ) -> tuple[np.ndarray, list[dict], list[SampleOutcome]]:
    """Draw blocks of n until n samples are kept (at most ``blocks`` blocks)."""
    units: list[np.ndarray] = []
    params: list[dict] = []
    outcomes: list[SampleOutcome] = []
    for block in range(blocks):
        u, p = _draw(priors, n, seed, skip=block * n)
        start = len(params)
        out = run(evaluate, [(pi, _seed_of(seed, start + i)) for i, pi in enumerate(p)])
        units.append(u)
        params += p
        outcomes += out
        if sum(o.kept for o in outcomes) >= n:
            break
    return np.vstack(units), params, outcomes


def _frame(priors: Sequence[Prior], units: np.ndarray, params: list[dict],
           outcomes: list[SampleOutcome], tests: Sequence[str], floor: dict[str, float]
           ) -> pd.DataFrame:
    rows = []
    for i, (p, o) in enumerate(zip(params, outcomes, strict=True)):
        row: dict[str, Any] = dict(p)
        row["dummy"] = float(units[i, -1])
        row["kept"] = bool(o.kept)
        for t in tests:
            m = float(o.margins.get(t, math.nan))
            row[f"untestable_{t}"] = bool(o.untestable.get(t, False))
            row[f"margin_{t}"] = m
            # A margin within the noise floor is not evidence either way: it does not hold.
            row[f"holds_{t}"] = bool(math.isfinite(m) and m > floor.get(t, 0.0))
        row.update({k: float(v) for k, v in o.metrics.items()})
        rows.append(row)
    return pd.DataFrame(rows)


def _decide_frame(frame: pd.DataFrame, test: str) -> tuple[str, float, tuple[float, float],
                                                           pd.DataFrame]:
    kept = frame[frame["kept"]]
    untestable = kept[f"untestable_{test}"].to_numpy(dtype=bool)
    testable = kept[~untestable]
    k = int(testable[f"holds_{test}"].sum())
    verdict, p, interval = decide(k, len(testable), int(untestable.sum()))
    return verdict, p, interval, testable


def run_study(evaluate: Callable[..., SampleOutcome], priors: Sequence[Prior],
              tests: Sequence[str], *, n: int = DEFAULT_SAMPLES, seed: int = 0,
              quick: bool = False, variants: bool = True, n_variant: int | None = None,
              n_floor: int | None = None, workers: int = 1, scheduler: Any = None,
              progress: Callable[[int, int], None] | None = None,
              units: dict[str, str] | None = None) -> StudyResult:
    """Draw, filter, evaluate and decide every test (the pre-registered procedure).

    Parameters
    ----------
    evaluate : callable
        ``evaluate(params, noise_seed) -> SampleOutcome`` (picklable for ``workers > 1``).
    priors : sequence of Prior
        The unknowns.
    tests : sequence of str
        The tests (keys of ``SampleOutcome.margins``).
    n : int
        Kept samples aimed at (blocks of n are drawn, at most 4).
    seed : int
        Master seed: the Sobol' scrambling and every sample's noise seed.
    quick : bool
        Label every verdict indicative.
    variants : bool
        Also decide each test under the prior variants.
    n_variant : int, optional
        Samples per variant (default n // 4, at least 4).
    n_floor : int, optional
        Samples of the noise floor (default 16; 4 with ``quick``).
    workers : int
        Local processes (1: this process).
    scheduler : str or distributed.Client, optional
        Run on this Dask cluster instead.
    progress : callable, optional
        ``progress(done, total)`` in samples.
    units : dict, optional
        Name -> unit for boundary texts (default each prior's ``unit``).

    Returns
    -------
    StudyResult
    """
    start = time.perf_counter()
    if n < 1:
        raise ValueError("n must be >= 1")
    priors = list(priors)
    n_var = max(4, n // 4) if n_variant is None else n_variant
    floor_n = (4 if quick else FLOOR_SAMPLES) if n_floor is None else n_floor
    planned = n + floor_n + (3 * n_var if variants else 0)
    done = [0]
    pool = SamplePool(workers)

    def run(fn: Callable[..., SampleOutcome], tasks: list) -> list[SampleOutcome]:
        out = map_samples(fn, tasks, workers=workers, scheduler=scheduler, progress=progress,
                          offset=done[0], total=max(planned, done[0] + len(tasks)), pool=pool)
        done[0] += len(tasks)
        return out

    try:
        return _run(evaluate, priors, tests, run, n=n, seed=seed, quick=quick,
                    variants=variants, n_var=n_var, floor_n=floor_n, units=units, start=start)
    finally:
        pool.close()


def _run(evaluate: Callable[..., SampleOutcome], priors: list[Prior], tests: Sequence[str],
         run: Callable[..., list[SampleOutcome]], *, n: int, seed: int, quick: bool,
         variants: bool, n_var: int, floor_n: int, units: dict[str, str] | None,
         start: float) -> StudyResult:

    unit_arr, params, outcomes = _collect(evaluate, priors, n, seed, run=run, blocks=MAX_BLOCKS)
    kept_idx = [i for i, o in enumerate(outcomes) if o.kept][:floor_n]
    second = run(evaluate, [(params[i], _seed_of(seed, i, "floor")) for i in kept_idx])
    floor = {}
    for t in tests:
        d = [abs(outcomes[i].margins.get(t, math.nan) - s.margins.get(t, math.nan))
             for i, s in zip(kept_idx, second, strict=True)]
        d = [x for x in d if math.isfinite(x)]
        floor[t] = float(np.median(d)) if d else 0.0
    frame = _frame(priors, unit_arr, params, outcomes, tests, floor)
    variant_verdicts: dict[str, dict[str, str]] = {t: {} for t in tests}
    if variants:
        for name, varied in prior_variants(priors).items():
            u, p, o = _collect(evaluate, varied, n_var, _seed_of(seed, name), run=run, blocks=2)
            vf = _frame(varied, u, p, o, tests, floor)
            for t in tests:
                variant_verdicts[t][name] = _decide_frame(vf, t)[0]
    names = [p.name for p in priors] + ["dummy"]
    unit_of = units or {p.name: p.unit for p in priors}
    summaries: dict[str, TestSummary] = {}
    kept_mask = frame["kept"].to_numpy(dtype=bool)
    for t in tests:
        verdict, prob, interval, testable = _decide_frame(frame, t)
        rows: list[dict[str, Any]] = []
        deciding: list[str] = []
        text = ""
        if len(testable) >= 4:
            sel = testable.index.to_numpy()
            sens = sensitivity(unit_arr[sel], names, testable[f"margin_{t}"].to_numpy(),
                               testable[f"holds_{t}"].to_numpy(dtype=bool),
                               seed=_seed_of(seed, t))
            rows, deciding = sens.as_rows(), sens.deciding()
            if verdict == "depends on unknowns":
                if deciding:
                    rule, acc = boundary(testable[deciding[0]].to_numpy(),
                                         testable[f"holds_{t}"].to_numpy(dtype=bool),
                                         deciding[0], unit_of.get(deciding[0], ""))
                    text = f"{rule} ({100 * acc:.0f} % of the samples classified by it)"
                else:
                    text = ("no single unknown beats the dummy input: the spread is noise or "
                            "an interaction of several unknowns")
        vv = variant_verdicts[t]
        summaries[t] = TestSummary(
            name=t, verdict=verdict, probability=prob, interval=interval,
            n_samples=int(kept_mask.sum()), n_untestable=int(
                frame.loc[kept_mask, f"untestable_{t}"].sum()),
            deciding_assumptions=deciding, boundary=text, prior_variants=vv,
            robust=bool(vv) and all(v == verdict for v in vv.values()),
            noise_floor=floor[t], indicative=bool(quick), sensitivity=rows)
    return StudyResult(frame, summaries, priors, len(frame), int(kept_mask.sum()), seed,
                       time.perf_counter() - start)

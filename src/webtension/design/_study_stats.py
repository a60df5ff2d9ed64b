"""Statistics of the study engine: the interval, the verdict rule, sensitivity, the boundary.

Everything here is the pre-registration of ``docs/reproduction.md`` ("The verdict rule",
"Sensitivity") in code; the constants are the document's numbers.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy import stats

__all__ = [
    "HOLDS_LOW",
    "NOT_HOLDS_HIGH",
    "UNTESTABLE_SHARE",
    "VERDICTS",
    "Sensitivity",
    "boundary",
    "decide",
    "jeffreys_interval",
    "sensitivity",
]

#: The verdicts, in the order of the rule.
VERDICTS: tuple[str, ...] = ("holds", "does not hold", "depends on unknowns",
                             "model disagreement", "untestable")
#: "holds" if the 90 % interval's low end is at least this.
HOLDS_LOW = 0.8
#: "does not hold" if its high end is at most this.
NOT_HOLDS_HIGH = 0.2
#: "untestable" if more than this share of the samples fail before any controller acts.
UNTESTABLE_SHARE = 0.2
#: Confidence of every interval.
LEVEL = 0.90
#: Bootstrap resamples of the sensitivity statistics.
N_BOOTSTRAP = 200
#: An unknown decides only if it beats the dummy in at least this share of the resamples.
BEATS_DUMMY = 0.90


def jeffreys_interval(k: int, n: int, level: float = LEVEL) -> tuple[float, float]:
    """The Jeffreys interval of a binomial proportion k / n.

    Parameters
    ----------
    k : int
        Successes.
    n : int
        Trials.
    level : float
        Confidence level.

    Returns
    -------
    (float, float)
        Beta(k + ½, n − k + ½) quantiles (1 ∓ level)/2; the low end 0 when k = 0, the high end
        1 when k = n (Brown, Cai & DasGupta 2001). (nan, nan) when n = 0.

    Examples
    --------
    >>> low, high = jeffreys_interval(64, 128)
    >>> round(high - low, 3)
    0.144
    >>> jeffreys_interval(0, 10)[0], jeffreys_interval(10, 10)[1]
    (0.0, 1.0)
    """
    if n <= 0:
        return math.nan, math.nan
    tail = 0.5 * (1.0 - level)
    dist = stats.beta(k + 0.5, n - k + 0.5)
    low = 0.0 if k == 0 else float(dist.ppf(tail))
    high = 1.0 if k == n else float(dist.ppf(1.0 - tail))
    return low, high


def decide(k: int, n_testable: int, n_untestable: int) -> tuple[str, float, tuple[float, float]]:
    """The verdict rule of ``docs/reproduction.md``.

    Parameters
    ----------
    k : int
        Testable samples on which the test holds.
    n_testable : int
        Testable samples (kept − untestable).
    n_untestable : int
        Samples that fail the working band before any controller acts.

    Returns
    -------
    (str, float, (float, float))
        Verdict, probability k / n_testable and its Jeffreys 90 % interval. "model
        disagreement" is never returned here: it needs a second model (the caller's).

    Examples
    --------
    >>> decide(120, 128, 0)[0], decide(3, 128, 0)[0], decide(60, 128, 0)[0]
    ('holds', 'does not hold', 'depends on unknowns')
    >>> decide(100, 100, 30)[0]
    'untestable'
    """
    n_all = n_testable + n_untestable
    p = k / n_testable if n_testable else math.nan
    interval = jeffreys_interval(k, n_testable)
    if n_all == 0 or n_untestable > UNTESTABLE_SHARE * n_all or n_testable == 0:
        return "untestable", p, interval
    if interval[0] >= HOLDS_LOW:
        return "holds", p, interval
    if interval[1] <= NOT_HOLDS_HIGH:
        return "does not hold", p, interval
    return "depends on unknowns", p, interval


@dataclass
class Sensitivity:
    """Rank correlation and KS statistic of each unknown against one test, with the dummy.

    Parameters
    ----------
    names : list of str
        Unknowns (the dummy last, named ``"dummy"``).
    rho : ndarray
        Median |Spearman ρ| of each with the margin over the bootstrap resamples.
    ks : ndarray
        Median KS statistic between holding and failing samples (0 when one group is empty).
    beats_dummy : ndarray
        Share of resamples in which |ρ| or KS exceeds the dummy's.
    """

    names: list[str]
    rho: np.ndarray
    ks: np.ndarray
    beats_dummy: np.ndarray

    def deciding(self) -> list[str]:
        """The unknowns that beat the dummy in ≥ 90 % of the resamples, by median |ρ|."""
        order = np.argsort(-self.rho, kind="stable")
        return [self.names[i] for i in order
                if self.names[i] != "dummy" and self.beats_dummy[i] >= BEATS_DUMMY]

    def as_rows(self) -> list[dict[str, float | str]]:
        """One row per unknown (``name``, ``abs_rank_correlation``, ``ks``, ``beats_dummy``)."""
        return [{"name": n, "abs_rank_correlation": float(r), "ks": float(k),
                 "beats_dummy": float(b)}
                for n, r, k, b in zip(self.names, self.rho, self.ks, self.beats_dummy,
                                      strict=True)]


def _abs_spearman(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    rx = np.apply_along_axis(stats.rankdata, 0, x)
    ry = stats.rankdata(y)
    rx = rx - rx.mean(axis=0)
    ry = ry - ry.mean()
    den = np.sqrt((rx ** 2).sum(axis=0) * (ry ** 2).sum())
    with np.errstate(all="ignore"):
        rho = (rx * ry[:, None]).sum(axis=0) / den
    return np.nan_to_num(np.abs(rho))


def _ks(x: np.ndarray, holds: np.ndarray) -> np.ndarray:
    if holds.all() or not holds.any():
        return np.zeros(x.shape[1])
    return np.array([stats.ks_2samp(x[holds, j], x[~holds, j]).statistic
                     for j in range(x.shape[1])])


def sensitivity(inputs: np.ndarray, names: Sequence[str], margin: np.ndarray,
                holds: np.ndarray, *, seed: int = 0) -> Sensitivity:
    """Bootstrapped |rank correlation| and KS of each input against a dummy input.

    Parameters
    ----------
    inputs : ndarray
        Shape (n, d + 1): the unknowns' unit (Sobol') columns, the dummy last.
    names : sequence of str
        d + 1 names, ``"dummy"`` last.
    margin : ndarray
        The test's continuous margin per sample.
    holds : ndarray of bool
        Whether the test held per sample.
    seed : int
        Bootstrap seed.

    Returns
    -------
    Sensitivity
    """
    x = np.asarray(inputs, dtype=float)
    y = np.nan_to_num(np.asarray(margin, dtype=float), nan=-1e9)
    h = np.asarray(holds, dtype=bool)
    n, d = x.shape
    rng = np.random.default_rng(seed)
    rhos = np.empty((N_BOOTSTRAP, d))
    kss = np.empty((N_BOOTSTRAP, d))
    for i in range(N_BOOTSTRAP):
        pick = rng.integers(0, n, n)
        rhos[i] = _abs_spearman(x[pick], y[pick])
        kss[i] = _ks(x[pick], h[pick])
    dummy = list(names).index("dummy")
    beats = ((rhos > rhos[:, [dummy]]) | (kss > kss[:, [dummy]])).mean(axis=0)
    return Sensitivity(list(names), np.median(rhos, axis=0), np.median(kss, axis=0), beats)


def boundary(values: np.ndarray, holds: np.ndarray, name: str, unit: str = ""
             ) -> tuple[str, float]:
    """The one-threshold rule on ``values`` that best separates holding from failing samples.

    Parameters
    ----------
    values : ndarray
        The unknown's sampled values (SI).
    holds : ndarray of bool
        Whether the test held.
    name : str
        The unknown's name.
    unit : str
        Its unit.

    Returns
    -------
    (str, float)
        ``"holds iff passive_damping > 912 N*s/m"`` and the share of samples it classifies
        correctly.

    Examples
    --------
    >>> x = np.linspace(0.0, 1.0, 11)
    >>> boundary(x, x > 0.45, "b", "N*s/m")
    ('holds iff b > 0.45 N*s/m', 1.0)
    """
    v = np.asarray(values, dtype=float)
    h = np.asarray(holds, dtype=bool)
    order = np.sort(np.unique(v))
    cuts = 0.5 * (order[1:] + order[:-1]) if order.size > 1 else order
    best = ("", -1.0)
    for c in cuts:
        for side, rule in ((">", v > c), ("<", v < c)):
            acc = float(np.mean(rule == h))
            if acc > best[1] + 1e-12:
                best = (f"holds iff {name} {side} {c:.3g} {unit}".rstrip(), acc)
    return best

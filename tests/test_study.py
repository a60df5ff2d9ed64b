"""The study engine on synthetic models whose answers are known (webtension.design.study)."""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest

from webtension.design.study import (
    Prior,
    SampleOutcome,
    decide,
    jeffreys_interval,
    parse_prior,
    prior_variants,
    run_study,
)
from webtension.errors import ParameterError

X = Prior("x", "uniform", 0.0, 1.0, (0.0, 1.0), "test")
Y = Prior("y", "loguniform", 1.0, 100.0, (0.1, 1000.0), "test", "damping", "N*s/m")


def threshold(params: dict[str, float], noise_seed: int, *, cut: float = 0.3,
              noise: float = 0.0) -> SampleOutcome:
    """Holds iff x > cut (probability 1 - cut on the uniform prior); y plays no part."""
    jitter = noise * np.random.default_rng(noise_seed).normal()
    return SampleOutcome(margins={"t": params["x"] - cut + jitter})


def test_jeffreys_interval_width_at_default_n() -> None:
    low, high = jeffreys_interval(64, 128)
    assert high - low <= 0.15  # the pre-registered N gives the pre-registered width
    low, high = jeffreys_interval(8, 16)
    assert high - low > 0.3


def test_jeffreys_interval_covers_true_p() -> None:
    """90 % coverage (Jeffreys is close to nominal) over repeated binomial draws."""
    rng = np.random.default_rng(0)
    p, n = 0.3, 60
    hits = 0
    for _ in range(2000):
        k = int(rng.binomial(n, p))
        low, high = jeffreys_interval(k, n)
        hits += low <= p <= high
    assert 0.86 <= hits / 2000 <= 0.95


@pytest.mark.parametrize(("k", "n", "u", "verdict"), [
    (128, 128, 0, "holds"), (115, 128, 0, "holds"), (100, 128, 0, "depends on unknowns"),
    (0, 128, 0, "does not hold"), (15, 128, 0, "does not hold"), (64, 128, 0,
                                                                   "depends on unknowns"),
    (90, 90, 30, "untestable"), (100, 100, 25, "holds"), (0, 0, 0, "untestable"),
])
def test_verdict_rule(k: int, n: int, u: int, verdict: str) -> None:
    assert decide(k, n, u)[0] == verdict


def test_verdict_rule_edges() -> None:
    """'holds' needs the low end >= 0.8: 109 of 128 (p = 0.85) does not reach it, 110 does."""
    assert jeffreys_interval(109, 128)[0] < 0.8 <= jeffreys_interval(110, 128)[0]
    assert decide(109, 128, 0)[0] == "depends on unknowns"
    assert decide(110, 128, 0)[0] == "holds"
    # 20 % untestable is allowed, 21 % is not
    assert decide(80, 80, 20)[0] == "holds"
    assert decide(79, 79, 21)[0] == "untestable"


@pytest.mark.parametrize(("cut", "verdict"), [(0.02, "holds"), (0.5, "depends on unknowns"),
                                              (0.98, "does not hold")])
def test_study_of_a_known_probability(cut: float, verdict: str) -> None:
    result = run_study(functools.partial(threshold, cut=cut), [X, Y], ["t"], n=128, seed=3,
                       variants=False)
    summary = result.tests["t"]
    assert summary.verdict == verdict
    assert summary.interval[0] <= 1 - cut <= summary.interval[1]
    assert abs(summary.probability - (1 - cut)) < 0.05  # Sobol' balance on one dimension


def test_sensitivity_names_the_deciding_input_and_not_the_others() -> None:
    result = run_study(functools.partial(threshold, cut=0.5), [X, Y], ["t"], n=128, seed=5,
                       variants=False)
    summary = result.tests["t"]
    assert summary.deciding_assumptions == ["x"]  # y and the dummy do nothing
    assert summary.boundary.startswith("holds iff x > 0.")
    rows = {r["name"]: r for r in summary.sensitivity}
    assert rows["x"]["abs_rank_correlation"] > 0.9
    assert rows["y"]["beats_dummy"] < 0.9


def test_pure_noise_names_nothing() -> None:
    """A test decided by noise alone: no unknown beats the dummy."""
    def noisy(params: dict[str, float], noise_seed: int) -> SampleOutcome:
        return SampleOutcome(margins={"t": float(np.random.default_rng(noise_seed).normal())})
    result = run_study(noisy, [X, Y], ["t"], n=128, seed=2, variants=False, n_floor=0)
    summary = result.tests["t"]
    assert summary.verdict == "depends on unknowns"
    assert summary.deciding_assumptions == []
    assert "no single unknown" in summary.boundary


def test_noise_floor_blocks_margins_within_noise() -> None:
    """Margins of 0.01 with noise of sd 0.05: the floor (second seed) exceeds most margins."""
    def small(params: dict[str, float], noise_seed: int) -> SampleOutcome:
        noise = 0.05 * float(np.random.default_rng(noise_seed).normal())
        return SampleOutcome(margins={"t": 0.01 + noise})
    result = run_study(small, [X], ["t"], n=64, seed=0, variants=False)
    summary = result.tests["t"]
    assert summary.noise_floor > 0.02
    assert summary.probability < 0.5  # without the floor it would be about 0.58


def test_consistency_filter_draws_more_blocks_and_counts() -> None:
    """Only x > 0.5 is consistent: 2 blocks of 32 reach 32 kept."""
    def filtered(params: dict[str, float], noise_seed: int) -> SampleOutcome:
        return SampleOutcome(kept=params["x"] > 0.5, margins={"t": params["x"] - 0.75})
    result = run_study(filtered, [X], ["t"], n=32, seed=1, variants=False)
    assert result.n_drawn == 64 and result.n_kept == 32
    assert abs(result.tests["t"].probability - 0.5) < 0.1  # within the kept half


def test_untestable_samples_are_excluded_and_counted() -> None:
    def partly(params: dict[str, float], noise_seed: int) -> SampleOutcome:
        return SampleOutcome(margins={"t": 1.0}, untestable={"t": params["x"] < 0.1})
    summary = run_study(partly, [X], ["t"], n=64, seed=0, variants=False).tests["t"]
    assert summary.verdict == "holds" and 4 <= summary.n_untestable <= 8

    def mostly(params: dict[str, float], noise_seed: int) -> SampleOutcome:
        return SampleOutcome(margins={"t": 1.0}, untestable={"t": params["x"] < 0.3})
    assert run_study(mostly, [X], ["t"], n=64, seed=0, variants=False
                     ).tests["t"].verdict == "untestable"


def test_prior_variants_change_the_verdict_when_the_prior_decides() -> None:
    """Holds iff x > 0.2 on x ~ U(0.45, 0.55)... twice as wide still holds, a log prior on
    a wide range does not: the verdict is reported per variant and not robust."""
    wide = Prior("x", "uniform", 0.01, 1.0, (0.001, 1.0), "test")
    result = run_study(functools.partial(threshold, cut=0.2), [wide], ["t"], n=64, seed=0,
                       n_variant=64)
    summary = result.tests["t"]
    assert set(summary.prior_variants) == {"half-width", "twice-width", "shape-swapped"}
    assert summary.prior_variants["half-width"] == "holds"  # U(0.26, 0.75): all hold
    assert summary.prior_variants["shape-swapped"] == "depends on unknowns"  # log: p ≈ 0.35
    assert summary.robust is False


def test_robust_when_every_variant_agrees() -> None:
    result = run_study(functools.partial(threshold, cut=-1.0), [X], ["t"], n=32, seed=0,
                       n_variant=16)
    summary = result.tests["t"]
    assert summary.verdict == "holds" and summary.robust


def test_prior_variant_widths() -> None:
    half, twice, swapped = prior_variants([Y]).values()
    assert math.isclose(half[0].a, 10 ** 0.5) and math.isclose(half[0].b, 10 ** 1.5)
    assert math.isclose(twice[0].a, 0.1) and math.isclose(twice[0].b, 1000.0)  # clipped
    assert swapped[0].shape == "uniform"


def test_sobol_draw_is_seeded_and_follows_the_prior() -> None:
    a = run_study(threshold, [X, Y], ["t"], n=32, seed=7, variants=False)
    b = run_study(threshold, [X, Y], ["t"], n=32, seed=7, variants=False)
    c = run_study(threshold, [X, Y], ["t"], n=32, seed=8, variants=False)
    assert a.samples["y"].equals(b.samples["y"]) and not a.samples["y"].equals(c.samples["y"])
    logs = np.log10(a.samples["y"])
    assert logs.min() >= 0 and logs.max() <= 2 and abs(logs.mean() - 1.0) < 0.1


def test_parse_prior_units_and_errors() -> None:
    priors = {"y": Y}
    assert parse_prior("y=uniform(2 N*s/m, 50)", priors).b == 50.0
    assert parse_prior(" y = normal(10, 2) ", priors).shape == "normal"
    for bad, word in [("z=uniform(1,2)", "z"), ("y=uniform(1)", "two"),
                      ("y=uniform(5,1)", "low < high"), ("y=uniform(1,5000)", "physical"),
                      ("y=loguniform(0,5)", "> 0"), ("y=beta(1,2)", "beta"),
                      ("y=uniform(1,__import__('os'))", "y"), ("y", "NAME="),
                      ("y=uniform(1 m, 2 m)", "y")]:
        with pytest.raises(ParameterError, match="y|z|NAME") as info:
            parse_prior(bad, priors)
        assert word in str(info.value)


def test_process_pool_gives_the_same_result_as_serial() -> None:
    serial = run_study(threshold, [X, Y], ["t"], n=16, seed=4, variants=False, n_floor=0)
    pooled = run_study(threshold, [X, Y], ["t"], n=16, seed=4, variants=False, n_floor=0,
                       workers=2)
    assert serial.samples.equals(pooled.samples)


def test_result_protocol() -> None:
    result = run_study(threshold, [X, Y], ["t"], n=16, seed=0, variants=False)
    frame = result.to_pandas()
    assert list(frame.columns[:2]) == ["x", "y"] and len(frame) == 16
    assert "16 kept of 16 drawn" in repr(result)
    median, low, high = result.metric("x")
    assert low < median < high

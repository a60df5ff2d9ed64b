"""Priors of the study engine: named distributions with sources, parsed, sampled, varied.

A :class:`Prior` holds SI values. ``--prior NAME=DIST`` strings are *parsed* (a regular
expression and :func:`webtension.units.to_si`), never evaluated.
"""

from __future__ import annotations

import math
import re
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace

import numpy as np
from scipy import stats
from scipy.stats import qmc

from webtension.errors import ParameterError
from webtension.units import to_si

__all__ = ["SHAPES", "Prior", "check_prior", "draw_unit", "parse_prior", "prior_variants"]

#: The distribution shapes a prior may have.
SHAPES: tuple[str, ...] = ("uniform", "loguniform", "normal")

_DIST = re.compile(r"^\s*([A-Za-z_][A-Za-z0-9_]*)\s*=\s*([a-z]+)\s*\(([^()]*)\)\s*$")


@dataclass(frozen=True)
class Prior:
    """One unknown of a study: a named distribution with its source.

    Parameters
    ----------
    name : str
        The unknown's name (``passive_damping``).
    shape : str
        ``"uniform"`` (a, b = low, high), ``"loguniform"`` (a, b = low, high, > 0) or
        ``"normal"`` (a, b = mean, standard deviation; truncated to ``physical``).
    a, b : float
        Parameters in SI.
    physical : tuple of float
        The physically possible range (SI); a prior must lie inside it.
    source : str
        Where the distribution comes from (paper, datasheet class, handbook).
    dimension : str
        A dimension of :data:`webtension.units.SI_UNITS` for parsing values with units.
    unit : str
        Unit shown with values (the SI unit of ``dimension`` unless given).
    """

    name: str
    shape: str
    a: float
    b: float
    physical: tuple[float, float]
    source: str
    dimension: str = "dimensionless"
    unit: str = ""

    def __post_init__(self) -> None:
        check_prior(self)

    def ppf(self, u: np.ndarray) -> np.ndarray:
        """Map uniform [0, 1) points to this prior (its inverse CDF).

        Parameters
        ----------
        u : ndarray
            Points in [0, 1).

        Returns
        -------
        ndarray
            Values, SI.
        """
        u = np.clip(np.asarray(u, dtype=float), 1e-12, 1.0 - 1e-12)
        if self.shape == "uniform":
            return self.a + u * (self.b - self.a)
        if self.shape == "loguniform":
            return np.exp(math.log(self.a) + u * (math.log(self.b) - math.log(self.a)))
        lo, hi = self.physical
        dist = stats.truncnorm((lo - self.a) / self.b, (hi - self.a) / self.b,
                               loc=self.a, scale=self.b)
        return np.asarray(dist.ppf(u), dtype=float)

    def bounds(self) -> tuple[float, float]:
        """The range the prior's mass lies in (normal: mean ± 2 sd, clipped), SI."""
        if self.shape == "normal":
            return (max(self.a - 2 * self.b, self.physical[0]),
                    min(self.a + 2 * self.b, self.physical[1]))
        return self.a, self.b

    def describe(self) -> str:
        """``loguniform(30, 5000) N*s/m`` (SI values)."""
        return f"{self.shape}({self.a:.4g}, {self.b:.4g}) {self.unit}".strip()


def check_prior(prior: Prior) -> None:
    """Raise ParameterError when ``prior`` is not a valid distribution in its physical range.

    Parameters
    ----------
    prior : Prior
        The prior.
    """
    field = f"--prior {prior.name}"
    lo, hi = prior.physical
    if prior.shape not in SHAPES:
        raise ParameterError(field, prior.shape, "one of " + ", ".join(SHAPES))
    if not (math.isfinite(prior.a) and math.isfinite(prior.b)):
        raise ParameterError(field, prior.describe(), "finite numbers")
    if prior.shape == "normal":
        if prior.b <= 0 or not lo <= prior.a <= hi:
            raise ParameterError(field, prior.describe(),
                                 f"sigma > 0 and a mean inside the physical range "
                                 f"[{lo:g}, {hi:g}] {prior.unit}".rstrip())
        return
    if not prior.a < prior.b:
        raise ParameterError(field, prior.describe(), "low < high")
    if prior.shape == "loguniform" and prior.a <= 0:
        raise ParameterError(field, prior.describe(), "loguniform bounds > 0")
    if prior.a < lo or prior.b > hi:
        raise ParameterError(field, prior.describe(),
                             f"inside the physical range [{lo:g}, {hi:g}] {prior.unit}".rstrip())


def parse_prior(text: str, priors: Mapping[str, Prior]) -> Prior:
    """Parse ``NAME=DIST`` (``uniform(a,b)``, ``loguniform(a,b)``, ``normal(mu,sigma)``).

    Values may carry units (``loguniform(300 N*s/m, 5000 N*s/m)``, ``uniform(5 Hz, 10 Hz)``),
    converted by :func:`webtension.units.to_si` in the prior's dimension.

    Parameters
    ----------
    text : str
        The option's value.
    priors : mapping
        The study's priors by name (the names allowed).

    Returns
    -------
    Prior
        The named prior with the new distribution (its source marked as the user's).

    Raises
    ------
    ParameterError
        Unknown name, unknown shape, a value that is not a number, outside the physical range.

    Examples
    --------
    >>> p = Prior("m", "uniform", 1.0, 2.0, (0.1, 10.0), "test", "mass", "kg")
    >>> parse_prior("m=loguniform(500 g, 3 kg)", {"m": p}).describe()
    'loguniform(0.5, 3) kg'
    """
    match = _DIST.match(text)
    if match is None:
        raise ParameterError("--prior", text, "NAME=uniform(a,b), NAME=loguniform(a,b) or "
                             "NAME=normal(mu,sigma)")
    name, shape, args = match.groups()
    if name not in priors:
        raise ParameterError("--prior", name, "one of " + ", ".join(sorted(priors)))
    if shape not in SHAPES:
        raise ParameterError(f"--prior {name}", shape, "one of " + ", ".join(SHAPES))
    parts = [p.strip() for p in args.split(",")]
    if len(parts) != 2 or not all(parts):
        raise ParameterError(f"--prior {name}", args, "two comma-separated values")
    base = priors[name]
    a, b = (to_si(p if _has_unit(p) else _number(p, name), base.dimension, f"--prior {name}")
            for p in parts)
    return replace(base, shape=shape, a=a, b=b, source=f"--prior {text.strip()}")


def _has_unit(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return True
    return False


def _number(text: str, name: str) -> float:
    value = float(text)
    if not math.isfinite(value):
        raise ParameterError(f"--prior {name}", text, "a finite number")
    return value


def _scaled(prior: Prior, factor: float) -> Prior:
    """The prior ``factor`` times as wide about its centre, clipped to the physical range."""
    lo, hi = prior.physical
    if prior.shape == "normal":
        return replace(prior, b=prior.b * factor)
    if prior.shape == "loguniform":
        centre, half = math.sqrt(prior.a * prior.b), 0.5 * math.log(prior.b / prior.a) * factor
        a, b = centre * math.exp(-half), centre * math.exp(half)
    else:
        centre, half = 0.5 * (prior.a + prior.b), 0.5 * (prior.b - prior.a) * factor
        a, b = centre - half, centre + half
    a, b = max(a, lo), min(b, hi)
    if prior.shape == "loguniform" and a <= 0:
        a = min(prior.a, b) * 1e-3
    return replace(prior, a=a, b=b)


def _swapped(prior: Prior) -> Prior:
    """Uniform ↔ log-uniform on the same bounds (a normal, or a bound ≤ 0, stays)."""
    if prior.shape == "uniform" and prior.a > 0:
        return replace(prior, shape="loguniform")
    if prior.shape == "loguniform":
        return replace(prior, shape="uniform")
    return prior


def prior_variants(priors: Sequence[Prior]) -> dict[str, list[Prior]]:
    """The pre-registered prior variants, every prior at once.

    Parameters
    ----------
    priors : sequence of Prior
        The nominal priors.

    Returns
    -------
    dict
        ``"half-width"``, ``"twice-width"``, ``"shape-swapped"`` -> priors.

    Examples
    --------
    >>> p = Prior("m", "uniform", 2.0, 4.0, (0.0, 100.0), "test")
    >>> [(v[0].a, v[0].b) for v in prior_variants([p]).values()]
    [(2.5, 3.5), (1.0, 5.0), (2.0, 4.0)]
    """
    return {"half-width": [_scaled(p, 0.5) for p in priors],
            "twice-width": [_scaled(p, 2.0) for p in priors],
            "shape-swapped": [_swapped(p) for p in priors]}


def draw_unit(n_dims: int, n: int, seed: int, *, skip: int = 0) -> np.ndarray:
    """Points ``skip`` … ``skip + n`` of a seeded scrambled Sobol' sequence in [0, 1)^d.

    Parameters
    ----------
    n_dims : int
        Dimensions.
    n : int
        Points.
    seed : int
        Scrambling seed.
    skip : int
        Points of the same sequence already used (a later block continues it).

    Returns
    -------
    ndarray
        Shape ``(n, n_dims)``.
    """
    sampler = qmc.Sobol(n_dims, scramble=True, seed=seed)
    with warnings.catch_warnings():
        # Balance properties need powers of two; other N are allowed, and stated.
        warnings.simplefilter("ignore", UserWarning)
        if skip:
            sampler.fast_forward(skip)
        return np.asarray(sampler.random(n), dtype=float)

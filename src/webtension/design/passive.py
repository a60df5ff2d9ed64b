"""Passive dancer design: M, k, b and the air pressure that attenuate a disturbance best.

The model is the paper's simplified passive dancer (eqs 19–22, implemented once in
:mod:`webtension.model.simplified_passive`): the spans act as springs K = EA/L1 + EA/L2 on the
dancer, the disturbance W reaches the tension as ``E = G_passive W`` and the attenuation ratio is
``r(ω) = |G_passive(jω)|``.

The design minimises the disturbance that gets through,

- over a **band** ``[f_lo, f_hi]``: the worst ratio ``max r(f)`` on the band;
- or for a **spectrum** of lines ``(f_i, a_i)`` (e.g. the harmonics ``webtension fft`` found in a
  log with the dancer locked): the RMS ratio ``sqrt(Σ (a_i r_i)²) / sqrt(Σ a_i²)``,

subject to

1. a **resonance margin**: the natural frequency ``√((k + K)/M)/2π`` at least ``margin`` times
   the highest disturbance frequency (near and above resonance a passive dancer amplifies);
2. a **damping ratio** ``b / (2√((k + K) M)) >= min_damping_ratio`` (eq. 23: an undamped dancer
   rings forever);
3. the **stroke**: the dancer's peak-to-peak travel under the disturbance,
   ``2 Σ a_i / |M s² + b s + k + K|``, within ``stroke``;
4. **eq. (21)**, the equilibrium: the load on the roll ``L`` (weight plus cylinder) must satisfy
   ``K L / (k + K) = wrap_factor · t_r`` (``2 t_r`` for the paper's 180° wrap), so the cylinder
   supplies ``L − M g``. With no cylinder ``M`` is fixed at ``L / g`` — the paper's reason that M
   cannot be arbitrarily small; with a cylinder the gauge pressure
   (:func:`webtension.design.loading.pressure_for_tension`) must lie in ``[0, max_pressure]``.

The search is exhaustive on a grid of (M, k, ζ) — log-spaced M and k, linear ζ — vectorised with
numpy, then polished by Nelder–Mead on the penalised objective. The **trade-off curve** is the
best achievable objective for each mass on the grid, with its resonance frequency.

Examples
--------
>>> from webtension.model.presets import osu_section
>>> from webtension.design.loading import DancerLoading
>>> design = design_passive(osu_section(), band_hz=(0.5, 3.0),
...                         options=PassiveDesignOptions(loading=DancerLoading(bore=0.0584)))
>>> design.feasible, design.resonance_hz >= 2.0 * 3.0
(True, True)
>>> bool(design.objective < 0.01)
True
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.optimize import minimize

from webtension.core.types import FloatArray
from webtension.design.disturbance import spectrum_lines
from webtension.design.loading import DancerLoading, pressure_for_tension
from webtension.errors import ParameterError, UnstableDesignError
from webtension.model.params import DancerSection
from webtension.model.simplified_passive import GRAVITY, attenuation_ratio_of

__all__ = ["PassiveDesignOptions", "PassiveDesign", "design_passive", "plot_tradeoff"]



@dataclass(frozen=True)
class PassiveDesignOptions:
    """Bounds and constraints of :func:`design_passive` (SI).

    Parameters
    ----------
    resonance_margin : float
        Natural frequency / highest disturbance frequency, at least (default 2).
    min_damping_ratio : float
        Smallest damping ratio ζ (default 0.05).
    mass_range : (float, float)
        Moving mass bounds, kg (default 0.5 to 50).
    spring_range : (float, float)
        Spring bounds, N/m (default 0 to 20 000); 0 is always on the grid.
    max_damping_ratio : float
        Largest ζ searched (default 1).
    stroke : float
        Available dancer travel, m (default 4.57 cm, the OSU Bellofram cylinder).
    loading : DancerLoading, optional
        The cylinder and geometry that load the dancer; ``None``: a weight-loaded dancer, whose
        mass eq. (21) fixes.
    max_pressure : float
        Largest gauge pressure the supply gives, Pa (default 6 bar).
    grid : int
        Grid points per dimension (default 24).
    """

    resonance_margin: float = 2.0
    min_damping_ratio: float = 0.05
    mass_range: tuple[float, float] = (0.5, 50.0)
    spring_range: tuple[float, float] = (0.0, 2.0e4)
    max_damping_ratio: float = 1.0
    stroke: float = 0.0457
    loading: DancerLoading | None = None
    max_pressure: float = 6.0e5
    grid: int = 24

    def __post_init__(self) -> None:
        if not self.resonance_margin >= 1.0:
            raise ParameterError("resonance_margin", self.resonance_margin, ">= 1")
        if not 0.0 <= self.min_damping_ratio <= self.max_damping_ratio:
            raise ParameterError("min_damping_ratio", self.min_damping_ratio,
                                 f"in [0, max_damping_ratio = {self.max_damping_ratio}]")
        lo, hi = self.mass_range
        if not 0.0 < lo <= hi:
            raise ParameterError("mass_range", self.mass_range, "0 < low <= high, kg")
        klo, khi = self.spring_range
        if not 0.0 <= klo <= khi:
            raise ParameterError("spring_range", self.spring_range, "0 <= low <= high, N/m")
        if not self.stroke > 0:
            raise ParameterError("stroke", self.stroke, "> 0 m")
        if not self.max_pressure > 0:
            raise ParameterError("max_pressure", self.max_pressure, "> 0 Pa")
        if not (isinstance(self.grid, int) and self.grid >= 4):
            raise ParameterError("grid", self.grid, "an integer >= 4")


@dataclass(frozen=True)
class PassiveDesign:
    """The result of :func:`design_passive`.

    Attributes
    ----------
    mass, spring, damping : float
        M (kg), k (N/m), b (N·s/m).
    pressure_pa : float
        Cylinder gauge pressure for eq. (21), Pa (NaN for a weight-loaded dancer).
    objective : float
        Worst ratio over the band, or the RMS ratio over the spectrum.
    ratio : ndarray
        r at ``freq_hz``.
    freq_hz : ndarray
        The frequencies the objective uses (band grid or spectrum lines), Hz.
    resonance_hz : float
        Natural frequency √((k + K)/M)/2π, Hz.
    damping_ratio : float
        ζ = b / (2√((k + K) M)).
    travel_pp : float
        Peak-to-peak dancer travel under the disturbance, m.
    load_n : float
        Load on the roll that eq. (21) requires, N.
    feasible : bool
        Whether every constraint holds.
    span_stiffness : float
        K1 + K2 of the section, N/m.
    constraints : dict
        Each constraint's value and limit, for the report.
    tradeoff : dict
        ``mass`` (kg), ``objective`` (best per mass, NaN where infeasible) and ``resonance_hz``
        (of that best design) along the mass grid.
    """

    mass: float
    spring: float
    damping: float
    pressure_pa: float
    objective: float
    ratio: FloatArray
    freq_hz: FloatArray
    resonance_hz: float
    damping_ratio: float
    travel_pp: float
    load_n: float
    feasible: bool
    span_stiffness: float = math.nan
    constraints: dict[str, Any] = field(default_factory=dict)
    tradeoff: dict[str, FloatArray] = field(default_factory=dict)

    def as_dict(self) -> dict[str, Any]:
        """A JSON-ready summary (arrays as lists)."""
        return {
            "mass_kg": self.mass, "spring_N_per_m": self.spring, "damping_N_s_per_m": self.damping,
            "pressure_Pa": None if math.isnan(self.pressure_pa) else self.pressure_pa,
            "objective": self.objective, "reduction_percent": 100.0 * (1.0 - self.objective),
            "resonance_hz": self.resonance_hz, "damping_ratio": self.damping_ratio,
            "travel_pp_m": self.travel_pp, "load_N": self.load_n, "feasible": self.feasible,
            "freq_hz": self.freq_hz.tolist(), "ratio": self.ratio.tolist(),
            "constraints": self.constraints,
            "tradeoff": {k: [None if not np.isfinite(x) else float(x) for x in v]
                         for k, v in self.tradeoff.items()},
        }


def _lines(band_hz: tuple[float, float] | None, spectrum: Any, amplitude: float
           ) -> tuple[FloatArray, FloatArray, bool]:
    if (band_hz is None) == (spectrum is None):
        raise ParameterError("band_hz/spectrum", None, "exactly one of a band or a spectrum")
    if band_hz is not None:
        lo, hi = (float(v) for v in band_hz)
        if not 0.0 < lo <= hi:
            raise ParameterError("band_hz", band_hz, "0 < low <= high, Hz")
        freq = np.geomspace(lo, hi, 48) if hi > lo else np.array([lo])
        if not amplitude > 0:
            raise ParameterError("amplitude", amplitude, "> 0 N")
        return freq, np.full(freq.size, amplitude / freq.size), True
    freq, amp = spectrum_lines(spectrum)
    return freq, amp, False


def _evaluate(mass: FloatArray, spring: FloatArray, zeta: FloatArray, *, section: DancerSection,
              freq: FloatArray, amp: FloatArray, band: bool, options: PassiveDesignOptions
              ) -> dict[str, FloatArray]:
    """Objective and constraint values for arrays of candidates (broadcast)."""
    K = section.K1 + section.K2
    damping = 2.0 * zeta * np.sqrt((spring + K) * mass)
    f = freq.reshape((1,) * mass.ndim + (-1,))
    M, k, b = (np.expand_dims(v, -1) for v in (mass, spring, damping))
    r = attenuation_ratio_of(f, mass=M, spring=k, damping=b, stiffness=K)
    if band:
        objective = r.max(axis=-1)
    else:
        objective = np.sqrt(((amp * r) ** 2).sum(axis=-1) / (amp**2).sum())
    s = 2j * np.pi * f
    travel = 2.0 * (amp / np.abs(M * s**2 + b * s + k + K)).sum(axis=-1)
    resonance = np.sqrt((spring + K) / mass) / (2.0 * math.pi)
    wrap = options.loading.wrap_factor if options.loading is not None else 2.0
    load = wrap * section.tension * (spring + K) / K
    if options.loading is None:
        pressure = np.full(np.shape(mass), np.nan)
        eq21 = np.abs(mass * GRAVITY - load) / load  # relative error of eq. (21)
    else:
        lo = options.loading
        sign = 1.0 if lo.weight_sense == "adds" else -1.0
        weight = sign * mass * GRAVITY * math.cos(math.radians(lo.arm_angle_deg))
        pressure = (load - weight) / lo.newtons_per_pascal
        eq21 = np.zeros(np.shape(mass))
    return {"objective": objective, "travel": travel, "resonance": resonance,
            "damping": damping, "pressure": pressure, "eq21": eq21, "load": load}


def _violation(values: dict[str, FloatArray], zeta: FloatArray, f_max: float,
               options: PassiveDesignOptions) -> FloatArray:
    """Sum of relative constraint violations (0 when feasible)."""
    v = np.maximum(0.0, 1.0 - values["resonance"] / (options.resonance_margin * f_max))
    v = v + np.maximum(0.0, options.min_damping_ratio - zeta)
    v = v + np.maximum(0.0, values["travel"] / options.stroke - 1.0)
    if options.loading is None:
        v = v + values["eq21"]
    else:
        p = values["pressure"]
        v = v + np.maximum(0.0, -p / options.max_pressure) + np.maximum(
            0.0, p / options.max_pressure - 1.0)
    return np.asarray(v, dtype=np.float64)


def design_passive(section: DancerSection, *, band_hz: tuple[float, float] | None = None,
                   spectrum: Any = None, amplitude: float = 1.0,
                   options: PassiveDesignOptions = PassiveDesignOptions()) -> PassiveDesign:
    """M, k, b (and the cylinder pressure) minimising the disturbance a passive dancer passes.

    Parameters
    ----------
    section : DancerSection
        Web (EA), spans L1, L2 and the reference tension; its dancer, if any, is ignored.
    band_hz : (float, float), optional
        Disturbance band, Hz: minimise the worst ratio on it.
    spectrum : sequence of (float, float), optional
        Disturbance lines (frequency Hz, amplitude N): minimise the RMS ratio.
    amplitude : float
        Total disturbance amplitude on a band, N, spread over its grid for the stroke check.
    options : PassiveDesignOptions
        Bounds and constraints.

    Returns
    -------
    PassiveDesign

    Raises
    ------
    UnstableDesignError
        When no candidate meets the constraints (the message names the binding one).
    """
    freq, amp, band = _lines(band_hz, spectrum, amplitude)
    f_max = float(freq.max())
    K = section.K1 + section.K2
    masses, M3, k3, z3 = _candidates(section, options)
    values = _evaluate(M3, k3, z3, section=section, freq=freq, amp=amp, band=band,
                       options=options)
    violation = _violation(values, z3, f_max, options)
    feasible = violation <= 1e-12
    if not feasible.any():
        raise UnstableDesignError(_why(values, violation, z3, f_max, options))
    score = np.where(feasible, values["objective"], np.inf)
    best = np.unravel_index(int(np.argmin(score)), score.shape)
    m0, k0, z0 = _polish(section, (float(M3[best]), float(k3[best]), float(z3[best])),
                         float(score[best]), freq=freq, amp=amp, band=band, options=options)
    final = _evaluate(np.array(m0), np.array(k0), np.array(z0), section=section, freq=freq,
                      amp=amp, band=band, options=options)
    pressure = math.nan
    if options.loading is not None:
        loading = _with_weight(options.loading, m0)
        pressure = pressure_for_tension(loading, float(final["load"]) / loading.wrap_factor)
    damping = float(final["damping"])
    ratio = attenuation_ratio_of(freq, mass=m0, spring=k0, damping=damping, stiffness=K)
    constraints = {
        "resonance_hz": {"value": float(final["resonance"]),
                         "min": options.resonance_margin * f_max},
        "damping_ratio": {"value": z0, "min": options.min_damping_ratio},
        "travel_pp_m": {"value": float(final["travel"]), "max": options.stroke},
        "eq21_load_N": {"value": float(final["load"]),
                        "weight_N": m0 * GRAVITY},
    }
    if options.loading is not None:
        constraints["pressure_Pa"] = {"value": pressure, "min": 0.0, "max": options.max_pressure}
    return PassiveDesign(mass=m0, spring=k0, damping=damping, pressure_pa=pressure,
                         objective=float(final["objective"]), ratio=ratio, freq_hz=freq,
                         resonance_hz=float(final["resonance"]), damping_ratio=z0,
                         travel_pp=float(final["travel"]), load_n=float(final["load"]),
                         feasible=True, span_stiffness=K, constraints=constraints,
                         tradeoff=_tradeoff(score, values["resonance"], masses, M3, options))


def _eq21_mass(section: DancerSection, spring: Any) -> Any:
    """Eq. (21) for a weight-loaded dancer: the mass that holds the tension, ``2 t (k + K)/(K g)``
    (wrap factor 2)."""
    K = section.K1 + section.K2
    return 2.0 * section.tension * (spring + K) / K / GRAVITY


def _candidates(section: DancerSection, options: PassiveDesignOptions
                ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """The grid searched: masses and the (M, k, ζ) arrays of every candidate."""
    n = options.grid
    masses = np.geomspace(*options.mass_range, n) if options.mass_range[0] < \
        options.mass_range[1] else np.array([options.mass_range[0]])
    klo, khi = options.spring_range
    springs = np.unique(np.r_[klo, np.geomspace(max(klo, 1.0), max(khi, 1.0), n - 1)]) \
        if khi > klo else np.array([klo])
    springs = springs[(springs >= klo) & (springs <= khi)]
    zetas = np.linspace(options.min_damping_ratio, options.max_damping_ratio, max(4, n // 2))
    if options.loading is not None:
        M3, k3, z3 = np.meshgrid(masses, springs, zetas, indexing="ij")
        return masses, M3, k3, z3
    # Eq. (21) fixes M for each k: a weight-loaded dancer has no free mass.
    M3 = np.broadcast_to(_eq21_mass(section, springs)[None, :, None],
                         (1, springs.size, zetas.size)).copy()
    k3 = np.broadcast_to(springs[None, :, None], M3.shape).copy()
    z3 = np.broadcast_to(zetas[None, None, :], M3.shape).copy()
    return masses, M3, k3, z3


def _polish(section: DancerSection, start: tuple[float, float, float], start_score: float, *,
            freq: FloatArray, amp: FloatArray, band: Any, options: PassiveDesignOptions
            ) -> tuple[float, float, float]:
    """The grid's best (M, k, ζ) refined by Nelder–Mead inside the bounds and constraints."""
    m0, k0, z0 = start
    klo, khi = options.spring_range
    f_max = float(freq.max())

    def penalised(x: FloatArray) -> float:
        k = np.array(max(x[1], 0.0))
        z = np.array(x[2])
        m = (np.array(math.exp(x[0])) if options.loading is not None
             else np.array(_eq21_mass(section, float(k))))
        if not (options.mass_range[0] <= float(m) <= options.mass_range[1] or
                options.loading is None) or not (klo <= float(k) <= khi) or not (
                options.min_damping_ratio <= float(z) <= options.max_damping_ratio):
            return math.inf
        vals = _evaluate(m, k, z, section=section, freq=freq, amp=amp, band=band,
                         options=options)
        v = float(_violation(vals, z, f_max, options))
        return math.inf if v > 1e-12 else float(vals["objective"])

    polished = minimize(penalised, np.array([math.log(m0), k0, z0]), method="Nelder-Mead",
                        options={"xatol": 1e-6, "fatol": 1e-9, "maxiter": 400})
    if not (np.isfinite(polished.fun) and polished.fun < start_score):
        return m0, k0, z0
    k0, z0 = max(float(polished.x[1]), 0.0), float(polished.x[2])
    m0 = math.exp(polished.x[0]) if options.loading is not None else float(
        _eq21_mass(section, k0))
    return m0, k0, z0


def _tradeoff(score: FloatArray, resonance: FloatArray, masses: FloatArray, M3: FloatArray,
              options: PassiveDesignOptions) -> dict[str, FloatArray]:
    """Best objective per mass (weight-loaded: per spring, the mass following eq. 21)."""
    axis_score = score.reshape(score.shape[0], -1) if options.loading is not None else \
        score.reshape(score.shape[1], -1)
    axis_res = resonance.reshape(axis_score.shape)
    pick = np.argmin(axis_score, axis=1)
    rows = np.arange(axis_score.shape[0])
    curve_obj = axis_score[rows, pick]
    return {
        "mass": masses if options.loading is not None else M3[0, :, 0],
        "objective": np.where(np.isfinite(curve_obj), curve_obj, np.nan),
        "resonance_hz": np.where(np.isfinite(curve_obj), axis_res[rows, pick], np.nan),
    }


def _with_weight(loading: DancerLoading, mass: float) -> DancerLoading:
    import dataclasses

    return dataclasses.replace(loading, dancer_weight=mass * GRAVITY)


def _why(values: dict[str, FloatArray], violation: FloatArray, zeta: FloatArray, f_max: float,
         options: PassiveDesignOptions) -> str:
    reasons = []
    if not (values["resonance"] >= options.resonance_margin * f_max).any():
        reasons.append(f"no mass in range puts the resonance above {options.resonance_margin:g}"
                       f" x {f_max:g} Hz (max {float(values['resonance'].max()):.3g} Hz): "
                       "lower the mass, stiffen the spans or shorten them")
    if not (values["travel"] <= options.stroke).any():
        reasons.append(f"the disturbance needs at least {float(values['travel'].min()):.3g} m of "
                       f"travel, more than the {options.stroke:g} m stroke")
    if options.loading is not None and not (values["pressure"] >= 0).any():
        reasons.append("the dancer's weight alone over-loads the web at every mass "
                       "(counterweight needed)")
    if options.loading is not None and not (values["pressure"] <= options.max_pressure).any():
        reasons.append(f"the cylinder needs more than {options.max_pressure:g} Pa")
    if not reasons:
        reasons.append("the constraints cannot all hold together")
    return "no passive dancer meets the constraints: " + "; ".join(reasons)


def plot_tradeoff(design: PassiveDesign, path: Any, *, title: str = "passive dancer design"
                  ) -> None:
    """Save the trade-off curve and the chosen design's r(f) to ``path`` (atomically).

    Parameters
    ----------
    design : PassiveDesign
        From :func:`design_passive`.
    path : str or Path
        Image file.
    title : str
        Figure title.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from webtension.io.atomic import save_figure_atomic

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 4))
    t = design.tradeoff
    ax1.semilogx(t["mass"], t["objective"], "o-", ms=3, label="best r over the disturbance")
    ax1.semilogx([design.mass], [design.objective], "r*", ms=12, label="chosen")
    ax1.set_xlabel("moving mass M [kg]")
    ax1.set_ylabel("attenuation ratio r (objective)")
    ax1.grid(alpha=0.3, which="both")
    twin = ax1.twinx()
    twin.semilogx(t["mass"], t["resonance_hz"], "--", color="gray", label="resonance")
    twin.set_ylabel("resonance [Hz]", color="gray")
    ax1.legend(loc="upper left", fontsize=8)
    f = np.geomspace(max(design.freq_hz.min() / 10, 1e-3), design.resonance_hz * 5, 400)
    r = attenuation_ratio_of(f, mass=design.mass, spring=design.spring, damping=design.damping,
                             stiffness=design.span_stiffness)
    ax2.loglog(f, r, label="r(f) of the design")
    ax2.axvspan(design.freq_hz.min(), design.freq_hz.max(), color="orange", alpha=0.2,
                label="disturbance")
    ax2.axhline(1.0, color="k", lw=0.8)
    ax2.axvline(design.resonance_hz, color="gray", ls="--", label="resonance")
    ax2.set_xlabel("frequency [Hz]")
    ax2.set_ylabel("r = |G_passive|")
    ax2.grid(alpha=0.3, which="both")
    ax2.legend(fontsize=8)
    fig.suptitle(f"{title}: M={design.mass:.3g} kg, k={design.spring:.3g} N/m, "
                 f"b={design.damping:.3g} N s/m", fontsize=10)
    fig.tight_layout()
    save_figure_atomic(fig, path, dpi=120)
    plt.close(fig)


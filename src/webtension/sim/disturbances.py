"""Disturbances as real lines have them: drive speed ripple and drift, broadband tension noise.

(The runout of out-of-round rollers is part of the rollers: its phase is the roller's own
integrated angle, see ``docs/physics.md``.) Everything here is a pure function of time, so the
right-hand side stays a function of ``(t, x, u)``, the same at every Runge-Kutta stage and in
any other integrator, and a run is reproduced exactly from the line file's seed:

- **speed ripple** of a speed drive: ``Σ a_i sin(2π f_i t + φ_i)`` added to its web-speed
  reference (m/s), at stated frequencies and amplitudes;
- **speed drift**: a random, piecewise-linear web-speed offset through Gaussian knots of rms
  ``σ_d`` every ``T_d`` seconds (a slow wander of the drive's reference);
- **tension noise**: a zero-order-held Gaussian tension of rms ``σ_n`` added to a span's
  tension (where it is taut), a new value every ``1 / (2 B)`` seconds (B the stated
  bandwidth): its power spectral density is ``σ_n² Δ sinc²(f Δ)``, ``Δ = 1 / (2 B)``.

The random values come from a counter-based generator, :func:`hash_normal`: a Gaussian from a
32-bit integer hash of ``(seed, channel, index)``, integer and float arithmetic only (no state,
no Python objects: it compiles with numba and translates to C).
"""

from __future__ import annotations

import math

from webtension._jit import inline_always

__all__ = ["drift_value", "hash_normal", "hash_uint32", "held_noise"]

_MASK32 = 0xFFFFFFFF


@inline_always
def hash_uint32(x: int) -> int:
    """A 32-bit integer hash with good avalanche (products stay below 2**59 in int64).

    Parameters
    ----------
    x : int
        A value in [0, 2**32).

    Returns
    -------
    int
        The hash, in [0, 2**32).

    Examples
    --------
    >>> hash_uint32(0), hash_uint32(1) != hash_uint32(2)
    (0, True)
    """
    x = (((x >> 16) ^ x) * 0x45D9F3B) & _MASK32
    x = (((x >> 16) ^ x) * 0x45D9F3B) & _MASK32
    return (x >> 16) ^ x


@inline_always
def hash_normal(seed: int, channel: int, index: int) -> float:
    """A standard-normal value determined by ``(seed, channel, index)`` (Box-Muller).

    Parameters
    ----------
    seed : int
        The line's disturbance seed.
    channel : int
        Which random signal (an element or span number).
    index : int
        Which sample of it (>= 0).

    Returns
    -------
    float
        The value.

    Examples
    --------
    >>> a = [hash_normal(7, 2, k) for k in range(20000)]
    >>> abs(sum(a) / len(a)) < 0.03, abs(sum(v * v for v in a) / len(a) - 1.0) < 0.05
    (True, True)
    """
    h = hash_uint32((seed * 0x2545F491 + channel * 0x9E3779B1 + 0x632BE5AB) & _MASK32)
    h = hash_uint32((h ^ (index & _MASK32)) & _MASK32)
    h = hash_uint32((h + ((index >> 32) & _MASK32) * 0x27D4EB2F + 0x165667B1) & _MASK32)
    u1 = (hash_uint32(h ^ 0x68E31DA4) + 0.5) / 4294967296.0
    u2 = (hash_uint32(h ^ 0x1B56C4E9) + 0.5) / 4294967296.0
    return math.sqrt(-2.0 * math.log(u1)) * math.cos(2.0 * math.pi * u2)


@inline_always
def held_noise(t: float, rms: float, hold: float, seed: int, channel: int) -> float:
    """Zero-order-held Gaussian noise of rms ``rms``, a new value every ``hold`` seconds.

    Parameters
    ----------
    t : float
        Time, s (>= 0; the value at t < 0 is the first one's).
    rms : float
        Its rms.
    hold : float
        Hold interval, s.
    seed, channel : int
        Its random stream.

    Returns
    -------
    float
        The value at ``t``.
    """
    k = int(math.floor(t / hold)) if t > 0.0 else 0
    return rms * hash_normal(seed, channel, k)


@inline_always
def drift_value(t: float, rms: float, knot_time: float, seed: int, channel: int) -> float:
    """Piecewise-linear random drift through Gaussian knots of rms ``rms`` every
    ``knot_time`` seconds (continuous; the knot at t = 0 is 0, so a run starts on its
    operating point).

    Parameters
    ----------
    t : float
        Time, s.
    rms : float
        Rms of the knots.
    knot_time : float
        Spacing of the knots, s.
    seed, channel : int
        Its random stream.

    Returns
    -------
    float
        The drift at ``t``.
    """
    if t <= 0.0:
        return 0.0
    s = t / knot_time
    k = int(math.floor(s))
    frac = s - k
    a = 0.0 if k == 0 else rms * hash_normal(seed, channel, k)
    b = rms * hash_normal(seed, channel, k + 1)
    return a + frac * (b - a)

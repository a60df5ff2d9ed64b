"""Built-in dancer sections: the paper's OSU endless platform and the Fife unwind/rewind line.

The paper does not list most parameters of its two experimental lines; the numbers below are
assumptions, each with its reasoning, shared with the simulator's ``osu.toml``. The passive
dancer's M, k, b are first guesses, to be calibrated against the paper's 28 % reduction.

Examples
--------
>>> s = osu_section()
>>> round(s.EA), s.L1, s.L2, s.speed, s.tension
(30968, 1.2, 1.0, 0.284, 36.5)
>>> round(osu_section(speed="200 fpm").speed, 3)
1.016
>>> f = fife_section()
>>> f.speed, f.tension, f.actuator.bandwidth_hz
(1.52, 66.7, 25.0)
"""

from __future__ import annotations

from typing import Any

from webtension.model.params import Actuator, DancerSection, PassiveDancer, Roller, Web

__all__ = [
    "OSU_SPEEDS",
    "OSU_DISTURBANCE_CIRCUMFERENCE",
    "FIFE_SPEEDS",
    "FIFE_TENSIONS",
    "osu_section",
    "fife_section",
]

#: The two web speeds of the OSU experiments, m/s (56 fpm and 200 fpm).
OSU_SPEEDS: tuple[float, float] = (0.284, 1.016)
#: Circumference of the out-of-round roller that makes the OSU disturbance, m
#: (0.284 m/s / 0.74 Hz ≈ 1.016 m/s / 2.7 Hz ≈ 0.38 m).
OSU_DISTURBANCE_CIRCUMFERENCE: float = 0.38
#: The two Fife web speeds, m/s (300 fpm and about 700 fpm).
FIFE_SPEEDS: tuple[float, float] = (1.52, 3.5)
#: The two Fife reference tensions, N (15 lbf and 20 lbf).
FIFE_TENSIONS: tuple[float, float] = (66.7, 89.0)


def osu_section(*, speed: Any = 0.284, tension: Any = 36.5, bearing_friction: Any = 0.0
                ) -> DancerSection:
    """The OSU endless web platform of the paper's Section 5, as a :class:`DancerSection`.

    Assumptions (the paper gives only the speeds, the tension, the cylinder and the actuator
    bandwidth):

    - web: PET film 6 in × 2 mil with E = 4 GPa, so EA = 30 968 N — a common test film on
      university web platforms; 36.5 N on 6 in is 1.4 pli, a normal tension for 2 mil PET;
    - rollers: R = 0.0508 m (4 in diameter idlers), J = 2.5e-3 kg·m² (a thin-walled aluminium
      shell of that size), bearing friction 0 as in the paper's analysis;
    - spans L1 = 1.2 m, L2 = 1.0 m: the platform satisfies the paper's L2 < 2 L1;
    - passive dancer on the Bellofram cylinder (bore 5.84 cm, stroke 4.57 cm): moving mass
      M = 3.0 kg, air-spring k = 400 N/m, damping b = 60 N·s/m — first guesses, to be calibrated
      against the measured 28 % reduction at 0.74 Hz;
    - active dancer: electro-mechanical actuator with 7 Hz position bandwidth (paper); a 5 cm
      stroke is assumed.

    Parameters
    ----------
    speed : float or str
        Web speed, m/s (the paper ran 0.284 and 1.016 m/s, i.e. 56 and 200 fpm).
    tension : float or str
        Reference tension, N (paper: 36.5 N = 8.2 lbf).
    bearing_friction : float or str
        Roller bearing friction B_f, N·m·s (default 0).
    """
    return DancerSection(
        web=Web(modulus=4.0e9, width=0.1524, thickness=5.08e-5),  # 6 in x 2 mil
        roller=Roller(radius=0.0508, inertia=2.5e-3, bearing_friction=bearing_friction),
        L1=1.2, L2=1.0, speed=speed, tension=tension,
        dancer=PassiveDancer(mass=3.0, spring=400.0, damping=60.0),
        actuator=Actuator(bandwidth_hz=7.0, stroke=0.05, max_velocity=0.5, max_force=500.0),
    )


def fife_section(*, speed: Any = 1.52, tension: Any = 66.7, bearing_friction: Any = 0.0
                 ) -> DancerSection:
    """The active dancer module on the Fife unwind/rewind line (Section 5), as a section.

    Assumptions (the paper gives the speeds, the tensions and the kind of actuator):

    - web: the same PET film 6 in × 2 mil, E = 4 GPa (EA = 30 968 N), so both lines can be
      compared; 66.7 N on 6 in is 2.5 pli, at the upper end of what 2 mil PET is run at;
    - rollers as on the OSU platform (R = 0.0508 m, J = 2.5e-3 kg·m², no bearing friction);
    - spans L1 = 1.0 m, L2 = 0.8 m: a compact module that respects L2 < 2 L1, as the paper
      requires of any active dancer;
    - no passive dancer on this line (``dancer`` is None);
    - actuator: electro-hydraulic cylinder with a linear displacement sensor, higher bandwidth
      than the OSU electro-mechanical drive: 25 Hz is assumed (well above the 15.5 Hz highest
      disturbance the paper tests), with a 10 cm stroke, 1 m/s and 2000 N limits.

    Parameters
    ----------
    speed : float or str
        Web speed, m/s (paper: 1.52 m/s = 300 fpm and about 3.5 m/s = 700 fpm).
    tension : float or str
        Reference tension, N (paper: 66.7 N = 15 lbf and 89.0 N = 20 lbf).
    bearing_friction : float or str
        Roller bearing friction B_f, N·m·s (default 0).
    """
    return DancerSection(
        web=Web(modulus=4.0e9, width=0.1524, thickness=5.08e-5),  # 6 in x 2 mil
        roller=Roller(radius=0.0508, inertia=2.5e-3, bearing_friction=bearing_friction),
        L1=1.0, L2=0.8, speed=speed, tension=tension,
        dancer=None,
        actuator=Actuator(bandwidth_hz=25.0, stroke=0.10, max_velocity=1.0, max_force=2000.0),
    )

"""Line parameters and the paper's linear models (active, passive, simplified passive).

The model functions are imported lazily (``webtension.model.active_state_space`` loads
:mod:`webtension.model.paper_active` on first use), so importing the parameters stays cheap.
"""

from __future__ import annotations

from types import ModuleType
from typing import TYPE_CHECKING

from webtension.core.lazy import attach

if TYPE_CHECKING:
    from webtension.model.paper_active import (  # noqa: F401
        ActivePolynomials,
        active_g_functions,
        active_io_polynomials,
        active_state_space,
        active_transfer_functions,
        active_transfer_polynomials,
    )
    from webtension.model.paper_passive import (  # noqa: F401
        PassivePolynomials,
        passive_h_functions,
        passive_io_polynomials,
        passive_state_space,
        passive_transfer_functions,
        passive_transfer_polynomials,
    )
    from webtension.model.presets import fife_section, osu_section  # noqa: F401
    from webtension.model.simplified_passive import (  # noqa: F401
        attenuation_ratio,
        equilibrium_tension_sum,
        g_mass,
        g_passive,
        inertia_compensated,
        low_frequency_ratio,
        resonance_hz,
    )

_LAZY: dict[str, str] = {
    **dict.fromkeys(["ActivePolynomials", "active_g_functions", "active_io_polynomials",
                     "active_state_space", "active_transfer_functions",
                     "active_transfer_polynomials"], "paper_active"),
    **dict.fromkeys(["PassivePolynomials", "passive_h_functions", "passive_io_polynomials",
                     "passive_state_space", "passive_transfer_functions",
                     "passive_transfer_polynomials"], "paper_passive"),
    **dict.fromkeys(["osu_section", "fife_section"], "presets"),
    **dict.fromkeys(["attenuation_ratio", "equilibrium_tension_sum", "g_mass", "g_passive",
                     "inertia_compensated", "low_frequency_ratio", "resonance_hz"],
                    "simplified_passive"),
}


def _module(name: str) -> ModuleType:
    """The submodule ``name``, imported now (plain imports: visible to readers and mypy)."""
    if name == "paper_active":
        from webtension.model import paper_active

        return paper_active
    if name == "paper_passive":
        from webtension.model import paper_passive

        return paper_passive
    if name == "presets":
        from webtension.model import presets

        return presets
    from webtension.model import simplified_passive

    return simplified_passive


__getattr__, __dir__ = attach(globals(), _LAZY, _module)

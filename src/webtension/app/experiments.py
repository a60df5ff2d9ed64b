"""The page's presets named after the paper's experiments, with the calibrated parameters.

The calibrated parameters live in one place, :mod:`webtension.experiments.presets` (the same
fits, with the same seed, as the report's calibration), so the page, ``webtension analyze``
and the report give the same number for the same experiment. The fits take tens of seconds,
so :class:`ExperimentPresets` runs them once in a background thread; until they are done the
page's menu shows the uncalibrated presets and says that the calibrated ones are coming.

Only the OSU experiments become form values: the Fife line's controllers are designed per
operating point on the linearized Fife line (``webtension reproduce``), not from a gain the
designer's section model could use.
"""

from __future__ import annotations

import threading
from typing import Any

from webtension.app._design import DEFAULTS, format_number

__all__ = ["ExperimentPresets", "form_values"]


def form_values(key: str, params: dict[str, Any]) -> tuple[dict[str, str], str]:
    """The form's values for an experiment and a note saying where each number comes from.

    Parameters
    ----------
    key : str
        A key of ``webtension.experiments.presets.PRESETS`` (an OSU experiment).
    params : dict
        ``preset_parameters(key)``.

    Returns
    -------
    tuple of (dict, str)
        Field values and the note.
    """
    values = {**DEFAULTS, "speed": format_number(params["speed_m_s"]),
              "tension": format_number(params["tension_N"]), "dancer": params["dancer"]}
    paper = params["paper"]
    paper_text = f"{paper:g} %" if isinstance(paper, (int, float)) else str(paper)
    if params["dancer"] == "passive":
        values.update(mass=format_number(params["mass_kg"]),
                      spring=format_number(params["spring_N_m"]),
                      damping=format_number(params["damping_eq22_N_s_m"]))
        note = (f"{key}: the paper reports {paper_text}. Damping b = "
                f"{params['damping_eq22_N_s_m']:.4g} N·s/m is fitted to the paper's 28 % at "
                "0.74 Hz on eq. 22 (the simulator's own fit on the osu line is "
                f"{params['damping_sim_N_s_m']:.4g} N·s/m); M and k are the shared preset's.")
    else:
        values.update(controller="pi", kp=format_number(params["kp"]),
                      ki=format_number(params["ki"]))
        note = (f"{key}: the paper reports {paper_text}. Kp = {params['kp']:.4g} m/s per N is "
                "fitted in the simulator to the paper's 75 % at load cell A (56 fpm); "
                f"Ki = {params['ki']:.4g} is 10/s · Kp (an assumed ratio).")
    return values, note


class ExperimentPresets:
    """The calibrated presets, computed once in the background.

    Parameters
    ----------
    seed : int
        Seed of the calibration (the report's default).
    enabled : bool
        Calibrate at all (tests that do not need it switch it off: it costs a CPU core for
        tens of seconds).
    """

    def __init__(self, seed: int = 0, *, enabled: bool = True) -> None:
        self.seed = seed
        self._lock = threading.Lock()
        self._state = "idle" if enabled else "disabled"
        self._presets: dict[str, dict[str, str]] = {}
        self._notes: dict[str, str] = {}
        self._error = ""

    def start(self) -> None:
        """Start the calibration thread (once)."""
        with self._lock:
            if self._state != "idle":
                return
            self._state = "calibrating"
        threading.Thread(target=self._compute, name="webtension-calibration",
                         daemon=True).start()

    def _compute(self) -> None:
        try:
            from webtension.experiments.presets import PRESETS, preset_parameters

            presets, notes = {}, {}
            for key, preset in PRESETS.items():
                if preset.line != "osu":
                    continue
                values, note = form_values(key, preset_parameters(key, seed=self.seed))
                title = f"{preset.title} — the paper's experiment, calibrated"
                presets[title], notes[title] = values, note
            with self._lock:
                self._presets, self._notes, self._state = presets, notes, "ready"
        except Exception as exc:  # the page keeps its plain presets and says why
            with self._lock:
                self._state, self._error = "failed", f"{type(exc).__name__}: {exc}"

    def status(self) -> dict[str, Any]:
        """``{"state", "presets", "notes", "error"}`` for ``GET /api/experiments``."""
        self.start()
        with self._lock:
            return {"state": self._state, "presets": dict(self._presets),
                    "notes": dict(self._notes), "error": self._error}

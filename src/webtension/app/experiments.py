"""The page's presets named after the paper's experiments, with the calibrated parameters.

The calibrated parameters live in one place, :mod:`webtension.experiments.presets` (the same
fits, with the same seed, as the report's calibration), so the page, ``webtension analyze``
and the report give the same number for the same experiment. The fits take tens of seconds,
so :class:`ExperimentPresets` runs them once in a background thread; until they are done the
page's menu shows the uncalibrated presets and says that the calibrated ones are coming.

Only the OSU experiments become form values: the Fife line's controllers are designed per
operating point on the linearized Fife line (``webtension reproduce``), not from a gain the
designer's section model could use.

Each preset also carries what the report says of its experiment
(:func:`webtension.experiments.presets.preset_reading`): the number simulated on the line as
its headline ``reduction_percent`` — the ``simulated`` of the ``summary.json`` row named by
``comparison`` when a report is read, else the report's own code path with the same seed —
the linear model's number labelled as such, and the study engine's median and 90 % range over
the kept samples read from the report's ``summary.json``. The form's own numbers below are the
designer's linear section model's, and the page says so.
"""

from __future__ import annotations

import json
import threading
from pathlib import Path
from typing import Any

from webtension.app._design import DEFAULTS, format_number

__all__ = ["MAX_SUMMARY_BYTES", "ExperimentPresets", "form_values", "read_summary"]

#: The largest ``summary.json`` the page reads (a full report's is a few hundred kB).
MAX_SUMMARY_BYTES = 50_000_000


def read_summary(path: str | Path) -> dict[str, Any]:
    """A report's ``summary.json`` (a report directory or the file itself).

    Parameters
    ----------
    path : str or Path
        The directory ``webtension reproduce --out`` wrote, or its ``summary.json``.

    Returns
    -------
    dict
        The parsed summary.

    Raises
    ------
    ParameterError
        ``report`` when the file is missing, too large, not JSON or not a summary.
    """
    from webtension.errors import ParameterError

    file = Path(path)
    if file.is_dir():
        file = file / "summary.json"
    allowed = "a webtension reproduce output directory or its summary.json"
    if not file.is_file():
        raise ParameterError("report", str(path), allowed + " (not found)")
    if file.stat().st_size > MAX_SUMMARY_BYTES:
        raise ParameterError("report", str(file), f"{allowed} of at most "
                             f"{MAX_SUMMARY_BYTES // 1_000_000} MB")
    try:
        summary = json.loads(file.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise ParameterError("report", str(file), f"{allowed} ({type(exc).__name__})"
                             ) from None
    if not isinstance(summary, dict) or not isinstance(summary.get("comparisons"), list):
        raise ParameterError("report", str(file), allowed + " (no comparisons list)")
    return summary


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
    report : str or Path, optional
        A ``webtension reproduce`` output directory (or its ``summary.json``) whose numbers
        the presets show (:func:`read_summary`); without one the headlines are computed by
        the report's code path and the ensemble's numbers are missing (the page says so).
    quick : bool
        Compute the headlines with the quick run's durations (tests).
    """

    def __init__(self, seed: int = 0, *, enabled: bool = True,
                 report: str | Path | None = None, quick: bool = False) -> None:
        self.seed = seed
        self.quick = quick
        self.report = None if report is None else Path(report)
        self._lock = threading.Lock()
        self._state = "idle" if enabled else "disabled"
        self._presets: dict[str, dict[str, str]] = {}
        self._notes: dict[str, str] = {}
        self._experiments: list[dict[str, Any]] = []
        self._error = ""
        self._report_error = ""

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
            from webtension.errors import ParameterError
            from webtension.experiments.presets import (
                PRESETS,
                preset_parameters,
                preset_reading,
            )

            summary, report_error = None, ""
            if self.report is not None:
                try:
                    summary = read_summary(self.report)
                except ParameterError as exc:  # the page says why it shows no report
                    report_error = str(exc)
            presets, notes, experiments = {}, {}, []
            for key, preset in PRESETS.items():
                if preset.line != "osu":
                    continue
                values, note = form_values(key, preset_parameters(key, seed=self.seed))
                title = f"{preset.title} — the paper's experiment, calibrated"
                presets[title], notes[title] = values, note
                experiments.append({**preset_reading(key, summary, seed=self.seed,
                                                   quick=self.quick),
                                    "title": title})
            with self._lock:
                self._presets, self._notes, self._state = presets, notes, "ready"
                self._experiments, self._report_error = experiments, report_error
        except Exception as exc:  # the page keeps its plain presets and says why
            with self._lock:
                self._state, self._error = "failed", f"{type(exc).__name__}: {exc}"

    def status(self) -> dict[str, Any]:
        """The answer of ``GET /api/experiments``.

        Returns
        -------
        dict
            ``state``, ``presets`` (title -> form values), ``notes``, ``error``,
            ``experiments`` (one :func:`~webtension.experiments.presets.preset_reading` per
            preset, with its form ``title``: ``reduction_percent`` is the headline shown,
            ``comparison`` the ``summary.json`` row it reproduces), ``report`` (the summary
            read, or None) and ``report_error``.
        """
        self.start()
        with self._lock:
            return {"state": self._state, "presets": dict(self._presets),
                    "notes": dict(self._notes), "error": self._error,
                    "experiments": [dict(e) for e in self._experiments],
                    "report": None if self.report is None else str(self.report),
                    "report_error": self._report_error}

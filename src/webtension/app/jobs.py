"""Runs of the nonlinear simulator in the background, for the page's "simulate on the line".

A :class:`JobManager` runs at most :data:`MAX_RUNNING` simulations at once, each in its own
thread, so a long run blocks neither the page nor the server (which keeps answering from its
own thread pool). A job simulates the design's saved line (:func:`~webtension.app.compute.
design_to_toml`, read back through the schema) twice with :func:`webtension.sim.simulate` —
with the dancer working (and the design's controller on an active dancer) and with the dancer
locked — and reports its progress chunk by chunk through the simulator's record sink, which is
also where a cancel takes effect. The result holds the load-cell tension and the dancer
position of both runs, their spectra over the steady half and the reduction at f0, next to the
linear model's reduction for the same design, and the files of the run (CSV, JSON summary,
the line TOML) for download.
"""

from __future__ import annotations

import csv
import io
import itertools
import json
import shutil
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from webtension.analysis.spectrum import amplitude_at, amplitude_spectrum
from webtension.app import compute
from webtension.app.line_view import design_fields, with_stable_step
from webtension.app.line_view import load_text as load_line_text
from webtension.app.loop_views import loop_controller_of
from webtension.core.events import EventKind
from webtension.errors import ParameterError, WebtensionError
from webtension.io.atomic import write_text_atomic
from webtension.sim import SimOptions, simulate

__all__ = ["MAX_DURATION", "MAX_KEPT", "MAX_RUNNING", "Job", "JobManager", "JobsBusy"]

#: Simulations running at once; a further start is refused (HTTP 429) until one ends.
MAX_RUNNING = 2
#: Finished jobs kept (with their files); the oldest are dropped beyond this.
MAX_KEPT = 6
#: Longest simulated time of one run, s.
MAX_DURATION = 600.0
#: Signals recorded (the load cell and the dancer of the designer's line).
SIGNALS = ("lc.filtered_N", "dancer.position_m")
#: At most this many points of a trace are sent to the page.
MAX_POINTS = 2000


class JobsBusy(WebtensionError):
    """Too many simulations are running."""


class _Cancelled(Exception):
    pass


@dataclass
class Job:
    """One background simulation: its state, progress and result.

    Parameters
    ----------
    id : str
        The job's id (in URLs).
    duration : float
        Simulated time of each of the two runs, s.
    state : str
        ``queued``, ``running``, then ``done``, ``failed`` or ``cancelled``.
    phase : str
        What runs now (shown next to the progress bar).
    progress : float
        Fraction done, 0 to 1 (each of the two runs is one half).
    message : str
        Why a job failed or was cancelled.
    result : dict or None
        The traces, spectra, reductions and the model comparison (when done).
    folder : Path or None
        Where the result files are.
    files : tuple of str
        The result files' names.
    started : float
        ``time.monotonic()`` at creation.
    cancel : threading.Event
        Set to stop the run at its next recorded chunk.
    signals : tuple of str
        The load cell's filtered tension and the dancer's position of the line that runs.
    """

    id: str
    duration: float
    state: str = "queued"  # queued → running → done | failed | cancelled
    phase: str = "starting (the first run compiles the simulator)"
    progress: float = 0.0
    message: str = ""
    result: dict[str, Any] | None = None
    folder: Path | None = None
    files: tuple[str, ...] = ()
    started: float = field(default_factory=time.monotonic)
    cancel: threading.Event = field(default_factory=threading.Event)
    signals: tuple[str, str] = SIGNALS

    def status(self) -> dict[str, Any]:
        """The job as JSON for the page."""
        return {"id": self.id, "state": self.state, "phase": self.phase,
                "progress": round(self.progress, 4), "message": self.message,
                "elapsed_s": round(time.monotonic() - self.started, 2),
                "files": list(self.files), "result": self.result}


class _Sink:
    """Collects the recorded chunks, reports progress and stops the run on cancel."""

    def __init__(self, job: Job, duration: float, base: float, share: float) -> None:
        self.job, self.duration, self.base, self.share = job, duration, base, share
        self.time: list[np.ndarray] = []
        self.data: list[np.ndarray] = []

    def begin(self, columns: tuple[str, ...]) -> None:
        self.columns = columns

    def write(self, time_s: np.ndarray, data: np.ndarray) -> None:
        if self.job.cancel.is_set():
            raise _Cancelled
        self.time.append(np.array(time_s))
        self.data.append(np.array(data))
        if time_s.size:
            self.job.progress = self.base + self.share * min(1.0, time_s[-1] / self.duration)

    def arrays(self) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        t = np.concatenate(self.time) if self.time else np.zeros(0)
        data = np.concatenate(self.data, axis=1) if self.data else np.zeros((len(SIGNALS), 0))
        return t, {name: data[i] for i, name in enumerate(self.columns)}


def _decimated(values: np.ndarray) -> list[float | None]:
    step = max(1, int(np.ceil(values.size / MAX_POINTS)))
    return [float(f"{v:.6g}") if np.isfinite(v) else None for v in values[::step]]


def _named(data: dict[str, np.ndarray], signals: tuple[str, str]) -> dict[str, np.ndarray]:
    """The recorded load cell and dancer under the designer line's names (``SIGNALS``)."""
    return {SIGNALS[0]: data[signals[0]], SIGNALS[1]: data[signals[1]]}


class JobManager:
    """The background simulations of one designer server.

    Parameters
    ----------
    max_running : int
        Simulations at once.
    """

    def __init__(self, max_running: int = MAX_RUNNING) -> None:
        self.max_running = max_running
        self._jobs: dict[str, Job] = {}
        self._lock = threading.Lock()
        self._ids = itertools.count(1)

    def start(self, values: dict[str, Any], duration: Any, line: Any = None) -> Job:
        """Validate the design and start simulating its line; returns the job.

        Parameters
        ----------
        values : dict
            The form's field values (as for ``/api/compute``).
        duration : str or float
            Simulated time of each run, s (a unit may be given).
        line : dict, optional
            ``{"text": TOML, "filename": NAME}``: the line the page draws (loaded or edited)
            instead of the design's own (``compute.design_to_toml``). Its dancer section is
            the one the page's form shows; the design's controller drives its ``[control]``.

        Raises
        ------
        ParameterError
            Bad design values or duration (naming the field).
        JobsBusy
            :data:`MAX_RUNNING` simulations are running already.
        """
        design = compute.parse_design(values)
        from webtension.units import to_si

        seconds = to_si(duration, "time", "sim_duration") if not isinstance(duration, bool) \
            else float("nan")
        f0 = design.disturbance.fundamental_hz
        if not (np.isfinite(seconds) and max(2.0, 6.0 / f0) <= seconds <= MAX_DURATION):
            raise ParameterError("sim_duration", duration,
                                 f"between {max(2.0, 6.0 / f0):.3g} s (six periods of f0) and "
                                 f"{MAX_DURATION:g} s")
        if line is None:
            text, filename = compute.design_to_toml(design), "design.toml"
        else:
            if not isinstance(line, dict):
                raise ParameterError("line", type(line).__name__, '{"text": ..., "filename": ...}')
            filename = str(line.get("filename") or "line.toml")
            text, _ = with_stable_step(str(line.get("text", "")), filename)
        loaded = load_line_text(text, filename)
        section = design_fields(loaded)
        if section["dancer"] is None or section["sensor"] is None:
            raise ParameterError("line", filename, "a line with a dancer and a load cell")
        if design.kind == "active" and loaded.control is None:
            raise ParameterError("line", filename, "a [control] table for an active dancer")
        with self._lock:
            running = sum(j.state in ("queued", "running") for j in self._jobs.values())
            if running >= self.max_running:
                raise JobsBusy(f"{running} simulations are running (at most "
                               f"{self.max_running}): wait for one or cancel it")
            job = Job(id=f"job{next(self._ids)}", duration=seconds,
                      signals=(f"{section['sensor']}.filtered_N",
                               f"{section['dancer']}.position_m"))
            self._jobs[job.id] = job
            self._evict()
        thread = threading.Thread(target=self._run, args=(job, design, loaded, text),
                                  name=f"webtension-{job.id}", daemon=True)
        thread.start()
        return job

    def get(self, job_id: str) -> Job | None:
        """The job called ``job_id`` (None when unknown or dropped).

        Parameters
        ----------
        job_id : str
            The id.
        """
        with self._lock:
            return self._jobs.get(job_id)

    def cancel(self, job_id: str) -> Job | None:
        """Ask the job to stop (it stops at the next recorded chunk).

        Parameters
        ----------
        job_id : str
            The id.
        """
        job = self.get(job_id)
        if job is not None:
            job.cancel.set()
        return job

    def close(self) -> None:
        """Cancel every job and delete their files."""
        with self._lock:
            jobs = list(self._jobs.values())
            self._jobs.clear()
        for job in jobs:
            job.cancel.set()
            if job.folder is not None:
                shutil.rmtree(job.folder, ignore_errors=True)

    def _evict(self) -> None:
        done = [j for j in self._jobs.values() if j.state not in ("queued", "running")]
        for job in done[:max(0, len(done) - MAX_KEPT)]:
            self._jobs.pop(job.id, None)
            if job.folder is not None:
                shutil.rmtree(job.folder, ignore_errors=True)

    # ------------------------------------------------------------------ the run
    def _simulate(self, job: Job, line: Any, controller: Any, base: float) -> Any:
        sink = _Sink(job, job.duration, base, 0.5)
        options = SimOptions(signals=job.signals, on_divergence="raise")
        result = simulate(line, controller, duration=job.duration, options=options, sink=sink)
        return sink.arrays(), result

    def _run(self, job: Job, design: compute.Design, line: Any, text: str) -> None:
        job.state = "running"
        try:
            loop = design.loop
            controller = loop_controller_of(loop) if design.kind == "active" else None
            job.phase = "with the dancer" + (f" ({loop.controller.upper()})"
                                             if controller is not None else "")
            (t, dancer), run1 = self._simulate(job, line, controller, 0.0)
            slack = [e.message for e in run1.events if e.kind == EventKind.SLACK]
            if slack:  # a reduction of a slack web would be a number without a meaning
                raise WebtensionError("the web went slack with the dancer working: "
                                      + "; ".join(slack[:3]))
            job.phase = "dancer locked"
            dancer_name = job.signals[1].split(".")[0]
            (t_locked, locked), _ = self._simulate(job, line.with_locked(dancer_name), None, 0.5)
            job.phase = "analysing"
            job.result = self._analyse(design, t, _named(dancer, job.signals),
                                       _named(locked, job.signals), run1)
            self._write_files(job, design, text, t, _named(dancer, job.signals), t_locked,
                              _named(locked, job.signals))
            job.progress = 1.0
            job.state, job.phase = "done", "done"
        except _Cancelled:
            job.state, job.phase, job.message = "cancelled", "cancelled", "cancelled by the user"
        except WebtensionError as exc:  # a diverged run, a slack web: the simulator's verdict
            # (named after the file the page knows, not the temporary copy the schema read)
            where = str(getattr(line, "path", "") or "")
            message = str(exc).replace(where, Path(where).name) if where else str(exc)
            job.state, job.phase, job.message = "failed", "failed", message
        except Exception as exc:  # keep the server alive; say what happened
            job.state, job.phase = "failed", "failed"
            job.message = f"internal error: {type(exc).__name__}: {exc}"

    def _analyse(self, design: compute.Design, t: np.ndarray, dancer: dict[str, np.ndarray],
                 locked: dict[str, np.ndarray], run: Any) -> dict[str, Any]:
        f0 = design.disturbance.fundamental_hz
        dt = float(np.median(np.diff(t))) if t.size > 1 else design.loop.sample_period
        fs = 1.0 / dt
        steady = t >= 0.5 * t[-1]
        tension = dancer["lc.filtered_N"]
        tension_locked = locked["lc.filtered_N"][:tension.size]
        a_dancer = float(amplitude_at(tension[steady] - tension[steady].mean(), fs, f0))
        a_locked = float(amplitude_at(tension_locked[steady] - tension_locked[steady].mean(),
                                      fs, f0))
        reduction = 100.0 * (1.0 - a_dancer / a_locked) if a_locked > 0 else None
        sp = amplitude_spectrum(tension[steady] - tension[steady].mean(), fs)
        sp_locked = amplitude_spectrum(tension_locked[steady] - tension_locked[steady].mean(), fs)
        keep = (sp.freq_hz > 0) & (sp.freq_hz <= max(4.0 * design.disturbance.harmonics * f0,
                                                     5.0))
        linear = compute.evaluate(design)["metrics"].get("reduction_percent")
        position_mm = 1e3 * dancer["dancer.position_m"]
        return {
            "fundamental_hz": f0, "amplitude_dancer_N": a_dancer, "amplitude_locked_N": a_locked,
            "reduction_percent": reduction, "linear_reduction_percent": linear,
            "realtime_factor": float(getattr(run, "realtime_factor", float("nan"))),
            "events": [str(getattr(e, "message", e)) for e in getattr(run, "events", [])],
            "comparison": {
                "rows": [
                    {"model": "the paper's linear section model (this page's plots)",
                     "quantity": "reduction at f0", "reading": (
                         "—" if linear is None else f"{linear:.3g} %")},
                    {"model": "the nonlinear line (webtension.sim, the saved TOML)",
                     "quantity": "reduction at f0 (load cell)", "reading": (
                         "—" if reduction is None else f"{reduction:.3g} %")},
                ],
                "sentence": ("The linear model is the dancer section alone with a prescribed "
                             "T0; the line also has the master drive, the free idlers that "
                             "absorb part of the runout, the load cell's filter and the "
                             "actuator's own dynamics, so the two reductions need not agree."),
            },
            "time": {"title": "Nonlinear line: load-cell tension and dancer position",
                     "x": _decimated(t), "xlabel": "time (s)", "ylabel": "load cell lc (N)",
                     "log_y": False, "markers": [],
                     "series": [{"name": "lc, with the dancer", "values": _decimated(tension)},
                                {"name": "lc, dancer locked",
                                 "values": _decimated(tension_locked)}],
                     "secondary": {"name": "dancer position (mm)",
                                   "values": _decimated(position_mm),
                                   "limit": 0.5e3 * design.section.actuator.stroke
                                   if design.section.actuator is not None else 0}},
            "spectrum": {"title": "Nonlinear line: FFT of the load-cell tension (steady half)",
                         "x": _decimated(sp.freq_hz[keep]), "xlabel": "frequency (Hz)",
                         "ylabel": "amplitude (N)", "log_y": False,
                         "markers": [{"x": f0, "label": f"{f0:.3g} Hz"}],
                         "series": [{"name": "with the dancer",
                                     "values": _decimated(sp.amplitude[keep])},
                                    {"name": "dancer locked",
                                     "values": _decimated(sp_locked.amplitude[keep])}]},
        }

    def _write_files(self, job: Job, design: compute.Design, text: str, t: np.ndarray,
                     dancer: dict[str, np.ndarray], t_locked: np.ndarray,
                     locked: dict[str, np.ndarray]) -> None:
        folder = Path(tempfile.mkdtemp(prefix=f"webtension-{job.id}-"))
        n = min(t.size, t_locked.size)
        buffer = io.StringIO()
        writer = csv.writer(buffer, lineterminator="\n")
        writer.writerow(["time_s", "lc.filtered_N", "dancer.position_m",
                         "locked.lc.filtered_N"])
        for i in range(n):
            writer.writerow([f"{t[i]:.6g}", f"{dancer['lc.filtered_N'][i]:.9g}",
                             f"{dancer['dancer.position_m'][i]:.9g}",
                             f"{locked['lc.filtered_N'][i]:.9g}"])
        write_text_atomic(folder / "run.csv", buffer.getvalue())
        summary = {k: v for k, v in (job.result or {}).items()
                   if k not in ("time", "spectrum")}
        summary["duration_s"] = job.duration
        write_text_atomic(folder / "summary.json", json.dumps(summary, indent=2,
                                                              allow_nan=False) + "\n")
        write_text_atomic(folder / "design.toml", text)
        job.folder = folder
        job.files = ("run.csv", "summary.json", "design.toml")

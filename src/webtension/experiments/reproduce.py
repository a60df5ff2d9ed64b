"""Re-run the paper's study and write the report: ``webtension reproduce``.

:func:`reproduce` runs every experiment of :data:`EXPERIMENTS` in order, each with its own
random stream derived from one seed, decides the paper's conclusions from the computed numbers
(:mod:`webtension.experiments.conclusions`) and writes into the output directory

- ``report.html``: one self-contained page (figures embedded, works offline);
- ``<figure>.png`` and ``<figure>.csv``: every figure and the data behind it;
- ``<table>.csv``: every extra table;
- ``summary.json``: ``comparisons`` (``experiment``, ``quantity``, ``paper``, ``simulated``,
  ``unit``, ...) and ``conclusions`` (``conclusion``, ``holds``, ``evidence``), plus the
  assumptions, calibrations and ``failed`` (experiments that raised).

An experiment that raises does not stop the other experiments, but it is loud: it is named in
``summary["failed"]`` (with the exception) and at the top of the report, its numbers are
``simulated: null`` and the conclusions that need them do not hold, and ``webtension
reproduce`` exits with code 1. Nothing is invented to fill the gap. On a healthy install
``failed`` and ``missing`` are empty (a test asserts it).
"""

from __future__ import annotations

import platform
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import pandas as pd

import webtension
from webtension.core.interrupts import check as check_interrupt
from webtension.core.interrupts import wait_for
from webtension.core.results import ResultProtocol, SignalTable
from webtension.experiments import (
    beyond,
    calibration,
    endless,
    fife,
    fig15,
    frequency_maps,
    hardware,
    passive_physics,
)
from webtension.experiments.conclusions import evaluate_conclusions
from webtension.experiments.context import RunContext
from webtension.experiments.definitions import PAPER
from webtension.experiments.ensemble import (
    EnsembleSettings,
    conclusion_fields,
    ensemble_result,
    run_ensemble,
)
from webtension.experiments.results import (
    Comparison,
    ExperimentResult,
    Verdict,
    comparison_table,
    plot_comparisons,
)
from webtension.report.files import atomic_write_bytes, atomic_write_text, write_csv, write_json
from webtension.report.html import Figure, ReportPage, Section, Table, build_html

__all__ = [
    "EXPERIMENTS",
    "ReproduceOutcome",
    "build_summary",
    "comparison_frame",
    "reproduce",
    "run_experiments",
]

#: An experiment: ``run(ctx, done) -> ExperimentResult``, ``done`` holding the results so far.
Experiment = Callable[[RunContext, dict[str, ExperimentResult]], ExperimentResult]

#: (experiment, title) in report order. Each is a function (plain references, so the import
#: graph, mypy and readers see every edge); its key is its module's name, with the function's
#: name after it when that is not ``run`` (``beyond_controllers``).
EXPERIMENTS: tuple[tuple[Experiment, str], ...] = (
    (calibration.run, "Calibration of the parameters the paper does not give"),
    (endless.run, "Endless platform (OSU): Figs. 11 and 12"),
    (passive_physics.run, "The passive dancer, physically"),
    (frequency_maps.run, "Passive dancer r(ω) and the L2/L1 constraint"),
    (fife.run, "Fife line: Figs. 13 and 14"),
    (fig15.run, "Fife line: Fig. 15 sweep"),
    (hardware.run, "Actuator and load cell (conclusions 4 and 5)"),
    (beyond.run_controllers, "Beyond the paper: better controllers"),
)

#: The ensemble's progress stage.
ENSEMBLE_TITLE = "The conclusions across the unknowns (the study engine)"

#: Tables longer than this go to their CSV file only; the report names the file.
LONG_TABLE_ROWS = 40

#: The experiments that need only each other (the Fife line): with ``parallel=True`` they run
#: in a second process while the OSU experiments run in this one (2 cores, half the time).
SECOND_PROCESS: frozenset[Experiment] = frozenset({fife.run, fig15.run, beyond.run_controllers})


@dataclass(repr=False)
class ReproduceOutcome(ResultProtocol):
    """What :func:`reproduce` produced.

    Follows the result protocol (:class:`webtension.core.results.ResultProtocol`): the signals
    are every experiment's comparisons (:func:`~webtension.experiments.results.comparison_table`),
    ``plot()`` draws them relative to the paper's numbers, ``success`` is false when an
    experiment failed or a number is missing, ``message`` says how many conclusions hold.

    Parameters
    ----------
    summary : dict
        The content of ``summary.json``.
    results : list of ExperimentResult
        Every experiment's result.
    verdicts : list of Verdict
        The paper's conclusions, decided.
    files : list of pathlib.Path
        Every file written.
    elapsed_s : float
        Wall-clock time of the run, s.
    """

    summary: dict[str, Any]
    results: list[ExperimentResult]
    verdicts: list[Verdict]
    files: list[Path] = field(default_factory=list)
    elapsed_s: float = 0.0

    @property
    def success(self) -> bool:
        """No experiment failed and no number is missing."""
        return all(r.success for r in self.results)

    @property
    def message(self) -> str:
        """How many of the paper's conclusions hold, and what failed."""
        holding = sum(1 for v in self.verdicts if v.holds)
        failed = [r.key for r in self.results if not r.success]
        return (f"{holding} of {len(self.verdicts)} conclusions hold"
                + (f"; not complete: {', '.join(failed)}" if failed else ""))

    def signal_table(self) -> SignalTable:
        """Every experiment's comparisons, one signal per quantity.

        Returns
        -------
        SignalTable
        """
        return comparison_table([c for r in self.results for c in r.comparisons],
                                title="the paper's numbers against the simulation",
                                attrs={"elapsed_s": self.elapsed_s})

    def plot(self, signals: Any = None, ax: Any = None) -> Any:
        """Every simulated number relative to the paper's.

        Parameters
        ----------
        signals : iterable of str, optional
            Ignored.
        ax : matplotlib Axes, optional
            Where to draw.

        Returns
        -------
        matplotlib.axes.Axes
        """
        return plot_comparisons([c for r in self.results for c in r.comparisons], ax=ax)


def _run_one(run: Experiment, title: str, ctx: RunContext,
             results: dict[str, ExperimentResult]) -> ExperimentResult:
    key = _key_of(run)
    try:
        result = run(ctx, results)
    except Exception as exc:  # noqa: BLE001 - reported loudly: summary["failed"], exit code 1
        result = ExperimentResult(
            key=key, title=title,
            failed=f"{title}: the experiment failed with {type(exc).__name__}: {exc}; "
                   "its numbers are not in this report")
    return result


def run_experiments(ctx: RunContext, *, on_done: Callable[[str], None] | None = None
                    ) -> list[ExperimentResult]:
    """Run every experiment of :data:`EXPERIMENTS`.

    Parameters
    ----------
    ctx : RunContext
        Seed and run size.
    on_done : callable, optional
        Called with each experiment's title when it finishes.

    Returns
    -------
    list of ExperimentResult
        In report order; later experiments may read earlier ones' metrics (the calibration).
    """
    return _run_chain(EXPERIMENTS, ctx, on_done=on_done)


def _run_chain(experiments: tuple[tuple[Experiment, str], ...] | list[tuple[Experiment, str]],
               ctx: RunContext, *, on_done: Callable[[str], None] | None = None
               ) -> list[ExperimentResult]:
    done: dict[str, ExperimentResult] = {}
    for run, title in experiments:
        check_interrupt()  # a signal whose KeyboardInterrupt was lost: stop between experiments
        ctx.say(title)
        start = time.perf_counter()
        result = _run_one(run, title, ctx, done)
        result.elapsed_s = time.perf_counter() - start
        done[result.key] = result
        if on_done is not None:
            on_done(title)
    return list(done.values())


def _worker_chain(experiments: list[tuple[Experiment, str]], seed: int, quick: bool
                  ) -> list[ExperimentResult]:
    """Run a chain of experiments in a worker process (no progress display there)."""
    return _run_chain(experiments, RunContext(seed=seed, quick=quick))


def _worker_ignores_ctrl_c() -> None:
    """In the worker: Ctrl-C reaches the whole process group; the parent decides and stops us."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _submit_with_ctrl_c_blocked(pool: Any, second: list[Any], ctx: RunContext) -> Any:
    """Start the worker with SIGINT and SIGTERM held back while it is spawned.

    The initializer ignores Ctrl-C only once the worker has imported everything; a Ctrl-C
    during its start-up would print a KeyboardInterrupt traceback from the child. A blocked
    signal mask survives fork and exec, so the child never sees SIGINT (SIGTERM stays
    unblocked there: it is how the worker is stopped). A signal that arrives here meanwhile is
    delivered once the worker is registered with the pool, which can then stop it; raised
    half-way through the spawn it would leave a worker the pool does not know of.
    """
    import signal

    from webtension.core.interrupts import deferred

    with deferred(block=(signal.SIGINT,)):
        return pool.submit(_worker_chain, second, ctx.seed, ctx.quick)


def _run_parallel(ctx: RunContext) -> list[ExperimentResult]:
    """The OSU chain here, the Fife chain in a second process; serial if that fails."""
    import concurrent.futures
    import multiprocessing

    second = [e for e in EXPERIMENTS if e[0] in SECOND_PROCESS]
    first = [e for e in EXPERIMENTS if e[0] not in SECOND_PROCESS]
    if not second:
        return run_experiments(ctx)
    try:
        pool = concurrent.futures.ProcessPoolExecutor(
            max_workers=1, mp_context=multiprocessing.get_context("spawn"),
            initializer=_worker_ignores_ctrl_c)
    except (OSError, ValueError):  # no processes allowed here: run everything in this one
        return run_experiments(ctx)
    try:
        future = _submit_with_ctrl_c_blocked(pool, second, ctx)
        results = _run_chain(first, ctx)
        ctx.say("Fife line (second process)")
        try:
            # Polled: a signal the kernel gave to another thread does not end a blocking
            # wait, and the worker's chain takes many seconds (issue 21: exit 143 17 s late).
            results += wait_for(lambda t: future.result(t) if _finished(future, t) else None)
        except (concurrent.futures.process.BrokenProcessPool, OSError, EOFError):
            results += _run_chain(second, ctx)  # the worker died: run its part here
    except BaseException:
        # Ctrl-C or SIGTERM (KeyboardInterrupt) or a failure here: stop the worker now rather
        # than wait for its whole chain (pool.shutdown(wait=True) would).
        for process in list((getattr(pool, "_processes", None) or {}).values()):
            process.terminate()
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    pool.shutdown()
    for _, title in second:
        ctx.say(title)
    order = {key: i for i, key in enumerate(
        _key_of(run) for run, _ in EXPERIMENTS)}
    return sorted(results, key=lambda r: order.get(r.key, len(order)))


def _finished(future: Any, timeout: float) -> bool:
    """Whether ``future`` is done after waiting at most ``timeout`` s."""
    import concurrent.futures

    return bool(concurrent.futures.wait([future], timeout).done)


def _key_of(run: Experiment) -> str:
    module_name = getattr(run, "__module__", None) or "experiment"
    function = getattr(run, "__name__", "run")
    return module_name.rsplit(".", 1)[-1] + (
        "" if function == "run" else "_" + function.removeprefix("run_"))


def build_summary(results: list[ExperimentResult], verdicts: list[Verdict], *,
                  seed: int, quick: bool) -> dict[str, Any]:
    """The ``summary.json`` object.

    Parameters
    ----------
    results : list of ExperimentResult
        Every experiment's result.
    verdicts : list of Verdict
        The conclusions.
    seed : int
        The seed of the run.
    quick : bool
        Whether it was a quick run.

    Returns
    -------
    dict
        Keys ``paper``, ``seed``, ``quick``, ``comparisons``, ``conclusions``, ``assumptions``,
        ``calibrations``, ``failed`` (experiments that raised, with the error), ``missing``
        (numbers an experiment could not compute), ``notes`` (events in the runs),
        ``figures``, ``timings_s`` (wall time per experiment).
    """
    comparisons: list[Comparison] = [c for r in results for c in r.comparisons]
    return {
        "paper": PAPER,
        "seed": seed,
        "quick": quick,
        "comparisons": [c.as_dict() for c in comparisons],
        "conclusions": [v.as_dict() for v in verdicts],
        "assumptions": [{"experiment": r.key, "parameter": a.parameter, "value": a.value,
                         "reasoning": a.reasoning} for r in results for a in r.assumptions],
        "calibrations": [{"experiment": r.key, **c.as_dict()}
                         for r in results for c in r.calibrations],
        "failed": [r.failed for r in results if r.failed],
        "missing": [m for r in results for m in r.missing],
        "notes": [n for r in results for n in r.notes],
        "figures": [f.name for r in results for f in r.figures],
        "timings_s": {r.key: round(r.elapsed_s, 2) for r in results},
    }


def comparison_frame(summary: dict[str, Any]) -> pd.DataFrame:
    """The summary table (every number the paper reports beside the simulated one).

    Parameters
    ----------
    summary : dict
        A ``summary.json`` object.

    Returns
    -------
    pandas.DataFrame
        Columns experiment, quantity, paper, simulated, unit, agrees, model.
    """
    rows = [{k: c[k] for k in ("experiment", "quantity", "paper", "simulated", "unit",
                               "agrees", "model")} for c in summary["comparisons"]]
    return pd.DataFrame(rows, columns=["experiment", "quantity", "paper", "simulated", "unit",
                                       "agrees", "model"])


def _page(summary: dict[str, Any], results: list[ExperimentResult],
          meta: dict[str, str]) -> ReportPage:
    intro = (f"A re-run, in simulation, of the comparative study of {PAPER}. Every number the "
             "paper reports stands beside the simulated one; each of the paper's conclusions is "
             "decided from the simulated numbers. Parameters the paper does not give are "
             "assumptions, listed with their reasoning; parameters fitted to one of the paper's "
             "numbers are labelled calibrated, with their target. A mismatch is reported as a "
             "mismatch.")
    warnings = ([f"FAILED: {m}" for m in summary["failed"]]
                + [f"Missing: {m}" for m in summary["missing"]]
                + [f"Note: {n}" for n in summary["notes"]])
    comparisons = pd.DataFrame(summary["comparisons"])
    if comparisons.empty:
        comparisons = pd.DataFrame(columns=["experiment", "quantity", "paper", "simulated",
                                            "unit", "agrees"])
    tables = [
        Table("Summary: the paper's numbers beside the simulated ones",
              comparisons[[c for c in comparisons.columns if c != "source"]],
              flag_column="agrees",
              caption="'agrees' applies the criterion in its column; '—' means nothing to "
                      "compare (not simulated, or the paper gives no legible number)."),
        _conclusions_table(summary),
    ]
    if summary["calibrations"]:
        tables.append(Table("Calibrated parameters (fitted to one of the paper's numbers)",
                            pd.DataFrame(summary["calibrations"]), caption=(
                                "Each row is fitted to exactly one number of the paper; every "
                                "other comparison is a prediction.")))
    if summary["assumptions"]:
        tables.append(Table("Assumptions of the experiments (not given in the paper)",
                            pd.DataFrame(summary["assumptions"])))
    sections = [_lines_section()]
    for result in results:
        sec_tables = [Table(name, frame) if len(frame) <= LONG_TABLE_ROWS else Table(
            name, pd.DataFrame([{"file": f"{_slug(name)}.csv", "rows": len(frame),
                                 "columns": ", ".join(map(str, frame.columns))}]),
            caption="A long table: its data are in the CSV file named here.")
            for name, frame in result.tables.items()]
        if result.assumptions:
            sec_tables.append(Table("Assumptions (not given in the paper)", pd.DataFrame(
                [(a.parameter, a.value, a.reasoning) for a in result.assumptions],
                columns=["parameter", "value", "reasoning"])))
        if result.calibrations:
            sec_tables.append(Table("Calibrated parameters", pd.DataFrame(
                [(c.parameter, f"{c.value:.6g} {c.unit}", f"{c.target:g} {c.target_unit}",
                  f"{c.achieved:.4g} {c.target_unit}", c.reached, c.fitted_to, c.method)
                 for c in result.calibrations],
                columns=["parameter", "value", "target (paper)", "achieved", "reached",
                         "fitted to", "method"]), flag_column="reached"))
        figures = [Figure(f.title, f.caption, f.png, [f"{f.name}.png", f"{f.name}.csv"])
                   for f in result.figures]
        sections.append(Section(result.title, result.description,
                                ([f"FAILED: {result.failed}"] if result.failed else [])
                                + [f"Missing: {m}" for m in result.missing]
                                + [f"Note: {n}" for n in result.notes], sec_tables, figures))
    return ReportPage(title="webtension reproduce: Dwivedula, Zhu & Pagilla (2006)", intro=intro,
                      meta=meta, warnings=warnings, tables=tables, sections=sections)


def _conclusions_table(summary: dict[str, Any]) -> Table:
    """The conclusions: the ensemble's verdict first, the single-line test beside it."""
    rows = []
    for c in summary["conclusions"]:
        interval = c.get("interval") or [None, None]
        rows.append({
            "conclusion": c["conclusion"], "verdict": c.get("verdict", "—"),
            "probability": c.get("probability"),
            "90 % interval": (f"[{interval[0]}, {interval[1]}]"
                              if interval[0] is not None else "—"),
            "deciding": ", ".join(c.get("deciding_assumptions", [])),
            "evidence (ensemble)": c.get("ensemble_evidence", "not run"),
            "single line (one assumed parameter set)": (
                f"{'holds' if c['holds'] else 'does not hold'}: {c['evidence']}"),
            "holds": c.get("verdict") == "holds" if "verdict" in c else c["holds"]})
    return Table("The paper's conclusions", pd.DataFrame(rows), flag_column="holds", caption=(
        "verdict: the study engine's, across the priors of docs/reproduction.md (holds if the "
        "90 % interval's low end ≥ 0.8, does not hold if its high end ≤ 0.2, otherwise depends "
        "on unknowns). The last column is the single-line test on the built-in lines' assumed "
        "parameters, kept for comparison: it is one sample, not evidence."))


def _lines_section() -> Section:
    """The built-in lines' own statement of what the paper gives and what is assumed."""
    blocks = []
    try:
        from webtension.sim import load_line

        for name in ("osu", "fife"):
            source = load_line(name).source
            header = [line for line in source.splitlines() if line.startswith("#")]
            cut = next((i for i, line in enumerate(source.splitlines())
                        if line.strip() and not line.startswith("#")), len(header))
            blocks.append("\n".join(source.splitlines()[:cut]) or "\n".join(header))
    except Exception as exc:  # noqa: BLE001 - the simulator may be missing in this checkout
        return Section("The built-in lines and their assumptions",
                       warnings=[f"Missing: the simulator's built-in lines ({exc})"])
    return Section(
        "The built-in lines and their assumptions",
        "Every simulated experiment runs on a built-in line of the simulator "
        "(webtension lines show osu / fife prints the full files). What the paper gives and "
        "every assumption, as the line files state them:", preformatted=blocks)


def reproduce(out_dir: str | Path = "webtension-report", *, seed: int = 0, quick: bool = False,
              progress: Callable[[str], None] | None = None,
              parallel: bool = True, ensemble: EnsembleSettings | None | bool = True,
              sample_progress: Callable[[str, int, int], None] | None = None
              ) -> ReproduceOutcome:
    """Run the whole reproduction and write the report directory.

    Parameters
    ----------
    out_dir : path-like
        Output directory (created when missing; files of the same names are replaced).
    seed : int
        Master seed (same seed, same CSV data).
    quick : bool
        Shorter runs and coarser grids, for tests.
    progress : callable, optional
        ``progress(message)`` for a progress display.
    parallel : bool
        Run the Fife-line experiments in a second process (:data:`SECOND_PROCESS`); the
        results are the same as a serial run's.
    ensemble : EnsembleSettings or bool
        Decide the conclusions across the priors (:mod:`webtension.experiments.ensemble`):
        True for the default settings (2 workers, 1 with ``parallel=False``), False to skip
        (the single-line verdicts only; no ``verdict`` keys).
    sample_progress : callable, optional
        ``sample_progress(study, done, total)`` as the ensemble's samples finish.

    Returns
    -------
    ReproduceOutcome
    """
    start = time.perf_counter()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    ctx = RunContext(seed=seed, quick=quick, progress=progress)
    results = _run_parallel(ctx) if parallel else run_experiments(ctx)
    verdicts = evaluate_conclusions(results)
    settings = (EnsembleSettings(quick=quick, workers=2 if parallel else 1)
                if ensemble is True else ensemble or None)
    if settings is not None:
        ctx.say(ENSEMBLE_TITLE)
        t0 = time.perf_counter()
        try:
            ens = run_ensemble(settings, seed=seed, progress=sample_progress)
        except Exception as exc:  # noqa: BLE001 - loud: summary["failed"], exit code 1
            results.append(ExperimentResult(
                key="ensemble", title=ENSEMBLE_TITLE,
                failed=f"{ENSEMBLE_TITLE}: failed with {type(exc).__name__}: {exc}; the "
                       "conclusions have no ensemble verdict in this report"))
        else:
            section = ensemble_result(ens)
            section.elapsed_s = time.perf_counter() - t0
            results.append(section)
            fields = conclusion_fields(ens)
            verdicts = [replace(v, ensemble=fields.get(v.key, {})) for v in verdicts]
    ctx.say("Conclusions")
    summary = build_summary(results, verdicts, seed=seed, quick=quick)
    files: list[Path] = []
    for result in results:
        for figure in result.figures:
            files.append(write_csv(out / f"{figure.name}.csv", figure.data))
            files.append(atomic_write_bytes(out / f"{figure.name}.png", figure.png))
        for name, frame in result.tables.items():
            files.append(write_csv(out / f"{_slug(name)}.csv", frame))
    files.append(write_csv(out / "summary_table.csv", comparison_frame(summary)))
    elapsed = time.perf_counter() - start
    meta = {"seed": str(seed), "run": "quick (--quick)" if quick else "full",
            "webtension": webtension.__version__, "python": platform.python_version(),
            "run time": f"{elapsed:.1f} s (before writing the report)"}
    files.append(write_json(out / "summary.json", summary))
    files.append(atomic_write_text(out / "report.html", build_html(_page(summary, results, meta))))
    return ReproduceOutcome(summary, results, verdicts, files, time.perf_counter() - start)


def _slug(name: str) -> str:
    return "".join(ch if ch.isalnum() or ch in "-_" else "_" for ch in name).strip("_").lower()

"""``webtension reproduce``: re-run the paper's experiments and write the report.

Writes ``report.html`` (self-contained), the figures' PNGs and CSV data and ``summary.json``
into ``--out`` (default ``./webtension-report``), shows progress on stderr and prints the
summary table. With ``--json`` the summary is printed on stdout as one JSON object (the table
then goes to stderr, so stdout stays valid JSON).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

import typer
from rich.console import Console
from rich.table import Table

from webtension.errors import ParameterError

__all__ = ["VERDICT_STYLE", "parse_priors", "register", "reproduce_command", "summary_table"]


def _fmt(value: Any) -> str:
    if value is None:
        return "—"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return f"{value:.3g}"
    return str(value)


def summary_table(summary: dict[str, Any]) -> list[Table]:
    """The rich tables printed at the end: comparisons, then conclusions.

    Parameters
    ----------
    summary : dict
        A ``summary.json`` object.

    Returns
    -------
    list of rich.table.Table
    """
    table = Table(title="The paper's numbers beside the simulated ones", show_lines=False)
    for column in ("experiment", "quantity", "paper", "simulated", "unit", "agrees", "model"):
        table.add_column(column, overflow="fold")
    for row in summary["comparisons"]:
        if row["paper"] is None:
            continue  # Fig. 15 bars: not legible in the paper; in summary.json and the report
        style = {True: "green", False: "red"}.get(row["agrees"], "")
        cells = [_fmt(row[k]) for k in ("experiment", "quantity", "paper", "simulated", "unit",
                                        "agrees", "model")]
        role = row.get("role", "prediction")
        if role == "calibrated":  # agreement by construction, if the fit reached its target
            cells[5] = "fitted (reached)" if row["agrees"] else "fitted (not reached)"
            style = "" if row["agrees"] else "red"
        elif role == "input":
            cells[5], style = "input", ""  # follows from the inputs: not evidence
        table.add_row(*cells, style=style)
    table.caption = ("'fitted (reached)': the number a parameter was calibrated to, and the fit "
                     "reached it (agreement by construction); 'input': follows from the inputs "
                     "by construction (not evidence); every other row is a prediction.")
    fits = Table(title="Calibrations (each fitted to one number of the paper)")
    for column in ("parameter", "value", "target", "achieved", "reached"):
        fits.add_column(column, overflow="fold")
    for row in summary.get("calibrations", []):
        unit = row.get("target_unit", "")
        fits.add_row(row["parameter"], f"{row['value']:.4g} {row['unit']}",
                     f"{row['target']:g} {unit}", _fmt(row["achieved"]) + f" {unit}",
                     "fitted (reached)" if row["reached"] else "not reached",
                     style="" if row["reached"] else "red")
    verdicts = Table(title="The paper's conclusions", show_lines=True)
    verdicts.add_column("conclusion", overflow="fold", ratio=2)
    verdicts.add_column("verdict", overflow="fold")
    verdicts.add_column("P [90 % interval]", overflow="fold")
    verdicts.add_column("evidence", overflow="fold", ratio=3)
    for row in summary["conclusions"]:
        verdict = row.get("verdict")
        if verdict is None:  # the ensemble was not run: the single-line test
            verdicts.add_row(row["conclusion"], "single line: " + _fmt(row["holds"]), "—",
                             row["evidence"], style="green" if row["holds"] else "red")
            continue
        low, high = row.get("interval") or [None, None]
        verdicts.add_row(row["conclusion"], verdict,
                         f"{_fmt(row.get('probability'))} [{_fmt(low)}, {_fmt(high)}]",
                         row.get("ensemble_evidence", ""),
                         style=VERDICT_STYLE.get(verdict, ""))
    return [table, fits, verdicts]


#: How each verdict is shown.
VERDICT_STYLE = {"holds": "green", "does not hold": "red", "untestable": "yellow"}


def parse_priors(texts: list[str]) -> dict[str, Any]:
    """``--prior NAME=DIST`` options, parsed against the reproduction's priors.

    Parameters
    ----------
    texts : list of str
        The options' values.

    Returns
    -------
    dict
        Name -> Prior.
    """
    from webtension.design.study import parse_prior
    from webtension.experiments.ensemble import ALL_PRIORS

    out = {}
    for text in texts:
        prior = parse_prior(text, ALL_PRIORS)
        out[prior.name] = prior
    return out


def reproduce_command(
    out: Path = typer.Option(Path("webtension-report"), "--out",
                             help="Output directory (report.html, PNGs, CSVs, summary.json)."),
    as_json: bool = typer.Option(False, "--json", help="Also print summary.json on stdout."),
    seed: int = typer.Option(0, "--seed", help="Master random seed (same seed, same data)."),
    quick: bool = typer.Option(False, "--quick",
                               help="Short runs, coarse grids, few samples: every verdict "
                                    "'indicative'."),
    samples: int | None = typer.Option(None, "--samples",
                                       help="Kept samples of the OSU study (default 128; "
                                            "16 with --quick)."),
    prior: list[str] = typer.Option([], "--prior",
                                    help="NAME=DIST replacing a pre-registered prior: "
                                         "uniform(a,b), loguniform(a,b), normal(mu,sigma); "
                                         "values may carry units."),
    scheduler: str | None = typer.Option(None, "--scheduler",
                                         help="Run the samples on this Dask scheduler "
                                              "(tcp://HOST:PORT)."),
) -> None:
    """Re-run the paper's experiments and decide its conclusions across what is not known."""
    from rich.progress import (
        BarColumn,
        Progress,
        SpinnerColumn,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    from webtension.core.scheduler import check_scheduler_reachable
    from webtension.io.atomic import check_output_directory

    # The options a user may get wrong are checked before the experiments are imported (a
    # second of CPU) and long before any run: a typo costs no reproduction.
    if not 0 <= seed < 2**63:
        raise ParameterError("--seed", seed, "an integer in [0, 2**63)")
    if samples is not None and samples < 1:
        raise ParameterError("--samples", samples, "an integer >= 1")
    if scheduler is not None:  # else found unreachable only after every experiment had run
        check_scheduler_reachable(scheduler, require_tcp=True)
    check_output_directory(out)  # an existing file, or a folder that cannot be written

    from webtension.experiments.ensemble import EnsembleSettings
    from webtension.experiments.reproduce import ENSEMBLE_TITLE, EXPERIMENTS, reproduce
    from webtension.io.atomic import atomic_directory

    settings = EnsembleSettings(n_osu=samples, quick=quick, priors=parse_priors(prior),
                                scheduler=scheduler)
    err = Console(stderr=True)
    with Progress(SpinnerColumn(), TextColumn("{task.description}"), BarColumn(),
                  TextColumn("{task.completed}/{task.total}"), TimeElapsedColumn(),
                  TextColumn("left"), TimeRemainingColumn(),
                  console=err, transient=False) as bar:
        task = bar.add_task("reproduce", total=len(EXPERIMENTS) + 2)
        stages = [title for _, title in EXPERIMENTS] + [ENSEMBLE_TITLE, "Conclusions"]
        seen: list[str] = []
        sample_tasks: dict[str, Any] = {}

        def progress(message: str) -> None:
            if message in stages:
                if message not in seen:
                    seen.append(message)
                bar.update(task, completed=len(seen) - 1, description=message)
            else:
                current = seen[-1] if seen else "reproduce"
                bar.update(task, description=f"{current} · {message}")

        def sample_progress(study: str, done: int, total: int) -> None:
            if study not in sample_tasks:
                sample_tasks[study] = bar.add_task(f"samples: {study}", total=total)
            bar.update(sample_tasks[study], completed=done, total=total)

        with atomic_directory(out) as staging:  # an interrupt leaves the old report whole
            outcome = reproduce(staging, seed=seed, quick=quick, progress=progress,
                                ensemble=settings, sample_progress=sample_progress)
        bar.update(task, completed=len(EXPERIMENTS) + 2, description="done")
    console = err if as_json else Console()
    if not console.is_terminal:
        console.width = max(console.width, 120)
    for table in summary_table(outcome.summary):
        console.print(table)
    for item in outcome.summary["missing"]:
        console.print(f"[yellow]missing:[/yellow] {item}")
    for item in outcome.summary["notes"]:
        console.print(f"note: {item}")
    console.print(f"report: {out / 'report.html'}  ({len(outcome.files)} files, "
                  f"{outcome.elapsed_s:.1f} s)")
    if as_json:
        sys.stdout.write(json.dumps(outcome.summary, indent=2, allow_nan=False) + "\n")
    if outcome.summary["failed"]:
        for item in outcome.summary["failed"]:
            err.print(f"[red]failed:[/red] {item}")
        raise typer.Exit(1)


def register(app: typer.Typer) -> None:
    """Add ``reproduce`` to the ``webtension`` command.

    Parameters
    ----------
    app : typer.Typer
        The main application.
    """
    app.command("reproduce")(reproduce_command)

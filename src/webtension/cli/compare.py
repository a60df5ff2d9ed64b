"""``webtension compare LINE``: passive or active dancer, and which controller, on your line.

Runs the study engine (``webtension.design.study``) on LINE across what a line file cannot
know exactly, and writes into ``--out`` ``report.html``, ``samples.csv`` and ``summary.json``
(the form of ``webtension reproduce``'s, with a ``recommendation``); the one-paragraph
recommendation is printed.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import typer

from webtension.errors import ParameterError

__all__ = ["compare_command", "log_fundamental", "register"]

_TIME = re.compile(r"^\s*(time|t)(\s*[\[(]?\s*s\s*[\])]?|_s)?\s*$", re.IGNORECASE)


def log_fundamental(path: Path, column: str) -> float:
    """The fundamental of ``column`` in a measured log, Hz (the project's FFT).

    The log needs a time column (``time``, ``t``, ``time_s``, ``time [s]``).

    Parameters
    ----------
    path : pathlib.Path
        The log.
    column : str
        The tension column.

    Returns
    -------
    float
    """
    from webtension.analysis.spectrum import analyze
    from webtension.io.logs import read_log, uniform_signal

    log = read_log(path)
    if column not in log.names:
        raise ParameterError("--column", column, "a column of the log: " + ", ".join(
            n for n in log.names), str(path))
    time = next((n for n in log.names if _TIME.match(n)), None)
    if time is None:
        raise ParameterError("--log", str(path), "a log with a time column named 'time' or "
                             "'t' (s)")
    signal = uniform_signal(log, column, time_column=time)
    values = signal.values - signal.values.mean()
    return float(analyze(values, signal.fs, n_harmonics=1, fmin=0.2).fundamental_hz)


def _page(line_name: str, comparison: Any, meta: dict[str, str]) -> str:
    import pandas as pd

    from webtension.report.html import ReportPage, Section, Table, build_html

    s = comparison.study.tests["active-beats-passive"]
    rec = comparison.recommendation
    table = pd.DataFrame([{"controller": c, "median %": comparison.study.metric(
        f"line_{c}_percent")[0], "5th %": comparison.study.metric(f"line_{c}_percent")[1],
        "95th %": comparison.study.metric(f"line_{c}_percent")[2]}
        for c in ("passive", "pi", "imc", "stc")])
    sens = pd.DataFrame(s.sensitivity)
    return build_html(ReportPage(
        title=f"webtension compare {line_name}", intro=rec["text"], meta=meta, warnings=[],
        tables=[Table("Reduction at the disturbance over the samples", table,
                      caption="Failed loops count 0 %; every controller designed once per "
                              "sample to Ms ≤ 1.6."),
                Table("What decides it (|rank correlation| and KS against a dummy input)",
                      sens)],
        sections=[Section("Samples", f"{comparison.study.n_kept} samples; every sample's "
                          "unknowns and results are in samples.csv.")]))


def compare_command(
    line: str = typer.Argument(..., help="A built-in line (osu, fife) or a line .toml file."),
    samples: int | None = typer.Option(None, "--samples", help="Samples (default 32; 4 with "
                                                                "--quick)."),
    seed: int = typer.Option(0, "--seed", help="Master random seed."),
    log: Path | None = typer.Option(None, "--log", help="A measured tension log: the "
                                                        "disturbance is its fundamental."),
    column: str | None = typer.Option(None, "--column", help="The log's tension column."),
    prior: list[str] = typer.Option([], "--prior", help="NAME=DIST replacing a prior: "
                                    "uniform(a,b), loguniform(a,b), normal(mu,sigma)."),
    scheduler: str | None = typer.Option(None, "--scheduler",
                                         help="Run the samples on this Dask scheduler."),
    out: Path = typer.Option(Path("webtension-compare"), "--out",
                             help="Output directory (report.html, samples.csv, summary.json)."),
    quick: bool = typer.Option(False, "--quick", help="Few samples, short runs: indicative."),
) -> None:
    """Passive or active dancer, and which controller, across what is not known of LINE."""
    import platform

    from rich.console import Console
    from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

    import webtension
    from webtension.design.study import parse_prior
    from webtension.experiments.compare_line import compare, line_priors
    from webtension.io.atomic import check_output_directory
    from webtension.report.files import atomic_write_text, write_csv, write_json
    from webtension.sim import load_line

    n = samples if samples is not None else (4 if quick else 32)
    if n < 1:
        raise ParameterError("--samples", n, "an integer >= 1")
    if seed < 0:
        raise ParameterError("--seed", seed, "an integer >= 0")
    if (log is None) != (column is None):
        raise ParameterError("--log/--column", str(log or column), "both --log FILE and "
                             "--column NAME, or neither")
    the_line = load_line(line)
    priors = {p.name: p for p in line_priors(the_line)}
    overrides = {}
    for text in prior:
        parsed = parse_prior(text, priors)
        overrides[parsed.name] = parsed
    fundamental = log_fundamental(log, column) if log is not None and column else None
    check_output_directory(out)
    err = Console(stderr=True)
    with Progress(TextColumn("samples"), BarColumn(), TextColumn("{task.completed}/"
                                                                 "{task.total}"),
                  TextColumn("left"), TimeRemainingColumn(), console=err) as bar:
        task = bar.add_task("samples", total=n)
        result = compare(the_line, n=n, seed=seed, quick=quick, priors=overrides,
                         fundamental_hz=fundamental, scheduler=scheduler,
                         progress=lambda d, t: bar.update(task, completed=d, total=t))
    out.mkdir(parents=True, exist_ok=True)
    test = result.study.tests["active-beats-passive"]
    summary = {
        "line": the_line.settings.name, "seed": seed, "quick": quick,
        "disturbance_hz": round(result.disturbance_hz, 4),
        "disturbance_source": f"{log} column {column}" if log is not None else
                              "the line's out-of-round roller",
        "recommendation": result.recommendation,
        "conclusions": [{"conclusion": "The best active controller beats a passive dancer in "
                         "its place by at least 10 points", "key": "active-beats-passive",
                         "holds": test.verdict == "holds", "evidence": result.recommendation[
                             "text"], **test.as_dict()}],
        "priors": [{"name": p.name, "distribution": p.describe(), "source": p.source}
                   for p in result.study.priors],
        "n_drawn": result.study.n_drawn, "n_kept": result.study.n_kept,
    }
    write_csv(out / "samples.csv", result.study.samples)
    write_json(out / "summary.json", summary)
    meta = {"seed": str(seed), "webtension": webtension.__version__,
            "python": platform.python_version()}
    atomic_write_text(out / "report.html", _page(the_line.settings.name, result, meta))
    Console().print(result.recommendation["text"])
    err.print(f"report: {out / 'report.html'}")


def register(app: typer.Typer) -> None:
    """Add ``compare`` to the ``webtension`` command.

    Parameters
    ----------
    app : typer.Typer
        The main application.
    """
    app.command("compare")(compare_command)


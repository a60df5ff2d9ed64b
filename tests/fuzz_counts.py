"""The fuzz counts table (issue 21 item 7): every fuzz case noted, then counted per area.

Kept apart from tests/fuzzing.py so that tests/conftest.py can print the table at the end of a
pytest run without importing the command line.
"""

from __future__ import annotations

import json
from collections import Counter
from pathlib import Path

__all__ = ["AREAS", "COUNTS_ENV", "case_key", "read_counts", "record", "table"]

#: Environment variable naming the folder where the fuzz tests leave their counts (set by
#: tests/conftest.py for a pytest run, by ``python tests/fuzzing.py`` for its own).
COUNTS_ENV = "WEBTENSION_FUZZ_COUNTS"

#: The areas of the table, in order (issue 21 item 7).
AREAS = ("CLI", "line files", "logs", "sweep specs", "HTTP bodies", "environment", "interrupts")

#: Columns of the table after executed and distinct: category -> heading.
COLUMNS = {"traceback": "tracebacks", "hang": "hangs", "kill": "kills",
           "wrong": "wrong successes", "other": "other failures"}

#: Judge categories and how they are counted in the table.
_COLUMN_OF = {"ok": None, "error": None, "refused": None, "diverged": None,
              "traceback": "traceback", "internal": "traceback", "hang": "hang", "kill": "kill",
              "non-finite": "wrong", "wrong": "wrong", "bad-error": "other", "bad-exit": "other"}


def case_key(*parts: object) -> str:
    """A short stable key of one case (distinct cases have distinct keys).

    Parameters
    ----------
    *parts : object
        What makes the case (argument list, file text, request body); JSON-serialisable or
        bytes.

    Returns
    -------
    str
    """
    import hashlib

    digest = hashlib.sha1()
    for part in parts:
        digest.update(part if isinstance(part, bytes) else
                      json.dumps(part, sort_keys=True, default=repr).encode())
        digest.update(b"\0")
    return digest.hexdigest()[:16]


def record(area: str, key: str, category: str, via: str = "") -> None:
    """Note one executed case for the counts table (nothing outside a counted run).

    Parameters
    ----------
    area : str
        One of :data:`AREAS`.
    key : str
        :func:`case_key` of the case.
    category : str
        Its judged category (``ok``, ``traceback``, ``hang``, ``kill``, ``non-finite``, ...).
    via : str
        How it ran (``console script``, ``batch``, ``library``).
    """
    import os

    folder = os.environ.get(COUNTS_ENV)
    if not folder or area not in AREAS:
        return
    line = json.dumps({"area": area, "key": key, "category": category, "via": via})
    with open(Path(folder) / f"counts-{os.getpid()}.jsonl", "a", encoding="utf-8") as f:
        f.write(line + "\n")


def read_counts(folder: Path) -> list[dict[str, str]]:
    """Every case :func:`record` noted below ``folder``.

    Parameters
    ----------
    folder : Path
        The counts folder.

    Returns
    -------
    list of dict
    """
    rows = []
    for path in sorted(folder.glob("counts-*.jsonl")):
        rows += [json.loads(line) for line in path.read_text(encoding="utf-8").splitlines()
                 if line.strip()]
    return rows


def table(rows: list[dict[str, str]]) -> str:
    """The counts per area: executed, distinct, and each kind of failure.

    Parameters
    ----------
    rows : list of dict
        :func:`read_counts`' rows.

    Returns
    -------
    str
        A plain-text table, one line per area, then how the CLI cases ran.
    """
    head = ["area", "executed", "distinct", *COLUMNS.values()]
    lines = [head]
    for area in AREAS:
        mine = [r for r in rows if r["area"] == area]
        counts = Counter(_COLUMN_OF.get(r["category"], "other") for r in mine)
        lines.append([area, str(len(mine)), str(len({r["key"] for r in mine})),
                      *(str(counts.get(c, 0)) for c in COLUMNS)])
    widths = [max(len(line[k]) for line in lines) for k in range(len(head))]
    text = ["  ".join(cell.rjust(w) if k else cell.ljust(w)
                      for k, (cell, w) in enumerate(zip(line, widths, strict=True)))
            for line in lines]
    for area in AREAS:
        vias = Counter(r["via"] for r in rows if r["area"] == area and r["via"])
        if vias:
            text.append(f"{area}: " + ", ".join(f"{n} {via}" for via, n in sorted(vias.items())))
    return "\n".join(text)

"""One self-contained HTML file: inline CSS, figures as base64 PNG, no network, no scripts.

The builder knows nothing about web tension: it lays out a title, key/value run information,
warnings, tables (pandas DataFrames) and sections of figures and tables. Everything is
escaped; the output opens offline in any browser.

Examples
--------
>>> import pandas as pd
>>> page = build_html(ReportPage(title="Demo", intro="Hello <world>",
...                              tables=[Table("Numbers", pd.DataFrame({"a": [1.5]}))]))
>>> "Hello &lt;world&gt;" in page, ">1.5</td>" in page, "http" in page.split("<body>")[1]
(True, True, False)
"""

from __future__ import annotations

import base64
import html
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd

__all__ = ["Figure", "ReportPage", "Section", "Table", "build_html"]

_CSS = """
body { font-family: -apple-system, 'Segoe UI', Helvetica, Arial, sans-serif; margin: 2em auto;
       max-width: 1100px; padding: 0 1em; color: #1a1a1a; line-height: 1.45; }
h1 { font-size: 1.7em; border-bottom: 2px solid #345; padding-bottom: .2em; }
h2 { font-size: 1.35em; margin-top: 2em; border-bottom: 1px solid #bbb; }
h3 { font-size: 1.1em; margin-top: 1.4em; }
table { border-collapse: collapse; margin: .6em 0 1.2em; font-size: .88em; }
th, td { border: 1px solid #ccc; padding: .25em .55em; text-align: left; vertical-align: top; }
th { background: #eef1f5; }
td.num { text-align: right; font-variant-numeric: tabular-nums; }
tr.yes td.flag { background: #e3f4e3; } tr.no td.flag { background: #fbe3e3; }
tr.na td.flag { background: #f3f3f3; }
figure { margin: 1em 0 1.6em; } figure img { max-width: 100%; border: 1px solid #ddd; }
figcaption { font-size: .9em; color: #333; margin-top: .3em; }
.warn { background: #fff4d6; border-left: 4px solid #e0a800; padding: .5em .8em; margin: .6em 0; }
.meta td:first-child { font-weight: 600; }
code { background: #f4f4f4; padding: 0 .2em; }
pre { background: #f6f6f6; padding: .6em; font-size: .8em; overflow-x: auto; }
.scroll { overflow-x: auto; max-width: 100%; }
@media (max-width: 700px) { body { margin: .5em auto; padding: 0 .5em; }
  table { font-size: .75em; } h1 { font-size: 1.3em; } }
"""


@dataclass
class Figure:
    """A figure in the report.

    Parameters
    ----------
    title : str
        Heading above the figure.
    caption : str
        Text below it.
    png : bytes
        PNG content (embedded as base64).
    files : list of str
        Names of the files holding its image and data (shown in the caption).
    """

    title: str
    caption: str
    png: bytes
    files: list[str] = field(default_factory=list)


@dataclass
class Table:
    """A table in the report.

    Parameters
    ----------
    title : str
        Heading above the table.
    frame : pandas.DataFrame
        Content (the index is not shown).
    flag_column : str, optional
        A column of True/False/None: rows are coloured green/red/grey by it.
    caption : str
        Text below the table.
    """

    title: str
    frame: pd.DataFrame
    flag_column: str | None = None
    caption: str = ""


@dataclass
class Section:
    """A section: heading, text, warnings, tables, figures.

    Parameters
    ----------
    title : str
        Heading.
    text : str
        Paragraphs (blank-line separated).
    warnings : list of str
        Shown highlighted (missing pieces, mismatches).
    tables : list of Table
        Tables, before the figures.
    figures : list of Figure
        Figures.
    preformatted : list of str
        Blocks shown verbatim (file excerpts), after the text.
    """

    title: str
    text: str = ""
    warnings: list[str] = field(default_factory=list)
    tables: list[Table] = field(default_factory=list)
    figures: list[Figure] = field(default_factory=list)
    preformatted: list[str] = field(default_factory=list)


@dataclass
class ReportPage:
    """The whole page.

    Parameters
    ----------
    title : str
        Page title.
    intro : str
        Paragraphs under the title.
    meta : dict
        Key/value run information (seed, duration, versions).
    warnings : list of str
        Highlighted notes at the top.
    tables : list of Table
        Tables at the top (the summary).
    sections : list of Section
        The body.
    """

    title: str
    intro: str = ""
    meta: dict[str, str] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)
    tables: list[Table] = field(default_factory=list)
    sections: list[Section] = field(default_factory=list)


def _e(text: Any) -> str:
    return html.escape(str(text), quote=True)


def _paragraphs(text: str) -> str:
    blocks = [b.strip() for b in text.split("\n\n") if b.strip()]
    return "".join(f"<p>{_e(b)}</p>\n" for b in blocks)


def _cell(value: Any) -> tuple[str, bool]:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "—", False
    if isinstance(value, bool):
        return ("yes" if value else "no"), False
    if isinstance(value, float):
        return f"{value:.4g}", True
    if isinstance(value, int | np.integer):
        return str(value), True
    return str(value), False


def _table(table: Table) -> str:
    frame = table.frame
    out = [f"<h3>{_e(table.title)}</h3>\n"] if table.title else []
    out.append("<div class='scroll'><table>\n<tr>"
               + "".join(f"<th>{_e(c)}</th>" for c in frame.columns) + "</tr>\n")
    for row in frame.itertuples(index=False):
        values = list(row)
        css = ""
        if table.flag_column is not None:
            flag = values[list(frame.columns).index(table.flag_column)]
            css = " class='na'" if flag is None or flag != flag else (
                " class='yes'" if bool(flag) else " class='no'")
        cells = []
        for column, value in zip(frame.columns, values, strict=True):
            text, numeric = _cell(value)
            classes = []
            if numeric:
                classes.append("num")
            if column == table.flag_column:
                classes.append("flag")
            attr = f" class='{' '.join(classes)}'" if classes else ""
            cells.append(f"<td{attr}>{_e(text)}</td>")
        out.append(f"<tr{css}>" + "".join(cells) + "</tr>\n")
    out.append("</table></div>\n")
    if table.caption:
        out.append(_paragraphs(table.caption))
    return "".join(out)


def _figure(figure: Figure) -> str:
    data = base64.b64encode(figure.png).decode("ascii")
    files = f" Files: {', '.join(figure.files)}." if figure.files else ""
    return (f"<figure><h3>{_e(figure.title)}</h3>\n"
            f"<img alt='{_e(figure.title)}' src='data:image/png;base64,{data}'/>\n"
            f"<figcaption>{_e(figure.caption + files)}</figcaption></figure>\n")


def _warnings(items: list[str]) -> str:
    return "".join(f"<div class='warn'>{_e(w)}</div>\n" for w in items)


def build_html(page: ReportPage) -> str:
    """Render a :class:`ReportPage` to one self-contained HTML document.

    Parameters
    ----------
    page : ReportPage
        The content.

    Returns
    -------
    str
        The HTML text (UTF-8, no external resources).
    """
    out = ["<!DOCTYPE html>\n<html lang='en'>\n<head>\n<meta charset='utf-8'/>\n"
           "<meta name='viewport' content='width=device-width, initial-scale=1'/>\n",
           f"<title>{_e(page.title)}</title>\n<style>{_CSS}</style>\n</head>\n<body>\n",
           f"<h1>{_e(page.title)}</h1>\n", _paragraphs(page.intro)]
    if page.meta:
        out.append("<table class='meta'>\n")
        out.extend(f"<tr><td>{_e(k)}</td><td>{_e(v)}</td></tr>\n" for k, v in page.meta.items())
        out.append("</table>\n")
    out.append(_warnings(page.warnings))
    out.extend(_table(t) for t in page.tables)
    if page.sections:
        out.append("<h2>Contents</h2>\n<ol>\n")
        out.extend(f"<li><a href='#s{i}'>{_e(s.title)}</a></li>\n"
                   for i, s in enumerate(page.sections))
        out.append("</ol>\n")
    for i, section in enumerate(page.sections):
        out.append(f"<h2 id='s{i}'>{_e(section.title)}</h2>\n")
        out.append(_paragraphs(section.text))
        out.extend(f"<pre>{_e(block)}</pre>\n" for block in section.preformatted)
        out.append(_warnings(section.warnings))
        out.extend(_table(t) for t in section.tables)
        out.extend(_figure(f) for f in section.figures)
    out.append("</body>\n</html>\n")
    return "".join(out)

"""The HTML report builder and the report's file output."""

from __future__ import annotations

import base64
import os
import re
from pathlib import Path

import pandas as pd
import pytest

from webtension.report import atomic_write_text, figure_png, new_figure, write_csv, write_json
from webtension.report.html import Figure, ReportPage, Section, Table, build_html


def _png() -> bytes:
    fig, ax = new_figure()
    ax.plot([0.0, 1.0, 2.0], [1.0, 0.0, 1.0])
    return figure_png(fig)


def test_html_is_self_contained_and_embeds_the_png() -> None:
    png = _png()
    page = ReportPage(title="T", intro="a < b", meta={"seed": "0"},
                      warnings=["missing: x"],
                      tables=[Table("S", pd.DataFrame({"q": ["r"], "ok": [True]}), flag_column="ok")],
                      sections=[Section("One", text="p1\n\np2", figures=[Figure("F", "cap", png)])])
    text = build_html(page)
    assert text.startswith("<!DOCTYPE html>")
    # No external resource of any kind: no src/href pointing outside the document.
    assert not re.search(r"(src|href)\s*=\s*['\"](?!data:|#)", text)
    assert "<script" not in text and "http://" not in text and "https://" not in text
    embedded = re.search(r"data:image/png;base64,([A-Za-z0-9+/=]+)", text)
    assert embedded is not None and base64.b64decode(embedded.group(1)) == png
    assert "a &lt; b" in text and "<p>p1</p>" in text and "<p>p2</p>" in text
    assert "class='yes'" in text and "missing: x" in text


def test_flag_column_colours_false_and_none_rows() -> None:
    frame = pd.DataFrame({"ok": [True, False, None]})
    text = build_html(ReportPage(title="T", tables=[Table("", frame, flag_column="ok")]))
    assert text.count("class='yes'") == 1 and text.count("class='no'") == 1
    assert text.count("class='na'") == 1


def test_write_csv_is_deterministic_and_atomic(tmp_path: Path) -> None:
    frame = pd.DataFrame({"t_s": [0.1 * i for i in range(50)], "tension_N": [1 / 3] * 50})
    first = write_csv(tmp_path / "a.csv", frame).read_bytes()
    second = write_csv(tmp_path / "a.csv", frame).read_bytes()
    assert first == second and b"\r" not in first
    assert pd.read_csv(tmp_path / "a.csv")["tension_N"].iloc[0] == pytest.approx(1 / 3, rel=1e-11)
    assert sorted(os.listdir(tmp_path)) == ["a.csv"]  # no temporary file left behind


def test_atomic_write_leaves_old_file_when_writing_fails(tmp_path: Path) -> None:
    target = atomic_write_text(tmp_path / "s.json", "old")
    with pytest.raises(ValueError):
        write_json(target, {"x": float("nan")})  # NaN is refused before anything is replaced
    assert target.read_text() == "old"
    assert sorted(os.listdir(tmp_path)) == ["s.json"]


def test_written_files_get_the_usual_permissions(tmp_path: Path) -> None:
    umask = os.umask(0o022)
    os.umask(umask)
    path = atomic_write_text(tmp_path / "r.html", "x")
    assert path.stat().st_mode & 0o777 == 0o666 & ~umask

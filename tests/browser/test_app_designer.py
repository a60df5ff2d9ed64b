"""The designer an engineer keeps open (issue 22), in a real headless Chromium.

One browser for the module and few pages: the drawn line is the design (an edit of L2 reaches
the plots and the simulated ``design.toml``), honest states (an out-of-date or failed run is
greyed, the tuner relaxes and says so), the loop views (Bode with margins, pole–zero map, steps,
the speed sweep, A/B), designs that last (TOML save/load, the link, localStorage, the zoom kept),
every screen from 320 to 1920 px (no sideways scroll, no overlapping labels), and accessibility
(slider value texts, focus rings, tables and keyboard read-out, axe-core with no serious or
critical violation at 390 and 1280 px). Screenshots go to the test's tmp folder; with
``WEBTENSION_SCREENSHOT_DIR`` set they are also copied there (``docs/app-screenshot-*.png``).
"""

from __future__ import annotations

import os
import shutil
import tomllib
from pathlib import Path
from typing import Any

import pytest
from test_app_browser import (  # the shared fixtures: one server and one browser per module
    _LAYOUT,
    _open,
    _path,
    _renders,
    _wait_render,
    _warning_codes,
    browser,
    server,
)

from webtension.app.server import DesignerServer

__all__ = ["browser", "server"]
AXE = Path(__file__).parent / "vendor" / "axe-core" / "axe.min.js"
pytestmark = pytest.mark.browser

_LABEL_OVERLAPS = """() => {
  const texts = [...document.querySelectorAll('#line-drawing text')].map(t => t.getBBox());
  const glyphs = [...document.querySelectorAll('#line-drawing circle.glyph')].map(c => c.getBBox());
  const hit = (a, b) => a.x < b.x + b.width - 0.5 && b.x < a.x + a.width - 0.5 &&
                        a.y < b.y + b.height - 0.5 && b.y < a.y + a.height - 0.5;
  const out = [];
  texts.forEach((a, i) => texts.forEach((b, j) => { if (j > i && hit(a, b)) out.push([i, j]); }));
  texts.forEach((a, i) => glyphs.forEach((g, j) => { if (hit(a, g)) out.push([i, 'glyph', j]); }));
  const svg = document.querySelector('#line-drawing svg').getBoundingClientRect();
  return {overlaps: out, n: texts.length, right: svg.right, width: innerWidth,
          outside: texts.filter(t => t.x < 0 || t.x + t.width > svg.width + 0.5).length};
}"""

_MARKER_OVERLAPS = """() => {
  const out = [];
  for (const [name, c] of Object.entries(window.webtensionPlots.charts)) {
    const ls = c.labels || [];
    ls.forEach((a, i) => ls.forEach((b, j) => {
      if (j > i && a.x < b.x + b.w && b.x < a.x + a.w && a.y < b.y + b.h && b.y < a.y + a.h)
        out.push(name);
    }));
  }
  return out;
}"""


def _shot(page: Any, tmp_path: Path, name: str) -> Path:
    shot = tmp_path / name
    page.screenshot(path=str(shot), full_page=True)
    assert shot.stat().st_size > 10_000
    target = os.environ.get("WEBTENSION_SCREENSHOT_DIR")
    if target:
        shutil.copyfile(shot, Path(target) / name)
    return shot


def _wait_loop(page: Any, before: int) -> None:
    page.wait_for_function(f"window.webtensionApp.loop.views > {before} && "
                           "!window.webtensionApp.loop.inflight && !window.webtensionApp.busy",
                           timeout=60_000)


def _wait_sim(page: Any, before: int) -> dict[str, Any]:
    page.wait_for_function(f"window.webtensionApp.sim.done > {before}", timeout=240_000)
    return dict(page.evaluate("window.webtensionApp.sim.last"))


def _edit_span(page: Any, span: str, value: str) -> None:
    page.click(f"#line-drawing g[data-table=span][data-name={span}] text")
    page.wait_for_selector("#line-editor:not(.hidden)")
    page.locator("#line-editor input[data-key=length]").fill(value)
    page.click("#line-apply")


def test_the_drawn_line_is_the_design(browser: Any, server: DesignerServer,
                                      tmp_path: Path) -> None:
    page = _open(browser, server, 1280)
    try:
        page.wait_for_function("window.webtensionApp.line.draws > 0")
        freq0 = _path(page, "frequency")
        # 1. Editing L2 in the drawing edits the design: the form, the plots, the warning.
        n = _renders(page)
        _edit_span(page, "L2", "3.3 m")
        page.wait_for_function("document.getElementById('f-L2').value === '3.3'")
        _wait_render(page, n)
        assert "span_ratio" in _warning_codes(page)
        assert _path(page, "frequency") != freq0
        assert page.evaluate("document.getElementById('line-source').value") == "edited"
        assert "edited line" in page.text_content("#line-source option[data-current]")
        # 2. "Simulate on the line" runs that line: its design.toml has L2 = 3.3 m.
        page.fill("#sim-duration", "9")
        done = int(page.evaluate("window.webtensionApp.sim.done"))
        page.click("#sim-start")
        job = _wait_sim(page, done)
        assert job["state"] == "done", job
        answer = page.request.get(f"{server.url}api/jobs/{job['id']}/files/design.toml")
        spans = {s["name"]: s["length"] for s in tomllib.loads(answer.text())["span"]}
        assert spans["L2"] == "3.3 m", spans
        assert page.is_hidden("#sim-stale")
        # 3. A change after the run marks it out of date and greys its plots.
        n = _renders(page)
        page.fill("#f-L1", "1.5")
        _wait_render(page, n)
        page.wait_for_selector("#sim-stale:not(.hidden)")
        assert "Out of date" in page.text_content("#sim-stale")
        assert "stale" in (page.get_attribute("#fig-simtime", "class") or "")
        # ... and the line took the form's change (one design, drawn and computed).
        page.wait_for_function("window.webtensionApp.line.view.design_fields.values.L1 === '1.5'")
        # 4. A failed run: the IMC preset drives the nonlinear line slack; the page says
        # "failed" with the simulator's message (no temporary path) and keeps the old plots grey.
        n = _renders(page)
        page.select_option("#line-source", "design")
        page.select_option("#preset", label="OSU platform, active dancer (IMC), 56 fpm")
        _wait_render(page, n)
        assert page.evaluate("document.querySelector('#line-source option[data-current]')") \
            is None
        done = int(page.evaluate("window.webtensionApp.sim.done"))
        page.click("#sim-start")
        job = _wait_sim(page, done)
        if job["state"] == "failed":
            assert "/tmp/" not in job["message"] and "webtension-line-" not in job["message"]
            assert "failed" in page.text_content("#sim-stale")
            assert "stale" in (page.get_attribute("#fig-simtime", "class") or "")
        else:  # the run succeeded on this machine: the new result is current
            assert page.is_hidden("#sim-stale")
        # 5. A built-in line: the form adopts its dancer section, drawn to scale, no label
        # touching another label or a roller.
        n = _renders(page)
        page.select_option("#line-source", "builtin:fife")
        page.wait_for_function("document.getElementById('f-L2').value === '0.8'")
        _wait_render(page, n)
        assert page.input_value("#f-L1") == "1" and page.input_value("#f-speed") == "1.52"
        scale = page.evaluate("window.webtensionApp.line.scale")
        boxes = page.evaluate(_LABEL_OVERLAPS)
        assert not boxes["overlaps"] and not boxes["outside"], boxes
        assert boxes["right"] <= boxes["width"], boxes
        # To scale: the distance of two rollers on one row is the span length times px/m.
        gap = page.evaluate("""() => {
          const c = (n) => document.querySelector(
            `#line-drawing g[data-table=element][data-name=${n}] circle.glyph`);
          return Math.abs(c('r1').cx.baseVal.value - c('r2').cx.baseVal.value);
        }""")
        assert gap == pytest.approx(0.6 * scale["px_per_m"], rel=1e-3)  # fife span2 = 0.6 m
        _shot(page, tmp_path, "line-fife-1280.png")
    finally:
        page.close()


def test_tuner_and_loop_views(browser: Any, server: DesignerServer, tmp_path: Path) -> None:
    page = _open(browser, server, 1280)
    try:
        # The tuner on the page's own active default (PI): relaxed, said, never an input error.
        n = _renders(page)
        page.check("input[name=dancer][value=active]")
        _wait_render(page, n)
        ki_before = page.input_value("#f-ki")
        n = _renders(page)
        page.click("#tune")
        page.wait_for_function("window.webtensionApp.lastTune !== undefined", timeout=120_000)
        _wait_render(page, n)
        note = page.text_content("#tune-note") or ""
        assert "best reachable" in note and page.input_value("#f-ki") != ki_before, note
        assert "input error" not in (page.text_content("#status") or "")
        # Loop views of the IMC: margins on the Bode plots equal the page's metrics.
        views = int(page.evaluate("window.webtensionApp.loop.views"))
        page.check("input[name=controller][value=imc]")
        _wait_loop(page, views)
        metrics = page.evaluate("window.webtensionApp.lastResult.metrics")
        margins = page.evaluate("window.webtensionApp.loop.last.bode.margins")
        assert margins["gain_margin_db"] == pytest.approx(metrics["gain_margin_db"], rel=1e-6)
        assert margins["phase_margin_deg"] == pytest.approx(metrics["phase_margin_deg"], rel=1e-6)
        gm = page.evaluate("window.webtensionPlots.charts.bode.spec.markers.map(m => m.label)")
        pm = page.evaluate("window.webtensionPlots.charts.phase.spec.markers.map(m => m.label)")
        assert gm and gm[0].startswith("GM") and pm and pm[0].startswith("PM"), (gm, pm)
        assert "slowest mode" in (page.text_content("#pz-slowest") or "")
        steps = page.evaluate("window.webtensionPlots.charts.steps.spec.series.map(s => s.name)")
        assert any("reference" in s for s in steps) and any("T0 step" in s for s in steps)
        # The sweep: reduction against speed, the design's speed marked.
        page.click("#sweep-run")
        page.wait_for_function("window.webtensionApp.loop.sweeps > 0", timeout=60_000)
        xs = page.evaluate("window.webtensionPlots.charts.sweep.data[0]")
        assert len(xs) > 10 and xs == sorted(xs)
        # A/B: pin, change a gain, every plot overlays B.
        page.click("#pin")
        views = int(page.evaluate("window.webtensionApp.loop.views"))
        page.fill("#f-kimc", "3e-4")
        _wait_loop(page, views)
        for plot in ("frequency", "time", "bode", "steps"):
            labels = page.evaluate(
                f"window.webtensionPlots.charts['{plot}'].plot.series.map(s => s.label)")
            assert any(str(s).startswith("B (pinned)") for s in labels), (plot, labels)
        assert not page.evaluate(_MARKER_OVERLAPS)
        _shot(page, tmp_path, "loop-views-1280.png")
        # The zoom survives a recompute.
        canvas = page.locator("#plot-frequency .u-over")
        canvas.scroll_into_view_if_needed()
        box = canvas.bounding_box()
        assert box is not None
        page.mouse.move(box["x"] + box["width"] * 0.2, box["y"] + 30)
        page.mouse.down()
        page.mouse.move(box["x"] + box["width"] * 0.6, box["y"] + box["height"] - 30, steps=5)
        page.mouse.up()
        zoom = page.evaluate("[window.webtensionPlots.charts.frequency.plot.scales.x.min,"
                             " window.webtensionPlots.charts.frequency.plot.scales.x.max]")
        n = _renders(page)
        page.fill("#f-kp", "2e-4")
        _wait_render(page, n)
        again = page.evaluate("[window.webtensionPlots.charts.frequency.plot.scales.x.min,"
                              " window.webtensionPlots.charts.frequency.plot.scales.x.max]")
        assert again == pytest.approx(zoom, rel=1e-9)
    finally:
        page.close()


def test_designs_that_last(browser: Any, server: DesignerServer, tmp_path: Path) -> None:
    page = _open(browser, server, 1280)
    try:
        n = _renders(page)
        page.fill("#f-L2", "1.7")
        page.check("input[name=dancer][value=active]")
        _wait_render(page, n)
        url = page.url
        assert "#design=" in url
        # Save as line TOML, change the form, load the file: the design comes back.
        with page.expect_download() as info:
            page.click("#save-toml")
        saved = tmp_path / "design.toml"
        info.value.save_as(str(saved))
        n = _renders(page)
        page.fill("#f-L2", "1.0")
        _wait_render(page, n)
        n = _renders(page)
        page.set_input_files("#line-file", str(saved))
        page.wait_for_function("document.getElementById('f-L2').value === '1.7'")
        _wait_render(page, n)
        assert page.is_checked("input[name=dancer][value=active]")
        assert page.evaluate("document.getElementById('line-source').value") == "file"
    finally:
        page.close()
    # The link reopens the same design in a new page ...
    context = browser[0]
    other = context.new_page()
    try:
        other.goto(url)
        other.wait_for_function("window.webtensionApp && window.webtensionApp.renders > 0")
        assert other.input_value("#f-L2") == "1.7"
        assert other.is_checked("input[name=dancer][value=active]")
        # ... and without a link the browser's last design comes back (localStorage).
        other.evaluate("localStorage.setItem(window.webtensionApp.storageKey, "
                       "JSON.stringify({fields: {L1: '1.4'}}))")
        other.goto(server.url + "?keep-storage")
        other.wait_for_function("window.webtensionApp && window.webtensionApp.renders > 0")
        assert other.input_value("#f-L1") == "1.4"
        assert "last design" in (other.text_content("#preset-note") or "")
        other.evaluate("localStorage.clear()")
    finally:
        other.close()


@pytest.mark.parametrize("width", [320, 390, 768, 1280, 1920])
def test_every_screen(browser: Any, server: DesignerServer, width: int, tmp_path: Path) -> None:
    page = _open(browser, server, width)
    try:
        _wait_loop(page, 0)
        page.wait_for_function("window.webtensionApp.line.draws > 0")
        page.wait_for_timeout(200)
        layout = page.evaluate(_LAYOUT)
        assert layout["scroll"] <= width and not layout["over"], layout
        preset = page.locator("#preset").bounding_box()
        assert preset is not None and preset["x"] + preset["width"] <= width
        summary = page.locator("#summary").bounding_box()
        form = page.locator("#design").bounding_box()
        assert summary is not None and form is not None
        if width < 900:  # the headline numbers and warnings come before the form
            assert summary["y"] < form["y"], (summary, form)
        assert not page.evaluate(_MARKER_OVERLAPS)
        assert not page.evaluate(_LABEL_OVERLAPS)["overlaps"]
        # The stroke ends are on the displacement plot's own axis, not on the tension plot.
        assert not any("stroke" in str(s) for s in page.evaluate(
            "window.webtensionPlots.charts.time.plot.series.map(s => s.label)"))
        if width in (390, 768, 1280, 1920):
            _shot(page, tmp_path, f"app-screenshot-{width}.png")
    finally:
        page.close()


@pytest.mark.parametrize("width", [390, 1280])
def test_accessibility(browser: Any, server: DesignerServer, width: int) -> None:
    page = _open(browser, server, width)
    try:
        _wait_loop(page, 0)
        texts = page.eval_on_selector_all(
            "input[type=range]", "rs => rs.map(r => r.getAttribute('aria-valuetext'))")
        assert texts and all(t and (any(ch.isdigit() for ch in t) or t.startswith("auto"))
                             for t in texts), texts
        assert page.get_attribute("#r-L2", "aria-valuetext") == "1 m"
        # The hidden file input shows its focus on its label.
        page.focus("#line-file")
        outline = page.evaluate("getComputedStyle(document.getElementById('load-toml'))"
                                ".outlineStyle")
        assert outline != "none"
        # Keyboard read-out and the data table of a plot.
        page.focus("#plot-time")
        page.keyboard.press("ArrowRight")
        page.keyboard.press("ArrowRight")
        assert "time (s): " in (page.text_content("#readout-time") or "")
        page.click("#table-frequency")
        assert page.locator("#datatable-frequency tbody tr").count() > 10
        # axe-core, offline: no serious or critical violation.
        page.add_script_tag(path=str(AXE))
        result = page.evaluate("axe.run(document, {resultTypes: ['violations']})")
        bad = [(v["id"], v["impact"], [n["target"] for n in v["nodes"]][:3])
               for v in result["violations"] if v["impact"] in ("serious", "critical")]
        assert not bad, bad
    finally:
        page.close()

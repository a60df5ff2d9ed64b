"""The designer page in a real headless Chromium (Playwright, sync API).

Runs the system Chromium (``/usr/bin/chromium``, Debian's package; ``.ci/run`` installs it) with
a fresh profile, against the designer served on 127.0.0.1 from a background thread. Skipped only
when Chromium or Playwright is missing on a developer machine; under CI (``CI`` set) a missing
browser is a failure.

Set ``WEBTENSION_SCREENSHOT=PATH`` to also save the final screenshot there (the README's
``docs/app-screenshot.png`` is made this way).
"""

from __future__ import annotations

import json
import os
import shutil
import statistics
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from webtension.app.server import DesignerServer

CHROMIUM = Path("/usr/bin/chromium")
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
                 "--no-first-run", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync"]
IN_CI = os.environ.get("CI", "").lower() not in ("", "0", "false", "no")

pytestmark = pytest.mark.browser


def _require_browser() -> Any:
    missing = []
    if not CHROMIUM.exists():
        missing.append(f"{CHROMIUM} (apt-get install chromium)")
    sync_api: Any = None
    try:
        from playwright import sync_api
    except ImportError:
        missing.append("the playwright Python package")
    if missing:
        message = "browser test needs " + " and ".join(missing)
        if IN_CI:
            pytest.fail(message + " -- CI must run it", pytrace=False)
        pytest.skip(message)
    return sync_api


@pytest.fixture(scope="module")
def server() -> Iterator[DesignerServer]:
    srv = DesignerServer(port=0, calibrate=False)
    srv.warm_up()  # compile the kernels before timing anything
    srv.start()
    yield srv
    srv.stop()


@pytest.fixture(scope="module")
def browser(server: DesignerServer, tmp_path_factory: pytest.TempPathFactory
            ) -> Iterator[tuple[Any, list[str], list[str]]]:
    """A persistent Chromium context with a fresh profile, the foreign-request guard and the
    page-error log shared by every page opened in it."""
    sync_api = _require_browser()
    profile = tmp_path_factory.mktemp("chromium-profile")
    foreign: list[str] = []
    errors: list[str] = []
    with sync_api.sync_playwright() as playwright:
        context = playwright.chromium.launch_persistent_context(
            str(profile), executable_path=str(CHROMIUM), headless=True, args=CHROMIUM_ARGS,
            viewport={"width": 1280, "height": 900}, accept_downloads=True)

        def guard(route: Any) -> None:
            # Everything must come from the local server: no CDN, no fonts, no telemetry.
            # (servers of this test module only listen on 127.0.0.1)
            if route.request.url.startswith(("http://127.0.0.1:", "data:", "blob:")):
                route.continue_()
            else:
                foreign.append(route.request.url)
                route.abort()

        context.route("**/*", guard)
        # Every page starts from the defaults: the designer keeps the last design in
        # localStorage, which the pages of one context share (a test that checks it opens
        # its page with ?keep-storage).
        context.add_init_script("if (!location.search.includes('keep-storage')) "
                                "{ try { localStorage.clear(); } catch (e) {} }")
        try:
            yield context, foreign, errors
            assert not errors, errors
            assert not foreign, foreign
        finally:
            context.close()


def _open(browser: tuple[Any, list[str], list[str]], server: DesignerServer,
          width: int) -> Any:
    context, _, errors = browser
    page = context.new_page()
    page.set_viewport_size({"width": width, "height": 900})
    page.on("pageerror", lambda exc: errors.append(str(exc)))
    page.goto(server.url)
    page.wait_for_function("window.webtensionApp && window.webtensionApp.renders > 0 && "
                           "!window.webtensionApp.busy", timeout=60_000)
    return page


@pytest.fixture(scope="module")
def browser_page(browser: tuple[Any, list[str], list[str]], server: DesignerServer
                 ) -> Iterator[tuple[Any, list[str]]]:
    page = _open(browser, server, 1280)
    yield page, browser[1]
    page.close()


def _path(page: Any, plot: str, index: int = 0) -> str:
    """The plotted values of one trace (as JSON), to tell whether a plot changed."""
    return str(page.evaluate(
        f"JSON.stringify(window.webtensionPlots.charts['{plot}'].data[{index + 1}])"))


def _n_traces(page: Any, plot: str) -> int:
    return int(page.evaluate(f"window.webtensionPlots.charts['{plot}'].plot.series.length - 1"))


def _renders(page: Any) -> int:
    return int(page.evaluate("window.webtensionApp.renders"))


def _errors(page: Any) -> int:
    return int(page.evaluate("window.webtensionApp.errors"))


def _wait_render(page: Any, before: int) -> float:
    """Wait for the next redraw; return its time from the last change to the frame, ms."""
    page.wait_for_function(f"window.webtensionApp.renders > {before} && "
                           "!window.webtensionApp.busy", timeout=20_000)
    return float(page.evaluate("window.webtensionApp.lastRedrawMs"))


def _warning_codes(page: Any) -> list[str]:
    return list(page.eval_on_selector_all("#warnings .warning", "ws => ws.map(w => w.dataset.code)"))


def test_designer_in_chromium(browser_page: tuple[Any, list[str]], tmp_path: Path) -> None:
    page, foreign = browser_page
    timings: list[float] = []
    assert "dancer designer" in page.title()
    assert _n_traces(page, "frequency") == 3
    assert "r(ω)" in page.text_content("#fig-frequency")

    # 0. The preset menu loads a whole design (here the paper's 200 fpm run) and back.
    start = _path(page, "time")
    n = _renders(page)
    page.select_option("#preset", label="OSU platform, passive dancer, 200 fpm")
    timings.append(_wait_render(page, n))
    assert page.input_value("#f-speed") == "1.016"
    assert _path(page, "time") != start
    n = _renders(page)
    page.select_option("#preset", label="OSU platform, passive dancer, 56 fpm")
    timings.append(_wait_render(page, n))
    assert _path(page, "time") == start

    # 1. A span change redraws the plots and raises the L2 > 2·L1 warning ...
    freq0, time0 = _path(page, "frequency"), _path(page, "time")
    assert "span_ratio" not in _warning_codes(page)
    n = _renders(page)
    page.fill("#f-L2", "3")
    timings.append(_wait_render(page, n))
    assert "span_ratio" in _warning_codes(page)
    assert "2·L1" in page.text_content("#warnings")
    freq1 = _path(page, "frequency")
    assert freq1 != freq0
    # ... and putting it back clears the warning.
    n = _renders(page)
    page.fill("#f-L2", "1.0")
    timings.append(_wait_render(page, n))
    assert "span_ratio" not in _warning_codes(page)
    assert _path(page, "frequency") == freq0

    # 2. Moving a slider (keyboard on the mass slider) changes r(ω) and the time response.
    # Sliders are throttled, not debounced: the plots follow while the slider moves (about a
    # second of key presses gives at least one intermediate redraw besides the final one).
    n = _renders(page)
    page.focus("#r-mass")
    for _ in range(40):
        page.keyboard.press("ArrowRight")
        page.wait_for_timeout(25)
    timings.append(_wait_render(page, n))
    assert _renders(page) >= n + 2
    assert float(page.input_value("#f-mass")) > 3.0
    assert _path(page, "frequency") != freq0
    assert _path(page, "time") != time0

    # 3. A bad value shows a message at the field and keeps the last valid plot.
    good_freq, good_time = _path(page, "frequency"), _path(page, "time")
    n_errors, n = _errors(page), _renders(page)
    page.fill("#f-L1", "-2 m")
    page.wait_for_function(f"window.webtensionApp.errors > {n_errors}", timeout=20_000)
    message = page.text_content("#err-L1") or ""
    assert "L1" in message and "between 0.01 and 100 m" in message
    assert "invalid" in (page.get_attribute("#f-L1", "class") or "")
    assert _renders(page) == n
    assert _path(page, "frequency") == good_freq and _path(page, "time") == good_time
    page.fill("#f-L1", "1.2")
    timings.append(_wait_render(page, n))
    assert (page.text_content("#err-L1") or "") == ""

    # 4. The active dancer: the sensitivity plot, then the IMC notch at the disturbance.
    n = _renders(page)
    page.check("input[name=dancer][value=active]")
    timings.append(_wait_render(page, n))
    assert "sensitivity" in page.text_content("#fig-frequency")
    assert page.is_visible("#f-kp") and not page.is_visible("#f-mass")
    pi_path = _path(page, "frequency")
    n = _renders(page)
    page.check("input[name=controller][value=imc]")
    timings.append(_wait_render(page, n))
    assert _path(page, "frequency") != pi_path
    reduction = float(page.evaluate("window.webtensionApp.lastResult.metrics.reduction_percent"))
    assert reduction > 80.0
    # The screenshot of the README: the paper's IMC on the active dancer at 56 fpm.
    shot = tmp_path / "app-screenshot.png"
    page.screenshot(path=str(shot), full_page=True)
    assert shot.stat().st_size > 20_000
    target = os.environ.get("WEBTENSION_SCREENSHOT")
    if target:
        shutil.copyfile(shot, target)

    # "Tune gains" fills in gains for max |S| <= 1.6 and redraws.
    kimc_before = page.input_value("#f-kimc")
    n = _renders(page)
    page.click("#tune")
    _wait_render(page, n)
    assert page.input_value("#f-kimc") != kimc_before
    assert float(page.evaluate("window.webtensionApp.lastResult.metrics.peak_sensitivity")) <= 1.61

    # 5. Save as a line TOML (a real download); webtension.sim reads it.
    with page.expect_download() as info:
        page.click("#save-toml")
    saved = tmp_path / "design.toml"
    info.value.save_as(str(saved))
    text = saved.read_text()
    assert "[control]" in text and 'name = "L2"' in text
    from webtension.sim import load_line

    assert load_line(str(saved)).control is not None

    # 6. Redraw time: from the change event to the drawn frame, debounce included.
    server_ms = float(page.evaluate("window.webtensionApp.lastServerMs"))
    summary = {"redraw_ms": [round(t) for t in timings], "median_ms": statistics.median(timings),
               "max_ms": max(timings), "last_server_ms": server_ms}
    # A measurement, printed (tests never assert timings: the CI machine is shared).
    print("\nredraw timing:", json.dumps(summary))

    assert not foreign, foreign


# ------------------------------------------------------------------ any screen, readable plots

_LAYOUT = """() => {
  const box = (sel) => document.querySelector(sel).getBoundingClientRect();
  const over = [...document.querySelectorAll('body *')].filter(e => {
    const r = e.getBoundingClientRect();
    return r.width > 0 && (r.right > innerWidth + 0.5 || r.left < -0.5)
      && !e.closest('.u-over, .u-under, .u-cursor-x, .u-cursor-y, .u-select');
  }).map(e => e.tagName + '#' + e.id + '.' + e.className).slice(0, 5);
  return {scroll: document.documentElement.scrollWidth, inner: innerWidth,
          form: box('#design'), results: box('#results'), over,
          plots: [...document.querySelectorAll('.chart-holder canvas')].map(
              c => c.getBoundingClientRect().width)};
}"""


@pytest.mark.parametrize("width", [390, 1280])
def test_layout_fits_the_screen(browser: Any, server: DesignerServer, width: int,
                                tmp_path: Path) -> None:
    page = _open(browser, server, width)
    try:
        layout = page.evaluate(_LAYOUT)
        assert layout["scroll"] <= width, layout  # no sideways scrolling
        assert not layout["over"], layout
        # frequency, time, its displacement companion, spectrum (and the loop views once drawn)
        assert len(layout["plots"]) >= 4 and min(layout["plots"]) >= 300, layout
        form, results = layout["form"], layout["results"]
        if width < 900:  # stacked: the plots below the form, both full width
            assert results["top"] >= form["bottom"] - 1, layout
            assert results["width"] >= width - 40, layout
        else:  # side by side
            assert results["left"] >= form["right"] - 1 and results["top"] < form["bottom"]
        # The active dancer too (its time plot has a second axis).
        n = _renders(page)
        page.check("input[name=dancer][value=active]")
        _wait_render(page, n)
        layout = page.evaluate(_LAYOUT)
        assert layout["scroll"] <= width and min(layout["plots"]) >= 300, layout
        page.wait_for_function("window.webtensionApp.line.draws > 0")
        page.wait_for_timeout(300)
        shot = tmp_path / f"app-{width}.png"
        page.screenshot(path=str(shot), full_page=True)
        target = os.environ.get("WEBTENSION_SCREENSHOT_DIR")
        if target:
            shutil.copyfile(shot, Path(target) / f"app-screenshot-{width}.png")
    finally:
        page.close()


@pytest.mark.parametrize("width", [390, 1280])
def test_plots_read_out_zoom_and_export(browser: Any, server: DesignerServer, width: int,
                                        tmp_path: Path) -> None:
    page = _open(browser, server, width)
    try:
        # Log axes where the data are magnitudes (frequency plot: both axes).
        scales = page.evaluate("(() => { const u = window.webtensionPlots.charts.frequency.plot;"
                               " return [u.scales.x.distr, u.scales.y.distr]; })()")
        assert scales == [3, 3]
        # Hover read-out: the legend shows the values under the cursor.
        canvas = page.locator("#plot-time .u-over")
        canvas.scroll_into_view_if_needed()
        bbox = canvas.bounding_box()
        assert bbox is not None
        page.mouse.move(bbox["x"] + bbox["width"] * 0.5, bbox["y"] + bbox["height"] * 0.5)
        page.wait_for_timeout(100)
        values = page.eval_on_selector_all("#plot-time .u-legend .u-value",
                                           "vs => vs.map(v => v.textContent)")
        assert values[0] != "—" and float(values[0]) > 0, values  # the time under the cursor
        assert any(v not in ("—", "") for v in values[1:]), values
        # Drag to zoom in on x, then reset.
        full = page.evaluate("window.webtensionPlots.charts.time.plot.scales.x.max - "
                             "window.webtensionPlots.charts.time.plot.scales.x.min")
        page.mouse.move(bbox["x"] + bbox["width"] * 0.3, bbox["y"] + 20)
        page.mouse.down()
        page.mouse.move(bbox["x"] + bbox["width"] * 0.5, bbox["y"] + 20, steps=5)
        page.mouse.up()
        zoomed = page.evaluate("window.webtensionPlots.charts.time.plot.scales.x.max - "
                               "window.webtensionPlots.charts.time.plot.scales.x.min")
        assert zoomed < 0.5 * full, (zoomed, full)
        page.click("#reset-time")
        back = page.evaluate("window.webtensionPlots.charts.time.plot.scales.x.max - "
                             "window.webtensionPlots.charts.time.plot.scales.x.min")
        assert back == pytest.approx(full, rel=1e-6)
        # Export: a PNG of the plot and its data as CSV (real downloads).
        with page.expect_download() as info:
            page.click("#png-frequency")
        png = tmp_path / "frequency.png"
        info.value.save_as(str(png))
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 5000
        with page.expect_download() as info:
            page.click("#csv-spectrum")
        csv = tmp_path / "spectrum.csv"
        info.value.save_as(str(csv))
        rows = csv.read_text().splitlines()
        assert rows[0].startswith('"frequency (Hz)","with the dancer","dancer locked"')
        data = page.evaluate("window.webtensionPlots.charts.spectrum.data")
        assert len(rows) == len(data[0]) + 1
        first = [float(v) for v in rows[1].split(",")]
        assert first == pytest.approx([col[0] for col in data])
    finally:
        page.close()


# ------------------------------------------------------------------ numbers that explain themselves


def test_numbers_name_their_model(browser: Any, server: DesignerServer) -> None:
    page = _open(browser, server, 1280)
    try:
        assert "paper's model" in page.text_content("#model-name")
        assert "eq. 22" in page.text_content("#fig-frequency .chart-model")
        # Passive default: eq. 22 and the full model side by side, with the reason.
        table = page.text_content("#comparison") or ""
        assert "eq. 22" in table and "eqs. 1–6" in table and "different questions" in table
        r = page.evaluate("window.webtensionApp.lastResult.metrics.r_at_fundamental")
        assert f"{100 * (1 - r):.3g} %" in table
        # The preset menu follows the design: a change makes it "custom", the values back
        # make it the preset again; switching to the active IMC design names that preset.
        assert page.input_value("#preset") == "OSU platform, passive dancer, 56 fpm"
        n = _renders(page)
        page.fill("#f-mass", "5")
        _wait_render(page, n)
        assert page.input_value("#preset") == ""
        n = _renders(page)
        page.fill("#f-mass", "3")
        _wait_render(page, n)
        assert page.input_value("#preset") == "OSU platform, passive dancer, 56 fpm"
        n = _renders(page)
        page.check("input[name=dancer][value=active]")
        page.check("input[name=controller][value=imc]")
        _wait_render(page, n)
        assert page.input_value("#preset") == "OSU platform, active dancer (IMC), 56 fpm"
        assert page.is_hidden("#comparison")
        # An unstable loop: no margins shown, marked meaningless.
        n = _renders(page)
        page.fill("#f-kimc", "0.05")
        _wait_render(page, n)
        assert page.evaluate("window.webtensionApp.lastResult.metrics.stable") is False
        metrics = page.text_content("#metrics") or ""
        assert "meaningless" in metrics and "gain margin" not in metrics
        # Limit lines and traces: distinct colours and dash patterns, no two traces alike.
        # (the tension plot and, under it, the displacement with the stroke ends)
        styles = page.evaluate("""['time', 'timeX'].flatMap(name =>
            window.webtensionPlots.charts[name].plot.series.slice(1).map(
            s => [s.label, String(s._stroke || s.stroke), JSON.stringify(s.dash || null),
                  s.width]))""")
        limits = [st for st in styles if "limit" in st[0]]
        traces = [st for st in styles if "limit" not in st[0]]
        assert len(limits) == 2 and len(traces) == 3
        assert {tuple(st[1:]) for st in limits}.isdisjoint({tuple(st[1:]) for st in traces})
        assert len({st[1] for st in traces}) == 3  # three different colours
        freq = page.evaluate("""window.webtensionPlots.charts.frequency.plot.series.slice(1).map(
            s => JSON.stringify([s.dash || null, s.width]))""")
        assert len(set(freq)) == len(freq)  # overlapping curves keep their own dash/width
    finally:
        page.close()


# ------------------------------------------------------------------ accessible basics

_CONTRAST = """() => {
  const parse = (c) => { const m = c.match(/[\\d.]+/g).map(Number);
                          return m.length > 3 ? m : [...m, 1]; };
  const lum = ([r, g, b]) => { const f = (v) => { v /= 255;
      return v <= 0.03928 ? v / 12.92 : Math.pow((v + 0.055) / 1.055, 2.4); };
    return 0.2126 * f(r) + 0.7152 * f(g) + 0.0722 * f(b); };
  const background = (el) => { for (let e = el; e; e = e.parentElement) {
      const c = parse(getComputedStyle(e).backgroundColor); if (c[3] > 0.5) return c; }
    return [255, 255, 255, 1]; };
  const bad = [];
  const walker = document.createTreeWalker(document.body, NodeFilter.SHOW_TEXT);
  while (walker.nextNode()) {
    const node = walker.currentNode, el = node.parentElement;
    if (!node.textContent.trim() || !el || !el.offsetParent) continue;
    const style = getComputedStyle(el);
    if (style.visibility === 'hidden' || el.closest('.u-legend .u-marker')) continue;
    const fg = parse(style.color), bg = background(el);
    const l1 = lum(fg), l2 = lum(bg);
    const ratio = (Math.max(l1, l2) + 0.05) / (Math.min(l1, l2) + 0.05);
    const large = parseFloat(style.fontSize) >= 24 ||
      (parseFloat(style.fontSize) >= 18.66 && Number(style.fontWeight) >= 700);
    if (ratio < (large ? 3 : 4.5)) bad.push([node.textContent.trim().slice(0, 30),
                                             style.color, ratio.toFixed(2)]);
  }
  const unlabelled = [...document.querySelectorAll('input, select, button')].filter(e => {
    if (e.offsetParent === null) return false;
    if (e.getAttribute('aria-label') || (e.labels && e.labels.length)) return false;
    return !(e.tagName === 'BUTTON' && e.textContent.trim());
  }).map(e => e.outerHTML.slice(0, 80));
  return {bad, unlabelled};
}"""


def test_accessible_basics(browser: Any, server: DesignerServer) -> None:
    page = _open(browser, server, 1280)
    try:
        for kind in ("passive", "active"):
            n = _renders(page)
            page.check(f"input[name=dancer][value={kind}]")
            if kind == "active":
                _wait_render(page, n)
            report = page.evaluate(_CONTRAST)
            assert not report["bad"], report["bad"]  # WCAG AA text contrast
            assert not report["unlabelled"], report["unlabelled"]  # every control labelled
        # Keyboard only: Tab reaches the speed field, typing changes it and redraws.
        page.focus("#preset")
        for _ in range(60):
            page.keyboard.press("Tab")
            if page.evaluate("document.activeElement.id") == "f-speed":
                break
        assert page.evaluate("document.activeElement.id") == "f-speed"
        n = _renders(page)
        page.keyboard.press("Control+A")
        page.keyboard.type("200 fpm")
        _wait_render(page, n)
        assert page.evaluate("window.webtensionApp.lastResult.metrics.fundamental_hz") == \
            pytest.approx(1.016 / 0.38, rel=1e-3)
        # The preset menu works from the keyboard as well.
        page.focus("#preset")
        n = _renders(page)
        page.keyboard.press("End")
        _wait_render(page, n)
        assert "Fife" in page.input_value("#preset")
    finally:
        page.close()


# ------------------------------------------------------------------ the line drawn, a run on it


@pytest.mark.parametrize("width", [390, 1280])
def test_line_is_drawn_and_edited(browser: Any, server: DesignerServer, width: int,
                                  tmp_path: Path) -> None:
    from webtension.sim import load_line

    page = _open(browser, server, width)
    try:
        page.wait_for_function("window.webtensionApp.line.draws > 0", timeout=30_000)
        # The design's own line: its dancer between spans L1 and L2.
        design = page.evaluate("window.webtensionApp.line.view")
        assert {s["name"] for s in design["spans"]} >= {"L1", "L2"}
        # A built-in line: every element, span and load cell drawn and clickable.
        draws = page.evaluate("window.webtensionApp.line.draws")
        page.select_option("#line-source", "builtin:fife")
        page.wait_for_function(f"window.webtensionApp.line.draws > {draws}")
        fife = load_line("fife")
        n_el = page.locator("#line-drawing g.el[data-table=element]").count()
        n_sp = page.locator("#line-drawing g.el[data-table=span]").count()
        n_lc = page.locator("#line-drawing g.el[data-table=load_cell]").count()
        assert (n_el, n_sp, n_lc) == (len(fife.elements), len(fife.spans), len(fife.load_cells))
        assert page.locator("#line-drawing circle").count() >= len(fife.elements)
        svg = page.eval_on_selector("#line-drawing svg", "s => s.getBoundingClientRect()")
        assert svg["right"] <= width and svg["width"] >= 300
        assert page.evaluate("document.documentElement.scrollWidth") <= width
        # Click the dancer: its parameters, grouped by table.
        page.click("#line-drawing g.el[data-name='dancer'] circle.glyph")
        assert "dancer" in (page.text_content("#line-editor h3") or "")
        mass = page.locator("#line-editor input[data-key='dancer.mass']")
        assert mass.input_value() == "5 kg"
        # A bad value: the schema's error with file:line [table] key; the drawing stays.
        draws = page.evaluate("window.webtensionApp.line.draws")
        mass.fill("-5 kg")
        page.click("#line-apply")
        page.wait_for_function("document.getElementById('line-error').textContent !== ''")
        error = page.text_content("#line-error") or ""
        assert "fife.toml:" in error and "[element 'dancer'.dancer] mass" in error, error
        assert page.evaluate("window.webtensionApp.line.draws") == draws
        # A good value: redrawn, and the text round-trips through the schema.
        mass.fill("6.5 kg")
        page.click("#line-apply")
        page.wait_for_function(f"window.webtensionApp.line.draws > {draws}")
        assert (page.text_content("#line-error") or "") == ""
        with page.expect_download() as info:
            page.click("#line-save")
        saved = tmp_path / "fife.toml"
        info.value.save_as(str(saved))
        assert load_line(str(saved)).element("dancer").dancer.mass == pytest.approx(6.5)
        # Keyboard: a span is reachable with Tab and opens with Enter.
        page.focus("#line-drawing g.el[data-table=span]")
        page.keyboard.press("Enter")
        assert "span" in (page.text_content("#line-editor h3") or "")
        assert page.locator("#line-editor input[data-key='length']").count() == 1
    finally:
        page.close()


@pytest.mark.parametrize("width", [390, 1280])
def test_simulate_on_the_line(browser: Any, server: DesignerServer, width: int,
                              tmp_path: Path) -> None:
    page = _open(browser, server, width)
    try:
        # A long run is cancelled; the page keeps working while it runs.
        page.fill("#sim-duration", "600")
        page.click("#sim-start")
        page.wait_for_function("window.webtensionApp.sim.job")
        assert page.is_enabled("#sim-cancel")
        n = _renders(page)
        page.fill("#f-L2", "1.1")
        _wait_render(page, n)  # the designer still answers
        done = page.evaluate("window.webtensionApp.sim.done")
        page.click("#sim-cancel")
        page.wait_for_function(f"window.webtensionApp.sim.done > {done}", timeout=60_000)
        assert page.evaluate("window.webtensionApp.sim.last.state") == "cancelled"
        assert "cancelled" in (page.text_content("#sim-status") or "")
        # A short run to the end: progress, plots, the comparison and the files.
        page.fill("#sim-duration", "20")
        done = page.evaluate("window.webtensionApp.sim.done")
        page.click("#sim-start")
        page.wait_for_function(f"window.webtensionApp.sim.done > {done}", timeout=180_000)
        job = page.evaluate("window.webtensionApp.sim.last")
        assert job["state"] == "done", job["message"]
        assert page.evaluate("document.getElementById('sim-progress').value") == 1
        assert "reduction at f0 on the line" in (page.text_content("#sim-status") or "")
        assert _n_traces(page, "simtime") >= 2 and _n_traces(page, "simspectrum") == 2
        assert _n_traces(page, "simtimeX") >= 3  # the dancer position and its stroke ends
        assert "linear model" in (page.text_content("#sim-comparison") or "")
        widths = page.eval_on_selector_all("#sim-panel .chart-holder canvas",
                                           "cs => cs.map(c => c.getBoundingClientRect().width)")
        assert len(widths) == 3 and min(widths) >= 300
        assert page.evaluate("document.documentElement.scrollWidth") <= width
        with page.expect_download() as info:
            page.click("#sim-files a:has-text('run.csv')")
        csv = tmp_path / "run.csv"
        info.value.save_as(str(csv))
        lines = csv.read_text().splitlines()
        assert lines[0] == "time_s,lc.filtered_N,dancer.position_m,locked.lc.filtered_N"
        assert len(lines) > 1000
    finally:
        page.close()


def test_calibrated_experiment_presets_in_the_menu(browser: Any,
                                                   monkeypatch: pytest.MonkeyPatch) -> None:
    """The menu gains the paper's experiments once the server's calibration is ready (here
    with known numbers: the real fits take tens of seconds); choosing one sets its gains and
    says where they come from."""
    from webtension.experiments import presets

    fake = presets.CalibratedParameters(eq22_damping=1234.5, sim_damping=678.9,
                                        active_kp=0.0012, active_ki=0.012, seed=0)
    monkeypatch.setattr(presets, "calibrated_parameters", lambda seed=0, quick=False: fake)
    srv = DesignerServer(port=0)
    srv.experiments.quick = True  # the headlines' runs at the quick durations
    srv.start()
    try:
        page = _open(browser, srv, 1280)
        page.wait_for_function("window.webtensionApp.experimentsReady === true",
                               timeout=120_000)
        label = "OSU platform, active dancer (PI), 56 fpm — the paper's experiment, calibrated"
        assert page.is_hidden("#experiment")
        n = _renders(page)
        page.select_option("#preset", label=label)
        _wait_render(page, n)
        assert float(page.input_value("#f-kp")) == pytest.approx(0.0012)
        assert "75 %" in (page.text_content("#preset-note") or "")
        assert page.input_value("#preset") == label
        # The headline is the number simulated on the line that GET /api/experiments gives
        # (the report's), and the linear model's number is labelled as such.
        listed = page.evaluate("fetch('/api/experiments').then(r => r.json())")
        entry = next(e for e in listed["experiments"] if e["title"] == label)
        headline = page.text_content("#experiment [data-headline]") or ""
        if entry["working"]:
            assert headline.endswith(" %")
            assert float(headline[:-2]) == pytest.approx(entry["reduction_percent"],
                                                         rel=5e-3, abs=5e-3)
        else:
            assert headline == "not a working loop"
        text = page.text_content("#experiment") or ""
        assert "Linear model" in text and "a linear model's number" in text
        assert entry["comparison"]["experiment"] in text
        page.close()
    finally:
        srv.stop()

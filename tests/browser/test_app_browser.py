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
    srv = DesignerServer(port=0)
    srv.warm_up()  # compile the kernels before timing anything
    srv.start()
    yield srv
    srv.stop()


@pytest.fixture(scope="module")
def browser_page(server: DesignerServer, tmp_path_factory: pytest.TempPathFactory
                 ) -> Iterator[tuple[Any, list[str]]]:
    sync_api = _require_browser()
    profile = tmp_path_factory.mktemp("chromium-profile")
    foreign: list[str] = []
    with sync_api.sync_playwright() as playwright:
        context = playwright.chromium.launch_persistent_context(
            str(profile), executable_path=str(CHROMIUM), headless=True, args=CHROMIUM_ARGS,
            viewport={"width": 1400, "height": 1000}, accept_downloads=True)
        try:
            page = context.new_page()

            def guard(route: Any) -> None:
                # Everything must come from the local server: no CDN, no fonts, no telemetry.
                if route.request.url.startswith(server.url) or route.request.url.startswith(
                        ("data:", "blob:")):
                    route.continue_()
                else:
                    foreign.append(route.request.url)
                    route.abort()

            page.route("**/*", guard)
            errors: list[str] = []
            page.on("pageerror", lambda exc: errors.append(str(exc)))
            page.goto(server.url)
            page.wait_for_function("window.webtensionApp && window.webtensionApp.renders > 0",
                                   timeout=30_000)
            yield page, foreign
            assert not errors, errors
        finally:
            context.close()


def _path(page: Any, plot: str, index: int = 0) -> str:
    return str(page.eval_on_selector(f"#plot-{plot}",
                                     f"s => s.querySelectorAll('path.series')[{index}]"
                                     ".getAttribute('d')"))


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
    assert page.locator("#plot-frequency path.series").count() == 3
    assert "r(ω)" in page.text_content("#plot-frequency")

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
    assert "L1" in message and "> 0" in message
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
    assert "sensitivity" in page.text_content("#plot-frequency")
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

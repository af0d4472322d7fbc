"""The HTML reports and the docs site in a real browser (Debian's headless Chromium).

Every ``report.html`` that ``reproduce``, ``compare`` (reduced case set), a small sweep and
``simulate`` write is opened from ``file://`` with every other request aborted, and checked:

- no console error and no page error;
- no request tried to leave the page (every non-``file:``/``data:`` request is recorded);
- every plot has rendered: each ``.ohm-plot`` holds a canvas with drawn (non-uniform) pixels;
- every animation plays: the frame and the image change after pressing Play;
- every keyed table cell equals its data file (``metrics.json``, ``compare.json``, the
  sweep's ``results.parquet``) exactly, and shows it as the report formats it;
- a full-page screenshot is not blank; it is saved in ``build/screenshots/``.

The built docs (``./scripts/docs.sh``) are opened the same way: the index and one gallery
page. Chromium comes from ``apt-get install chromium chromium-driver``
(``scripts/setup-browser.sh``); off CI a machine without it skips these tests, on CI
(``CI=true``) they fail.
"""

from __future__ import annotations

import json
import os
import shutil
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from PIL import Image

from ohmdrive.webreport.page import metric_text

ROOT = Path(__file__).resolve().parents[1]
SHOTS = ROOT / "build" / "screenshots"
DOCS = ROOT / "docs" / "_build" / "html"
CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
LAUNCH_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
               "--disable-component-update", "--disable-sync", "--no-first-run"]
RENDER_TIMEOUT = 20.0  # s for Bokeh to draw every plot


def _need_browser() -> None:
    if Path(CHROMIUM).exists():
        pytest.importorskip("playwright.sync_api")
        return
    message = f"no Chromium at {CHROMIUM}: run ./scripts/setup-browser.sh"
    if os.environ.get("CI"):
        pytest.fail(message)
    pytest.skip(message)


@pytest.fixture(scope="module")
def browser() -> Iterator[Any]:
    _need_browser()
    from playwright.sync_api import sync_playwright

    with sync_playwright() as pw:
        b = pw.chromium.launch(executable_path=CHROMIUM, headless=True, args=LAUNCH_ARGS)
        yield b
        b.close()


class Visit:
    """A page opened offline, with its console errors and attempted requests."""

    def __init__(self, browser: Any, path: Path) -> None:
        self.errors: list[str] = []
        self.outside: list[str] = []
        self.page = browser.new_page(viewport={"width": 1280, "height": 900})
        self.page.on("console", lambda m: self.errors.append(m.text)
                     if m.type == "error" else None)
        self.page.on("pageerror", lambda e: self.errors.append(str(e)))
        self.page.route("**/*", self._route)
        self.page.goto(path.as_uri(), wait_until="load")

    def _route(self, route: Any) -> None:
        url = route.request.url
        if url.startswith(("file:", "data:")):
            route.continue_()
        else:
            self.outside.append(url)
            route.abort()

    def screenshot(self, name: str) -> np.ndarray:
        SHOTS.mkdir(parents=True, exist_ok=True)
        path = SHOTS / f"{name}.png"
        self.page.screenshot(path=str(path), full_page=True)
        return np.asarray(Image.open(path).convert("RGB"))

    def close(self) -> None:
        self.page.close()


def _not_blank(pixels: np.ndarray) -> None:
    assert pixels.shape[0] > 300 and pixels.shape[1] > 300
    colours = np.unique(pixels.reshape(-1, 3)[::7], axis=0)
    assert len(colours) > 50, "the screenshot is (nearly) one colour"
    assert float(pixels.std()) > 10.0


_CANVAS_DRAWN = """c => {
  if (!c.width || !c.height) return 0;
  const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
  let n = 0;
  for (let i = 0; i < d.length; i += 16) {
    if (d[i + 3] > 0 && (d[i] < 235 || d[i + 1] < 235 || d[i + 2] < 235)) n++;
  }
  return n;
}"""


def _plots_drawn(visit: Visit) -> dict[str, int]:
    """Drawn pixels of the best canvas of each plot (0: nothing drawn yet)."""
    page = visit.page
    out = {}
    plots = page.locator(".ohm-plot")
    for i in range(plots.count()):
        plot = plots.nth(i)
        name = plot.get_attribute("data-plot") or str(i)
        canvases = plot.locator("canvas")  # Playwright pierces Bokeh's shadow roots
        out[name] = max([canvases.nth(j).evaluate(_CANVAS_DRAWN)
                         for j in range(canvases.count())] or [0])
    return out


def _wait_for_plots(visit: Visit) -> dict[str, int]:
    deadline = RENDER_TIMEOUT * 1000
    waited = 0
    drawn = _plots_drawn(visit)
    while (not drawn or min(drawn.values()) < 200) and waited < deadline:
        visit.page.wait_for_timeout(250)
        waited += 250
        drawn = _plots_drawn(visit)
    return drawn


def _resolve(data: Any, key: str) -> Any:
    for part in key.split("/"):
        data = data[int(part)] if isinstance(data, list) else data[part]
    return data


def _sweep_values(folder: Path) -> dict[str, Any]:
    import pandas as pd

    df = pd.read_parquet(folder / "results.parquet")
    out: dict[str, Any] = {}
    for ctrl, sub in df.groupby("controller"):
        out[str(ctrl)] = {"runs": len(sub), "failed": int(sub["failed"].sum()),
                          "median_rms_error": float(np.nanmedian(sub["rms_error"]))}
    return out


def _check_tables(visit: Visit, folder: Path) -> int:
    cells = visit.page.locator("table.ohm-table td[data-key]")
    checked = 0
    sources: dict[str, Any] = {}
    for i in range(cells.count()):
        cell = cells.nth(i)
        source = cell.evaluate("td => td.closest('table').dataset.source")
        if source not in sources:
            sources[source] = (_sweep_values(folder) if source == "results.parquet" else
                               json.loads((folder / source).read_text()))
        key = cell.get_attribute("data-key")
        shown = json.loads(cell.get_attribute("data-value"))
        expected = _resolve(sources[source], key)
        if isinstance(expected, float) and isinstance(shown, float):
            assert shown == pytest.approx(expected, rel=1e-12), key
        else:
            assert shown == expected, key
        assert cell.inner_text().strip() == metric_text(expected), key
        checked += 1
    return checked


def _check_players(visit: Visit) -> int:
    players = visit.page.locator(".ohm-player")
    for i in range(players.count()):
        player = players.nth(i)
        img = player.locator("img")
        assert img.evaluate("i => i.complete && i.naturalWidth") > 0
        before = (player.get_attribute("data-frame"), img.get_attribute("src"))
        player.locator("button").click()
        visit.page.wait_for_timeout(600)
        after = (player.get_attribute("data-frame"), img.get_attribute("src"))
        assert after[0] != before[0] and after[1] != before[1], "the animation did not play"
        assert int(after[0] or 0) > 0
        player.locator("button").click()  # pause
    return players.count()


#: Which report has which parts (the least number of each a page must have).
EXPECT = {"reproduce": {"plots": 16, "players": 2, "cells": 48},
          "compare": {"plots": 3, "players": 0, "cells": 24},
          "sweep": {"plots": 4, "players": 0, "cells": 6},
          "simulate": {"plots": 5, "players": 1, "cells": 6}}


@pytest.mark.parametrize("name", list(EXPECT))
def test_report_in_the_browser(name: str, browser: Any, reports: dict[str, Path]) -> None:
    folder = reports[name]
    visit = Visit(browser, folder / "report.html")
    try:
        drawn = _wait_for_plots(visit)
        assert len(drawn) >= EXPECT[name]["plots"]
        blank = [p for p, n in drawn.items() if n < 200]
        assert not blank, f"plots not rendered: {blank}"
        assert _check_players(visit) == EXPECT[name]["players"]
        assert _check_tables(visit, folder) >= EXPECT[name]["cells"]
        _not_blank(visit.screenshot(f"report-{name}"))
        assert visit.outside == [], "requests tried to leave the page"
        assert visit.errors == [], "console errors"
    finally:
        visit.close()


def _docs_or_skip() -> None:
    if not (DOCS / "index.html").exists():
        message = f"no built docs in {DOCS}: run ./scripts/docs.sh"
        if os.environ.get("OHMDRIVE_REQUIRE_DOCS"):
            pytest.fail(message)
        pytest.skip(message)


def _gallery_page() -> Path:
    pages = sorted((DOCS / "auto_examples").glob("plot_*.html"))
    assert pages, "the gallery has no example page"
    return pages[0]


@pytest.mark.parametrize("which", ["index", "gallery"])
def test_docs_in_the_browser(which: str, browser: Any) -> None:
    _docs_or_skip()
    path = DOCS / "index.html" if which == "index" else _gallery_page()
    visit = Visit(browser, path)
    try:
        visit.page.wait_for_timeout(500)
        assert "ohmdrive" in visit.page.title().lower()
        images = visit.page.locator("img")
        for i in range(images.count()):
            assert images.nth(i).evaluate("i => i.complete && i.naturalWidth") > 0
        if which == "gallery":
            assert images.count() >= 1, "a gallery page shows the example's figure"
        _not_blank(visit.screenshot(f"docs-{which}"))
        assert visit.outside == [], "requests tried to leave the page"
        assert visit.errors == [], "console errors"
    finally:
        visit.close()

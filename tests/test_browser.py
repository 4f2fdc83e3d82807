"""The HTML report of ``flexhub paper`` and the documentation, loaded in a real browser.

Headless Chromium (Debian's ``chromium``; ``.ci/run`` installs it) driven by Playwright
(``pip install ".[browser]"``). Each page is loaded at a laptop and at a phone-sized viewport:
every image must decode, the console must stay free of errors, nothing may overflow the page
sideways, and a screenshot is saved (to ``$FLEXHUB_SCREENSHOTS`` if set, else the test's temporary
folder). The documentation is checked where it has been built (``docs/_build/html``, or
``$FLEXHUB_DOCS_HTML``); ``.ci/run`` builds it first.
"""

from __future__ import annotations

import base64
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

# CI sets FLEXHUB_REQUIRE_BROWSER=1: there a missing browser or site is a failure, not a skip
REQUIRED = os.environ.get("FLEXHUB_REQUIRE_BROWSER") == "1"
ROOT = Path(__file__).resolve().parents[1]
DOCS = Path(os.environ.get("FLEXHUB_DOCS_HTML", ROOT / "docs" / "_build" / "html"))
CHROMIUM = os.environ.get("FLEXHUB_CHROMIUM") or shutil.which("chromium")


def _missing(reason: str) -> None:
    if REQUIRED:
        raise RuntimeError(f"FLEXHUB_REQUIRE_BROWSER=1 but {reason}")
    pytest.skip(reason, allow_module_level=True)


try:
    from playwright import sync_api
except ImportError:
    _missing('Playwright is not installed (pip install ".[browser]")')
if not CHROMIUM:
    _missing("no headless Chromium: install Debian's chromium (apt-get install chromium)")
if REQUIRED and not (DOCS / "index.html").exists():
    _missing(f"the documentation is not built at {DOCS}")
VIEWPORTS = {"laptop": (1366, 768), "phone": (390, 844)}
FLAGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]


@pytest.fixture(scope="module")
def browser():
    with sync_api.sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=FLAGS)
        yield b
        b.close()


@pytest.fixture(scope="module")
def shots(tmp_path_factory):
    out = os.environ.get("FLEXHUB_SCREENSHOTS")
    folder = Path(out) if out else tmp_path_factory.mktemp("screenshots")
    folder.mkdir(parents=True, exist_ok=True)
    return folder


def inspect(browser, path: Path, viewport: tuple[int, int], shot: Path | None = None) -> dict:
    """Load ``path``; its images, console errors and sideways overflow (and a screenshot)."""
    page = browser.new_page(viewport={"width": viewport[0], "height": viewport[1]})
    errors: list[str] = []
    page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.on("requestfailed", lambda r: errors.append(f"failed to load {r.url[:120]}"))
    page.goto(path.as_uri(), wait_until="load")
    images = page.evaluate(
        "Array.from(document.images).map(i => ({src: i.currentSrc.slice(0, 120),"
        " ok: i.complete && i.naturalWidth > 0, width: i.getBoundingClientRect().width}))"
    )
    overflow = page.evaluate(
        "document.documentElement.scrollWidth - document.documentElement.clientWidth"
    )
    if shot is not None:
        page.screenshot(path=str(shot), full_page=True)
    page.close()
    return {"images": images, "errors": errors, "overflow": overflow}


@pytest.fixture(scope="module")
def report(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("paper") / "rep"
    exe = str(Path(sys.executable).with_name("flexhub"))
    proc = subprocess.run(
        [exe, "paper", "--out", str(out), "--quiet"], capture_output=True, text=True, timeout=600
    )
    assert proc.returncode == 0, proc.stderr
    return out


def _check(result: dict, expect_images: int, where: str) -> None:
    broken = [i["src"] for i in result["images"] if not i["ok"]]
    assert not broken, f"{where}: images that do not load: {broken}"
    assert len(result["images"]) >= expect_images, f"{where}: images missing"
    assert not result["errors"], f"{where}: console errors: {result['errors']}"
    assert result["overflow"] <= 1, f"{where}: the page is {result['overflow']} px too wide"


@pytest.mark.parametrize("viewport", VIEWPORTS)
def test_the_report_loads_with_every_figure(browser, report, shots, viewport):
    pngs = sorted(report.glob("*.png"))
    assert len(pngs) >= 6
    result = inspect(
        browser, report / "report.html", VIEWPORTS[viewport], shots / f"report-{viewport}.png"
    )
    _check(result, len(pngs), f"report.html ({viewport})")
    assert all(i["width"] <= VIEWPORTS[viewport][0] for i in result["images"])
    assert (shots / f"report-{viewport}.png").stat().st_size > 10_000


def test_a_broken_or_missing_figure_fails_the_check(browser, report, tmp_path):
    """The check above must be able to fail: corrupt one figure, drop another."""
    html = (report / "report.html").read_text(encoding="utf-8")
    uris = re.findall(r'src="data:image/png;base64,([^"]+)"', html)
    assert len(uris) >= 6
    garbage = base64.b64encode(b"not a png at all").decode()
    broken = html.replace(uris[0], garbage, 1)
    (tmp_path / "broken.html").write_text(broken, encoding="utf-8")
    result = inspect(browser, tmp_path / "broken.html", VIEWPORTS["laptop"])
    with pytest.raises(AssertionError, match="images that do not load"):
        _check(result, len(uris), "broken")
    dropped = re.sub(
        r"<figure><img [^>]*><figcaption>[^<]*</figcaption></figure>", "", html, count=1
    )
    (tmp_path / "dropped.html").write_text(dropped, encoding="utf-8")
    result = inspect(browser, tmp_path / "dropped.html", VIEWPORTS["laptop"])
    with pytest.raises(AssertionError, match="images missing"):
        _check(result, len(uris), "dropped")


DOC_PAGES = {
    "index.html": 0,
    "theory.html": 0,
    "api.html": 0,
    "auto_tutorials/index.html": 6,
    "auto_tutorials/tutorial_01_paper_system.html": 2,
    "auto_tutorials/tutorial_05_rest_to_rest_slew.html": 2,
}


@pytest.mark.skipif(
    not (DOCS / "index.html").exists(),
    reason=f"the documentation is not built at {DOCS} (README: 'Build the documentation')",
)
@pytest.mark.parametrize("viewport", VIEWPORTS)
@pytest.mark.parametrize("page", DOC_PAGES)
def test_the_docs_load(browser, shots, viewport, page):
    name = page.replace("/", "-").removesuffix(".html")
    result = inspect(
        browser, DOCS / page, VIEWPORTS[viewport], shots / f"docs-{name}-{viewport}.png"
    )
    _check(result, DOC_PAGES[page], f"{page} ({viewport})")

"""The built documentation opens in a real browser: a headless-Chromium screenshot of its home page and
of the model page is kept in ``test-artifacts/`` (git-ignored).

Driven with selenium through chromedriver (``/usr/bin/chromedriver``, Debian's ``chromium-driver``).
The pages come from ``make docs`` (``docs/_build/html``), which ``.ci/run`` builds before the tests.
"""

import os
import shutil
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
HTML = ROOT / "docs" / "_build" / "html"
ARTIFACTS = ROOT / "test-artifacts"


@pytest.fixture(scope="module")
def browser():
    webdriver = pytest.importorskip("selenium.webdriver")
    driver_path = shutil.which("chromedriver")
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    if not (driver_path and chromium):
        pytest.skip("needs chromium and chromedriver")
    if not (HTML / "index.html").is_file():
        if os.environ.get("CI"):
            pytest.fail("docs/_build/html/index.html missing: .ci/run builds the docs (make docs) before the tests")
        pytest.skip("the documentation is not built (make docs)")
    from selenium.webdriver.chrome.service import Service

    opts = webdriver.ChromeOptions()
    opts.binary_location = chromium
    for flag in ("--headless=new", "--no-sandbox", "--disable-gpu", "--window-size=1200,1600"):
        opts.add_argument(flag)
    drv = webdriver.Chrome(service=Service(driver_path), options=opts)
    yield drv
    drv.quit()


@pytest.mark.requires_chromium
@pytest.mark.parametrize(
    "page, must_show",
    [
        ("index.html", ["evenergy", "Getting started", "Tutorials", "API reference"]),
        ("model.html", ["Eq. 1", "Eq. 17", "pi_command", "fit_article_maps"]),
    ],
)
def test_docs_page_renders_and_is_screenshotted(browser, page, must_show):
    browser.get((HTML / page).as_uri())
    text = browser.find_element("tag name", "body").text
    for s in must_show:
        assert s in text, f"{page}: {s!r} not shown"
    assert "`" not in text, f"{page}: a literal backtick is shown (unrendered markup)"
    ARTIFACTS.mkdir(exist_ok=True)
    shot = ARTIFACTS / f"docs-{Path(page).stem}.png"
    browser.save_screenshot(str(shot))
    assert shot.stat().st_size > 20_000

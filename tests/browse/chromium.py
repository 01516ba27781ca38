"""Headless Chromium for the browser tests: Debian's ``chromium`` and ``chromium-driver`` (which
``make test`` installs with apt-get where it can), driven by selenium (the dev extra)."""

from __future__ import annotations

import shutil

import pytest

WINDOW = (1400, 1000)
BINARIES = ("chromium", "chromium-browser", "google-chrome")


def chromium_driver():
    """A headless Chrome WebDriver; skips the test, saying why, where no browser can run."""
    webdriver = pytest.importorskip("selenium.webdriver", reason="selenium is not installed (pip install -e '.[dev]')")
    from selenium.webdriver.chrome.options import Options
    from selenium.webdriver.chrome.service import Service

    binary = next((b for b in map(shutil.which, BINARIES) if b), None)
    driver = shutil.which("chromedriver")
    if binary is None or driver is None:
        pytest.skip(
            "no headless browser: chromium and chromedriver are not on PATH and could not be installed "
            "(`make test` installs Debian's chromium and chromium-driver where apt-get is available)"
        )
    options = Options()
    options.binary_location = binary
    for arg in (
        "--headless=new",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-dev-shm-usage",
        f"--window-size={WINDOW[0]},{WINDOW[1]}",
    ):
        options.add_argument(arg)
    return webdriver.Chrome(service=Service(driver), options=options)

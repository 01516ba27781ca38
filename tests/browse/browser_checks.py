"""What a person would check in the browser, as functions both browser tests call: the index
lists every evaluated run, a scenario page plays (the slider moves the drawn ego) and draws."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
from PIL import Image

MIN_COLOURS = 8  # a drawn BEV has map, agents, ego, trajectories: many colours; a blank one has 1-2


def index_row_count(driver, site: Path) -> int:
    driver.get((site / "index.html").resolve().as_uri())
    return len(driver.find_elements("css selector", "#runs tbody tr"))


def filtered_count(driver, words: str) -> int:
    """Type ``words`` into the index's filter (the index must be open); the rows left."""
    box = driver.find_element("id", "filter")
    box.clear()
    if words:
        box.send_keys(words)
    else:  # clear() fires no input event
        driver.execute_script("document.getElementById('filter').dispatchEvent(new Event('input'))")
    return len(driver.find_elements("css selector", "#runs tbody tr"))


def first_sorted_score(driver) -> float:
    """Click the score header once (ascending); the first row's score as shown (CLS x100)."""
    driver.find_element("css selector", '#runs th[data-key="score"]').click()
    return float(driver.find_element("css selector", "#runs tbody tr td.num").text)


def first_page_link(driver) -> str:
    """The href of the first linked scenario in the index (the index must be open)."""
    return driver.find_element("css selector", "#runs tbody a").get_attribute("href")


def ego_positions(driver, url: str) -> tuple[str, str]:
    """Open ``url``; the left canvas's drawn ego centre (pixels) at the first and the last frame."""
    driver.get(url)
    canvas = driver.find_element("id", "canvas-a")
    before = canvas.get_attribute("data-ego-px")
    driver.execute_script(
        "const s = document.getElementById('slider'); s.value = s.max;s.dispatchEvent(new Event('input'));"
    )
    return before, canvas.get_attribute("data-ego-px")


def canvas_colours(driver, screenshot: Path) -> int:
    """Save a screenshot of the page to ``screenshot``; the distinct colours in the left canvas."""
    driver.save_screenshot(str(screenshot))
    png = driver.find_element("id", "canvas-a").screenshot_as_png
    pixels = np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).reshape(-1, 3)
    return len(np.unique(pixels, axis=0))


def browser_errors(driver) -> list:
    """Severe messages of the page's console (a script error stops the player)."""
    return [e for e in driver.get_log("browser") if e.get("level") == "SEVERE"]

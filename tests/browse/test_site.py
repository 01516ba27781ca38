"""The scenario browser built from real simulations: what it writes, and how it behaves in Chromium."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

from cafe_ad.browse.build import SUMMARY
from cafe_ad.sim.history_store import history_path, load_history
from tests.browse import browser_checks
from tests.browse.builders import HISTORIES, OBSERVATION, PLANNERS, write_site
from tests.browse.chromium import chromium_driver
from tests.browse.test_index import _undelta


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    root = tmp_path_factory.mktemp("browse")
    cfg, summary, results = write_site(root)
    return root, cfg, summary, results


def _embedded(path, element_id):
    text = path.read_text()
    return json.loads(
        re.search(rf'<script type="application/json" id="{element_id}">(.*?)</script>', text, re.S).group(1)
    )


def test_index_lists_every_run_and_pages_are_one_per_scenario(site):
    root, cfg, summary, results = site
    out = root / cfg.out_dir
    rows = _embedded(out / "index.html", "rows")
    assert len(rows) == len(results) == summary.runs
    pages = sorted({r["page"] for r in rows if r["page"]})
    assert len(pages) == summary.pages == 2  # two scenarios; splits and planners share a page
    assert all((out / p).is_file() for p in pages)
    doc = json.loads((out / SUMMARY).read_text())
    assert sorted(doc["page_bytes"]) == sorted((out / p).stat().st_size for p in pages)


def test_the_cap_limits_pages_not_index_rows(tmp_path):
    cfg, summary, results = write_site(tmp_path, max_pages=1)
    rows = _embedded(tmp_path / cfg.out_dir / "index.html", "rows")
    assert summary.pages == 1 and len(rows) == len(results)
    assert len({r["page"] for r in rows if r["page"]}) == 1


def test_page_replays_the_stored_history(site):
    root, cfg, _, results = site
    rows = _embedded(root / cfg.out_dir / "index.html", "rows")
    row = next(r for r in rows if r["page"])
    scene = _embedded(root / cfg.out_dir / row["page"], "scene")
    assert set(scene["planners"]) == set(PLANNERS)
    stored = load_history(history_path(root / HISTORIES, "idm", OBSERVATION, row["token"], row["scenario_type"]))
    run = scene["planners"]["idm"]
    xy = scene["scale"]["xy"]
    x = np.array(_undelta(run["x"], run["n"])) / xy + stored.ego_x[0]
    np.testing.assert_allclose(x, stored.ego_x[:: cfg.frame_stride], atol=1.0 / xy)
    assert len(run["plan"]) == run["n"] and all(len(p) >= 4 for p in run["plan"])
    assert scene["tracks"], "the moving vehicle and the pedestrian are drawn"
    assert scene["map"]["lanes"] and scene["metrics"]["names"]
    assert len(scene["map"]["light_lanes"]) == 1  # connector 10 carries the light
    lights = scene["light_sets"][run["lights"]]
    assert set(lights) == {"0"} and set(lights["0"]) == {"R"} and len(lights["0"]) == run["n"]
    assert scene["metrics"]["by_planner"]["idm"]["score"] == pytest.approx(
        results.query("planner == 'idm' and token == @row['token'] and split == 'hard'")["score"].iloc[0], abs=1e-4
    )


def test_in_chromium_index_rows_slider_and_drawing(site, tmp_path):
    root, cfg, _, results = site
    driver = chromium_driver()
    try:
        out = root / cfg.out_dir
        assert browser_checks.index_row_count(driver, out) == len(results)
        idm_hard = results.query("planner == 'idm' and split == 'hard'")
        assert browser_checks.filtered_count(driver, "idm hard") == len(idm_hard)
        assert browser_checks.first_sorted_score(driver) == pytest.approx(100 * idm_hard["score"].min(), abs=0.05)
        browser_checks.filtered_count(driver, "")
        url = browser_checks.first_page_link(driver)
        before, after = browser_checks.ego_positions(driver, url)
        assert before and after and before != after, (before, after)
        assert browser_checks.canvas_colours(driver, tmp_path / "page.png") >= browser_checks.MIN_COLOURS
        assert (tmp_path / "page.png").stat().st_size > 0
        assert not browser_checks.browser_errors(driver)
    finally:
        driver.quit()

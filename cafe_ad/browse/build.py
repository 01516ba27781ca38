"""Build the scenario browser from the evaluate stage's results tables and compact histories."""

from __future__ import annotations

from pathlib import Path
from typing import Callable, Mapping, Sequence

import pandas as pd

from cafe_ad.browse.config import BrowseConfig
from cafe_ad.browse.index import STATUS_OK, PageKey, index_rows, metric_breakdown, page_key, read_results, select_pages
from cafe_ad.browse.scene import build_scene
from cafe_ad.browse.site import SiteSummary, write_site
from cafe_ad.io import atomic_path, write_json
from cafe_ad.nuplan.map_api import MapAPI
from cafe_ad.outputs import SCENARIO_TYPE
from cafe_ad.sim.history_store import history_path, load_history

SUMMARY = "summary.json"  # in the site folder: what was written, and its sizes

MapLoader = Callable[[str], MapAPI]  # map name (location) -> its map


def _histories(results: pd.DataFrame, histories_root: Path) -> dict[PageKey, dict[str, Path]]:
    """page -> {planner: history file} for every scored run whose history is on disk."""
    out: dict[PageKey, dict[str, Path]] = {}
    ok = results[results["status"] == STATUS_OK].drop_duplicates(["planner", "observation", "token", SCENARIO_TYPE])
    for row in ok.itertuples(index=False):
        path = history_path(histories_root, row.planner, row.observation, row.token, row.scenario_type)
        if path.is_file():
            out.setdefault(page_key(row), {})[str(row.planner)] = path
    return out


def build_browser(
    root: Path, cfg: BrowseConfig, histories_root: Path, maps: MapLoader, metric_names: Mapping[str, Sequence[str]]
) -> SiteSummary:
    """Write ``<root>/<cfg.out_dir>`` whole (atomically): the index of every results row, and pages
    for up to ``cfg.max_pages`` scenarios (``index.select_pages``) that have stored histories.
    ``metric_names``: observation model -> the metrics its score aggregates (listed per run)."""
    root = Path(root)
    results = read_results(root / cfg.eval_dir)
    files = _histories(results, Path(histories_root))
    pages = select_pages(results, files, cfg.max_pages)
    rows = index_rows(results, metric_names, cfg.fail_below, pages)
    scenes = []
    for key in pages:
        histories = {planner: load_history(path) for planner, path in sorted(files[key].items())}
        first = next(iter(histories.values()))
        names = list(metric_names.get(key.observation, ()))
        scenes.append(
            (
                key.relative_path,
                build_scene(histories, maps(first.map_name), cfg, metric_breakdown(results, key, names), names),
            )
        )
    description = (
        f"{len(rows)} evaluated runs (planner x split x observation model x scenario); "
        f"{len(pages)} scenarios have a page (at most {cfg.max_pages}: browse.max_pages), linked "
        f"from their token. A metric is listed as failing below {cfg.fail_below:g}."
    )
    with atomic_path(root / cfg.out_dir) as tmp:
        Path(tmp).mkdir(parents=True)
        summary = write_site(Path(tmp), rows, scenes, description)
        write_json(
            Path(tmp) / SUMMARY,
            {
                "runs": summary.runs,
                "pages": summary.pages,
                "page_bytes": list(summary.page_bytes),
                "mean_page_bytes": round(summary.mean_page_bytes),
                "asset_bytes": summary.asset_bytes,
            },
        )
    return summary

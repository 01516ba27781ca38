"""Write the static site: ``index.html``, ``scenarios/<observation>/<token>_<type>.html``, ``assets/``.

Each page carries its data inline (a ``<script type="application/json">``) and loads the shared
scripts by relative path, because a page opened from the file system may not fetch other files
(browsers refuse ``fetch`` of ``file://`` URLs). The canvas player draws from that data, so a page
is its JSON plus a few hundred bytes of HTML, and the animation is as smooth as the browser draws.
"""

from __future__ import annotations

import html
import json
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

from cafe_ad.outputs import SCENARIO_TYPE

ASSETS = Path(__file__).with_name("assets")
ASSET_FILES = ("style.css", "index.js", "player.js")
INDEX = "index.html"
SELECT_COLUMNS = (("planner", "planner"), ("split", "split"), ("observation", "observation"), (SCENARIO_TYPE, "type"))
INDEX_HEADERS = (
    ("planner", "planner"),
    ("split", "split"),
    ("observation", "observation"),
    (SCENARIO_TYPE, "scenario type"),
    ("token", "scenario"),
    ("score", "CLS x100"),
    ("status", "status"),
    ("failing", "failing metrics"),
)


@dataclass(frozen=True)
class SiteSummary:
    """What a build wrote: runs in the index, pages and their bytes (pages only, assets apart)."""

    runs: int
    pages: int
    page_bytes: tuple[int, ...]
    asset_bytes: int

    @property
    def mean_page_bytes(self) -> float:
        return sum(self.page_bytes) / len(self.page_bytes) if self.page_bytes else 0.0


def _json_script(element_id: str, data) -> str:
    # "</" would end the script element early; JSON allows the escaped form
    text = json.dumps(data, separators=(",", ":"), allow_nan=False).replace("</", "<\\/")
    return f'<script type="application/json" id="{element_id}">{text}</script>'


def _head(title: str, assets: str) -> str:
    return (
        f'<!doctype html>\n<html lang="en"><head><meta charset="utf-8"><title>{html.escape(title)}</title>'
        f'<link rel="stylesheet" href="{assets}/style.css"></head><body>\n'
    )


def index_html(rows: list[dict], description: str) -> str:
    """The index page of ``rows`` (``cafe_ad.browse.index.index_rows``)."""
    selects = "".join(
        f'<label>{label} <select id="f-{key}"><option value="">all</option></select></label>'
        for key, label in SELECT_COLUMNS
    )
    heads = "".join(f'<th data-key="{key}">{label}</th>' for key, label in INDEX_HEADERS)
    return (
        _head("cafe-ad: simulated scenarios", "assets")
        + "<h1>Simulated scenarios</h1>\n"
        + f"<p>{html.escape(description)}</p>\n"
        + f'<div id="filters">{selects}<input type="text" id="filter" '
        'placeholder="words every row must contain, e.g. collisions"><span id="count"></span></div>\n'
        + f'<table id="runs"><thead><tr>{heads}</tr></thead><tbody></tbody></table>\n'
        + _json_script("rows", rows)
        + '\n<script src="assets/index.js"></script>\n</body></html>\n'
    )


def scenario_html(scene: dict, depth: int) -> str:
    """A scenario page; ``depth`` = folders between it and the site root (for relative links)."""
    up = "/".join([".."] * depth)
    sc = scene["scenario"]
    panes = "".join(
        f'<div class="pane"><select id="planner-{s}"></select><canvas id="canvas-{s}"></canvas></div>'
        for s in ("a", "b")
    )
    legend = (
        '<span><i style="background:#ff7f0e"></i>ego (footprints: every 1 s)</span>'
        '<span><i style="background:#9467bd"></i>chosen trajectory</span>'
        '<span><i style="background:#2ca02c"></i>expert (dashed box)</span>'
        '<span><i style="background:#1f77b4"></i>vehicle</span><span><i style="background:#e377c2"></i>'
        'pedestrian</span><span><i style="background:#17becf"></i>bicycle</span>'
        '<span><i style="background:#8c564b"></i>static</span><span><i style="background:#c5e1a5"></i>'
        'route</span><span><i style="background:#d62728"></i>red light</span>'
    )
    return (
        _head(scene["title"], f"{up}/assets")
        + f'<p><a href="{up}/{INDEX}">all scenarios</a></p>\n'
        + f"<h1>{html.escape(sc['scenario_type'])} &middot; {html.escape(sc['token'])}</h1>\n"
        + f"<p>log {html.escape(sc['log_name'])}, map {html.escape(sc['map_name'])}, "
        f"{html.escape(sc['observation'])} agents</p>\n"
        + '<div class="controls"><button id="play">play</button><input type="range" id="slider" '
        'min="0" max="0" value="0" step="1"><span id="time"></span></div>\n'
        + f'<div class="side"><div class="panes">{panes}</div>'
        '<table id="metrics"></table></div>\n'
        + f'<div class="legend">{legend}</div>\n'
        + _json_script("scene", scene)
        + f'\n<script src="{up}/assets/player.js"></script>\n</body></html>\n'
    )


def write_site(out_dir: Path, rows: list[dict], scenes: Sequence[tuple[str, dict]], description: str) -> SiteSummary:
    """Write the whole site into ``out_dir`` (an existing folder, which the caller renames into
    place when complete). ``scenes``: (relative page path, scene data) pairs."""
    out_dir = Path(out_dir)
    (out_dir / "assets").mkdir(parents=True, exist_ok=True)
    asset_bytes = 0
    for name in ASSET_FILES:
        shutil.copyfile(ASSETS / name, out_dir / "assets" / name)
        asset_bytes += (out_dir / "assets" / name).stat().st_size
    (out_dir / INDEX).write_text(index_html(rows, description), encoding="utf-8")
    sizes = []
    for rel, scene in scenes:
        page = out_dir / rel
        page.parent.mkdir(parents=True, exist_ok=True)
        text = scenario_html(scene, depth=len(Path(rel).parts) - 1)
        page.write_text(text, encoding="utf-8")
        sizes.append(len(text.encode("utf-8")))
    return SiteSummary(len(rows), len(sizes), tuple(sizes), asset_bytes)

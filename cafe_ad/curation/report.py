"""``reports/curation.md``: the curated training splits side by side, from their manifests.

Per strategy: the training count, the candidates and logs it drew from, its own dominant-type
mask (count above the mean count per type), the static share (split label and any tag), what
choosing the split cost and, for ``hard``, what its proxy cost; then the counts per type, a
table of type x strategy. Then, when the curated planners were trained and evaluated
(``curate.runs``), their closed-loop section (``cafe_ad/analysis/curation_closed_loop.py``);
without them the report says that it describes the splits only.
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Sequence

from cafe_ad.curation.manifest import Manifest
from cafe_ad.outputs import CURATION_MANIFEST_FILE, read_json

log = logging.getLogger(__name__)

NOT_YET = (
    "**No curated planner was trained and evaluated in this run** (curate.runs lists no strategy, "
    "or its stages did not run): the tables below describe the training splits only and say "
    "nothing about what a strategy does to the closed-loop score."
)


def read_manifests(curate_dir: Path, strategies: Sequence[str]) -> dict[str, Manifest]:
    """{strategy: manifest} for the listed strategies whose ``manifest.json`` exists (in list order)."""
    out = {}
    for s in strategies:
        path = Path(curate_dir) / s / CURATION_MANIFEST_FILE
        if path.exists():
            out[s] = Manifest.from_json(read_json(path), source=str(path))
        else:
            log.warning("curation report: %s not found (strategy %s not run)", path, s)
    return out


def _fmt(x: float | None, digits: int = 2) -> str:
    return "n/a" if x is None else f"{x:.{digits}f}"


def render(manifests: dict[str, Manifest], missing: Sequence[str] = (), closed_loop: Sequence[str] = ()) -> str:
    """The Markdown page (``missing``: strategies listed in params.yaml without a manifest;
    ``closed_loop``: the lines of ``analysis.curation_closed_loop.closed_loop_section``, after the splits)."""
    lines = ["# Curated training splits", ""] + ([] if closed_loop else [NOT_YET, ""])
    if missing:
        lines += [f"Strategies without outputs (not run): {', '.join(missing)}.", ""]
    if not manifests:
        return "\n".join(lines + ["No curated split was found (run the curate stage).", ""])
    lines += [
        "## Splits",
        "",
        "Val/test are the split stage's own in every strategy (its log assignment); only the "
        "training rows differ. Dominant: the strategy's own mask (training count above the mean "
        "count per type). Static share: training scenarios labelled with a static type; by tag: "
        "those with any static tag. Split cost: choosing, labelling and tabling the split (wall s), "
        "the proxy apart.",
        "",
        "| strategy | training | candidates | logs | types | dominant types | static share | "
        "static share (tags) | split cost (s) | proxy cost (CPU s) |",
        "|---|---:|---:|---:|---:|---|---:|---:|---:|---:|",
    ]
    for name, m in manifests.items():
        proxy = "-" if m.proxy is None else f"{m.proxy.cpu_s:.1f}"
        lines.append(
            f"| {name} | {m.size} | {m.candidates} | {m.num_logs} | {len(m.counts)} | "
            f"{', '.join(m.dominant_types) or '-'} | {m.static_share:.3f} | {m.static_tag_share:.3f} | "
            f"{m.seconds:.3f} | {proxy} |"
        )
    proxies = {n: m.proxy for n, m in manifests.items() if m.proxy is not None}
    if proxies:
        lines += [
            "",
            "## The hard proxy",
            "",
            "A seeded pool of training candidates simulated in closed loop (cafe_ad/sim/evaluation.py, "
            "the mine stage's code path); a scored scenario below the threshold is hard and "
            "over-sampled, every other candidate weighs 1.",
            "",
            "| strategy | planner | observation | pool | scored | failed | no map | hard | CPU s | wall s | "
            "CPU s per scored | mean score |",
            "|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
        ]
        for name, p in proxies.items():
            per = p.cpu_s / p.scored if p.scored else None
            lines.append(
                f"| {name} | {p.planner} | {p.observation} | {p.pool} | {p.scored} | {p.failed} | {p.no_map} | "
                f"{p.hard} | {p.cpu_s:.1f} | {p.wall_s:.1f} | {_fmt(per, 1)} | {_fmt(p.mean_score, 3)} |"
            )
    types = sorted(set().union(*(m.counts for m in manifests.values())))
    lines += [
        "",
        "## Training scenarios per type",
        "",
        "Type x strategy; `*` marks a type dominant in that strategy's own mask.",
        "",
        "| type | " + " | ".join(manifests) + " |",
        "|---|" + "---:|" * len(manifests),
    ]
    for t in types:
        cells = [f"{m.counts.get(t, 0)}{'*' if t in m.dominant_types else ''}" for m in manifests.values()]
        lines.append(f"| {t} | " + " | ".join(cells) + " |")
    lines.append("| **total** | " + " | ".join(str(m.size) for m in manifests.values()) + " |")
    return "\n".join(lines + ["", *closed_loop]).rstrip("\n") + "\n"

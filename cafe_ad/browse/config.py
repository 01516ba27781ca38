"""The ``browse`` section of params.yaml (values live there; names and types only here)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from cafe_ad.config import DEFAULT_PARAMS, load_section


@dataclass(frozen=True)
class BrowseConfig:
    """The browse stage.

    Attributes:
        out_dir: the site's folder (index.html, scenarios/, assets/).
        eval_dir: the evaluate stage's results tables (``<planner>_<observation>_<split>.parquet``).
        max_pages: how many scenario pages are written (the index lists every run regardless).
        frame_stride: draw every n-th simulated frame.
        fail_below: a metric whose score is below this is listed as failing.
        expert_planner: whose metrics the breakdown shows as the expert's.
        second_planner: the right-hand planner a scenario page opens with.
        map_margin_m: map drawn around the bounding box of the ego and expert paths.
        map_simplify_m: tolerance of the drawn map's polyline simplification.
        xy_decimals, heading_decimals: resolution of the written coordinates and headings.
        canvas_px: side of each planner's square canvas.
    """

    out_dir: str
    eval_dir: str
    max_pages: int
    frame_stride: int
    fail_below: float
    expert_planner: str
    second_planner: str
    map_margin_m: float
    map_simplify_m: float
    xy_decimals: int
    heading_decimals: int
    canvas_px: int

    def validate(self) -> None:
        if self.max_pages < 0 or self.frame_stride < 1 or self.canvas_px < 1:
            raise ValueError("max_pages must be >= 0, frame_stride and canvas_px >= 1")

    @property
    def xy_scale(self) -> int:
        """Coordinates are written as integers: metres times this."""
        return 10**self.xy_decimals

    @property
    def heading_scale(self) -> int:
        return 10**self.heading_decimals


def load_browse_config(params: Path = DEFAULT_PARAMS) -> BrowseConfig:
    return load_section(BrowseConfig, "browse", params)

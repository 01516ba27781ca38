"""Small nuPlan log databases with controlled ego motion and objects (on tests/support/nuplan_log).

``write_log`` drives the ego along +x at ``speed`` (m/s, per frame) from (0, 0), heading 0, in
``n_scenes`` scenes; ``objects`` are boxes placed relative to the ego rear axle of a frame;
``tags`` maps frame -> types. ``write_params`` writes a params
file pointing at a data root, built from the repository's params.yaml.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np
import yaml

from tests.support.nuplan_log import FRAME_US, BoxRows, EgoRows, SceneRows, TrackRows, write_synthetic_log

REPO = Path(__file__).resolve().parents[2]
DB_GLOB = "nuplan-v1.1/splits/mini/*.db"


@dataclass(frozen=True)
class Box:
    """An object at ``frame``: category name, centre relative to the ego rear axle (m), length (m)."""

    frame: int
    category: str
    dx: float
    dy: float
    length: float = 4.0
    speed: float = 0.0


@dataclass
class Log:
    path: Path
    frame_tokens: list[str]
    x: np.ndarray


def write_log(
    path: Path,
    *,
    n_frames: int = 120,
    n_scenes: int = 6,
    speed: float | np.ndarray = 5.0,
    tags: Mapping[int, Sequence[str]] = {},
    objects: Sequence[Box] = (),
    map_version: str = "us-nv-las-vegas-strip",
    start_us: int = 1_600_000_000_000_000,
) -> Log:
    v = np.broadcast_to(np.asarray(speed, np.float64), (n_frames,)).copy()
    x = np.concatenate([[0.0], np.cumsum(v[:-1] * FRAME_US / 1e6)])
    nb = len(objects)
    lengths = [b.length for b in objects]
    written = write_synthetic_log(
        path,
        start_us=start_us,
        map_version=map_version,
        vehicle_name="veh-01",
        ego=EgoRows(x, np.zeros(n_frames), np.zeros(n_frames), v),
        scenes=SceneRows(
            [f"scene-{i:03d}" for i in range(n_scenes)],
            np.minimum(np.arange(n_frames) * n_scenes // n_frames, n_scenes - 1),
            [None] * n_scenes,
            [["1"]] * n_scenes,
        ),
        tracks=TrackRows([b.category for b in objects], np.full(nb, 2.0), lengths, np.ones(nb)),
        boxes=BoxRows(
            np.array([b.frame for b in objects], np.int64),
            np.arange(nb),
            [x[b.frame] + b.dx for b in objects],
            [b.dy for b in objects],
            np.zeros(nb),
            [b.speed for b in objects],
            np.zeros(nb),
            np.full(nb, 2.0),
            lengths,
            np.ones(nb),
        ),
        tags=[(f, t, None) for f, ts_ in tags.items() for t in ts_],
    )
    frames = written.frames
    return Log(path, frames, x)


def write_params(path: Path, root: Path, **sections: dict) -> Path:
    """A params file: the repository's, with data pointing at ``root`` and section overrides."""
    doc = yaml.safe_load((REPO / "params.yaml").read_text())
    doc["data"].update(nuplan_root=None, synthetic_root=str(root), db_glob=DB_GLOB)
    for name, values in sections.items():
        for k, val in values.items():
            if isinstance(val, dict):
                doc[name][k].update(val)
            else:
                doc[name][k] = val
    path.write_text(yaml.safe_dump(doc))
    return path


def write_tagged_logs(logs_dir: Path, n: int) -> None:
    """``n`` small logs for the stages past extract: each stands still for its first half (near-
    duplicate frames), then drives; stationary / high_magnitude_speed tags, one changing_lane in
    log i at frame 40 + 2i, and more pedestrians (near_multiple_pedestrians) the later the log."""
    logs_dir.mkdir(parents=True, exist_ok=True)
    for i in range(n):
        peds = [Box(f, "pedestrian", 5.0 + k, 3.0) for f in (44, 55) for k in range(i + 3)]
        write_log(
            logs_dir / f"log-{i}.db",
            speed=[0.0] * 60 + [4.0] * 60,
            tags={
                40 + k: (["stationary"] if k < 20 else ["high_magnitude_speed"]) + (["changing_lane"] if k == i else [])
                for k in range(0, 40, 2)
            }
            | {55: ["near_multiple_pedestrians"]},
            objects=peds,
        )

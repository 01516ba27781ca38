"""Where the data is: the synthetic root by default, or a real nuPlan root.

One setting chooses (``data.nuplan_root`` in params.yaml); nuPlan's own environment variables are
honoured too. Precedence, highest first:
  1. ``data.nuplan_root`` set in params  -> a real root;
  2. ``NUPLAN_DATA_ROOT`` in the environment -> a real root;
  3. otherwise the synthetic root ``data.synthetic_root`` written by the ``synth`` stage.
``NUPLAN_MAPS_ROOT`` overrides ``<root>/maps`` and ``NUPLAN_DB_FILES`` (a .db file, a folder, or
several joined by ',') overrides ``<root>/<data.db_glob>``, as in the devkit.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping, Optional

from cafe_ad.nuplan.errors import NuPlanFormatError


@dataclass(frozen=True)
class DataConfig:
    """``data`` section of params.yaml.

    Attributes:
        nuplan_root: a real nuPlan data root, or None for the synthetic world.
        synthetic_root: where the synth stage writes its nuPlan-format root.
        maps_version: map root json stem, 'nuplan-maps-v1.0'.
        db_glob: log databases under the root, relative glob.
    """

    nuplan_root: Optional[str]
    synthetic_root: str
    maps_version: str
    db_glob: str


@dataclass(frozen=True)
class DataRoots:
    data_root: Path
    maps_root: Path
    db_files: tuple[Path, ...]
    synthetic: bool


def real_root(cfg: DataConfig, env: Mapping[str, str] = os.environ) -> Optional[Path]:
    """The real nuPlan root if one is configured, else None (use the synthetic world)."""
    if cfg.nuplan_root:
        return Path(cfg.nuplan_root).expanduser()
    if env.get("NUPLAN_DATA_ROOT"):
        return Path(env["NUPLAN_DATA_ROOT"]).expanduser()
    return None


def _expand_db_files(spec: str) -> list[Path]:
    out: list[Path] = []
    for part in (p.strip() for p in spec.split(",")):
        if not part:
            continue
        p = Path(part).expanduser()
        out.extend(sorted(p.rglob("*.db")) if p.is_dir() else [p])
    return out


def resolve_roots(cfg: DataConfig, env: Mapping[str, str] = os.environ, *, must_exist: bool = True) -> DataRoots:
    """Resolve the data root, the maps root and the sorted list of log databases."""
    real = real_root(cfg, env)
    root = real if real is not None else Path(cfg.synthetic_root)
    maps_root = Path(env["NUPLAN_MAPS_ROOT"]).expanduser() if env.get("NUPLAN_MAPS_ROOT") else root / "maps"
    if env.get("NUPLAN_DB_FILES"):
        dbs = _expand_db_files(env["NUPLAN_DB_FILES"])
    else:
        dbs = sorted(root.glob(cfg.db_glob))
    if must_exist:
        if not root.exists():
            raise NuPlanFormatError(root, "data root does not exist" + ("" if real else " (run the synth stage)"))
        if not dbs:
            raise NuPlanFormatError(root, f"no log databases found (looked for {cfg.db_glob})")
    return DataRoots(root, maps_root, tuple(dbs), synthetic=real is None)

"""DuckDB over every stage output: one view per output that exists.

``registered_views`` is the registry: (view name, path glob relative to the root, reader), the
paths declared in ``cafe_ad.outputs``. A later stage adds its output with one line. A view whose
files do not exist yet is simply not created.

``connect(attach_logs=True)`` also attaches every raw log database of the data root read-only
through DuckDB's SQLite scanner, loaded offline from the ``duckdb-ext-sqlite`` package; each is a
catalog named ``log_<n>`` and the ``log_dbs`` table maps catalog -> file.
"""

from __future__ import annotations

import glob
import importlib.util
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

import duckdb

from cafe_ad import outputs
from cafe_ad.config import DEFAULT_PARAMS, load_section


@dataclass(frozen=True)
class View:
    """One registered output. ``reader``: 'parquet', 'types_json', 'dominant_json' or 'curation'.
    ``scalar_only``: drop LIST/BLOB/STRUCT columns (the feature cache: its metadata columns, not
    the tensors)."""

    name: str
    glob: str
    reader: str = "parquet"
    scalar_only: bool = False


def registered_views(cache_dir: Path, curate_dir: Path) -> tuple[View, ...]:
    """Every output's view (paths from ``cafe_ad.outputs``; ``cache_dir`` = ``cache.out_dir``,
    ``curate_dir`` = ``curate.out_dir``)."""
    return (
        View("scenarios", str(outputs.SCENARIOS)),
        View("logs", str(outputs.LOGS)),
        View("split", str(outputs.SPLIT)),
        View("types", str(outputs.SCENARIO_TYPES), reader="types_json"),
        View("dominant", str(outputs.DOMINANT_TYPES), reader="dominant_json"),
        View("features", str(Path(cache_dir) / "*.parquet"), scalar_only=True),  # the index and failures
        # every training candidate of every strategy: (strategy, token, type, in_split, ...)
        View("curation", str(Path(curate_dir) / "*" / outputs.CURATED_CANDIDATES_FILE), reader="curation"),
        View("test14", str(outputs.MINE_DIR / "test14_*.parquet")),
        View("eval", str(outputs.EVAL_DIR / "*.parquet")),
        *(View(name, str(outputs.analysis_table_path(name))) for name in outputs.ANALYSIS_TABLES),
    )


_NON_SCALAR = ("[]", "STRUCT", "MAP", "BLOB", "UNION", "[")
SQLITE_EXTENSION_PACKAGE = "duckdb_ext"  # top-level module of the duckdb-ext-sqlite wheel
SQLITE_EXTENSION_FILE = "sqlite_scanner.duckdb_extension"


def _quote(s: str) -> str:
    return "'" + s.replace("'", "''") + "'"


def _create_view(con: duckdb.DuckDBPyConnection, view: View, root: Path) -> bool:
    pattern = str(root / view.glob)
    files = sorted(glob.glob(pattern))
    if not files:
        return False
    src = _quote(pattern)
    if view.reader == "types_json":
        # {type: id} -> rows (scenario_type, type_id)
        sql = (
            f"SELECT k AS scenario_type, CAST(j->>k AS INTEGER) AS type_id FROM "
            f"(SELECT json(content) AS j FROM read_text({src})), unnest(json_keys(j)) AS t(k) ORDER BY type_id"
        )
    elif view.reader == "dominant_json":
        # the mask document -> rows (scenario_type, train_count, mean_count_per_type, dominant)
        sql = (
            f"SELECT k AS scenario_type, CAST(j->'train_counts'->>k AS BIGINT) AS train_count, "
            f"CAST(j->>'mean_count_per_type' AS DOUBLE) AS mean_count_per_type, "
            f"list_contains(CAST(j->'dominant_types' AS VARCHAR[]), k) AS dominant FROM "
            f"(SELECT json(content) AS j FROM read_text({src})), unnest(json_keys(j->'train_counts')) AS t(k) "
            f"ORDER BY train_count DESC, scenario_type"
        )
    elif view.reader == "curation":
        sql = (
            f"SELECT strategy, token, scenario_type AS type, in_split, log_name, proxy_score "
            f"FROM read_parquet({src}, union_by_name=true)"
        )
    else:
        cols = "*"
        if view.scalar_only:
            desc = con.execute(f"DESCRIBE SELECT * FROM read_parquet({src}, union_by_name=true)").fetchall()
            keep = [f'"{name}"' for name, typ, *_ in desc if not any(t in typ for t in _NON_SCALAR)]
            if not keep:
                return False
            cols = ", ".join(keep)
        sql = f"SELECT {cols} FROM read_parquet({src}, union_by_name=true)"
    con.execute(f'CREATE OR REPLACE VIEW "{view.name}" AS {sql}')
    return True


def sqlite_extension_path() -> Optional[Path]:
    """The sqlite_scanner extension file shipped by duckdb-ext-sqlite, or None if not installed."""
    spec = importlib.util.find_spec(SQLITE_EXTENSION_PACKAGE)
    if spec is None or not spec.submodule_search_locations:
        return None
    for base in spec.submodule_search_locations:
        hits = sorted(Path(base).rglob(SQLITE_EXTENSION_FILE))
        version_hits = [h for h in hits if f"v{duckdb.__version__}" in h.parts]
        if version_hits or hits:
            return (version_hits or hits)[0]
    return None


def attach_log_dbs(con: duckdb.DuckDBPyConnection, db_files: list[Path]) -> None:
    """Attach each log DB read-only as catalog ``log_<n>``; table ``log_dbs(catalog, file)``."""
    ext = sqlite_extension_path()
    if ext is None:
        raise RuntimeError("the duckdb-ext-sqlite package is not installed (needed for attach_logs)")
    con.execute(f"LOAD {_quote(str(ext))}")
    rows = []
    for i, f in enumerate(db_files):
        name = f"log_{i}"
        con.execute(f"ATTACH {_quote(str(f))} AS {name} (TYPE sqlite, READ_ONLY)")
        rows.append((name, str(f)))
    con.execute("CREATE OR REPLACE TEMP TABLE log_dbs (catalog VARCHAR, file VARCHAR)")
    if rows:
        con.executemany("INSERT INTO log_dbs VALUES (?, ?)", rows)


def connect(
    root: str | os.PathLike = ".",
    read_only: bool = True,
    *,
    attach_logs: bool = False,
    db_files: Optional[list[Path]] = None,
) -> duckdb.DuckDBPyConnection:
    """An in-memory DuckDB connection with a view per existing stage output under ``root``.

    ``read_only`` is kept for API symmetry: the connection is in-memory and the views read the
    files, never write them. ``attach_logs`` attaches the raw log DBs (``db_files`` or those of
    the data root in ``root/params.yaml``). Folders that params choose (``cache.out_dir``) are
    read from ``root/params.yaml``, or from the working directory's where the root has none.
    """
    root = Path(root)
    con = duckdb.connect(":memory:")
    try:
        con.execute("SET enable_progress_bar = false")
    except duckdb.InvalidInputException:
        pass  # inside Jupyter without ipywidgets DuckDB refuses the setting; the bar is off there anyway
    params = root / DEFAULT_PARAMS if (root / DEFAULT_PARAMS).exists() else DEFAULT_PARAMS
    for view in registered_views(outputs.cache_dir(params), outputs.curate_dir(params)):
        _create_view(con, view, root)
    if attach_logs:
        if db_files is None:
            from cafe_ad.nuplan.roots import DataConfig, resolve_roots

            cfg = load_section(DataConfig, "data", root / DEFAULT_PARAMS)
            if cfg.nuplan_root is None and not Path(cfg.synthetic_root).is_absolute():
                cfg = DataConfig(None, str(root / cfg.synthetic_root), cfg.maps_version, cfg.db_glob)
            db_files = list(resolve_roots(cfg).db_files)
        attach_log_dbs(con, list(db_files))
    return con


def views(con: duckdb.DuckDBPyConnection) -> list[str]:
    """Names of the views defined on the connection."""
    return [r[0] for r in con.execute("SELECT view_name FROM duckdb_views() WHERE NOT internal ORDER BY 1").fetchall()]

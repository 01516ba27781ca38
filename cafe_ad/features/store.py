"""Parquet shards of feature samples: one row per sample, metadata columns plus tensor columns.

Layout of a shard (``<out_dir>/shards/<log_name>-<k>.parquet``):

- metadata columns, plain Parquet types that DuckDB reads without touching the tensors:
  token, log_name, scenario_type, type_id (int32), dominant (bool), split, timestamp_us (int64),
  origin_x / origin_y / origin_yaw (float64);
- for every array field ``name`` of ``containers.FIELD_SPECS`` (e.g. ``agents.position``): a
  ``large_binary`` column with the C-order bytes of the array (dtype fixed by FIELD_SPECS) and a
  ``name.shape`` column (``list<int32>``). Reading back is ``np.frombuffer`` on the Arrow data
  buffer sliced by its offsets: no per-element Python work. A field that a sample lacks (the
  cost map when switched off) is null.
- schema metadata ``cafe_ad.failures``: JSON list of {token, reason} for the shard's samples that
  failed to build, so a resumed run still reports them.

A shard is written under a temporary name and renamed when complete (``cafe_ad.io.atomic_path``):
a shard is complete iff its final name exists.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Sequence

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from cafe_ad.features.containers import FIELD_SPECS, FeatureSample, SampleMeta, sample_arrays, sample_from_arrays
from cafe_ad.io import atomic_path
from cafe_ad.outputs import SCENARIO_TYPE

SHARDS_DIR = "shards"
INDEX_FILE = "index.parquet"
FAILURES_KEY = b"cafe_ad.failures"
SHAPE_SUFFIX = ".shape"
COMPRESSION = "zstd"  # padding and invalid frames are zeros: zstd roughly halves the bytes

META_SCHEMA = pa.schema(
    [
        ("token", pa.string()),
        ("log_name", pa.string()),
        (SCENARIO_TYPE, pa.string()),
        ("type_id", pa.int32()),
        ("dominant", pa.bool_()),
        ("split", pa.string()),
        ("timestamp_us", pa.int64()),
        ("origin_x", pa.float64()),
        ("origin_y", pa.float64()),
        ("origin_yaw", pa.float64()),
    ]
)
META_COLUMNS = tuple(META_SCHEMA.names)


def shard_schema() -> pa.Schema:
    """The full shard schema: metadata columns, then (bytes, shape) per array field."""
    cols = list(META_SCHEMA)
    for name in FIELD_SPECS:
        cols.append(pa.field(name, pa.large_binary()))
        cols.append(pa.field(name + SHAPE_SUFFIX, pa.list_(pa.int32())))
    return pa.schema(cols)


@dataclass(frozen=True)
class SampleFailure:
    """A sample the builder could not build: its token and why."""

    token: str
    reason: str


def samples_to_table(samples: Sequence[FeatureSample]) -> pa.Table:
    """Pack samples into one Arrow table of the shard schema (validates every sample)."""
    schema = shard_schema()
    meta_cols = {name: [getattr(s.meta, name) for s in samples] for name in META_COLUMNS}
    data: dict[str, pa.Array] = {n: pa.array(v, type=META_SCHEMA.field(n).type) for n, v in meta_cols.items()}
    flat = []
    for s in samples:
        s.validate()
        flat.append(sample_arrays(s))
    for name, (dtype, _ndim) in FIELD_SPECS.items():
        arrays = [f.get(name) for f in flat]
        data[name] = pa.array(
            [None if a is None else np.ascontiguousarray(a, dtype=dtype).tobytes() for a in arrays],
            type=pa.large_binary(),
        )
        data[name + SHAPE_SUFFIX] = pa.array(
            [None if a is None else list(a.shape) for a in arrays], type=pa.list_(pa.int32())
        )
    return pa.table([data[f.name] for f in schema], schema=schema)


def write_shard(
    path: Path, samples: Sequence[FeatureSample], failures: Sequence[SampleFailure], row_group_size: int
) -> None:
    """Write one shard atomically (temp name + rename)."""
    table = samples_to_table(samples)
    meta = dict(table.schema.metadata or {})
    meta[FAILURES_KEY] = json.dumps([{"token": f.token, "reason": f.reason} for f in failures]).encode()
    table = table.replace_schema_metadata(meta)
    with atomic_path(Path(path)) as tmp:
        pq.write_table(table, tmp, row_group_size=row_group_size, compression=COMPRESSION)


def _binary_column(col: pa.ChunkedArray | pa.Array) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(offsets (n+1,) int64, data uint8, valid (n,) bool) of a large_binary column."""
    arr = col.combine_chunks() if isinstance(col, pa.ChunkedArray) else col
    validity, offsets, data = arr.buffers()
    off = np.frombuffer(offsets, dtype=np.int64)[arr.offset : arr.offset + len(arr) + 1]
    raw = np.frombuffer(data, dtype=np.uint8) if data is not None else np.zeros(0, np.uint8)
    valid = ~np.asarray(arr.is_null().to_numpy(zero_copy_only=False), dtype=bool)
    return off, raw, valid


def table_to_samples(table: pa.Table) -> list[FeatureSample]:
    """Unpack a shard table (or row group) into samples; arrays view the Arrow buffers (read-only)."""
    n = table.num_rows
    meta_py = {name: table.column(name).to_pylist() for name in META_COLUMNS}
    metas = [SampleMeta(**{name: meta_py[name][i] for name in META_COLUMNS}) for i in range(n)]
    per_row: list[dict[str, np.ndarray]] = [{} for _ in range(n)]
    for name, (dtype, _ndim) in FIELD_SPECS.items():
        off, raw, valid = _binary_column(table.column(name))
        shapes = table.column(name + SHAPE_SUFFIX).to_pylist()
        for i in range(n):
            if valid[i]:
                per_row[i][name] = raw[off[i] : off[i + 1]].view(dtype).reshape(shapes[i])
    return [sample_from_arrays(m, a) for m, a in zip(metas, per_row)]


def shard_failures(path: Path) -> list[SampleFailure]:
    """The failures recorded in a shard's schema metadata."""
    meta = pq.read_schema(path).metadata or {}
    return [SampleFailure(**d) for d in json.loads(meta.get(FAILURES_KEY, b"[]"))]


@dataclass(frozen=True)
class RowGroupRef:
    """One row group of one shard: the data loader's read unit."""

    shard: Path
    row_group: int
    num_rows: int


class FeatureStore:
    """A cache folder: its shards, their row groups and the index.

    Attributes:
        root: the cache folder (``cache.out_dir``).
    """

    def __init__(self, root: Path):
        self.root = Path(root)

    @property
    def shards_dir(self) -> Path:
        return self.root / SHARDS_DIR

    @property
    def shard_glob(self) -> str:
        """The glob DuckDB's ``features`` view reads (metadata columns only)."""
        return str(self.shards_dir / "*.parquet")

    def shard_paths(self) -> list[Path]:
        """Complete shards (final names only; temporaries start with '.'), sorted."""
        return sorted(p for p in self.shards_dir.glob("*.parquet") if not p.name.startswith("."))

    def row_groups(self) -> list[RowGroupRef]:
        """Every non-empty row group of every shard, in shard then row-group order."""
        out = []
        for path in self.shard_paths():
            md = pq.ParquetFile(path).metadata
            for g in range(md.num_row_groups):
                rows = md.row_group(g).num_rows
                if rows:
                    out.append(RowGroupRef(path, g, rows))
        return out

    def read_row_group(self, ref: RowGroupRef) -> list[FeatureSample]:
        return table_to_samples(pq.ParquetFile(ref.shard).read_row_group(ref.row_group))

    def row_group_splits(self, ref: RowGroupRef) -> frozenset[str]:
        """The ``split`` values in one row group (its split column only is read)."""
        return frozenset(self.row_splits(ref).tolist())

    def row_splits(self, ref: RowGroupRef) -> np.ndarray:
        """(num_rows,) object: the ``split`` of every row of one row group (that column only is read)."""
        return self.row_column(ref, "split")

    def row_column(self, ref: RowGroupRef, name: str) -> np.ndarray:
        """(num_rows,) object: one metadata column (``META_COLUMNS``) of one row group, read alone."""
        col = pq.ParquetFile(ref.shard).read_row_group(ref.row_group, columns=[name]).column(name)
        return np.asarray(col.to_pylist(), dtype=object)

    def read_shard(self, path: Path) -> list[FeatureSample]:
        return table_to_samples(pq.read_table(path))

    def read_meta(self) -> pa.Table:
        """Metadata columns of every sample plus shard / row (tensor columns are not read)."""
        tables = []
        for path in self.shard_paths():
            t = pq.read_table(path, columns=list(META_COLUMNS))
            t = t.append_column("shard", pa.array([str(path.relative_to(self.root))] * t.num_rows, pa.string()))
            t = t.append_column("row", pa.array(np.arange(t.num_rows, dtype=np.int64)))
            tables.append(t)
        if not tables:
            schema = META_SCHEMA.append(pa.field("shard", pa.string())).append(pa.field("row", pa.int64()))
            return schema.empty_table()
        return pa.concat_tables(tables)

    def failures(self) -> list[SampleFailure]:
        return [f for p in self.shard_paths() for f in shard_failures(p)]

    def write_index(self) -> Path:
        """Write ``index.parquet`` (one row per sample: metadata, shard, row) atomically."""
        path = self.root / INDEX_FILE
        with atomic_path(path) as tmp:
            pq.write_table(self.read_meta(), tmp, compression=COMPRESSION)
        return path


def cached_tokens(root: Path, splits: Sequence[str]) -> frozenset[str]:
    """The scenario tokens the store under ``root`` holds as one of ``splits`` (metadata only)."""
    meta = FeatureStore(root).read_meta()
    keep = np.isin(np.asarray(meta.column("split").to_pylist(), dtype=object), list(splits))
    return frozenset(np.asarray(meta.column("token").to_pylist(), dtype=object)[keep].tolist())


def iter_samples(store: FeatureStore) -> Iterable[FeatureSample]:
    """Every sample of the store in shard order (convenience for analysis and tests)."""
    for ref in store.row_groups():
        yield from store.read_row_group(ref)


__all__ = [
    "FeatureStore",
    "RowGroupRef",
    "SampleFailure",
    "iter_samples",
    "samples_to_table",
    "shard_failures",
    "shard_schema",
    "table_to_samples",
    "write_shard",
    "META_COLUMNS",
]

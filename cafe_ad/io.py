"""Atomic output: every stage writes to a temporary name and renames when complete.

A crash leaves at most a ``*.tmp`` file beside the target, never a half-written target, and a
rerun overwrites the temporary file. ``os.replace`` is atomic on one filesystem.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
from pathlib import Path
from typing import Any, Iterator


def tmp_name(path: Path) -> Path:
    """The temporary name used while ``path`` is being written (same folder, same filesystem)."""
    path = Path(path)
    return path.with_name(f".{path.name}.{os.getpid()}.tmp")


@contextlib.contextmanager
def atomic_path(path: Path) -> Iterator[Path]:
    """Yield a temporary path to write; rename it onto ``path`` only if the block succeeds.

    Works for files and for directories (a directory target is replaced whole).
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = tmp_name(path)
    _remove(tmp)
    try:
        yield tmp
    except BaseException:
        _remove(tmp)
        raise
    if path.is_dir() and tmp.is_dir():
        _remove(path)
    os.replace(tmp, path)


def _remove(p: Path) -> None:
    if p.is_dir() and not p.is_symlink():
        shutil.rmtree(p)
    elif p.exists() or p.is_symlink():
        p.unlink()


def write_json(path: Path, obj: Any) -> None:
    """Write ``obj`` as indented, key-sorted JSON atomically (stable bytes for DVC)."""
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(obj, indent=2, sort_keys=True, default=_json_default) + "\n")


def write_text(path: Path, text: str) -> None:
    with atomic_path(path) as tmp:
        tmp.write_text(text)


def _json_default(o: Any) -> Any:
    import numpy as np

    if isinstance(o, np.integer):
        return int(o)
    if isinstance(o, np.floating):
        return float(o)
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, Path):
        return str(o)
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


def write_parquet(path: Path, table: "Any", **kwargs: Any) -> None:
    """Write a pyarrow Table or pandas DataFrame to Parquet atomically."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    if not isinstance(table, pa.Table):
        table = pa.Table.from_pandas(table, preserve_index=False)
    with atomic_path(path) as tmp:
        pq.write_table(table, tmp, **kwargs)


FINGERPRINT_NAME = ".fingerprint.json"


def prepare_resumable_dir(out_dir: Path, fingerprint: Any) -> bool:
    """Make ``out_dir`` ready for a resumable stage; return True when earlier work is reusable.

    A resumable stage (declared ``persist: true`` in dvc.yaml, so DVC keeps its output between
    runs) skips the pieces it already finished. That is only right when they were made with the
    same inputs, so the folder carries a fingerprint (the params and inputs that change its
    contents). A different fingerprint wipes the folder; the same one keeps it.
    """
    out_dir = Path(out_dir)
    want = json.dumps(fingerprint, sort_keys=True, default=_json_default)
    marker = out_dir / FINGERPRINT_NAME
    if out_dir.exists():
        if marker.exists() and marker.read_text() == want:
            return True
        _remove(out_dir)
    out_dir.mkdir(parents=True)
    with atomic_path(marker) as tmp:
        tmp.write_text(want)
    return False


def source_files(module: str) -> tuple[Path, list[Path]]:
    """(the folder names are relative to, the Python sources) of ``module``: a package's every
    file under it, a plain module's own file alone."""
    import importlib

    mod = importlib.import_module(module)
    path = Path(mod.__file__)
    return path.parent, sorted(path.parent.rglob("*.py")) if hasattr(mod, "__path__") else [path]


def source_digest(*modules: str) -> str:
    """md5 over the Python sources of ``modules``, for fingerprints: a package (e.g.
    'cafe_ad.synth') counts with every file under it, a plain module ('cafe_ad.geometry') alone.

    A resumable stage's finished pieces depend on the code that made them as much as on its
    params: DVC reruns the stage when the code changes, and the digest makes it redo the pieces.
    """
    import hashlib

    h = hashlib.md5()
    for name in sorted(modules):
        base, files = source_files(name)
        h.update(name.encode())
        for f in files:
            h.update(str(f.relative_to(base)).encode())
            h.update(f.read_bytes())
    return h.hexdigest()

"""Scenario type -> integer id, frozen by sorted type name (stable across runs and machines).

CAFE-AD's ``type2id.json`` used directory-listing order, which is arbitrary; sorting by name gives
the same role (a fixed classifier index per type) with an order anyone can reproduce.
"""

from __future__ import annotations

from typing import Iterable

import numpy as np


def type_ids(types: Iterable[str]) -> dict[str, int]:
    """``{type: id}`` with ids 0..K-1 in sorted name order over the distinct ``types``."""
    return {name: i for i, name in enumerate(sorted({str(t) for t in types}))}


def encode(types: np.ndarray, mapping: dict[str, int]) -> np.ndarray:
    """(N,) int32 ids of the type names (vectorized); a name missing from ``mapping`` is an error."""
    names = np.asarray(sorted(mapping), dtype=object)
    arr = np.asarray(types, dtype=object)
    pos = np.searchsorted(names, arr)
    pos = np.clip(pos, 0, max(len(names) - 1, 0))
    if len(arr) and (len(names) == 0 or not np.all(names[pos] == arr)):
        missing = sorted(set(arr.tolist()) - set(mapping))
        raise KeyError(f"scenario types without an id: {missing[:5]}")
    ids = np.asarray([mapping[n] for n in names], np.int32) if len(names) else np.zeros(0, np.int32)
    return ids[pos] if len(arr) else np.zeros(0, np.int32)

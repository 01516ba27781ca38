"""nuPlan tokens: BLOBs in SQLite, lowercase hex strings in Python and Parquet.

Real logs use 8-byte tokens (16 hex characters); the devkit's test generator writes 4-byte
ones. Nothing here assumes a length when reading.
"""

from __future__ import annotations

import hashlib
from typing import Iterable, Optional

TOKEN_BYTES = 8  # real nuPlan logs: BLOB(8), 16 hex characters


def to_hex(blob: Optional[bytes]) -> Optional[str]:
    """SQLite BLOB -> lowercase hex string (None stays None)."""
    return None if blob is None else bytes(blob).hex()


def to_blob(token: Optional[str]) -> Optional[bytes]:
    """Hex string -> bytes for SQLite (None stays None). Raises ValueError on bad hex."""
    return None if token is None else bytes.fromhex(token)


def derive_tokens(namespace: str, table: str, indices: Iterable[int], nbytes: int = TOKEN_BYTES) -> list[str]:
    """Deterministic tokens: a hash of (namespace, table, index).

    The synthetic world names every row this way, so the same seed gives the same bytes and
    tokens never collide across logs (the namespace is the log name).
    """
    prefix = f"{namespace}/{table}/".encode()
    return [hashlib.blake2b(prefix + str(i).encode(), digest_size=nbytes).hexdigest() for i in indices]

"""Task functions for the executor tests: top-level, so both engines can pickle them by name."""

from __future__ import annotations

import os
import signal
from pathlib import Path

from cafe_ad.stages.extract import _read_one


def square(x: int) -> int:
    return x * x


def scaled(factor: int, x: int) -> int:
    return factor * x


def fail_on_three(marker_dir: str, x: int) -> int:
    """Raises for x == 3 on every attempt; counts its attempts in a file per input."""
    tally = Path(marker_dir) / f"attempts-{x}"
    with tally.open("a") as fh:
        fh.write(".")
    if x == 3:
        raise ValueError(f"input {x} is bad")
    return x


def die_once(marker_dir: str, x: int) -> int:
    """Kills its own process on the first attempt of x == 1 (a marker file remembers it)."""
    marker = Path(marker_dir) / f"died-{x}"
    if x == 1 and not marker.exists():
        marker.write_text(str(os.getpid()))
        os.kill(os.getpid(), signal.SIGKILL)
    return x + 100


def attempts(marker_dir: str, x: int) -> int:
    tally = Path(marker_dir) / f"attempts-{x}"
    return len(tally.read_text()) if tally.exists() else 0


def extract_or_raise(context, path: Path):
    """The extract stage's task, except that log-b raises (a bug outside its format handling)."""
    if Path(path).name == "log-b.db":
        raise RuntimeError(f"{path}: injected failure")
    return _read_one(context, path)  # the stage's own, bound before a test patches the stage

"""What a process reads of ``params.yaml``, recorded for the check that each DVC stage declares it.

DVC reruns a stage when one of the params it *declares* changes; a value the stage reads but does
not declare goes stale silently. With ``CAFE_AD_PARAMS_TRACE=<file>`` set, ``config.read_yaml``
returns a ``TracedParams`` mapping: every leaf value read is appended to ``<file>`` by its dotted
key, and a mapping read whole (iterated, as ``from_mapping`` does) by its own key, one JSON line
``{"argv": ..., "key": ...}`` each, per process, without repeats. ``argv`` is the command line
of the first traced process of the tree (a stage), which its children (loader workers, notebook
kernels) inherit, so their reads count as the stage's. The end-to-end test runs ``dvc repro``
with it and compares each stage's keys with the params dvc.lock records for it.
"""

from __future__ import annotations

import json
import os
import sys
from typing import Any, Iterator

TRACE_ENV = "CAFE_AD_PARAMS_TRACE"
_ARGV_ENV = "CAFE_AD_PARAMS_TRACE_ARGV"

if os.environ.get(TRACE_ENV):  # at import, before the stage starts any child process
    os.environ.setdefault(_ARGV_ENV, " ".join(sys.argv))

_seen: set[str] = set()


def _record(key: str) -> None:
    if not key or key in _seen:
        return
    _seen.add(key)
    with open(os.environ[TRACE_ENV], "a", encoding="utf-8") as f:  # one short line: atomic append
        f.write(json.dumps({"argv": os.environ.get(_ARGV_ENV, " ".join(sys.argv)), "key": key}) + "\n")


class TracedParams(dict):
    """A params mapping that records what is read of it (see the module docstring)."""

    def __init__(self, data: dict, prefix: str = ""):
        super().__init__(data)
        self._prefix = prefix

    def _key(self, key: str) -> str:
        return f"{self._prefix}{key}"

    def __getitem__(self, key: str) -> Any:
        value = super().__getitem__(key)
        if isinstance(value, dict):
            return TracedParams(value, f"{self._key(key)}.")
        _record(self._key(key))
        return value

    def get(self, key: str, default: Any = None) -> Any:
        return self[key] if key in self else default

    def _whole(self) -> None:
        _record(self._prefix.rstrip("."))

    def __iter__(self) -> Iterator[str]:
        self._whole()
        return super().__iter__()

    def keys(self):
        self._whole()
        return super().keys()

    def items(self):
        self._whole()
        return super().items()

    def values(self):
        self._whole()
        return super().values()


def traced(data: dict) -> dict:
    """``data`` as it is, or traced when ``CAFE_AD_PARAMS_TRACE`` is set."""
    return TracedParams(data) if os.environ.get(TRACE_ENV) else data


def uncovered(read: set[str], declared: set[str]) -> set[str]:
    """The keys of ``read`` that no declared param covers (``d`` covers ``d`` and ``d.*``)."""
    return {k for k in read if not any(k == d or k.startswith(f"{d}.") for d in declared)}


def plain(value: Any) -> Any:
    """``value`` with every traced mapping in it turned back into a plain dict (recorded as read
    whole), so that no ``TracedParams`` leaves the loader: configurations are pickled into
    checkpoints and ``dataclasses.asdict`` keeps a dict's own type."""
    if isinstance(value, TracedParams):
        return {k: plain(v) for k, v in value.items()}
    if isinstance(value, dict):
        return {k: plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return type(value)(plain(v) for v in value)
    return value

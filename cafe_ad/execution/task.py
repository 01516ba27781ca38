"""What runs inside a worker: the caller's function, with any exception turned into a value.

An exception comes back as ``Raised`` (its type, message and formatted traceback as text), so
every engine hands the driver the same thing and the driver alone decides about retries.
"""

from __future__ import annotations

import traceback
from dataclasses import dataclass
from typing import Any, Callable


@dataclass(frozen=True)
class Raised:
    """A task attempt that did not return: ``error_type`` 'WorkerDied' when its process died."""

    error_type: str
    message: str
    traceback: str


WORKER_DIED = "WorkerDied"


def call_task(fn: Callable, context: Any, item: Any) -> Any:
    """``fn(item)``, or ``fn(context, item)`` when the stage gave a shared context; Raised on error."""
    try:
        return fn(item) if context is None else fn(context, item)
    except Exception as err:  # noqa: BLE001 - a failing task is the driver's to retry or ledger
        return Raised(type(err).__name__, str(err), traceback.format_exc())

"""The failure ledger: the tasks that failed after their retries, and whether the stage goes on.

A stage's ledger is ``<its output folder>/task_failures.json``; it is written when a task
failed and removed when a rerun has none, so a stale ledger never outlives its failures. When
the failed share passes ``executor.max_failure_share`` the ledger is still written, then
``TaskFailuresError`` names the failed inputs and the stage exits non-zero.
"""

from __future__ import annotations

import logging
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Optional

from cafe_ad.io import write_json
from cafe_ad.outputs import TASK_LEDGER_FILE

log = logging.getLogger(__name__)

LEDGER_FILE = TASK_LEDGER_FILE
TRACEBACK_LINES = 12  # the tail kept per failure: enough for the raising frames, not a whole dump
NAMED_IN_ERROR = 10  # failed inputs listed in the exception message (the ledger has them all)


@dataclass(frozen=True)
class TaskFailure:
    """One task that failed on its every attempt.

    Attributes:
        key: the input, as the stage names it (a log file, a shard job, a scenario token).
        error_type: the exception's class name, or 'WorkerDied' when the process running it died.
        message: the exception's message. traceback: the last lines of its traceback.
        attempts: how many times it ran (1 + the retries it got).
    """

    key: str
    error_type: str
    message: str
    traceback: str
    attempts: int


def traceback_tail(text: str) -> str:
    return "\n".join(text.rstrip("\n").splitlines()[-TRACEBACK_LINES:])


class TaskFailuresError(RuntimeError):
    """More tasks failed than ``executor.max_failure_share`` allows; names them."""

    def __init__(self, label: str, failures: list[TaskFailure], total: int, allowed: float, ledger: Optional[Path]):
        keys = [f.key for f in failures]
        shown = ", ".join(keys[:NAMED_IN_ERROR]) + (
            f" and {len(keys) - NAMED_IN_ERROR} more" if len(keys) > NAMED_IN_ERROR else ""
        )
        where = f"; ledger: {ledger}" if ledger is not None else ""
        super().__init__(
            f"{label}: {len(failures)} of {total} task(s) failed (share {len(failures) / total:.3f} > "
            f"executor.max_failure_share {allowed}): {shown}{where}"
        )
        self.failures = failures


@dataclass
class Outcome:
    """What ``run_tasks`` returns.

    Attributes:
        results: one entry per input, in input order; None for a failed input (and for every
            input when the caller consumed the results through ``on_result``).
        failures: the ledger, in input order.
    """

    results: list[Any]
    failures: list[TaskFailure] = field(default_factory=list)

    @property
    def failed_share(self) -> float:
        return len(self.failures) / len(self.results) if self.results else 0.0


def settle(outcome: Outcome, label: str, max_share: float, ledger: Optional[Path]) -> None:
    """Write (or clear) the ledger; raise TaskFailuresError above the allowed failure share."""
    if ledger is not None:
        if outcome.failures:
            write_json(
                ledger,
                {
                    "stage": label,
                    "tasks": len(outcome.results),
                    "failed": len(outcome.failures),
                    "max_failure_share": max_share,
                    "failures": [asdict(f) for f in outcome.failures],
                },
            )
        elif ledger.exists():
            ledger.unlink()
    for f in outcome.failures:
        log.warning("%s: %s failed after %d attempt(s): %s: %s", label, f.key, f.attempts, f.error_type, f.message)
    if outcome.failed_share > max_share:
        raise TaskFailuresError(label, outcome.failures, len(outcome.results), max_share, ledger)

"""``run_tasks``: map a function over a stage's inputs with the configured engine.

The driver loop is the same for every engine: at most ``capacity`` tasks in flight, a task that
raised or whose worker died is resubmitted until it has had ``1 + max_retries`` attempts, then
ledgered and skipped; results come back in input order (to ``on_result`` as soon as every
earlier input is settled, so a stage can stream them to disk); one progress bar per stage
counts completed, failed and running tasks.
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any, Callable, Optional, Sequence

from tqdm import tqdm

from cafe_ad.execution.config import ExecutorConfig
from cafe_ad.execution.ledger import Outcome, TaskFailure, settle, traceback_tail
from cafe_ad.execution.task import Raised

log = logging.getLogger(__name__)


def _engine(fn: Callable, context: Any, cfg: ExecutorConfig, workers: int, n: int, fresh: bool):
    if cfg.kind == "ray":
        from cafe_ad.execution.ray_backend import RayTasks  # ray is imported only here

        return RayTasks(fn, context, cfg)
    from cafe_ad.execution.local import InProcess, ProcessPool

    if workers <= 1 or n <= 1:
        return InProcess(fn, context)
    return ProcessPool(fn, context, min(workers, n), fresh)


class _Progress:
    def __init__(self, label: str, total: int, unit: str, enabled: bool):
        self.bar = tqdm(total=total, desc=label, unit=unit, disable=not enabled)
        self.ok = self.failed = 0

    def show(self, running: int, ok: Optional[bool] = None) -> None:
        if ok is not None:
            self.ok, self.failed = self.ok + ok, self.failed + (not ok)
            self.bar.update(1)
        self.bar.set_postfix_str(f"completed={self.ok} failed={self.failed} running={running}", refresh=False)


def run_tasks(
    fn: Callable,
    inputs: Sequence[Any],
    cfg: ExecutorConfig,
    workers: int,
    label: str,
    *,
    context: Any = None,
    keys: Optional[Sequence[str]] = None,
    ledger: Optional[Path] = None,
    on_result: Optional[Callable[[int, Any, Optional[TaskFailure]], None]] = None,
    progress: bool = True,
    unit: str = "task",
    fresh_workers: bool = False,
) -> Outcome:
    """Run ``fn(item)`` (``fn(context, item)`` with a context) for every input.

    Args:
        fn: a top-level (picklable) function; inputs and results must pickle and stay small.
        workers: local processes (<= 1: this process); Ray uses the cluster's CPUs instead.
        label: the stage's name, in the progress bar, the log and the errors.
        context: one object every task shares (held once: in the forked workers' memory, in
            Ray's object store; not pickled into every task).
        keys: how the ledger names each input (default: ``str(input)``).
        ledger: the failure ledger's path (None: no ledger file, the share check still applies).
        on_result: called as ``on_result(index, result, failure)`` in input order (result None
            and the ledger entry as ``failure`` for a failed input, else failure None); the
            results are then not kept in the Outcome.
        fresh_workers: local pool workers start empty (spawn) and are recycled, for tasks that
            gather memory (fn, context and inputs must then pickle); Ray's workers are its own.
    Raises: TaskFailuresError when the failed share passes ``cfg.max_failure_share``.
    """
    inputs = list(inputs)
    n = len(inputs)
    names = [str(k) for k in (keys if keys is not None else inputs)]
    results: list[Any] = [None] * n
    attempts = [0] * n
    failures: dict[int, TaskFailure] = {}
    settled: dict[int, Any] = {}  # finished, waiting for an earlier input before on_result
    engine = _engine(fn, context, cfg, workers, n, fresh_workers) if n else None  # first: Ray logs while it starts
    bar = _Progress(label, n, unit, progress)
    queue = list(range(n - 1, -1, -1))  # next input at the end
    in_flight, emitted = 0, 0
    try:
        while queue or in_flight:
            while queue and in_flight < engine.capacity:
                i = queue.pop()
                attempts[i] += 1
                engine.submit(i, inputs[i])
                in_flight += 1
            bar.show(min(in_flight, engine.slots))
            for i, res in engine.wait():
                in_flight -= 1
                if isinstance(res, Raised):
                    if attempts[i] <= cfg.max_retries:
                        log.info(
                            "%s: %s attempt %d failed (%s: %s), retrying",
                            label,
                            names[i],
                            attempts[i],
                            res.error_type,
                            res.message,
                        )
                        queue.append(i)
                        continue
                    failures[i] = TaskFailure(
                        names[i], res.error_type, res.message, traceback_tail(res.traceback), attempts[i]
                    )
                    res = None
                bar.show(min(in_flight, engine.slots), ok=i not in failures)
                if on_result is None:
                    results[i] = res
                    continue
                settled[i] = res
                while emitted in settled:
                    on_result(emitted, settled.pop(emitted), failures.get(emitted))
                    emitted += 1
    finally:
        if engine is not None:
            engine.close()
        bar.bar.close()
    outcome = Outcome(results, [failures[i] for i in sorted(failures)])
    settle(outcome, label, cfg.max_failure_share, ledger)
    return outcome

"""The ``local`` engine: this process when ``workers <= 1``, else a pool of forked processes.

Fork, as the stages always used: the shared context (a planner factory, a feature config) is
inherited by the workers, never pickled, so closures work. ``fresh`` workers (synth) are
spawned instead, with nothing inherited, and replaced every ``TASKS_PER_FRESH_WORKER`` tasks. A worker that dies breaks the whole
pool; the tasks then in flight (at most ``workers``, the driver never queues more) come back as
'WorkerDied' attempts and a fresh pool takes their retries.
"""

from __future__ import annotations

import logging
import multiprocessing as mp
import sys
from collections import deque
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import Any, Callable

from cafe_ad.execution.task import WORKER_DIED, Raised, call_task

log = logging.getLogger(__name__)

_CONTEXT: Any = None  # per worker process, set by the pool's initializer
# fresh workers are replaced after this many tasks: bounds the memory a long run's workers gather
TASKS_PER_FRESH_WORKER = 50


class InProcess:
    """Runs each task when the driver waits for it (lazily: results stream, memory stays flat)."""

    def __init__(self, fn: Callable, context: Any):
        self.fn, self.context = fn, context
        self.slots = self.capacity = 1
        self.queue: deque[tuple[int, Any]] = deque()

    def submit(self, index: int, item: Any) -> None:
        self.queue.append((index, item))

    def wait(self) -> list[tuple[int, Any]]:
        index, item = self.queue.popleft()
        return [(index, call_task(self.fn, self.context, item))]

    def close(self) -> None:
        self.queue.clear()


def _init(context: Any) -> None:
    global _CONTEXT
    _CONTEXT = context
    if "torch" in sys.modules:  # learned planners: one intra-op thread per worker, no oversubscription
        sys.modules["torch"].set_num_threads(1)


def _pool_call(fn: Callable, item: Any) -> Any:
    return call_task(fn, _CONTEXT, item)


class ProcessPool:
    """A fork-context ProcessPoolExecutor of ``workers`` processes, rebuilt when one dies."""

    def __init__(self, fn: Callable, context: Any, workers: int, fresh: bool):
        self.fn, self.context = fn, context
        self.slots = self.capacity = workers
        self.fresh = fresh or not sys.platform.startswith("linux")
        self.ctx = mp.get_context("spawn" if self.fresh else "fork")
        self.pool = self._pool()
        self.futures: dict[Future, int] = {}

    def _pool(self) -> ProcessPoolExecutor:
        recycle = {"max_tasks_per_child": TASKS_PER_FRESH_WORKER} if self.fresh else {}
        return ProcessPoolExecutor(
            self.slots, mp_context=self.ctx, initializer=_init, initargs=(self.context,), **recycle
        )

    def submit(self, index: int, item: Any) -> None:
        self.futures[self.pool.submit(_pool_call, self.fn, item)] = index

    def wait(self) -> list[tuple[int, Any]]:
        done, _ = wait(self.futures, return_when=FIRST_COMPLETED)
        out, broken = [], False
        for fut in done:
            index = self.futures.pop(fut)
            err = fut.exception()
            if isinstance(err, BrokenProcessPool):
                broken = True
                out.append((index, Raised(WORKER_DIED, str(err), "")))
            elif err is not None:  # the result did not pickle back, or the like
                out.append((index, Raised(type(err).__name__, str(err), "")))
            else:
                out.append((index, fut.result()))
        if broken:  # every task still in the dead pool is charged an attempt
            log.warning("a worker process died; restarting the pool (%d task(s) in flight)", len(self.futures))
            out += [(i, Raised(WORKER_DIED, "a worker process of the pool died", "")) for i in self.futures.values()]
            self.futures.clear()
            self.pool.shutdown(wait=False, cancel_futures=True)
            self.pool = self._pool()
        return out

    def close(self) -> None:
        self.pool.shutdown(wait=True, cancel_futures=True)
        self.futures.clear()

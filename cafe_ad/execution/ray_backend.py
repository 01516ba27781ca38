"""The ``ray`` engine: one Ray task per input, on a cluster (``address`` / RAY_ADDRESS) or a local Ray.

Imported only when ``executor.kind`` is 'ray'. The shared context goes into the object store
once (``ray.put``) and each task gets its reference; tasks return what the stage's function
returns (paths, counts, small tables), never the logs or feature tensors themselves. Ray's own
retries are off: the driver retries (exceptions and dead workers alike) and counts the attempts
for the ledger. Tasks run in the driver's working directory, where the stages' relative paths
point (on a cluster that folder must be shared).
"""

from __future__ import annotations

import logging
import os
from typing import Any, Callable

from cafe_ad.execution.config import ExecutorConfig
from cafe_ad.execution.task import Raised, call_task

log = logging.getLogger(__name__)

QUEUE_PER_CPU = 2  # tasks queued per cluster CPU: keeps every CPU busy, the driver's ray.wait list short


def _ray_task(fn: Callable, context: Any, item: Any, cwd: str) -> Any:
    if os.getcwd() != cwd and os.path.isdir(cwd):
        os.chdir(cwd)
    return call_task(fn, context, item)


def _import_ray():
    try:
        import ray
    except ImportError as err:
        raise ImportError(
            "executor.kind is 'ray' but the ray package is not installed: pip install ray==2.60.0 "
            "(or the project's dev extra), or set executor.kind: local"
        ) from err
    return ray


class RayTasks:
    """Submits ``fn`` as Ray tasks; starts (and later stops) a local Ray when none is running."""

    def __init__(self, fn: Callable, context: Any, cfg: ExecutorConfig):
        ray = self.ray = _import_ray()
        self.owned = False
        if not ray.is_initialized():
            address = cfg.ray_address()
            extra = {} if address else {"num_cpus": cfg.num_cpus}
            log.info("ray: %s", f"joining {address}" if address else "starting a local Ray")
            ray.init(address=address, include_dashboard=False, logging_level=logging.WARNING, **extra)
            self.owned = True
        self.slots = max(1, int(ray.cluster_resources().get("CPU", 1)))
        self.capacity = QUEUE_PER_CPU * self.slots
        self.fn, self.cwd = fn, os.getcwd()
        self.context = ray.put(context)
        self.remote = ray.remote(max_retries=0, retry_exceptions=False)(_ray_task)
        self.refs: dict[Any, int] = {}

    def submit(self, index: int, item: Any) -> None:
        self.refs[self.remote.remote(self.fn, self.context, item, self.cwd)] = index

    def wait(self) -> list[tuple[int, Any]]:
        ready, _ = self.ray.wait(list(self.refs), num_returns=1)
        rest = [r for r in self.refs if r not in ready]
        more = self.ray.wait(rest, num_returns=len(rest), timeout=0)[0] if rest else []
        out = []
        for ref in [*ready, *more]:
            index = self.refs.pop(ref)
            try:
                out.append((index, self.ray.get(ref)))
            except self.ray.exceptions.RayError as err:  # the worker died (killed, out of memory), or the like
                out.append((index, Raised(type(err).__name__, str(err).strip().splitlines()[0], str(err))))
        return out

    def close(self) -> None:
        for ref in self.refs:
            self.ray.cancel(ref, force=True)
        self.refs.clear()
        if self.owned:
            self.ray.shutdown()

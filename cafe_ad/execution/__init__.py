"""One way to fan a stage's work out: ``run_tasks`` over a local process pool or Ray.

``config`` reads params.yaml's ``executor:`` section, ``ledger`` holds what failed and decides
whether the stage goes on, ``run`` is the driver loop (retries, order, progress), ``local`` and
``ray_backend`` are the two engines (the second imported only when chosen).
"""

from cafe_ad.execution.config import ExecutorConfig, load_executor_config, unchecked_local
from cafe_ad.execution.ledger import LEDGER_FILE, Outcome, TaskFailure, TaskFailuresError
from cafe_ad.execution.run import run_tasks

__all__ = [
    "LEDGER_FILE",
    "ExecutorConfig",
    "Outcome",
    "TaskFailure",
    "TaskFailuresError",
    "load_executor_config",
    "run_tasks",
    "unchecked_local",
]

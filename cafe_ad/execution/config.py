"""The ``executor:`` section of params.yaml: which engine runs the stages' fanned-out tasks.

Every default lives in params.yaml; this module declares names and types only.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

from cafe_ad.config import DEFAULT_PARAMS, load_section

KINDS = ("local", "ray")


@dataclass(frozen=True)
class ExecutorConfig:
    """How a stage's tasks (one log, one shard job, one scenario) are run.

    Attributes:
        kind: 'local' (this process, or a local process pool of the stage's ``workers``) or
            'ray' (one Ray task per input; never imported under 'local').
        address: the Ray cluster to join; None reads RAY_ADDRESS, and without it a local Ray is
            started for the stage.
        max_retries: extra attempts of a task that raised or whose worker died.
        max_failure_share: the share of tasks that may fail (after their retries) before the
            stage fails; the failures below it are written to the stage's failure ledger.
        num_cpus: CPUs of a local Ray (None: all of them); ignored when joining a cluster.
    """

    kind: str
    address: Optional[str]
    max_retries: int
    max_failure_share: float
    num_cpus: Optional[int]

    def validate(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"kind must be one of {', '.join(KINDS)}, got {self.kind!r}")
        if self.max_retries < 0:
            raise ValueError("max_retries must be >= 0")
        if not 0.0 <= self.max_failure_share <= 1.0:
            raise ValueError("max_failure_share must be in [0, 1]")
        if self.num_cpus is not None and self.num_cpus < 1:
            raise ValueError("num_cpus must be >= 1 or null")

    def ray_address(self) -> Optional[str]:
        """The cluster to join: the params' address, else RAY_ADDRESS, else None (start one)."""
        return self.address or os.environ.get("RAY_ADDRESS") or None


def load_executor_config(params: Path = DEFAULT_PARAMS) -> ExecutorConfig:
    return load_section(ExecutorConfig, "executor", params)


def unchecked_local() -> ExecutorConfig:
    """What library callers without a params file get (tests, benchmarks, notebooks): the local
    engine, no retries, every failure tolerated, i.e. a stage's parallel map as it always was.
    Not a default of the setting: the stages always pass params.yaml's ``executor``."""
    return ExecutorConfig(kind="local", address=None, max_retries=0, max_failure_share=1.0, num_cpus=None)

"""The one error type for malformed nuPlan-format input: it names the file and the problem."""

from __future__ import annotations

from pathlib import Path


class NuPlanFormatError(ValueError):
    """A log database, map file or data root is missing, unreadable or not in nuPlan's format."""

    def __init__(self, path: Path | str, problem: str):
        self.path = Path(path)
        self.problem = problem
        super().__init__(f"{self.path}: {problem}")

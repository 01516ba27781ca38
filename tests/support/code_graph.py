"""The project's static import graph, file by file, for the tests that check what a fingerprint or a
dvc.yaml stage declares as its code against what that code imports.

Only ``import cafe_ad...`` and ``from cafe_ad... import ...`` count (the code has no relative or
string imports outside the CLI's dispatch, which is plumbing). Plumbing modules are neither
required nor followed: they read params, write files or run tasks, and do not shape what a stage
writes (the params themselves are declared, and their tests pin the rest).
"""

from __future__ import annotations

import ast
import functools
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
PACKAGE = "cafe_ad"
PLUMBING = frozenset(
    {"cafe_ad.cli", "cafe_ad.config", "cafe_ad.io", "cafe_ad.outputs", "cafe_ad.execution", "cafe_ad.params_trace"}
)


def module_name(path: Path) -> str:
    """'cafe_ad.sim.runner' for cafe_ad/sim/runner.py, 'cafe_ad.sim' for its __init__.py."""
    parts = path.relative_to(REPO).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def module_file(name: str) -> Path | None:
    """The file that defines module ``name`` (a plain module's, a package's __init__.py), None when
    ``name`` is not a module (an attribute: ``from cafe_ad.geometry import wrap``)."""
    base = REPO.joinpath(*name.split("."))
    for candidate in (base.with_suffix(".py"), base / "__init__.py"):
        if candidate.is_file():
            return candidate
    return None


def is_plumbing(name: str) -> bool:
    return any(name == p or name.startswith(p + ".") for p in PLUMBING)


@functools.cache
def imported_files(path: Path) -> frozenset[Path]:
    """The project files ``path`` imports: each named module, and each name imported from a
    package that is a sub-module of it (parsed once per file for all the tests of a session)."""
    names = set()
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.ImportFrom) and node.level == 0 and (node.module or "").startswith(PACKAGE):
            names.add(node.module)
            names |= {f"{node.module}.{a.name}" for a in node.names}
        elif isinstance(node, ast.Import):
            names |= {a.name for a in node.names if a.name.split(".")[0] == PACKAGE}
    found = set()
    for name in names:
        if is_plumbing(name):
            continue
        # importing a.b.c runs a/__init__.py and a/b/__init__.py too
        parts = name.split(".")
        for n in range(2, len(parts) + 1):
            f = module_file(".".join(parts[:n]))
            if f is not None:
                found.add(f)
    return frozenset(found)


def closure(start: list[Path]) -> set[Path]:
    """Every project file reached from ``start`` through imports (``start`` included), plumbing
    left out and not followed."""
    seen: set[Path] = set()
    todo = [p for p in start if not is_plumbing(module_name(p))]
    while todo:
        f = todo.pop()
        if f in seen:
            continue
        seen.add(f)
        todo += sorted(imported_files(f) - seen)
    return seen


def top_level(path: Path) -> str:
    """The unit a fingerprint names for a file: its top-level package or plain module."""
    return ".".join(module_name(path).split(".")[:2])

"""The package layers of cafe_ad/, read from the source's imports (ast; nothing is imported).

Layers, lowest first; a package may import from its own layer and the layers below, never above:

0. ground floor: ``config`` (with ``params_trace``), ``io``, ``geometry``, ``constants``, ``idm``, ``outputs``, ``execution`` (no project imports
   above them: file formats, parameter loading, plane geometry, time units, the IDM law, running tasks local or on Ray)
1. ``nuplan`` (the nuPlan formats: logs, maps, schema)
2. ``scenarios``, ``curation``, ``features``, ``synth``, ``sim``, ``model``, ``training`` (the domain)
3. ``analysis``, ``browse``, ``db`` (reading the pipeline's outputs)
4. ``stages``, ``cli`` (the DVC stages and the command line that wires everything)

Within a layer, packages may import each other but the arrows must not close a cycle. The stage
modules do not import one another either: what two stages share lives in a lower layer.
Every module is counted, imports inside functions included (a lazy import is still an arrow).
"""

from __future__ import annotations

import ast
from pathlib import Path

PKG = Path(__file__).resolve().parents[1] / "cafe_ad"
LAYERS: tuple[frozenset[str], ...] = (
    frozenset({"config", "params_trace", "io", "geometry", "constants", "idm", "outputs", "execution", "__init__"}),
    frozenset({"nuplan"}),
    frozenset({"scenarios", "curation", "features", "synth", "sim", "model", "training"}),
    frozenset({"analysis", "browse", "db"}),
    frozenset({"stages", "cli"}),
)
LAYER_OF = {name: k for k, names in enumerate(LAYERS) for name in names}


def _module_name(path: Path) -> str:
    rel = path.relative_to(PKG.parent).with_suffix("")
    parts = rel.parts[:-1] if rel.name == "__init__" else rel.parts
    return ".".join(parts)


def _imports(path: Path) -> set[str]:
    """Absolute names of the cafe_ad modules ``path`` imports (relative imports resolved)."""
    here = _module_name(path).split(".")
    package = here if path.name == "__init__.py" else here[:-1]
    out = set()
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[: len(package) - node.level + 1]
                name = ".".join(base + ([node.module] if node.module else []))
            else:
                name = node.module or ""
            out.add(name)
            # `from cafe_ad import db` names a module, not an attribute
            out.update(f"{name}.{a.name}" for a in node.names if name == "cafe_ad")
    return {n for n in out if n.split(".")[0] == "cafe_ad" and n != "cafe_ad"}


def _top(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "__init__"


MODULES = {_module_name(p): _imports(p) for p in sorted(PKG.rglob("*.py"))}


def _package_arrows() -> dict[tuple[str, str], list[str]]:
    """(from package, to package) -> the importing module names."""
    arrows: dict[tuple[str, str], list[str]] = {}
    for mod, names in MODULES.items():
        for name in names:
            a, b = _top(mod), _top(name)
            if a != b:
                arrows.setdefault((a, b), []).append(f"{mod} -> {name}")
    return arrows


def test_every_package_has_a_layer():
    unplaced = sorted({_top(m) for m in MODULES} - set(LAYER_OF))
    assert not unplaced, f"place these cafe_ad packages in a layer of tests/test_layers.py: {unplaced}"


def test_no_import_goes_up_a_layer():
    up = [
        line
        for (a, b), lines in _package_arrows().items()
        if LAYER_OF.get(b, 99) > LAYER_OF.get(a, 99)
        for line in lines
    ]
    assert not up, "imports from a lower layer to a higher one:\n" + "\n".join(sorted(up))


def _cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One cycle of ``graph`` as a node list (first node repeated at the end), or None."""
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        stack.append(node)
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == 1:
                return stack[stack.index(nxt) :] + [nxt]
            if nxt not in state and (found := visit(nxt)):
                return found
        stack.pop()
        state[node] = 2
        return None

    for node in sorted(graph):
        if node not in state and (found := visit(node)):
            return found
    return None


def test_no_cycle_between_packages():
    graph: dict[str, set[str]] = {}
    for a, b in _package_arrows():
        graph.setdefault(a, set()).add(b)
    cycle = _cycle(graph)
    arrows = _package_arrows()
    assert cycle is None, (
        "package import cycle "
        + " -> ".join(cycle)
        + ":\n"
        + "\n".join(line for a, b in zip(cycle[:-1], cycle[1:]) for line in arrows[(a, b)])
    )


def test_the_cycle_finder_finds_one():
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert _cycle({"a": {"b", "c"}, "b": {"c"}}) is None


def test_stages_do_not_import_each_other():
    shared = [
        f"{mod} -> {name}"
        for mod, names in MODULES.items()
        if mod.startswith("cafe_ad.stages.")
        for name in names
        if name.startswith("cafe_ad.stages.") and name != mod
    ]
    assert not shared, "stage modules importing other stage modules:\n" + "\n".join(sorted(shared))

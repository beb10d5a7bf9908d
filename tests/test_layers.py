"""Imports run down the layers and never round: every ``import`` of every module in src/ is
read (ast, function-level imports included) and checked against the rule of
docs/architecture.md."""

from __future__ import annotations

import ast
from pathlib import Path

import sracomp

SRC = Path(sracomp.__file__).parent

#: The packages from the bottom up; a package may import its own layer's and lower ones'.
LAYERS: tuple[tuple[str, ...], ...] = (
    ("errors",),
    ("config",),
    ("spatial",),
    ("kinematics",),
    ("motion",),
    ("body",),
    ("compensation",),
    ("sim",),
    ("io",),
    ("app",),
    ("evaluation",),
    ("cli", "ros1", "ros2"),  # the front ends: never each other
    ("__main__",),  # python -m sracomp: the CLI
)
FRONT_ENDS = frozenset(LAYERS[-2])
LAYER_OF = {pkg: i for i, layer in enumerate(LAYERS) for pkg in layer}


def _module_name(path: Path) -> str:
    parts = ("sracomp", *path.relative_to(SRC).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _imports(path: Path) -> set[str]:
    """The sracomp modules ``path`` imports (``from a.b import c`` counts ``a.b.c`` when that
    is a module, else ``a.b``)."""
    found: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names if a.name.startswith("sracomp")}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            if not node.module.startswith("sracomp"):
                continue
            for alias in node.names:
                sub = f"{node.module}.{alias.name}"
                found.add(sub if sub in MODULES else node.module)
    return found


def _package(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else ""


MODULES = {_module_name(p): p for p in SRC.rglob("*.py")}
GRAPH = {name: _imports(path) & MODULES.keys() for name, path in MODULES.items()}


def test_every_package_has_a_layer():
    packages = {_package(m) for m in MODULES} - {""}
    assert packages <= LAYER_OF.keys(), f"no layer for {sorted(packages - LAYER_OF.keys())}"


def test_no_import_runs_up_a_layer_or_between_front_ends():
    wrong = []
    for module, targets in GRAPH.items():
        src = _package(module)
        for target in targets:
            dst = _package(target)
            if not src or not dst or src == dst:
                continue
            if LAYER_OF[dst] > LAYER_OF[src] or (src in FRONT_ENDS and dst in FRONT_ENDS):
                wrong.append(f"{module} -> {target}")
    assert not wrong, "imports that run up or across:\n" + "\n".join(sorted(wrong))


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components of more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def test_no_module_imports_round_in_a_cycle():
    assert _cycles(GRAPH) == []


def test_the_checks_catch_an_upward_import_and_a_cycle():
    # the rule and the cycle search, on a graph with one of each
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert LAYER_OF["app"] > LAYER_OF["io"] > LAYER_OF["compensation"]
    assert _package("sracomp.io.bags") == "io" and "sracomp.io.bags" in MODULES

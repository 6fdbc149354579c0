"""The orchestrator's structure: no import circle anywhere, no private name reached from outside.

`make lint` runs import-linter's layers contract (pyproject.toml): a layer imports only the ones
below it. This test holds every module, inside a layer too, to no circle at all, counting
imports inside functions (grimp reads them all), and checks that no module imports another's
private names.
"""

from __future__ import annotations

import ast
from pathlib import Path

import grimp

SRC = Path(__file__).resolve().parents[1] / "src" / "orchestrator"


def circles(edges: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan's algorithm)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in edges.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            scc = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                scc.append(w)
                if w == v:
                    break
            if len(scc) > 1:
                found.append(sorted(scc))

    for v in sorted(edges):
        if v not in index:
            visit(v)
    return found


def test_the_circle_finder_finds_a_circle() -> None:
    assert circles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert circles({"a": {"b"}, "b": set()}) == []


def test_no_module_of_the_orchestrator_is_in_an_import_circle() -> None:
    graph = grimp.build_graph("orchestrator")
    edges = {m: set(graph.find_modules_directly_imported_by(m)) for m in graph.modules}
    assert len(edges) > 40  # the whole package was read
    assert circles(edges) == []


def test_no_module_imports_another_modules_private_names() -> None:
    offences = []
    for path in SRC.rglob("*.py"):
        tree = ast.parse(path.read_text(), str(path))
        for node in ast.walk(tree):
            if not isinstance(node, ast.ImportFrom) or not (node.module or "").startswith(
                "orchestrator"
            ):
                continue
            for alias in node.names:
                is_module = (SRC.parent / node.module.replace(".", "/") / alias.name).with_suffix(
                    ".c"
                ).exists()  # a C extension of the same package (cosim/_stepper.c)
                if alias.name.startswith("_") and not is_module:
                    offences.append(f"{path.relative_to(SRC)}:{node.lineno}: {alias.name}")
    assert offences == []

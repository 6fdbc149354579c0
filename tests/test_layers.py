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


def circles(graph: grimp.ImportGraph) -> list[tuple[str, ...]]:
    """Every import ``a -> b`` that closes a circle: a chain of imports leads from ``b`` back to
    ``a``; each circle as that chain, from ``a``."""
    found = []
    for a in sorted(graph.modules):
        for b in sorted(graph.find_modules_directly_imported_by(a)):
            back = graph.find_shortest_chain(importer=b, imported=a)
            if back is not None:
                found.append((a, *back))
    return found


def test_the_circle_finder_finds_a_circle() -> None:
    graph = grimp.ImportGraph()
    for a, b in (("p.a", "p.b"), ("p.b", "p.c"), ("p.c", "p.a"), ("p.d", "p.a")):
        graph.add_import(importer=a, imported=b)
    assert circles(graph) == [
        ("p.a", "p.b", "p.c", "p.a"),
        ("p.b", "p.c", "p.a", "p.b"),
        ("p.c", "p.a", "p.b", "p.c"),
    ]


def test_no_module_of_the_orchestrator_is_in_an_import_circle() -> None:
    graph = grimp.build_graph("orchestrator")
    assert len(graph.modules) > 40  # the whole package was read
    assert circles(graph) == []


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

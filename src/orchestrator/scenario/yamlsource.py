"""YAML loading that remembers where every key and item came from.

PyYAML's composer gives nodes with marks; we construct plain Python data from them and keep a
map from key path (a tuple of keys and list indices) to the 1-based line, so that validation
errors can say ``nedc.yaml:12: fmus.roadload.parameters.kp: ...``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from orchestrator.errors import Problem, ScenarioError

__all__ = ["Source", "load_yaml"]

KeyPath = tuple[Any, ...]


class Source:
    """Parsed YAML data with the line of each key path, and the key paths ``--set`` changed.

    ``problems`` holds what was wrong but did not stop the parse (duplicate keys), so that it is
    reported together with everything else.
    """

    def __init__(
        self,
        file: str,
        data: Any,
        lines: dict[KeyPath, int],
        problems: list[Problem] | None = None,
    ) -> None:
        self.file = file
        self.data = data
        self.lines = lines
        self.problems = problems or []
        self.overrides: dict[KeyPath, str] = {}  # key path -> the --set text that set it

    def line(self, path: KeyPath) -> int | None:
        """Line of ``path``, or of its nearest ancestor that has one."""
        path = tuple(path)
        while path:
            if path in self.lines:
                return self.lines[path]
            path = path[:-1]
        return self.lines.get((), None)

    def problem(self, path: KeyPath, message: str) -> Problem:
        path = tuple(path)
        for n in range(len(path), 0, -1):
            if path[:n] in self.overrides:
                return Problem(f"--set {self.overrides[path[:n]]}", None, dotted(path), message)
        return Problem(self.file, self.line(path), dotted(path), message)


def dotted(path: KeyPath) -> str:
    out = ""
    for p in path:
        if isinstance(p, int):
            out += f"[{p}]"
        else:
            out += ("." if out else "") + str(p)
    return out


_MAX_NODES = 100_000  # aliases can make a short file expand exponentially ("billion laughs")


class _Builder:
    """Builds plain data from composed nodes, recording lines and duplicate keys."""

    def __init__(self, loader: Any) -> None:
        self.loader = loader
        self.lines: dict[KeyPath, int] = {}
        self.problems: list[Problem] = []
        self.nodes = 0

    def build(self, node: yaml.Node, path: KeyPath, active: tuple[int, ...] = ()) -> Any:
        self.nodes += 1
        line = node.start_mark.line + 1
        if self.nodes > _MAX_NODES or id(node) in active:
            raise ScenarioError(
                [Problem(self.loader.name, line, dotted(path), "YAML aliases expand too far")]
            )
        self.lines.setdefault(path, line)
        if isinstance(node, yaml.MappingNode):
            return self._mapping(node, path, active + (id(node),))
        if isinstance(node, yaml.SequenceNode):
            inner = active + (id(node),)
            return [self.build(n, path + (i,), inner) for i, n in enumerate(node.value)]
        return self.loader.construct_object(node, deep=True)

    def _mapping(self, node: yaml.MappingNode, path: KeyPath, active: tuple[int, ...]) -> Any:
        out: dict[Any, Any] = {}
        for key_node, value_node in node.value:
            if not isinstance(key_node, yaml.ScalarNode):
                line = key_node.start_mark.line + 1
                self.problems.append(
                    Problem(self.loader.name, line, dotted(path), "a key must be a plain name")
                )
                continue
            key = self.loader.construct_object(key_node, deep=True)
            key_path = path + (key,)
            if key in out:
                line = key_node.start_mark.line + 1
                first = f"duplicate key (first on line {self.lines.get(key_path)})"
                self.problems.append(Problem(self.loader.name, line, dotted(key_path), first))
                continue
            self.lines[key_path] = key_node.start_mark.line + 1
            out[key] = self.build(value_node, key_path, active)
        return out


def load_yaml(path: str | Path) -> Source:
    path = Path(path)
    name = str(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as e:
        raise ScenarioError([Problem(name, None, "", f"cannot read file ({e.strerror})")]) from None
    except UnicodeDecodeError as e:
        raise ScenarioError(
            [Problem(name, None, "", f"not a UTF-8 text file (byte {e.start}: {e.reason})")]
        ) from None
    return load_yaml_text(text, name)


def load_yaml_text(text: str, name: str) -> Source:
    loader: Any = None
    try:
        loader = yaml.SafeLoader(text)  # its reader already rejects some characters
        loader.name = name
        node = loader.get_single_node()
        builder = _Builder(loader)
        data = {} if node is None else builder.build(node, ())
    except yaml.MarkedYAMLError as e:
        mark = e.problem_mark or e.context_mark
        line = mark.line + 1 if mark else None
        raise ScenarioError([Problem(name, line, "", f"not valid YAML: {e.problem}")]) from None
    except yaml.YAMLError as e:
        raise ScenarioError([Problem(name, None, "", f"not valid YAML: {e}")]) from None
    except RecursionError:
        raise ScenarioError([Problem(name, None, "", "YAML nested too deeply")]) from None
    finally:
        if loader is not None:
            loader.dispose()
    return Source(name, data, builder.lines, builder.problems)

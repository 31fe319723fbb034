"""A scenario file's YAML nodes with their field paths and lines: every check on a value
reports `file:line: field: what is wrong`."""

from __future__ import annotations

import math
from typing import Any, NoReturn
from collections.abc import Sequence

from yaml.constructor import ConstructorError, SafeConstructor
from yaml.nodes import MappingNode, Node, ScalarNode, SequenceNode

from harness.scenario.model import located_error


class Context:
    def __init__(self, source: str):
        self.source = source
        self.constructor = SafeConstructor()

    def construct(self, node: Node) -> Any:
        try:
            return self.constructor.construct_object(node, deep=True)
        except ConstructorError as err:
            mark = err.problem_mark or node.start_mark
            raise located_error(self.source, mark.line + 1, None, f"not valid YAML: {err.problem}") from None


class Field:
    """One value of the file: its node, its field path and the line to report."""

    def __init__(self, ctx: Context, node: Node, path: str, line: int):
        self.ctx, self.node, self.path, self.line = ctx, node, path, line

    def fail(self, message: str, line: int | None = None, path: str | None = None) -> NoReturn:
        raise located_error(self.ctx.source, line or self.line, path if path is not None else (self.path or None),
                            message)

    def child(self, name: str) -> str:
        return f"{self.path}.{name}" if self.path else name

    # what is there
    def value(self) -> Any:
        return self.ctx.construct(self.node)

    @property
    def is_null(self) -> bool:
        return isinstance(self.node, ScalarNode) and self.node.tag == "tag:yaml.org,2002:null"

    def describe(self) -> str:
        if isinstance(self.node, MappingNode):
            return "a mapping"
        if isinstance(self.node, SequenceNode):
            return "a list"
        v = self.value()
        return "null" if v is None else repr(v)

    # structure
    def mapping(self, allowed: Sequence[str], required: Sequence[str] = (), what: str = "") -> dict[str, Field]:
        if not isinstance(self.node, MappingNode):
            self.fail(f"must be a mapping{what or ' with keys ' + ', '.join(allowed)}, got {self.describe()}")
        self.ctx.constructor.flatten_mapping(self.node)  # YAML merge keys (<<)
        out: dict[str, Field] = {}
        for key_node, value_node in self.node.value:
            line = key_node.start_mark.line + 1
            key = self.ctx.construct(key_node) if isinstance(key_node, ScalarNode) else None
            if not isinstance(key, str):
                self.fail(f"keys are names, got {key!r}" if key is not None else "keys are names, got a mapping or list",
                          line=line)
            path = self.child(key)
            if key in out:
                self.fail("duplicate key", line=line, path=path)
            if key not in allowed:
                self.fail(f"unknown key; allowed: {', '.join(allowed)}", line=line, path=path)
            out[key] = Field(self.ctx, value_node, path, line)
        for key in required:
            if key not in out:
                self.fail("required", path=self.child(key))
        return out

    def free_mapping(self) -> dict:
        """A mapping whose keys are checked elsewhere (overrides, params): plain data."""
        if self.is_null:
            return {}
        if not isinstance(self.node, MappingNode):
            self.fail(f"must be a mapping, got {self.describe()}")
        value = self.value()
        for key in value:
            if not isinstance(key, str):
                self.fail(f"keys are names, got {key!r}")
        return value

    def sequence(self, what: str = "a list") -> list[Field]:
        if not isinstance(self.node, SequenceNode):
            self.fail(f"must be {what}, got {self.describe()}")
        return [Field(self.ctx, item, f"{self.path}[{i}]", item.start_mark.line + 1)
                for i, item in enumerate(self.node.value)]

    # scalars
    def number(self, condition: str | None = None, *, nonzero: bool = False) -> float:
        """condition: None, 'positive' (> 0) or 'non_negative' (>= 0)."""
        wanted = {None: "a number", "positive": "a positive number", "non_negative": "a number >= 0"}[condition]
        if nonzero:
            wanted = "a non-zero number"
        v = self.value() if isinstance(self.node, ScalarNode) else None
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            self.fail(f"must be {wanted}, got {self.describe()}")
        if not math.isfinite(v):
            self.fail(f"must be {wanted} (finite), got {v!r}")
        if (condition == "positive" and not v > 0) or (condition == "non_negative" and not v >= 0) \
                or (nonzero and v == 0):
            self.fail(f"must be {wanted}, got {v!r}")
        return float(v)

    def integer(self, minimum: int, wanted: str) -> int:
        v = self.value() if isinstance(self.node, ScalarNode) else None
        if isinstance(v, bool) or not isinstance(v, int) or v < minimum:
            self.fail(f"must be {wanted}, got {self.describe()}")
        return v

    def floor(self) -> int | None:
        if self.is_null:
            return None
        return self.integer(1, "a floor number (an integer >= 1)")

    def text(self, choices: Sequence[str] | None = None) -> str:
        v = self.value() if isinstance(self.node, ScalarNode) else None
        if choices is not None:
            if v not in choices or not isinstance(v, str):
                self.fail(f"must be one of {', '.join(choices)}, got {self.describe()}")
            return v
        if not isinstance(v, str) or not v.strip():
            self.fail(f"must be a non-empty text, got {self.describe()}")
        return v

    def boolean(self) -> bool:
        v = self.value() if isinstance(self.node, ScalarNode) else None
        if not isinstance(v, bool):
            self.fail(f"must be true or false, got {self.describe()}")
        return v

    def pair(self, unit: str) -> tuple[float, float]:
        """[a, b] with a <= b."""
        items = self.sequence(f"a range [min, max] in {unit}") if isinstance(self.node, SequenceNode) else None
        if items is None or len(items) != 2:
            self.fail(f"must be a range [min, max] in {unit}, got {self.describe()}")
        a, b = items[0].number(), items[1].number()
        if a > b:
            self.fail(f"the range [min, max] must have min <= max, got [{a:g}, {b:g}]")
        return a, b


def index_lines(node: Node, path: str, lines: dict[str, int]) -> None:
    """Field path -> line of every value in the document (the key's line in a mapping)."""
    if isinstance(node, MappingNode):
        for key_node, value_node in node.value:
            if isinstance(key_node, ScalarNode):
                child = f"{path}.{key_node.value}" if path else key_node.value
                lines.setdefault(child, key_node.start_mark.line + 1)
                index_lines(value_node, child, lines)
    elif isinstance(node, SequenceNode):
        for i, item in enumerate(node.value):
            child = f"{path}[{i}]"
            lines.setdefault(child, item.start_mark.line + 1)
            index_lines(item, child, lines)

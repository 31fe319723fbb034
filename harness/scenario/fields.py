"""A scenario file's YAML nodes with their field paths and lines: every check on a value
reports `file:line: field: what is wrong`."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, NoReturn
from collections.abc import Sequence

from yaml.constructor import ConstructorError, SafeConstructor
from yaml.nodes import MappingNode, Node, ScalarNode, SequenceNode

from stack.core.params import yaml_text_hint
from stack.core.yaml_input import index_lines  # noqa: F401  (the loader's import)
from twin.world_spec import MAX_FLOOR_NUMBER
from harness.scenario.model import (MAX_ANGLE_DEG, MAX_COORDINATE, MAX_DISTANCE, MAX_DURATION, MAX_NUMBER,
                                    located_error)

DESCRIBE_CHARS = 80  # a value quoted in a message is cut to this many characters


@dataclass(frozen=True)
class Bound:
    """The largest magnitude a number may have, its unit and where the bound comes from."""

    limit: float
    unit: str
    why: str


NUMBER = Bound(MAX_NUMBER, "", "MAX_NUMBER")
COORDINATE = Bound(MAX_COORDINATE, "m", "no world is larger; MAX_COORDINATE")
DISTANCE = Bound(MAX_DISTANCE, "m", "MAX_DISTANCE")
DURATION = Bound(MAX_DURATION, "s", "one hour of simulated time; MAX_DURATION")
ANGLE = Bound(MAX_ANGLE_DEG, "deg", "ten turns; MAX_ANGLE_DEG")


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
        except (ValueError, OverflowError, TypeError, RecursionError) as err:  # e.g. a 5000-digit integer
            raise located_error(self.source, node.start_mark.line + 1, None,
                                f"not valid YAML: cannot read the value: {err}") from None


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
        text = "null" if v is None else repr(v)
        return text if len(text) <= DESCRIBE_CHARS else text[:DESCRIBE_CHARS] + "..."

    # structure
    def mapping(self, allowed: Sequence[str], required: Sequence[str] = (), what: str = "") -> dict[str, Field]:
        if not isinstance(self.node, MappingNode):
            self.fail(f"must be a mapping{what or ' with keys ' + ', '.join(allowed)}, got {self.describe()}")
        try:
            self.ctx.constructor.flatten_mapping(self.node)  # YAML merge keys (<<)
        except ConstructorError as err:
            self.fail(f"not valid YAML: {err.problem}", line=(err.problem_mark.line + 1) if err.problem_mark else None)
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
    def number(self, condition: str | None = None, *, nonzero: bool = False, bound: Bound | None = NUMBER) -> float:
        """condition: None, 'positive' (> 0) or 'non_negative' (>= 0); finite, and at most
        `bound` in magnitude (None: the caller checks its own bound)."""
        wanted = {None: "a number", "positive": "a positive number", "non_negative": "a number >= 0"}[condition]
        if nonzero:
            wanted = "a non-zero number"
        v = self.value() if isinstance(self.node, ScalarNode) else None
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            self.fail(f"must be {wanted}, got {self.describe()}{yaml_text_hint(v)}")
        if not math.isfinite(v):
            self.fail(f"must be {wanted} (finite), got {v!r}")
        if (condition == "positive" and not v > 0) or (condition == "non_negative" and not v >= 0) \
                or (nonzero and v == 0):
            self.fail(f"must be {wanted}, got {v!r}")
        if bound is not None and abs(v) > bound.limit:
            unit = f" {bound.unit}" if bound.unit else ""
            self.fail(f"must be {wanted} of at most {bound.limit:g}{unit} in magnitude ({bound.why}), got {v:g}")
        return float(v)

    def integer(self, minimum: int, wanted: str, maximum: int | None = None, why: str = "") -> int:
        v = self.value() if isinstance(self.node, ScalarNode) else None
        if isinstance(v, bool) or not isinstance(v, int) or v < minimum:
            self.fail(f"must be {wanted}, got {self.describe()}{yaml_text_hint(v, integer=True)}")
        if maximum is not None and v > maximum:
            self.fail(f"must be at most {maximum}" + (f" ({why})" if why else "") + f", got {self.describe()}")
        return v

    def floor(self) -> int | None:
        if self.is_null:
            return None
        return self.integer(1, "a floor number (an integer >= 1)", MAX_FLOOR_NUMBER, "MAX_FLOOR_NUMBER")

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

    def pair(self, unit: str, bound: Bound = NUMBER) -> tuple[float, float]:
        """[a, b] with a <= b."""
        items = self.sequence(f"a range [min, max] in {unit}") if isinstance(self.node, SequenceNode) else None
        if items is None or len(items) != 2:
            self.fail(f"must be a range [min, max] in {unit}, got {self.describe()}")
        a, b = items[0].number(bound=bound), items[1].number(bound=bound)
        if a > b:
            self.fail(f"the range [min, max] must have min <= max, got [{a:g}, {b:g}]")
        return a, b

"""Reading YAML within bounds: what a file can make the reader do.

Every YAML file the stack, the twin and the harness read from a user (scenarios, world
specs, map YAMLs, nav2 parameter files) goes through `compose_yaml` / `load_yaml`, which
refuse, with a `YamlInputError` (a ValueError; `line` where one place is to blame):

* a text of more than MAX_YAML_BYTES characters;
* a document of more than MAX_YAML_NODES values counted with every alias expanded (a
  945-byte "billion laughs" names 10^9 values through nested aliases; the walk over the
  composed nodes counts each distinct node once, so checking costs no more than reading);
* nesting deeper than MAX_YAML_DEPTH (PyYAML composes recursively);
* an alias inside the mapping or list it names (an endless value);
* a value PyYAML cannot construct (an integer of more than 4300 digits, month 13).

Anchors and aliases within the bounds work as usual (the shipped scenarios share their
expectations with `&amcl_expect`).
"""

from __future__ import annotations

from typing import Any

import yaml
from yaml.nodes import MappingNode, Node, ScalarNode, SequenceNode

MAX_YAML_BYTES = 1_000_000  # a scenario, world spec, map or parameter file (the largest shipped: 4.2 kB)
MAX_YAML_NODES = 20_000  # values in the document with every alias expanded (the largest shipped scenario: 407)
MAX_YAML_DEPTH = 32  # nesting of mappings and lists (the shipped files: at most 8)


class YamlInputError(ValueError):
    """A YAML text beyond the bounds above, or with a value PyYAML cannot construct; `line`
    (1-based) when one place is to blame."""

    def __init__(self, message: str, line: int | None = None):
        super().__init__(message)
        self.line = line


def _children(node: Node) -> list[Node]:
    if isinstance(node, MappingNode):
        return [n for pair in node.value for n in pair]
    if isinstance(node, SequenceNode):
        return list(node.value)
    return []


def check_yaml_nodes(root: Node, max_nodes: int = MAX_YAML_NODES, max_depth: int = MAX_YAML_DEPTH) -> None:
    """Refuse a composed document that, with its aliases expanded, has more than `max_nodes`
    values or nests deeper than `max_depth`, or whose alias sits inside the node it names (a
    loop). Linear in the number of distinct nodes: each node's expanded size is counted once."""
    size: dict[int, int] = {}
    depth: dict[int, int] = {}
    on_path: set[int] = set()
    todo: list[tuple[Node, bool]] = [(root, False)]
    while todo:
        node, finished = todo.pop()
        key = id(node)
        if finished:
            kids = _children(node)
            size[key] = 1 + sum(size[id(k)] for k in kids)
            depth[key] = 1 + max((depth[id(k)] for k in kids), default=0)
            on_path.discard(key)
            line = node.start_mark.line + 1
            if size[key] > max_nodes:
                raise YamlInputError(f"too many values: more than {max_nodes} with aliases expanded (a YAML alias "
                                     f"repeats the whole value it names; MAX_YAML_NODES)", line)
            if depth[key] > max_depth:
                raise YamlInputError(f"nested more than {max_depth} levels deep (MAX_YAML_DEPTH)", line)
            continue
        if key in size:
            continue
        if key in on_path:
            raise YamlInputError("an alias refers to a mapping or list that contains it (an endless value)",
                                 node.start_mark.line + 1)
        on_path.add(key)
        todo.append((node, True))
        todo.extend((k, False) for k in _children(node) if id(k) not in size)


def _check_nesting(text: str, loader) -> None:
    """Refuse nesting beyond MAX_YAML_DEPTH from the parser's events, before composing:
    PyYAML's scanner slows down with every open flow level (2000 '[' take seconds)."""
    depth = 0
    for event in yaml.parse(text, Loader=loader):
        if isinstance(event, (yaml.MappingStartEvent, yaml.SequenceStartEvent)):
            depth += 1
            if depth > MAX_YAML_DEPTH:
                raise YamlInputError(f"nested more than {MAX_YAML_DEPTH} levels deep (MAX_YAML_DEPTH)",
                                     event.start_mark.line + 1)
        elif isinstance(event, (yaml.MappingEndEvent, yaml.SequenceEndEvent)):
            depth -= 1


def compose_yaml(text: str, loader=yaml.SafeLoader) -> Node | None:
    """yaml.compose within the bounds above (yaml.YAMLError for text that is not YAML)."""
    if len(text) > MAX_YAML_BYTES:
        raise YamlInputError(f"{len(text)} characters; a YAML input file is at most {MAX_YAML_BYTES} (MAX_YAML_BYTES)")
    _check_nesting(text, loader)
    try:
        root = yaml.compose(text, Loader=loader)
    except RecursionError:
        raise YamlInputError(f"nested too deeply to read (at most {MAX_YAML_DEPTH} levels, MAX_YAML_DEPTH)") from None
    if root is not None:
        check_yaml_nodes(root)
    return root


def construct_yaml(node: Node, loader=yaml.SafeLoader) -> Any:
    """The Python value of a checked node; a value PyYAML cannot build (an integer of more
    digits than Python converts, a timestamp of month 13, ...) is a YamlInputError."""
    constructor = loader("")
    try:
        return constructor.construct_document(node)
    except yaml.YAMLError:
        raise
    except (ValueError, OverflowError, TypeError, RecursionError) as err:
        raise YamlInputError(f"cannot read a value: {err}", node.start_mark.line + 1) from None


def load_yaml(text: str, loader=yaml.SafeLoader) -> Any:
    """yaml.load within the bounds above; None for an empty document."""
    root = compose_yaml(text, loader)
    return None if root is None else construct_yaml(root, loader)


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

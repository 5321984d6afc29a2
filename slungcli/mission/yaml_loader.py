"""The YAML loader of mission, sweep and criteria files: PyYAML's SafeLoader that refuses
duplicate keys and bounds what a small file can make it build (nesting depth, nodes with aliases
expanded, integer length). Its own module so that the criteria parser uses it without importing
the mission package's validation (which imports the criteria)."""

from __future__ import annotations

import re
from typing import Any

import yaml

from slungcli.mission.schema import MAX_INT_DIGITS, MAX_YAML_DEPTH, MAX_YAML_NODES, _fmt_num
from slungcli.mission.text import _printable, _type_name


class _YamlLimitError(yaml.composer.ComposerError):
    """Valid YAML that exceeds a bound of FILE_CHECKS (not a syntax error)."""


class _UniqueKeyLoader(yaml.SafeLoader):
    """SafeLoader that refuses duplicate keys instead of keeping the last one silently, and
    bounds what a small file can make it build: nesting depth, nodes with aliases expanded (a
    "billion laughs" is a few hundred bytes of anchors), and integer length."""

    def __init__(self, stream: Any) -> None:
        super().__init__(stream)
        self._depth = 0

    def compose_node(self, parent: Any, index: Any) -> Any:
        # the composer recurses per level: bound it before Python's recursion limit does
        self._depth += 1
        try:
            if self._depth > MAX_YAML_DEPTH:
                raise _YamlLimitError(
                    None, None, f"nested more than {MAX_YAML_DEPTH} levels deep",
                    self.peek_event().start_mark)
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1

    def compose_document(self) -> Any:
        node = super().compose_document()
        if node is not None:
            _check_expansion(node)
        return node


def _check_expansion(root: yaml.Node) -> None:
    """Refuse a document whose node graph, with every alias expanded, exceeds MAX_YAML_NODES or
    is recursive. Linear in the graph: each distinct node's expanded size is computed once."""
    sizes: dict[int, int] = {}
    on_path: set[int] = set()
    stack: list[tuple[yaml.Node, bool]] = [(root, False)]
    while stack:
        node, done = stack.pop()
        nid = id(node)
        children = _children(node)
        if done:
            on_path.discard(nid)
            size = 1 + sum(sizes[id(c)] for c in children)
            if size > MAX_YAML_NODES:
                raise _YamlLimitError(
                    None, None, f"the document expands to more than {_fmt_num(MAX_YAML_NODES)} "
                    f"nodes (YAML aliases repeat what they refer to)", node.start_mark)
            sizes[nid] = size
            continue
        if nid in sizes:
            continue
        if nid in on_path:
            raise _YamlLimitError(None, None, "a recursive alias (a node that "
                                              "contains itself)", node.start_mark)
        on_path.add(nid)
        stack.append((node, True))
        stack.extend((c, False) for c in children if id(c) not in sizes)


def _children(node: yaml.Node) -> list[yaml.Node]:
    if isinstance(node, yaml.SequenceNode):
        return list(node.value)
    if isinstance(node, yaml.MappingNode):
        return [n for pair in node.value for n in pair]
    return []


def _construct_unique_mapping(loader: _UniqueKeyLoader, node: yaml.MappingNode) -> dict:
    seen: dict[Any, Any] = {}
    for key_node, _ in node.value:
        key = loader.construct_object(key_node)
        mark = key_node.start_mark
        try:
            duplicate = key in seen
        except TypeError:  # a list or mapping used as a key: no mission key is one
            raise yaml.constructor.ConstructorError(
                None, None, f"a key must be a plain name, not {_type_name(key)}", mark) from None
        if duplicate:
            raise yaml.constructor.ConstructorError(
                None, None,
                f"duplicate key {_printable(repr(key))} (line {mark.line + 1}, column "
                f"{mark.column + 1})", None)
        seen[key] = True
    return loader.construct_mapping(node)


def _construct_bounded_int(loader: _UniqueKeyLoader, node: yaml.ScalarNode) -> int:
    digits = sum(c.isalnum() for c in str(node.value))
    if digits > MAX_INT_DIGITS:
        raise _YamlLimitError(
            None, None, f"an integer of {digits} digits is out of range (allowed: at most "
            f"{MAX_INT_DIGITS} digits)", node.start_mark)
    return loader.construct_yaml_int(node)


_UniqueKeyLoader.add_constructor(
    yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_unique_mapping)
_UniqueKeyLoader.add_constructor("tag:yaml.org,2002:int", _construct_bounded_int)
# YAML 1.1 (PyYAML) reads 1e-3 as a string because it has no dot; YAML 1.2 and users read a
# number. Resolve exponent floats without a dot as floats too (the ones with a dot already are).
_UniqueKeyLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float", re.compile(r"^[-+]?[0-9][0-9_]*[eE][-+]?[0-9]+$"),
    list("-+0123456789"))

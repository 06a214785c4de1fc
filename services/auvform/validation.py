"""Checks at the edge, where a user's input comes in: field checks for the frozen dataclasses of the
mission schema (`auvform.config.schema`, `auvform.vehicle.model_spec`, `auvform.navigation.params`;
a failed check is a ConfigError naming the field, which the loader prefixes with the field's path in
the mission), the bounded form in which messages show a user's value, and a YAML parser that refuses
alias bombs."""

from __future__ import annotations

import dataclasses
import math
import reprlib
from collections.abc import Collection, Mapping
from typing import Any

import yaml

from auvform.errors import ConfigError

_SHOWN = reprlib.Repr()
_SHOWN.maxlevel = 2
_SHOWN.maxlist = _SHOWN.maxtuple = _SHOWN.maxdict = _SHOWN.maxset = 4
_SHOWN.maxstring = _SHOWN.maxother = 60
_SHOWN_CHARS = 100


def shown(value: Any) -> str:
    """A user's value as a message shows it: its repr, cut short (a YAML alias can expand a few lines
    of a mission into a value whose full repr would take minutes to format)."""
    text = _SHOWN.repr(value)
    return text if len(text) <= _SHOWN_CHARS else text[: _SHOWN_CHARS - 3] + "..."


def require(ok: bool, name: str, message: str) -> None:
    """Raise ConfigError(name, message) unless `ok`."""
    if not ok:
        raise ConfigError(name, message)


def finite(name: str, value: float) -> None:
    """`value` of field `name` must be a finite number."""
    require(math.isfinite(value), name, f"must be a finite number (got {value})")


def positive(name: str, value: float) -> None:
    """`value` of field `name` must be a finite number > 0."""
    finite(name, value)
    require(value > 0.0, name, f"must be > 0 (got {value})")


def default_of(obj: Any, name: str) -> Any:
    """The default of dataclass field `name` of `obj` (MISSING if it has none)."""
    f = next(f for f in dataclasses.fields(obj) if f.name == name)
    return f.default if f.default_factory is dataclasses.MISSING else f.default_factory()


def only_with(obj: Any, selector: str, uses: Mapping[str, Collection[str]]) -> None:
    """Fields of dataclass `obj` that only some values of its field `selector` (a model or kind) use
    must keep their defaults under the other values: there a value would have no effect, which is
    an error naming the model in force. `uses` maps each such field to the values that use it."""
    current = getattr(obj, selector)
    for name, users in uses.items():
        require(current in users or getattr(obj, name) == default_of(obj, name), name,
                f"only used with {selector}: {' or '.join(users)} ({selector} is {current})")


def non_negative(name: str, value: float) -> None:
    """`value` of field `name` must be a finite number >= 0."""
    finite(name, value)
    require(value >= 0.0, name, f"must be >= 0 (got {value})")


MAX_YAML_NODES = 100_000
"""How many nodes a YAML document may hold once its aliases are expanded. A shipped mission holds a
few hundred; nine nested anchors of nine items each (an "alias bomb") expand to 9**9, which a
check or message walking the data would take minutes or gigabytes over."""


class YamlTooLarge(yaml.composer.ComposerError):
    """A YAML document refused for its alias expansion (see MAX_YAML_NODES)."""


class _BoundedLoader(yaml.SafeLoader):
    """PyYAML's safe loader, refusing a document whose alias expansion passes MAX_YAML_NODES (and an
    alias inside the collection it names, whose expansion never ends), and a mapping that gives a key
    twice (PyYAML keeps the last silently; YAML requires keys to be unique)."""

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict[Any, Any]:
        # The mapping's own keys, before a merge key (`<<: *base`) brings in the keys it overrides.
        first: dict[tuple[str, str], yaml.Node] = {}
        for key_node, _ in node.value:
            if not isinstance(key_node, yaml.ScalarNode) or key_node.tag == "tag:yaml.org,2002:merge":
                continue
            key = (key_node.tag, key_node.value)
            if key in first:
                raise yaml.constructor.ConstructorError(
                    "while constructing a mapping", node.start_mark,
                    f"duplicate key {key_node.value!r} (first on line {first[key].start_mark.line + 1})",
                    key_node.start_mark)
            first[key] = key_node
        return super().construct_mapping(node, deep)

    def __init__(self, stream: str) -> None:
        super().__init__(stream)
        self._sizes: dict[int, int] = {}  # id(node) -> nodes it expands to, for nodes composed so far

    def compose_node(self, parent: Any, index: Any) -> Any:
        if self.check_event(yaml.AliasEvent):
            mark = self.peek_event().start_mark
            node = super().compose_node(parent, index)
            if id(node) not in self._sizes:
                raise YamlTooLarge(
                    None, None, "an alias refers to the collection it is in (its expansion never ends)", mark)
            return node
        node = super().compose_node(parent, index)
        if node is None:  # never: PyYAML composes a node or raises (its stubs allow None)
            return node
        if isinstance(node, yaml.SequenceNode):
            size = 1 + sum(self._sizes[id(item)] for item in node.value)
        elif isinstance(node, yaml.MappingNode):
            size = 1 + sum(self._sizes[id(k)] + self._sizes[id(v)] for k, v in node.value)
        else:
            size = 1
        if size > MAX_YAML_NODES:
            raise YamlTooLarge(
                None, None, f"refused: its aliases expand to more than {MAX_YAML_NODES} values",
                node.start_mark)
        self._sizes[id(node)] = size
        return node


def safe_yaml(text: str) -> Any:
    """Parse YAML text as `yaml.safe_load` does, with alias expansion bounded (yaml.YAMLError past
    MAX_YAML_NODES, with the mark of the value that passes it)."""
    loader = _BoundedLoader(text)
    try:
        return loader.get_single_data()
    finally:
        loader.dispose()

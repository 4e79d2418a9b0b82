"""A study file's YAML with line numbers: where each key is, and errors at ``FILE:LINE``.

:func:`line_map` walks the composed YAML nodes into a map from key paths to lines (duplicate keys
refused); :class:`Source` turns a key path into ``FILE:LINE: key.path: message``;
:func:`check_expansion` refuses alias bombs, recursive aliases and documents nested too deeply
before anything is built; :func:`yaml_error` and :func:`pydantic_error` put YAML's and pydantic's
errors at their line, in words a user can act on (docs/config.md, "Bounds" and errors).
"""

from __future__ import annotations

import difflib
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import yaml
from pydantic import BaseModel, ValidationError

from railquake_cli.errors import ConfigError

# --------------------------------------------------------------------------------------------
# YAML with line numbers


class Loader(yaml.SafeLoader):
    """SafeLoader that also reads ``1e5`` / ``9.8e5`` as floats (YAML 1.1 wants ``9.8e+5``)."""


Loader.yaml_implicit_resolvers = {
    key: list(value) for key, value in yaml.SafeLoader.yaml_implicit_resolvers.items()
}
Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(
        r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
        |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
        |[-+]?\.[0-9_]+(?:[eE][-+]?[0-9]+)?)$""",
        re.X,
    ),
    list("-+0123456789."),
)

KeyPath = tuple[str | int, ...]


# Bounds of hostile input (docs/config.md, "Bounds"): a YAML document expands (aliases followed)
# to at most MAX_YAML_VALUES values and nests at most MAX_YAML_DEPTH levels.
MAX_YAML_VALUES = 200_000
MAX_YAML_DEPTH = 200


def check_expansion(root: yaml.Node, where: str) -> None:
    """ConfigError naming the line of a recursive alias, of a document nested too deeply, or of
    one whose aliases expand it past MAX_YAML_VALUES (a "billion laughs" bomb); linear in the
    number of distinct nodes (each node's expanded size is computed once)."""
    size: dict[int, int] = {}
    on_path: set[int] = set()
    stack: list[tuple[yaml.Node, int]] = [(root, 0)]
    while stack:
        node, depth = stack.pop()
        key = id(node)
        children: list[yaml.Node] = []
        if isinstance(node, yaml.MappingNode):
            for k, v in node.value:
                children += [k, v]
        elif isinstance(node, yaml.SequenceNode):
            children = list(node.value)
        if key in size:
            continue
        if key in on_path:  # all children done: its size
            on_path.discard(key)
            total = 1 + sum(size[id(c)] for c in children)
            size[key] = total
            if total > MAX_YAML_VALUES:
                raise ConfigError(
                    f"{where}:{node.start_mark.line + 1}: (top level): YAML aliases expand this "
                    f"to more than {MAX_YAML_VALUES} values; expected a study file without "
                    "alias bombs"
                )
            continue
        if depth > MAX_YAML_DEPTH:
            raise ConfigError(
                f"{where}:{node.start_mark.line + 1}: (top level): nested more than "
                f"{MAX_YAML_DEPTH} levels deep; expected a study file"
            )
        on_path.add(key)
        stack.append((node, depth))
        for child in children:
            if id(child) in on_path:
                raise ConfigError(
                    f"{where}:{child.start_mark.line + 1}: (top level): recursive YAML alias "
                    "(an anchor used inside itself); expected values that do not contain "
                    "themselves"
                )
            if id(child) not in size:
                stack.append((child, depth + 1))


def line_map(
    node: yaml.Node,
    path: KeyPath,
    lines: dict[KeyPath, int],
    where: str,
    seen_nodes: set[int] | None = None,
) -> None:
    lines.setdefault(path, node.start_mark.line + 1)
    # an aliased node is mapped once, at its anchor (its other paths get their parent's line):
    # walking every alias path would be exponential in an alias bomb
    seen_nodes = set() if seen_nodes is None else seen_nodes
    if id(node) in seen_nodes:
        return
    seen_nodes.add(id(node))
    if isinstance(node, yaml.MappingNode):
        seen: set[str] = set()
        for key_node, value_node in node.value:
            key = str(key_node.value)
            if key in seen:
                raise ConfigError(
                    f"{where}:{key_node.start_mark.line + 1}: {dotted(path + (key,))}: "
                    "duplicate key; expected each key once"
                )
            seen.add(key)
            lines[path + (key,)] = key_node.start_mark.line + 1
            line_map(value_node, path + (key,), lines, where, seen_nodes)
    elif isinstance(node, yaml.SequenceNode):
        for index, item in enumerate(node.value):
            lines[path + (index,)] = item.start_mark.line + 1
            line_map(item, path + (index,), lines, where, seen_nodes)


def dotted(path: Sequence[str | int]) -> str:
    out = ""
    for part in path:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += ("." if out else "") + str(part)
    return out or "(top level)"


@dataclass(frozen=True)
class Source:
    """Where a config came from, to turn key paths into ``FILE:LINE`` messages."""

    file: str
    lines: Mapping[KeyPath, int]

    def line(self, path: Sequence[str | int]) -> int:
        path = tuple(path)
        while path and path not in self.lines:
            path = path[:-1]
        return self.lines.get(path, 1)

    def error(self, path: Sequence[str | int], message: str) -> ConfigError:
        return ConfigError(f"{self.file}:{self.line(path)}: {dotted(path)}: {message}")


def yaml_error(exc: yaml.YAMLError, file: str) -> ConfigError:
    mark = getattr(exc, "problem_mark", None)
    line = mark.line + 1 if mark is not None else 1
    problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
    if isinstance(exc, yaml.constructor.ConstructorError) and "tag" in str(problem):
        problem = f"{problem}; only plain YAML values are read (no !!python or other tags)"
    return ConfigError(f"{file}:{line}: (top level): not valid YAML ({problem})")


def _expected_keys(model: type[BaseModel], loc: Sequence[str | int]) -> list[str] | None:
    """Field names allowed at ``loc`` (the mapping holding an unknown key), or None."""
    current: Any = model
    for part in loc:
        if isinstance(part, int):
            continue
        if not (isinstance(current, type) and issubclass(current, BaseModel)):
            return None
        fieldinfo = current.model_fields.get(part)
        if fieldinfo is None:
            by_alias = {f.alias: f for f in current.model_fields.values() if f.alias}
            fieldinfo = by_alias.get(part)
            if fieldinfo is None:
                return None
        current = _model_of(fieldinfo.annotation)
    if isinstance(current, type) and issubclass(current, BaseModel):
        return sorted(f.alias or name for name, f in current.model_fields.items())
    return None


def _model_of(annotation: Any) -> Any:
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation
    for arg in getattr(annotation, "__args__", ()) or ():
        found = _model_of(arg)
        if found is not None:
            return found
    return None


_EXPECT = {
    "int_parsing": "expected a whole number",
    "int_type": "expected a whole number",
    "int_from_float": "expected a whole number",
    "float_parsing": "expected a number",
    "float_type": "expected a number",
    "string_type": "expected a string",
    "bool_parsing": "expected true or false",
    "bool_type": "expected true or false",
    "list_type": "expected a list",
    "dict_type": "expected a mapping",
    "model_type": "expected a mapping",
    "model_attributes_type": "expected a mapping",
}


def pydantic_error(
    exc: ValidationError, src: Source, data: Any, model: type[BaseModel]
) -> ConfigError:
    """The ConfigError at ``FILE:LINE`` of the first (most telling) pydantic error of ``model``."""
    errors = exc.errors(include_url=False)
    # a union (list | range) reports one error per branch: prefer the branch the input is
    chosen = _pick_error(errors, data)
    loc = [p for p in chosen["loc"] if not _is_branch_tag(p)]
    kind = chosen["type"]
    value = _value_at(data, loc)
    if kind == "extra_forbidden":
        allowed = _expected_keys(model, loc[:-1]) or []
        hint = difflib.get_close_matches(str(loc[-1]), allowed, n=1)
        did = f" (did you mean {hint[0]}?)" if hint else ""
        return src.error(loc, f"unknown key{did}; expected one of {', '.join(allowed)}")
    if kind == "missing":
        return src.error(loc[:-1] if len(loc) > 1 else (), f"missing key {loc[-1]!r}")
    msg = chosen["msg"]
    if msg.startswith("Value error, "):
        msg = msg[len("Value error, ") :]
    expected = _EXPECT.get(kind)
    shown = f"{value!r}: " if value is not _MISSING and not isinstance(value, dict | list) else ""
    if expected:
        return src.error(loc, f"{shown}{expected}")
    if kind == "literal_error":
        return src.error(loc, f"{shown}{msg[0].lower() + msg[1:]}")
    return src.error(loc, f"{shown}{msg[0].lower() + msg[1:]}")


_MISSING = object()


_TAG_WORDS = {
    "str": "a string",
    "int": "a whole number",
    "float": "a number",
    "bool": "true or false",
    "GridRange": "a range {from:, to:, step:}",
}


def _is_branch_tag(part: Any) -> bool:
    return isinstance(part, str) and (part in _TAG_WORDS or part.startswith(("list[", "dict[")))


def _tag_words(tag: str) -> str:
    if tag.startswith("list["):
        return "a list"
    if tag.startswith("dict["):
        return "a mapping"
    return _TAG_WORDS.get(tag, tag)


def _tag_matches(tag: str, value: Any) -> bool:
    if tag.startswith("list["):
        return isinstance(value, list)
    if tag.startswith("dict[") or tag == "GridRange":
        return isinstance(value, dict)
    if tag == "str":
        return isinstance(value, str)
    return False


def _pick_error(errors: Sequence[Any], data: Any) -> Any:
    """The error of the union branch the input is (or a combined one when it is none)."""
    branches: list[str] = []
    for err in errors:
        loc = err["loc"]
        tags = [p for p in loc if _is_branch_tag(p)]
        if not tags:
            return err
        before = [p for p in loc[: loc.index(tags[0])]]
        if _tag_matches(tags[0], _value_at(data, before)):
            return err
        branches.append(tags[0])
    first = errors[0]
    loc = first["loc"]
    tags = [p for p in loc if _is_branch_tag(p)]
    if tags:
        base = tuple(loc[: loc.index(tags[0])])
        words = list(dict.fromkeys(_tag_words(t) for t in branches))
        return {"loc": base, "type": "union", "msg": "expected " + " or ".join(words)}
    return first


def _value_at(data: Any, loc: Sequence[Any]) -> Any:
    current = data
    for part in loc:
        try:
            current = current[part]
        except (KeyError, IndexError, TypeError):
            return _MISSING
    return current

"""Typed configuration schemas: plain data (YAML, command-line values) in, frozen dataclasses out.

A schema is a frozen dataclass whose fields are annotated with the types below; :func:`build`
coerces a mapping into it and gives one error naming the key path (``persons.count: ...``) for an
unknown key, a missing required key or a value of the wrong type. A dataclass may define
``check(self, path)`` for its own range and cross-field rules, raising :class:`SchemaError` (or a
subclass); :func:`build` calls it with the dataclass's key path (empty at the top level: name keys
with :func:`key_path`). Both the dataset recipe (:mod:`datagen.recipe`) and the training config
(:mod:`training.config`) are such schemas.

Field types understood: ``bool``, ``int``, ``float`` (an int is accepted and made a float; must
be finite), ``str``, ``typing.Any`` (taken as given), ``typing.Literal[...]``, ``X | None`` and
other unions (the first type the value fits), ``tuple[X, Y]`` (a list of exactly that many),
``tuple[X, ...]``, ``dict[K, V]``, a nested schema dataclass, and :class:`Subset` ``[D]`` (some of
dataclass ``D``'s fields, a plain dict). An inline field (metadata :data:`INLINE`) has its
dataclass's keys at the parent's level (``data.resolutions`` for the loader settings held in ``data``).

YAML text becomes plain data through :func:`parse_yaml` (a safe loader that also refuses a key
given twice) or :func:`read_yaml_file` (also: UTF-8 only, not empty).
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from pathlib import Path
from typing import Any, Generic, TypeVar

import yaml

INLINE_KEY = "schema_inline"

INLINE = types.MappingProxyType({INLINE_KEY: True})
"""Field metadata of an inline field: ``dataclasses.field(default_factory=D, metadata=INLINE)``
holds a ``D`` whose keys sit beside the parent's own keys."""

T = TypeVar("T")


class SchemaError(ValueError):
    """Data that does not fit its schema; the message names the key path."""


class DuplicateKeyError(yaml.YAMLError):
    """A YAML mapping that gives one key twice (YAML forbids it; PyYAML would keep the last)."""


class Subset(Generic[T]):
    """Annotation ``Subset[D]``: a mapping of some of dataclass ``D``'s field names to values of
    those fields' types (e.g. overrides of a model's hyper-parameters); a plain dict at run time."""


def key_path(path: str, name: str) -> str:
    """The path of key ``name`` under ``path`` (``""``: the top level), for messages."""
    return f"{path}.{name}" if path else name


def _where(path: str) -> str:
    return path or "(top level)"


def _keys(cls: type) -> dict[str, tuple[str | None, Any]]:
    """Every key a mapping for ``cls`` may hold -> (the inline field holding it or None, its type)."""
    hints = typing.get_type_hints(cls)
    out: dict[str, tuple[str | None, Any]] = {}
    for f in dataclasses.fields(cls):
        if f.metadata.get(INLINE_KEY):
            sub = typing.get_type_hints(hints[f.name])
            out.update({g.name: (f.name, sub[g.name]) for g in dataclasses.fields(hints[f.name])})
        else:
            out[f.name] = (None, hints[f.name])
    return out


def _has_default(f: dataclasses.Field) -> bool:
    return f.default is not dataclasses.MISSING or f.default_factory is not dataclasses.MISSING


def _check(obj: Any, path: str, error: type[Exception]) -> None:
    """``obj.check(path)`` when it has one; a :class:`SchemaError` it raises comes out as ``error``
    (so a schema class shared by several configs can raise the generic one)."""
    check = getattr(obj, "check", None)
    if not callable(check):
        return
    try:
        check(path)
    except SchemaError as exc:
        if isinstance(exc, error):
            raise
        raise error(str(exc)) from None


def build(cls: type[T], data: Any, path: str = "", error: type[Exception] = SchemaError) -> T:
    """``data`` (a mapping) coerced into the schema dataclass ``cls``; keys left out take their
    defaults. Any problem raises ``error`` with a message that starts with the key path under
    ``path`` (the empty path: keys are named from the top)."""
    if not isinstance(data, dict):
        raise error(f"{_where(path)}: expected a mapping, got {type(data).__name__}")
    keys = _keys(cls)
    unknown = sorted(set(data) - set(keys), key=str)
    if unknown:
        raise error(f"{key_path(path, str(unknown[0]))}: unknown key (allowed: {', '.join(sorted(keys))})")
    values: dict[str, Any] = {}
    inlined: dict[str, dict[str, Any]] = {}
    for name, value in data.items():
        holder, hint = keys[name]
        if holder is None:
            values[name] = _coerce(hint, value, key_path(path, name), error)
        else:
            inlined.setdefault(holder, {})[name] = value
    hints = typing.get_type_hints(cls)
    for f in dataclasses.fields(cls):
        if f.metadata.get(INLINE_KEY):
            # the inlined keys are named at this level: they carry this path
            values[f.name] = build(hints[f.name], inlined.get(f.name, {}), path, error)
        elif f.name not in values and not _has_default(f):
            raise error(f"{key_path(path, f.name)}: required key missing")
    obj = cls(**values)
    # Nested defaults were not coerced above; they are valid by construction but check anyway.
    for f in dataclasses.fields(cls):
        sub = getattr(obj, f.name)
        if dataclasses.is_dataclass(sub) and f.name not in data and not f.metadata.get(INLINE_KEY):
            _check(sub, key_path(path, f.name), error)
    _check(obj, path, error)
    return obj


def _describe(hint: Any) -> str:
    if typing.get_origin(hint) is typing.Literal:
        return " or ".join(repr(a) for a in typing.get_args(hint))
    return {bool: "true or false", int: "an integer", float: "a number", str: "a string"}.get(
        hint, getattr(hint, "__name__", str(hint)))


def _coerce(hint: Any, value: Any, path: str, error: type[Exception]) -> Any:
    if hint is Any:
        return value
    if dataclasses.is_dataclass(hint):
        return build(hint, value, path, error)
    origin = typing.get_origin(hint)
    if origin in (typing.Union, types.UnionType):
        args = typing.get_args(hint)
        if value is None and type(None) in args:
            return None
        arms = [a for a in args if a is not type(None)]
        if len(arms) == 1:
            return _coerce(arms[0], value, path, error)
        for arm in arms:
            try:
                return _coerce(arm, value, path, error)
            except error:
                continue
        raise error(f"{path}: expected {' or '.join(_describe(a) for a in arms)}, got {value!r}")
    if origin is typing.Literal:
        if not any(type(value) is type(a) and value == a for a in typing.get_args(hint)):
            raise error(f"{path}: expected {_describe(hint)}, got {value!r}")
        return value
    if origin is Subset:
        (target,) = typing.get_args(hint)
        if not isinstance(value, dict):
            raise error(f"{path}: expected a mapping, got {value!r}")
        fields = typing.get_type_hints(target)
        unknown = sorted(set(value) - set(fields), key=str)
        if unknown:
            raise error(f"{key_path(path, str(unknown[0]))}: unknown key (allowed: {', '.join(sorted(fields))})")
        return {k: _coerce(fields[k], v, key_path(path, k), error) for k, v in value.items()}
    if origin is dict:
        key_hint, value_hint = typing.get_args(hint)
        if not isinstance(value, dict):
            raise error(f"{path}: expected a mapping, got {value!r}")
        return {_coerce(key_hint, k, f"{path}", error): _coerce(value_hint, v, key_path(path, str(k)), error)
                for k, v in value.items()}
    if origin is tuple and typing.get_args(hint)[-1] is Ellipsis:
        item_hint = typing.get_args(hint)[0]
        if not isinstance(value, (list, tuple)):
            raise error(f"{path}: expected a list, got {value!r}")
        return tuple(_coerce(item_hint, v, f"{path}[{i}]", error) for i, v in enumerate(value))
    if origin is tuple:
        args = typing.get_args(hint)
        if not isinstance(value, (list, tuple)) or len(value) != len(args):
            raise error(f"{path}: expected a list of {len(args)} numbers, got {value!r}")
        return tuple(_coerce(a, v, f"{path}[{i}]", error) for i, (a, v) in enumerate(zip(args, value)))
    if hint is bool:
        if not isinstance(value, bool):
            raise error(f"{path}: expected true or false, got {value!r}")
        return value
    if hint is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise error(f"{path}: expected an integer, got {value!r}")
        return value
    if hint is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise error(f"{path}: expected a number, got {value!r}")
        value = float(value)
        if not math.isfinite(value):
            raise error(f"{path}: must be finite, got {value}")
        return value
    if hint is str:
        if not isinstance(value, str):
            raise error(f"{path}: expected a string, got {value!r}")
        return value
    raise error(f"{path}: unsupported schema type {hint}")


def overlay(cls: type, base: dict[str, Any], new: dict[str, Any]) -> dict[str, Any]:
    """Plain data for schema ``cls``: ``new`` laid over ``base``. The mappings of nested schema
    dataclasses merge key by key; every other value (a list, a ``dict`` or :class:`Subset`
    field) replaces the old one whole. Nothing is checked here: :func:`build` does that."""
    keys = _keys(cls)
    out = dict(base)
    for name, value in new.items():
        hint = keys[name][1] if name in keys else None
        if dataclasses.is_dataclass(hint) and isinstance(value, dict) and isinstance(out.get(name), dict):
            out[name] = overlay(hint, out[name], value)
        else:
            out[name] = value
    return out


def to_data(obj: Any) -> Any:
    """The plain data of a schema object, in the layout :func:`build` reads: dataclasses become
    dicts (an inline field's keys laid into its parent's), tuples lists."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        out: dict[str, Any] = {}
        for f in dataclasses.fields(obj):
            value = to_data(getattr(obj, f.name))
            if f.metadata.get(INLINE_KEY):
                out.update(value)
            else:
                out[f.name] = value
        return out
    if isinstance(obj, (list, tuple)):
        return [to_data(v) for v in obj]
    if isinstance(obj, dict):
        return {k: to_data(v) for k, v in obj.items()}
    return obj


_MERGE_TAG = "tag:yaml.org,2002:merge"


def _refuse_duplicate_keys(node: yaml.Node, path: str, seen: set[int]) -> None:
    """Walk the composed YAML tree; a mapping that gives a scalar key twice is a
    :class:`DuplicateKeyError` naming its key path and both lines."""
    if id(node) in seen:  # an alias: its subtree was walked where it was anchored
        return
    seen.add(id(node))
    if isinstance(node, yaml.MappingNode):
        first: dict[tuple[str, str], int] = {}
        for key_node, value_node in node.value:
            if isinstance(key_node, yaml.ScalarNode) and key_node.tag != _MERGE_TAG:
                key = (key_node.tag, key_node.value)
                line = key_node.start_mark.line + 1
                if key in first:
                    raise DuplicateKeyError(f"duplicate key {key_path(path, key_node.value)} "
                                            f"(line {line}; first on line {first[key]})")
                first[key] = line
                _refuse_duplicate_keys(value_node, key_path(path, key_node.value), seen)
            else:
                _refuse_duplicate_keys(value_node, path, seen)
    elif isinstance(node, yaml.SequenceNode):
        for i, item in enumerate(node.value):
            _refuse_duplicate_keys(item, f"{path}[{i}]", seen)


def parse_yaml(text: str, root: str = "", loader: type[yaml.SafeLoader] = yaml.SafeLoader) -> Any:
    """The plain data of YAML ``text`` (None for an empty document), read by ``loader`` (a
    :class:`yaml.SafeLoader`: object tags are refused). A key given twice in one mapping is a
    :class:`DuplicateKeyError` naming its key path below ``root``; bad YAML a
    :class:`yaml.YAMLError`."""
    reader = loader(text)
    try:
        node = reader.get_single_node()
        if node is None:
            return None
        _refuse_duplicate_keys(node, root, set())
        return reader.construct_document(node)
    finally:
        reader.dispose()


def read_yaml_file(path: str | Path, error: type[Exception], what: str = "file", root: str = "",
                   loader: type[yaml.SafeLoader] = yaml.SafeLoader) -> Any:
    """The plain data of the YAML file at ``path`` (:func:`parse_yaml`); one ``error`` naming
    the file for each way it can be unusable: unreadable, not UTF-8, empty (nothing but blanks
    and comments), not valid YAML, a duplicate key. ``what`` names the file's role in messages."""
    path = Path(path)
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise error(f"{path}: cannot read {what} ({exc.strerror})") from None
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise error(f"{path}: not UTF-8 text (byte 0x{raw[exc.start]:02x} at offset {exc.start}); "
                    f"save the {what} as UTF-8") from None
    try:
        data = parse_yaml(text, root, loader)
    except DuplicateKeyError as exc:
        raise error(f"{path}: {exc}") from None
    except yaml.YAMLError as exc:
        raise error(f"{path}: not valid YAML ({exc})") from None
    except RecursionError:
        raise error(f"{path}: not valid YAML (nested too deeply)") from None
    if data is None:
        raise error(f"{path}: empty {what} (no keys); write the keys to set, or {{}} for every default")
    return data

"""Configurations: pydantic v2 models, validated in one place.

Every configuration of the package (a replication's ``config.json``, a live
session's ``--config`` file) is a :class:`ConfigModel`: unknown keys, wrong
types (no silent coercion: ``"yes"`` is not a bool, ``true`` is not a
number, ``"200"`` is not a rate) and out-of-range values are rejected, and
the defaults live in the model. :func:`load_config` reads a file, a mapping
or a model into a model and turns pydantic's errors into one
:class:`ConfigError` whose message names the key's full path::

    config key 'learner.lern': unknown key (known: checkpoint, learn)
    config key 'input.kind': unknown kind 'camra'; expected one of 'simulated', 'playback', 'lsl'

Values are validated as JSON would give them (strict JSON mode: a list may
fill a tuple, a string a path). A file with a key twice in one object is
refused (naming the key, the file and the line of the second), and so is a
configuration nested deeper than :data:`MAX_DEPTH` levels (no configuration
is; a crafted one would exhaust the parser's recursion). A key renamed since (a model's
:attr:`ConfigModel.RENAMED`) or a value renamed since (:attr:`ConfigModel.RENAMED_VALUES`) is refused
before validation, naming the new name::

    config key 'reward.decay' was renamed 'reward_trace_decay'
    config key 'study.heat_x': 'trace_decay' is now 'reward_trace_decay'

This module imports nothing else of the package, so every layer can use it.
"""

from __future__ import annotations

import json
import os
import types
import typing
from collections.abc import Mapping
from pathlib import Path
from typing import Any, ClassVar, TypeVar

from pydantic import BaseModel, ConfigDict, ValidationError

__all__ = [
    "ConfigModel",
    "ConfigError",
    "load_config",
    "config_error",
    "read_json",
    "check_depth",
    "check_renamed",
    "renamed_key",
    "MAX_DEPTH",
]

M = TypeVar("M", bound="ConfigModel")

#: the deepest nesting of objects and arrays a configuration may have (the deepest model is about 6)
MAX_DEPTH = 32


class ConfigError(ValueError):
    """A configuration that cannot be used; the message names the key's full path (:attr:`key`)."""

    def __init__(self, message: str, key: str | None = None) -> None:
        self.key = key
        super().__init__(message)


class ConfigModel(BaseModel):
    """Base of every configuration model: unknown keys forbidden, strict types, finite numbers, immutable."""

    model_config = ConfigDict(extra="forbid", strict=True, frozen=True, validate_default=True, allow_inf_nan=False)

    #: keys renamed since, old -> new: a configuration that still uses an old key is refused, naming the new one
    RENAMED: ClassVar[Mapping[str, str]] = {}
    #: values renamed since, key -> {old -> new} (a key whose values are names: a string or a list of them)
    RENAMED_VALUES: ClassVar[Mapping[str, Mapping[str, str]]] = {}

    def to_json(self) -> dict[str, Any]:
        """The configuration as JSON values, every default filled in."""
        return self.model_dump(mode="json")

    @classmethod
    def prepare(cls, data: dict[str, Any]) -> dict[str, Any]:
        """Fill in what depends on other keys before validation (:func:`load_config` calls it on the JSON
        data; a ``mode="before"`` validator would see Python values, not JSON's)."""
        return data


def load_config(
    model: type[M],
    source: str | os.PathLike | Mapping[str, Any] | BaseModel,
    *,
    overrides: Mapping[str, Any] | None = None,
) -> M:
    """Read ``source`` (a JSON file, a mapping or a model) into ``model``, or raise :class:`ConfigError`.

    ``overrides`` are set on top by dotted key (``{"input.kind": "lsl"}``)
    before validation: the command line's flags.
    """
    where = ""
    if isinstance(source, BaseModel):
        data: Any = source.model_dump(mode="json")
    elif isinstance(source, Mapping):
        check_depth(source)
        data = json.loads(json.dumps(source, default=str))  # a deep copy, with JSON's types
    else:
        p = Path(source)
        where = str(p)
        if not p.is_file():
            raise ConfigError(f"{p}: no such configuration file")
        try:
            data = read_json(p.read_text(), where)
        except UnicodeDecodeError as e:
            raise ConfigError(f"{p}: not valid JSON ({e})") from e
    check_depth(data, where)
    if not isinstance(data, dict):
        raise ConfigError(
            f"{where + ': ' if where else ''}the configuration must be a JSON object, not a JSON {_json_kind(data)}"
        )
    for key, value in (overrides or {}).items():
        node = data
        *head, last = key.split(".")
        for k in head:
            if not isinstance(node.get(k), dict):
                node[k] = {}
            node = node[k]
        node[last] = value
    check_renamed(model, data, where)
    try:
        return model.model_validate_json(json.dumps(model.prepare(data)))
    except ValidationError as e:
        raise config_error(model, e, where) from None


def renamed_key(model: type[BaseModel], key: str) -> str | None:
    """The new name of ``key`` (dotted: ``"study.heat_x"``) if it is one that ``model`` renamed since, else None."""
    node: Any = model
    *head, last = key.split(".")
    for part in head:
        node = _strip(node)
        if not (isinstance(node, type) and issubclass(node, BaseModel)) or part not in node.model_fields:
            return None
        node = node.model_fields[part].annotation
    node = _strip(node)
    if isinstance(node, type) and issubclass(node, ConfigModel) and last not in node.model_fields:
        return node.RENAMED.get(last)
    return None


def check_renamed(model: type[BaseModel], data: Any, where: str = "") -> None:
    """ConfigError if ``data`` (JSON values for ``model``) uses a key or a value renamed since
    (:attr:`ConfigModel.RENAMED`, :attr:`ConfigModel.RENAMED_VALUES`, at any depth), naming its path and the
    new name. A tagged union is followed into the branch its ``kind`` names (every branch without one)."""
    prefix = f"{where}: " if where else ""
    todo: list[tuple[Any, Any, str]] = [(model, data, "")]
    while todo:
        node, value, path = todo.pop()
        branches = _branches(node)
        node = _strip(node)
        if branches is not None:
            kind = value.get("kind") if isinstance(value, dict) else None
            todo += [(m, value, path) for tag, m in branches.items() if kind is None or tag == kind]
        elif isinstance(node, type) and issubclass(node, BaseModel):
            if not isinstance(value, dict):
                continue
            renamed = node.RENAMED if issubclass(node, ConfigModel) else {}
            renamed_values = node.RENAMED_VALUES if issubclass(node, ConfigModel) else {}
            for k, v in value.items():
                at = f"{path}.{k}" if path else k
                if k in renamed and k not in node.model_fields:
                    raise ConfigError(f"{prefix}config key {at!r} was renamed {renamed[k]!r}", at)
                new = renamed_values.get(k, {})
                for i, item in enumerate(v if isinstance(v, list) else [v]):
                    if isinstance(item, str) and item in new:
                        where_item = f"{at}[{i}]" if isinstance(v, list) else at
                        raise ConfigError(
                            f"{prefix}config key {where_item!r}: {item!r} is now {new[item]!r}", where_item
                        )
                if k in node.model_fields:
                    todo.append((node.model_fields[k].annotation, v, at))
        elif typing.get_origin(node) in (typing.Union, types.UnionType):
            todo += [(a, value, path) for a in typing.get_args(node)]
        elif typing.get_origin(node) in (list, tuple) and isinstance(value, list):
            args = [a for a in typing.get_args(node) if a is not Ellipsis]
            if args:
                todo += [(args[min(i, len(args) - 1)], v, f"{path}[{i}]") for i, v in enumerate(value)]
        elif typing.get_origin(node) is dict and isinstance(value, dict):
            args = typing.get_args(node)
            if args:
                todo += [(args[-1], v, f"{path}.{k}" if path else str(k)) for k, v in value.items()]


def _depth_error(where: str, path: str) -> ConfigError:
    at = f" at {path!r}" if path else ""
    return ConfigError(f"{where + ': ' if where else ''}the configuration is nested deeper than {MAX_DEPTH} levels{at}")


def check_depth(data: Any, where: str = "") -> None:
    """ConfigError if objects and arrays nest deeper than :data:`MAX_DEPTH` (walked without recursion)."""
    todo = [(data, 0, "")]
    while todo:
        node, depth, path = todo.pop()
        if isinstance(node, (dict, list)):
            if depth >= MAX_DEPTH:
                raise _depth_error(where, path)
            if isinstance(node, dict):
                todo += [(v, depth + 1, f"{path}.{k}" if path else str(k)) for k, v in node.items()]
            else:
                todo += [(v, depth + 1, f"{path}[{i}]") for i, v in enumerate(node)]


def _key_lines(s: str, start: int, scan_once) -> list[tuple[str, int]]:
    """The keys of the object whose text begins after ``start`` (the index after its ``{``), with their lines."""
    ws = json.decoder.WHITESPACE.match
    out = []
    pos = ws(s, start).end()
    if s[pos : pos + 1] == "}":
        return out
    while True:
        key, after = json.decoder.scanstring(s, pos + 1)
        out.append((key, s.count("\n", 0, pos) + 1))
        pos = ws(s, ws(s, after).end() + 1).end()  # past the ':'
        _, pos = scan_once(s, pos)
        pos = ws(s, pos).end()
        if s[pos : pos + 1] != ",":
            return out
        pos = ws(s, pos + 1).end()


def read_json(text: str, where: str = "") -> Any:
    """JSON text as Python values; ConfigError for invalid JSON, a key twice in an object (naming it, with
    ``where`` and the line of its second occurrence) or a nesting too deep for the parser."""
    dec = json.JSONDecoder()
    plain = json.decoder.JSONObject

    def parse_object(s_and_end, strict, scan_once, object_hook, object_pairs_hook, memo=None):
        pairs, end = plain(s_and_end, strict, scan_once, object_hook, lambda p: p, memo)
        keys = [k for k, _ in pairs]
        if len(set(keys)) != len(keys):
            seen: set[str] = set()
            for key, line in _key_lines(s_and_end[0], s_and_end[1], scan_once):
                if key in seen:
                    raise ConfigError(f"{where + ': ' if where else ''}line {line}: duplicate key {key!r}", key)
                seen.add(key)
        return dict(pairs), end

    dec.parse_object = parse_object
    dec.scan_once = json.scanner.py_make_scanner(dec)  # the Python scanner: it calls parse_object
    try:
        return dec.decode(text)
    except json.JSONDecodeError as e:
        raise ConfigError(f"{where + ': ' if where else ''}not valid JSON ({e})") from None
    except RecursionError:
        raise _depth_error(where, "") from None


def config_error(model: type[BaseModel], err: ValidationError, where: str = "") -> ConfigError:
    """One line from pydantic's errors: the first key's full path and what is wrong with it.

    Where a key may take several types (``true`` or seconds), pydantic reports
    one error per alternative; a broken constraint (``>= 0``) says more than
    a type the value was never meant to have, so it is the one reported.
    """
    errors = err.errors(include_url=False)
    walked = [(_walk(model, tuple(e.get("loc", ()))), e) for e in errors]
    first = walked[0][0][0]
    same = [w for w in walked if w[0][0] == first]
    constraint = [w for w in same if not _type_like(w[1]["type"])]
    (path, parent), e = constraint[0] if constraint else same[0]
    if not constraint and len(same) > 1:  # a value of none of a key's types: name them all
        wants = list(dict.fromkeys(w[1]["msg"].split("should be ", 1)[-1] for w in same))
        e = {**e, "msg": "Input should be " + " or ".join(wants), "type": "union_type"}
    kind, value, ctx = e["type"], e.get("input"), e.get("ctx") or {}
    if kind == "extra_forbidden":
        msg = "unknown key"
        if parent is not None:
            msg += f" (known: {', '.join(sorted(parent.model_fields))})"
    elif kind == "missing":
        msg = "is missing"
    elif kind == "union_tag_invalid":
        key = str(ctx.get("discriminator", "kind")).strip("'")
        path = f"{path}.{key}" if path else key
        msg = f"unknown {key} {ctx.get('tag')!r}; expected one of {ctx.get('expected_tags')}"
    elif kind == "union_tag_not_found":
        key = str(ctx.get("discriminator", "kind")).strip("'")
        path = f"{path}.{key}" if path else key
        msg = "is missing"
    elif kind in ("model_type", "model_attributes_type", "dict_type"):
        msg = f"must be a JSON object, not a JSON {_json_kind(value)}"
    else:
        msg = e["msg"][0].lower() + e["msg"][1:]
        if isinstance(value, (str, int, float, bool, type(None), list)) and (
            not isinstance(value, list) or kind.endswith("_type")
        ):
            msg += f", got {json.dumps(value)[:80]}"
    prefix = f"{where}: " if where else ""
    if not path:
        return ConfigError(f"{prefix}the configuration: {msg}")
    return ConfigError(f"{prefix}config key {path!r}: {msg}", path)


def _type_like(kind: str) -> bool:
    """An error that says which type or value was expected (not a broken constraint of the right type)."""
    return kind.endswith("_type") or kind in ("literal_error", "enum")


def _json_kind(v: Any) -> str:
    return {
        dict: "object",
        list: "array",
        str: "string",
        bool: "boolean",
        int: "number",
        float: "number",
        type(None): "null",
    }.get(type(v), type(v).__name__)


def _walk(model: type[BaseModel], loc: tuple[Any, ...]) -> tuple[str, type[BaseModel] | None]:
    """The user's key path of a pydantic error location, and the model that holds its last key.

    A discriminated union puts the chosen branch's tag into the location
    (``('input', 'playback', 'path')``) and a plain union the alternative's
    name (``('loop', 'spin', 'bool')``): both are dropped, as is any
    validator's own step (``function-after[...]``).
    """
    out = ""
    node: Any = model
    parent: type[BaseModel] | None = None
    skip_label = False
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
            node = _item(node)
            continue
        if not isinstance(part, str) or part.startswith(("function-", "json-or-python", "lax-or-strict")):
            continue
        if skip_label:  # the alternative of a plain union that this error is about
            skip_label = False
            continue
        branches = _branches(node)
        if branches is not None:  # a tagged union: this part is the tag that chose the branch
            node = branches.get(part)
            continue
        node = _strip(node)
        parent = node if isinstance(node, type) and issubclass(node, BaseModel) else None
        out += ("." if out else "") + part
        field = parent.model_fields.get(part) if parent is not None else None
        node = None if field is None else field.annotation
        stripped = _strip(node)
        skip_label = typing.get_origin(stripped) in (typing.Union, types.UnionType) and _branches(node) is None
    return out, parent


def _branches(node: Any) -> dict[str, type[BaseModel]] | None:
    """A discriminated union of models -> {tag: model}; anything else -> None."""
    node = _strip(node)
    args = typing.get_args(node)
    if typing.get_origin(node) not in (typing.Union, types.UnionType):
        return None
    out = {}
    for a in args:
        a = _strip(a)
        if isinstance(a, type) and issubclass(a, BaseModel) and "kind" in a.model_fields:
            for tag in typing.get_args(a.model_fields["kind"].annotation):
                out[tag] = a
    return out or None


def _strip(node: Any) -> Any:
    """Annotated[X, ...] -> X; Optional[X] (X | None) -> X when X alone remains."""
    while typing.get_origin(node) is typing.Annotated:
        node = typing.get_args(node)[0]
    if typing.get_origin(node) in (typing.Union, types.UnionType):
        rest = [a for a in typing.get_args(node) if a is not type(None)]
        if len(rest) == 1:
            return _strip(rest[0])
        return typing.Union[tuple(rest)]  # noqa: UP007 - a runtime union of the remaining members
    return node


def _item(node: Any) -> Any:
    """The element type of list[X] / tuple[X, ...] / dict[str, X]."""
    node = _strip(node)
    args = typing.get_args(node)
    return args[-1] if args else None

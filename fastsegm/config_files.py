"""Reading the YAML settings files of the CLI into checked dataclasses, with errors naming the file.

Values are type-checked where they are read, against the dataclass's annotations (or, for the
dict-shaped configs, a table of types; `check_value`):

- `int`: an integer (`batch_size: 2.5` and `batch_size: true` are errors);
- `float`: a number; an integer is taken as the float it equals. PyYAML (YAML 1.1) reads a number
  in exponent form without a dot, such as `lr: 1e-3`, as the *string* "1e-3": such a string is
  accepted as the number it spells (and only such a string: `lr: "fast"` is an error);
- `bool`: true or false only (`hflip: "no"`, quoted, is a string; `hflip: 1` an integer: errors);
- `str`: a string; `X | None`: X or null; `tuple[...]` / `list[...]`: a YAML list of such values;
  `Literal[...]`: one of the listed values.

An error names the source (the file, or "flags"), the section, the key, the expected type and
the value found.
"""

from __future__ import annotations

import collections.abc
import dataclasses
import re
import types
import typing
from pathlib import Path
from typing import Any, Mapping, TypeVar

T = TypeVar("T")

#: A number in exponent form that YAML 1.1 (PyYAML) leaves a string: 1e-3, 5E+4, -2.5e-7.
_EXPONENT_NUMBER = re.compile(r"^[-+]?(?:\d+\.?\d*|\.\d+)[eE][-+]?\d+$")


def read_yaml_mapping(path: str | Path, what: str) -> dict[str, Any]:
    """The mapping in the YAML file `path` (an empty file is {}); `what` names the kind of file in
    errors ("finetune config"). Raises FileNotFoundError / ValueError naming the file."""
    import yaml

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{what} {path} does not exist")
    try:
        values = yaml.safe_load(path.read_text(encoding="utf-8")) or {}
    except yaml.YAMLError as exc:
        raise ValueError(f"{path}: not valid YAML: {exc}") from None
    if not isinstance(values, dict):
        raise ValueError(f"{path}: expected a mapping of {what} options, got {type(values).__name__}")
    return values


class ConfigTypeError(ValueError):
    """A config value of the wrong type (a ValueError, so the CLI reports it as bad input)."""


def describe(annotation: Any) -> str:
    """The expected type in words: 'an integer', 'a number or null', 'a list of integers', ..."""
    origin, args = typing.get_origin(annotation), typing.get_args(annotation)
    if annotation is Any:
        return "any value"
    if annotation is type(None) or annotation is None:
        return "null"
    if origin in (typing.Union, types.UnionType):
        parts = [describe(a) for a in args if a is not type(None)]
        text = " or ".join(parts)
        return f"{text} or null" if type(None) in args else text
    if origin is typing.Literal:
        return "one of " + ", ".join(repr(a) for a in args)
    if origin in (tuple, list, collections.abc.Sequence):
        inner = [a for a in args if a is not Ellipsis]
        if len(inner) == 1:
            return f"a list of {_plural(describe(inner[0]))}"
        return "a list" if not inner else f"a list of {len(inner)} values ({', '.join(map(describe, inner))})"
    if origin in (dict, collections.abc.Mapping) or annotation in (dict, collections.abc.Mapping):
        return "a mapping"
    names = {bool: "true or false", int: "an integer", float: "a number", str: "a string"}
    if annotation in names:
        return names[annotation]
    return f"a {getattr(annotation, '__name__', annotation)}"


def _plural(text: str) -> str:
    for article in ("an ", "a "):
        if text.startswith(article):
            word = text[len(article):]
            return word if word.endswith("s") else word + "s"
    return text


def _hint(value: Any, annotation: Any) -> str:
    """Why a value the user wrote does not read as they meant, when that is clear."""
    wants = set(typing.get_args(annotation) or (annotation,))
    if isinstance(value, str) and bool in wants and value.strip().lower() in _BOOL_WORDS:
        return "; write true or false, without quotes"
    if isinstance(value, str) and wants & {int, float}:
        try:
            float(value)
        except ValueError:
            return ""
        return "; write the number without quotes"
    if isinstance(value, float) and int in wants and float not in wants:
        return "; a whole number is needed"
    return ""


_BOOL_WORDS = ("true", "false", "yes", "no", "on", "off", "y", "n", "1", "0")


_NO_MATCH = object()


def _convert(value: Any, annotation: Any) -> Any:
    """`value` as `annotation` wants it, or _NO_MATCH."""
    if annotation is Any:
        return value
    if annotation is type(None) or annotation is None:
        return value if value is None else _NO_MATCH
    origin, args = typing.get_origin(annotation), typing.get_args(annotation)
    if origin in (typing.Union, types.UnionType):
        if value is None:
            return None if type(None) in args else _NO_MATCH
        for member in args:
            if member is not type(None):
                converted = _convert(value, member)
                if converted is not _NO_MATCH:
                    return converted
        return _NO_MATCH
    if origin is typing.Literal:
        return value if any(value == a and type(value) is type(a) for a in args) else _NO_MATCH
    if origin in (tuple, list, collections.abc.Sequence):
        if not isinstance(value, (list, tuple)):
            return _NO_MATCH
        if origin is tuple and args and args[-1] is not Ellipsis:
            if len(args) != len(value):
                return _NO_MATCH
            items = [_convert(v, a) for v, a in zip(value, args)]
        else:
            item_type = args[0] if args else Any
            items = [_convert(v, item_type) for v in value]
        if any(item is _NO_MATCH for item in items):
            return _NO_MATCH
        return tuple(items) if origin is tuple else list(items)
    if origin in (dict, collections.abc.Mapping) or annotation in (dict, collections.abc.Mapping):
        if not isinstance(value, Mapping):
            return _NO_MATCH
        value_type = args[1] if len(args) == 2 else Any
        items = {k: _convert(v, value_type) for k, v in value.items()}
        return _NO_MATCH if any(v is _NO_MATCH for v in items.values()) else items
    if annotation is bool:
        return value if isinstance(value, bool) else _NO_MATCH
    if annotation is int:
        return value if isinstance(value, int) and not isinstance(value, bool) else _NO_MATCH
    if annotation is float:
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            return float(value)
        if isinstance(value, str) and _EXPONENT_NUMBER.match(value.strip()):
            return float(value)
        return _NO_MATCH
    if isinstance(annotation, type):
        return value if isinstance(value, annotation) else _NO_MATCH
    return value  # an annotation this reader does not know: no check


def check_value(value: Any, annotation: Any, where: str) -> Any:
    """`value` checked against the type `annotation` (and converted: an int or an exponent string
    for a float field, a list for a tuple field). `where` names the value in the error ("my.yaml:
    pretrain option 'lr'"). Raises ConfigTypeError (a ValueError) naming `where`, the expected type
    and the value."""
    converted = _convert(value, annotation)
    if converted is _NO_MATCH:
        raise ConfigTypeError(f"{where} must be {describe(annotation)}, got {_found(value)}"
                              f"{_hint(value, annotation)}")
    return converted


def _found(value: Any) -> str:
    """A value as the YAML that gave it reads: null, true, the string '1', 2.5 (a float)."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, str):
        return f"the string {value!r}"
    return f"{value!r} ({type(value).__name__})"


def check_values(values: Mapping[str, Any], types_by_key: Mapping[str, Any], where: str) -> dict[str, Any]:
    """Every value of `values` whose key `types_by_key` lists, checked (`check_value`) as
    "{where}.{key}"; other keys pass unchanged. For the dict-shaped configs, whose values are
    stored as given: an integer of a float field stays an integer."""
    checked = {}
    for key, value in values.items():
        if key in types_by_key:
            converted = check_value(value, types_by_key[key], f"{where}.{key}")
            # An integer stays one (a float field takes it as is): the value, as written, may be
            # hashed or stored.
            is_int = isinstance(value, int) and not isinstance(value, bool)
            value = value if is_int and isinstance(converted, float) else converted
        checked[key] = value
    return checked


def field_types(cls: type) -> dict[str, Any]:
    """The resolved annotation of each field of the dataclass `cls`."""
    hints = typing.get_type_hints(cls)
    return {field.name: hints.get(field.name, Any) for field in dataclasses.fields(cls)}


def dataclass_from_mapping(cls: type[T], values: Mapping[str, Any], source: str, what: str) -> T:
    """`cls(**values)` for a dataclass, refusing unknown keys and values of the wrong type (the
    field's annotation, `check_value`). Raises ValueError naming `source` (a file or "flags"), the
    key, and the known keys or the expected type; `what` names the options ("pretrain")."""
    fields = field_types(cls)
    unknown = sorted(set(values) - set(fields))
    if unknown:
        raise ValueError(f"{source}: unknown {what} option(s) {unknown}; known: {sorted(fields)}")
    checked = {key: check_value(value, fields[key], f"{source}: {what} option {key!r}")
               for key, value in values.items()}
    try:
        return cls(**checked)
    except TypeError as exc:
        raise ValueError(f"{source}: {exc}") from None

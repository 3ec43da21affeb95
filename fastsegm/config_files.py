"""Reading the YAML settings files of the CLI into checked dataclasses, with errors naming the file."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any, Mapping, TypeVar

T = TypeVar("T")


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


def dataclass_from_mapping(cls: type[T], values: Mapping[str, Any], source: str, what: str) -> T:
    """`cls(**values)` for a dataclass, refusing unknown keys. Raises ValueError naming `source`
    (a file or "flags"), the unknown keys and the known ones; `what` names the options."""
    fields = {field.name for field in dataclasses.fields(cls)}
    unknown = sorted(set(values) - fields)
    if unknown:
        raise ValueError(f"{source}: unknown {what} option(s) {unknown}; known: {sorted(fields)}")
    try:
        return cls(**dict(values))
    except TypeError as exc:
        raise ValueError(f"{source}: {exc}") from None

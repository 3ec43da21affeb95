"""A workflow config checked against its schema: types, allowed values, unknown keys, defaults.

`check_config` fills in the defaults of `workflow/schemas/config.schema.yaml` object by object,
then validates the result; the first problem becomes a `PlanError` that names the key, so a bad
value stops the DAG before any job (`fastsegm.plan.Plan` calls it). `check_protocol_sections`
catches the one kind of unread key the schema cannot see. Torch-free.
"""

from __future__ import annotations

import copy
import json
from pathlib import Path
from typing import Any, Mapping

#: fastsegm/schemas links to the checkout's workflow/schemas/ and is package data, so an installed
#: fastsegm (a wheel, not only a checkout) checks configs too. Resolved: in a checkout this is
#: workflow/schemas/config.schema.yaml itself, the file the messages name.
SCHEMA_PATH = (Path(__file__).resolve().parent / "schemas" / "config.schema.yaml").resolve()


class PlanError(ValueError):
    """A workflow config that cannot be run: the message names the key and what was expected."""


def load_schema(path: str | Path = SCHEMA_PATH) -> dict[str, Any]:
    """The workflow config's JSON schema (YAML on disk)."""
    import yaml

    with open(path, encoding="utf-8") as handle:
        return yaml.safe_load(handle)


def _key_path(error: Any) -> str:
    return ".".join(str(part) for part in error.absolute_path) or "(top level)"


def _fill_defaults(value: Any, schema: Mapping[str, Any]) -> Any:
    """A copy of `value` with the schema's defaults filled in, object by object."""
    if isinstance(value, dict) and schema.get("type") == "object":
        out = dict(value)
        properties = schema.get("properties", {})
        for key, sub in properties.items():
            if key not in out and "default" in sub:
                out[key] = copy.deepcopy(sub["default"])
            if key in out:
                out[key] = _fill_defaults(out[key], sub)
        extra = schema.get("additionalProperties")
        if isinstance(extra, Mapping):
            for key in out:
                if key not in properties:
                    out[key] = _fill_defaults(out[key], extra)
        return out
    return value


def check_config(config: Mapping[str, Any], schema: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """The config with defaults filled in. Raises PlanError naming the first bad key (types,
    allowed values, unknown keys), after the schema's defaults are applied."""
    import jsonschema

    schema = load_schema() if schema is None else schema
    filled = _fill_defaults(json.loads(json.dumps(dict(config))), schema)
    validator = jsonschema.Draft202012Validator(schema)
    errors = sorted(validator.iter_errors(filled), key=lambda e: (list(e.absolute_path), e.message))
    if errors:
        first = errors[0]
        more = f" (and {len(errors) - 1} more problem(s))" if len(errors) > 1 else ""
        raise PlanError(f"config key {_key_path(first)}: {first.message}{more}; every key is described "
                        f"in workflow/schemas/config.schema.yaml")
    return filled


def check_protocol_sections(config: Mapping[str, Any]) -> None:
    """protocol_settings.datasets.D is keyed by protocol ('all' or a protocol's name): a method's
    name there (other than its protocol's) is read by no method, so its settings would be silently
    ignored. Raises PlanError naming the key and where a method's own settings go."""
    methods = config.get("methods", {})
    for dataset, sections in config["protocol_settings"].get("datasets", {}).items():
        for key in sections:
            entry = methods.get(key)
            if entry is not None and entry.get("protocol") != key:
                raise PlanError(f"config key protocol_settings.datasets.{dataset}.{key}: {key!r} is a method, "
                                f"not a protocol; these sections are keyed by protocol ('all' or a methods' "
                                f"protocol), so no method reads it: put {key}'s own settings in "
                                f"methods.{key}.settings")

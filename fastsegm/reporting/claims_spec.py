"""The claims spec (claims.yaml): loaded, checked, its `for_each` checks expanded.

`fastsegm.reporting.claims` decides the checks; this module only reads them, so that a malformed
spec fails before any result is looked at, naming the claim and the check.
"""

from __future__ import annotations

import operator
from pathlib import Path
from typing import Any, Mapping

from fastsegm.reporting.cells import VALUE_KEYS
from fastsegm.reporting.collect import METRIC_KEYS
from fastsegm.reporting.intervals import INTERVAL_MODES
from fastsegm.reporting.published import load_yaml_resource

OPERATORS = {">=": operator.ge, ">": operator.gt, "<=": operator.le, "<": operator.lt}
CHECK_KINDS = ("compare", "within", "highest", "stream")


def load_claims_spec(path: str | Path | None = None) -> dict[str, Any]:
    """The claims spec (the package's claims.yaml by default), checked and with for_each expanded.

    Raises ValueError naming the claim and check when a kind, operator, value or cell is malformed.
    """
    data, where = load_yaml_resource(path, "claims.yaml")
    tol = data.get("tolerance", {})
    if not isinstance(tol, Mapping) or not isinstance(tol.get("floor", 1.0), (int, float)) \
            or tol.get("std", "larger") not in ("larger", "none"):
        raise ValueError(f"{where}: tolerance must be {{floor: number, std: larger|none}}, got {tol!r}")
    claims = data.get("claims")
    if not isinstance(claims, list) or not claims:
        raise ValueError(f"{where}: 'claims' must be a non-empty list")
    spec = {"tolerance": {"floor": float(tol.get("floor", 1.0)), "std": tol.get("std", "larger")},
            "claims": [], "where": where}
    for i, claim in enumerate(claims):
        label = f"{where}: claims[{i}]"
        if not isinstance(claim, Mapping) or "id" not in claim or "text" not in claim \
                or not isinstance(claim.get("checks"), list) or not claim["checks"]:
            raise ValueError(f"{label}: a claim needs id, text and a non-empty list of checks")
        checks = []
        for j, check in enumerate(claim["checks"]):
            checks.extend(_expand(check, f"{label} (id {claim['id']}).checks[{j}]"))
        spec["claims"].append({"id": str(claim["id"]), "text": str(claim["text"]), "checks": checks})
    return spec


def _expand(check: Any, label: str) -> list[dict[str, Any]]:
    if not isinstance(check, Mapping) or check.get("kind") not in CHECK_KINDS:
        raise ValueError(f"{label}: kind must be one of {CHECK_KINDS}, got {check!r}")
    items = check.get("for_each")
    if items is None:
        return [_validated(dict(check), label)]
    if not isinstance(items, list) or not items:
        raise ValueError(f"{label}: for_each must be a non-empty list")

    def fill(value: Any, name: str) -> Any:
        if isinstance(value, str):
            return value.replace("{method}", name)
        if isinstance(value, Mapping):
            return {k: fill(v, name) for k, v in value.items()}
        if isinstance(value, list):
            return [fill(v, name) for v in value]
        return value

    base = {k: v for k, v in check.items() if k != "for_each"}
    return [_validated(fill(base, str(name)), f"{label} [{name}]") for name in items]


def _validated(check: dict[str, Any], label: str) -> dict[str, Any]:
    kind = check["kind"]
    if check.setdefault("op", ">=" if kind == "compare" else ">") not in OPERATORS:
        raise ValueError(f"{label}: op {check['op']!r} is not one of {list(OPERATORS)}")
    if kind in ("compare", "within"):
        for side in ("left", "right"):
            ref = check.get(side)
            if not isinstance(ref, Mapping) or not isinstance(ref.get("cell"), str) \
                    or ref.get("value") not in VALUE_KEYS:
                raise ValueError(f"{label}: {side} must be {{cell: name, value: one of {list(VALUE_KEYS)}}}, "
                                 f"got {ref!r}")
    else:
        if not isinstance(check.get("cell"), str) or check.get("value") not in VALUE_KEYS:
            raise ValueError(f"{label}: needs cell (a name) and value (one of {list(VALUE_KEYS)})")
        others = check.get("among" if kind == "highest" else "baselines")
        if not isinstance(others, list) or not others:
            raise ValueError(f"{label}: {'among' if kind == 'highest' else 'baselines'} must be a non-empty list")
        if kind == "stream" and not isinstance(check.get("n_B"), int):
            raise ValueError(f"{label}: stream needs an integer n_B")
    offset = check.get("offset", 0)
    if not (isinstance(offset, (int, float)) or offset in ("tol", "-tol", "+tol")):
        raise ValueError(f"{label}: offset must be a number, 'tol' or '-tol', got {offset!r}")
    if not isinstance(check.get("scale", 1), (int, float)):
        raise ValueError(f"{label}: scale must be a number")
    if "tol" in check and not isinstance(check["tol"], (int, float)):
        raise ValueError(f"{label}: tol must be a number (points)")
    if "interval" in check:
        values = ([check[side]["value"] for side in ("left", "right")] if kind in ("compare", "within")
                  else [check["value"]])
        if check["interval"] not in INTERVAL_MODES or kind == "within" or any(v not in METRIC_KEYS for v in values):
            raise ValueError(f"{label}: interval must be one of {list(INTERVAL_MODES)}, on a compare, highest or "
                             f"stream check of mAPs ({list(METRIC_KEYS)}); got interval {check['interval']!r} on "
                             f"a {kind} check of {values}")
    return check

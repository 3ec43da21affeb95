"""Decide the paper's claims from a ResultSet, with the checks of claims.yaml.

The checks name the paper's methods (roles); the report passes the measured cells keyed by role
(`cells.role_view`). Every verdict is computed from the cells (never typed) and comes with the
numbers that decided it (named by the measured method). Statuses: "holds", "does not hold",
"not run" (a cell or value it needs has no data). A check with `interval: disjoint` also needs the
bootstrap intervals of the mAPs it orders to be disjoint (`fastsegm.reporting.intervals`).
"""

from __future__ import annotations

import dataclasses
import operator
from pathlib import Path
from typing import Any, Mapping

from fastsegm.reporting.cells import VALUE_KEYS, Cell, ResultSet, Stat, nearest_point, stream_point
from fastsegm.reporting.collect import METRIC_KEYS
from fastsegm.reporting.intervals import INTERVAL_MODES, disjointness
from fastsegm.reporting.published import load_yaml_resource

HOLDS, FAILS, NOT_RUN = "holds", "does not hold", "not run"
OPERATORS = {">=": operator.ge, ">": operator.gt, "<=": operator.le, "<": operator.lt}
CHECK_KINDS = ("compare", "within", "highest", "stream")


@dataclasses.dataclass
class CheckResult:
    """One check of a claim: what it compares, its status and the deciding numbers."""

    description: str
    status: str
    numbers: str


@dataclasses.dataclass
class ClaimResult:
    """A claim on one dataset: holds if every check holds, does not hold if one fails, else not run."""

    claim: str
    text: str
    dataset: str
    checks: list[CheckResult]

    @property
    def status(self) -> str:
        statuses = [c.status for c in self.checks]
        if FAILS in statuses:
            return FAILS
        if statuses and all(s == HOLDS for s in statuses):
            return HOLDS
        return NOT_RUN

    @property
    def numbers(self) -> str:
        return "; ".join(f"{c.numbers} [{c.status}]" for c in self.checks)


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


def _fmt(stat: Stat, key: str) -> str:
    if stat.mean is None:
        return "—"
    unit = " s" if key.endswith("_s") else ""
    spread = f" ± {stat.std:.2f}" if stat.std is not None else ""
    return f"{stat.mean:.2f}{spread}{unit} (n={stat.n})"


def _describe(cell: Cell, key: str) -> str:
    """"ours mAP50_segm 83.06 ± 0.92 (n_B = 10)", with missing trials and stand-ins flagged."""
    extras = []
    if cell.config.get("n_B") is not None:
        extras.append(f"n_B = {cell.config['n_B']}")
    if cell.config.get("budget_s") is not None:
        extras.append(f"budget {cell.config['budget_s']:g} s")
    if cell.missing_trials:
        extras.append(f"n = {cell.trials_label()}")
    if "stands in" in cell.note:
        extras.append(cell.note)
    extra = f" ({'; '.join(extras)})" if extras else ""
    return f"{cell.name} {key} {_fmt(cell.stat(key), key)}{extra}"


def tolerance(spec: Mapping[str, Any], check: Mapping[str, Any], *stats: Stat) -> float:
    """tol = max(floor, the larger std of the compared stats), or the check's own `tol`."""
    if "tol" in check:
        return float(check["tol"])
    floor = spec["tolerance"]["floor"]
    if spec["tolerance"]["std"] == "none":
        return floor
    return max([floor] + [s.std for s in stats if s.std is not None])


def _lookup(results: ResultSet, dataset: str, ref: Mapping[str, Any]) -> tuple[Cell | None, str]:
    cell = results.cell(dataset, ref["cell"])
    if cell is None:
        return None, f"no data for {ref['cell']}"
    if cell.stat(ref["value"]).mean is None:
        return None, f"no {ref['value']} for {ref['cell']}"
    return cell, ""


def _compare(results: ResultSet, dataset: str, check: Mapping[str, Any], spec: Mapping[str, Any]) -> CheckResult:
    left, right = check["left"], check["right"]
    op, scale, offset = check["op"], float(check.get("scale", 1)), check.get("offset", 0)
    scale_text = f"{scale:g} × " if scale != 1 else ""
    if isinstance(offset, str):
        offset_text = " - tol" if offset.startswith("-") else " + tol"
    else:
        offset_text = f" {'+' if offset >= 0 else '-'} {abs(offset):g}" if offset else ""
    desc = f"{left['cell']}.{left['value']} {op} {scale_text}{right['cell']}.{right['value']}{offset_text}"
    lcell, why_l = _lookup(results, dataset, left)
    rcell, why_r = _lookup(results, dataset, right)
    if lcell is None or rcell is None:
        return CheckResult(desc, NOT_RUN, "; ".join(w for w in (why_l, why_r) if w))
    lstat, rstat = lcell.stat(left["value"]), rcell.stat(right["value"])
    if isinstance(offset, str):
        tol = tolerance(spec, check, lstat, rstat)
        shift, shift_text = (-tol, f" - tol {tol:.2f}") if offset.startswith("-") else (tol, f" + tol {tol:.2f}")
    else:
        shift, shift_text = float(offset), (f" {'+' if offset >= 0 else '-'} {abs(offset):g}" if offset else "")
    bound = scale * rstat.mean + shift
    status = HOLDS if OPERATORS[op](lstat.mean, bound) else FAILS
    ratio = ""
    if left["value"].endswith("_s") and right["value"].endswith("_s") and rstat.mean > 0 and lstat.mean > 0:
        quotient = lstat.mean / rstat.mean
        ratio = f"; {lcell.name}/{rcell.name} = {quotient:.3f}" + (f" (1/{1 / quotient:.1f})" if quotient < 1 else "")
    result = f" = {bound:.2f}" if scale != 1 or shift else ""
    numbers = (f"{_describe(lcell, left['value'])} {op} {scale_text}{_describe(rcell, right['value'])}"
               f"{shift_text}{result}{ratio}")
    if check.get("interval"):
        higher = (lcell, left["value"], rcell, right["value"])
        pair = higher if op in (">", ">=") else higher[2:] + higher[:2]
        status, numbers = _with_intervals(status, numbers, [pair])
    return CheckResult(desc, status, numbers)


def _with_intervals(status: str, numbers: str, pairs: list[tuple[Cell, str, Cell, str]]) -> tuple[str, str]:
    """A check's status and numbers once its intervals are asked to be disjoint: a check that holds
    on the means does not hold when a pair's intervals overlap."""
    overlap, text = disjointness(pairs)
    if status == HOLDS and overlap:
        return FAILS, f"{numbers}; {text}: the difference is within the test-set sampling error"
    return status, f"{numbers}; {text}"


def _within(results: ResultSet, dataset: str, check: Mapping[str, Any], spec: Mapping[str, Any]) -> CheckResult:
    left, right = check["left"], check["right"]
    desc = f"|{left['cell']}.{left['value']} - {right['cell']}.{right['value']}| <= tol"
    lcell, why_l = _lookup(results, dataset, left)
    rcell, why_r = _lookup(results, dataset, right)
    if lcell is None or rcell is None:
        return CheckResult(desc, NOT_RUN, "; ".join(w for w in (why_l, why_r) if w))
    lstat, rstat = lcell.stat(left["value"]), rcell.stat(right["value"])
    tol = tolerance(spec, check, lstat, rstat)
    gap = abs(lstat.mean - rstat.mean)
    numbers = (f"|{_describe(lcell, left['value'])} - {_describe(rcell, right['value'])}| = {gap:.2f}"
               f" vs tol {tol:.2f}")
    return CheckResult(desc, HOLDS if gap <= tol else FAILS, numbers)


def _highest(results: ResultSet, dataset: str, check: Mapping[str, Any], spec: Mapping[str, Any]) -> CheckResult:
    key, op = check["value"], check["op"]
    desc = f"{check['cell']}.{key} {op} every other of {', '.join(check['among'])}"
    cell, why = _lookup(results, dataset, {"cell": check["cell"], "value": key})
    others = {name: results.cell(dataset, name) for name in check["among"] if name != check["cell"]}
    present = [c for c in others.values() if c is not None and c.stat(key).mean is not None]
    absent = [n for n, c in others.items() if c is None or c.stat(key).mean is None]
    if cell is None or not present:
        return CheckResult(desc, NOT_RUN, why or "no other method has data")
    best = max(present, key=lambda c: c.stat(key).mean)
    status = HOLDS if OPERATORS[op](cell.stat(key).mean, best.stat(key).mean) else FAILS
    numbers = f"{_describe(cell, key)} {op} best other {_describe(best, key)}"
    if absent:
        numbers += f" (no data: {', '.join(absent)})"
    if check.get("interval"):
        status, numbers = _with_intervals(status, numbers, [(cell, key, other, key) for other in present])
    return CheckResult(desc, status, numbers)


def _stream(results: ResultSet, dataset: str, check: Mapping[str, Any], spec: Mapping[str, Any]) -> CheckResult:
    key, op, n_B = check["value"], check["op"], check["n_B"]
    desc = f"{check['cell']}.{key} at n_B = {n_B} {op} each baseline at the nearest budget"
    point = stream_point(results, dataset, check["cell"], n_B)
    if point is None or point.stat(key).mean is None or point.stat("after_acquisition_s").mean is None:
        return CheckResult(desc, NOT_RUN, f"no {check['cell']} run at n_B = {n_B} with {key} and timings")
    t = point.stat("after_acquisition_s").mean
    parts, failed, absent, nearest = [], False, [], []
    for baseline in check["baselines"]:
        near = nearest_point(results.curves.get(dataset, {}).get(baseline, []), t, key)
        if near is None:
            absent.append(baseline)
            continue
        nearest.append(near)
        ok = OPERATORS[op](point.stat(key).mean, near.stat(key).mean)
        failed |= not ok
        budget = near.config.get("budget_s")
        where = f"budget {budget:g} s, " if budget is not None else ""
        parts.append(f"{baseline} ({where}{near.stat('after_acquisition_s').mean:.1f} s): "
                     f"{_fmt(near.stat(key), key)}{'' if ok else ' (not exceeded)'}")
    if not parts:
        return CheckResult(desc, NOT_RUN, f"no baseline has a trade-off curve ({', '.join(absent)})")
    numbers = (f"{check['cell']} n_B = {n_B} at {t:.1f} s after acquisition: {_fmt(point.stat(key), key)} "
               f"{op} " + "; ".join(parts))
    if absent:
        numbers += f" (no curve: {', '.join(absent)})"
    status = FAILS if failed else HOLDS
    if check.get("interval"):
        status, numbers = _with_intervals(status, numbers, [(point, key, near, key) for near in nearest])
    return CheckResult(desc, status, numbers)


_CHECKERS = {"compare": _compare, "within": _within, "highest": _highest, "stream": _stream}


def evaluate_claims(results: ResultSet, spec: Mapping[str, Any],
                    datasets: list[str] | None = None) -> list[ClaimResult]:
    """Every claim of `spec` on every dataset (default: all datasets of `results`, sorted)."""
    datasets = sorted(set(results.cells) | set(results.curves)) if datasets is None else datasets
    out = []
    for dataset in datasets:
        for claim in spec["claims"]:
            checks = [_CHECKERS[c["kind"]](results, dataset, c, spec) for c in claim["checks"]]
            out.append(ClaimResult(claim["id"], claim["text"], dataset, checks))
    return out

"""Decide the paper's claims from a ResultSet, with the checks of claims.yaml.

The checks name the paper's methods (roles); the report passes the measured cells keyed by role
(`cells.role_view`). Every verdict is computed from the cells (never typed) and comes with the
numbers that decided it (named by the measured method) and the fewest trials they rest on (`n`;
the report prints "n = 1" beside a verdict that rests on one trial, whose spread is unknown).
Statuses: "holds", "does not hold", "not run" (a cell or value it needs has no data, or the cell
is a stand-in for a configuration that was not run: `Cell.stand_in`), and "partial": a `highest` or
`stream` check that holds against the comparators with data while others have none, or a claim
some of whose checks hold while the others were not run. A stand-in or a missing comparator
never gives "holds". The spec is read by `claims_spec` (re-exported here: `load_claims_spec`).
mAPs are compared by their mean over trials, times by their median (`cells.time_of`). A check
with `interval: disjoint` also needs the bootstrap intervals of the mAPs it orders to be disjoint
(`fastsegm.reporting.intervals`).
"""

from __future__ import annotations

import dataclasses
from typing import Any, Mapping

from fastsegm.reporting.cells import (STREAM_VARIANT, Cell, ResultSet, Stat, nearest_point, stream_point,
                                      stream_time, time_of)
from fastsegm.reporting.claims_spec import OPERATORS, load_claims_spec
from fastsegm.reporting.intervals import disjointness

__all__ = ["CheckResult", "ClaimResult", "FAILS", "HOLDS", "NOT_RUN", "PARTIAL", "evaluate_claims",
           "load_claims_spec", "tolerance", "verdict"]

HOLDS, FAILS, NOT_RUN, PARTIAL = "holds", "does not hold", "not run", "partial"


def verdict(status: str, n: int | None) -> str:
    """A status as the report prints it: "holds (n = 1)" when it rests on a single trial."""
    return f"{status} (n = 1)" if n == 1 else status


@dataclasses.dataclass
class CheckResult:
    """One check of a claim: what it compares, its status, the deciding numbers and the fewest
    trials of the cells that decided it (None when not run)."""

    description: str
    status: str
    numbers: str
    n: int | None = None


@dataclasses.dataclass
class ClaimResult:
    """A claim on one dataset: does not hold if a check fails, holds if every check holds, not run
    if no check was decided, else partial."""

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
        if all(s == NOT_RUN for s in statuses):
            return NOT_RUN
        return PARTIAL

    @property
    def n(self) -> int | None:
        """The fewest trials any decided check rests on (None if none was decided)."""
        counts = [c.n for c in self.checks if c.n is not None]
        return min(counts) if counts else None

    @property
    def verdict(self) -> str:
        return verdict(self.status, self.n)

    @property
    def numbers(self) -> str:
        return "; ".join(f"{c.numbers} [{verdict(c.status, c.n)}]" for c in self.checks)


def _is_time(key: str) -> bool:
    return key.endswith("_s")


def _value(cell: Cell, key: str) -> float | None:
    """What a check compares: a time's median over trials (`time_of`), an mAP's mean."""
    return time_of(cell, key) if _is_time(key) else cell.stat(key).mean


def _fmt(stat: Stat, key: str) -> str:
    if stat.mean is None:
        return "—"
    spread = f" ± {stat.std:.2f}" if stat.std is not None else ""
    if _is_time(key) and stat.median is not None:
        return f"median {stat.median:.2f} s (mean {stat.mean:.2f}{spread}, n={stat.n})"
    return f"{stat.mean:.2f}{spread}{' s' if _is_time(key) else ''} (n={stat.n})"


def _describe(cell: Cell, key: str) -> str:
    """"ours mAP50_segm 83.06 ± 0.92 (n=3) (n_B = 10)", with missing trials and loaded phases flagged."""
    extras = []
    if cell.config.get("n_B") is not None:
        extras.append(f"n_B = {cell.config['n_B']}")
    if cell.config.get("budget_s") is not None:
        extras.append(f"budget {cell.config['budget_s']:g} s")
    if cell.missing_trials:
        extras.append(f"n = {cell.trials_label()}")
    if _is_time(key) and cell.loaded:
        extras.append(f"loaded: {', '.join(cell.loaded)}")
    extra = f" ({'; '.join(extras)})" if extras else ""
    return f"{cell.name} {key} {_fmt(cell.stat(key), key)}{extra}"


def _usable(cell: Cell | None, name: str, key: str) -> str:
    """Why `cell` cannot decide a check on `key` ("" when it can)."""
    if cell is None:
        return f"no data for {name}"
    if cell.stand_in:
        return f"{name} was not run ({cell.stand_in})"
    if _value(cell, key) is None:
        return f"no {key} for {name}"
    return ""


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
    why = _usable(cell, ref["cell"], ref["value"])
    return (None, why) if why else (cell, "")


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
    lvalue, rvalue = _value(lcell, left["value"]), _value(rcell, right["value"])
    if isinstance(offset, str):
        tol = tolerance(spec, check, lstat, rstat)
        shift, shift_text = (-tol, f" - tol {tol:.2f}") if offset.startswith("-") else (tol, f" + tol {tol:.2f}")
    else:
        shift, shift_text = float(offset), (f" {'+' if offset >= 0 else '-'} {abs(offset):g}" if offset else "")
    bound = scale * rvalue + shift
    status = HOLDS if OPERATORS[op](lvalue, bound) else FAILS
    ratio = ""
    if _is_time(left["value"]) and _is_time(right["value"]) and rvalue > 0 and lvalue > 0:
        quotient = lvalue / rvalue
        ratio = f"; {lcell.name}/{rcell.name} = {quotient:.3f}" + (f" (1/{1 / quotient:.1f})" if quotient < 1 else "")
    result = f" = {bound:.2f}" if scale != 1 or shift else ""
    numbers = (f"{_describe(lcell, left['value'])} {op} {scale_text}{_describe(rcell, right['value'])}"
               f"{shift_text}{result}{ratio}")
    check_n = min(lstat.n, rstat.n)
    if check.get("interval"):
        higher = (lcell, left["value"], rcell, right["value"])
        pair = higher if op in (">", ">=") else higher[2:] + higher[:2]
        status, numbers = _with_intervals(status, numbers, [pair])
    return CheckResult(desc, status, numbers, check_n)


def _with_intervals(status: str, numbers: str, pairs: list[tuple[Cell, str, Cell, str]]) -> tuple[str, str]:
    """A check's status and numbers once its intervals are asked to be disjoint: a check that holds
    on the means does not hold when a pair's intervals overlap."""
    overlap, text = disjointness(pairs)
    if status in (HOLDS, PARTIAL) and overlap:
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
    gap = abs(_value(lcell, left["value"]) - _value(rcell, right["value"]))
    numbers = (f"|{_describe(lcell, left['value'])} - {_describe(rcell, right['value'])}| = {gap:.2f}"
               f" vs tol {tol:.2f}")
    return CheckResult(desc, HOLDS if gap <= tol else FAILS, numbers, min(lstat.n, rstat.n))


def _highest(results: ResultSet, dataset: str, check: Mapping[str, Any], spec: Mapping[str, Any]) -> CheckResult:
    key, op = check["value"], check["op"]
    desc = f"{check['cell']}.{key} {op} every other of {', '.join(check['among'])}"
    cell, why = _lookup(results, dataset, {"cell": check["cell"], "value": key})
    others = {name: results.cell(dataset, name) for name in check["among"] if name != check["cell"]}
    present = [c for n, c in others.items() if not _usable(c, n, key)]
    absent = [_usable(c, n, key) for n, c in others.items() if _usable(c, n, key)]
    if cell is None or not present:
        return CheckResult(desc, NOT_RUN, why or "no other method has data: " + "; ".join(absent))
    best = max(present, key=lambda c: _value(c, key))
    held = OPERATORS[op](_value(cell, key), _value(best, key))
    # Beaten by one comparator is decisive; beating those with data says nothing of the others.
    status = FAILS if not held else PARTIAL if absent else HOLDS
    numbers = f"{_describe(cell, key)} {op} best other {_describe(best, key)}"
    if absent:
        numbers += f" (undecided against the others: {'; '.join(absent)})"
    if check.get("interval"):
        status, numbers = _with_intervals(status, numbers, [(cell, key, other, key) for other in present])
    return CheckResult(desc, status, numbers, min(c.stat(key).n for c in (cell, *present)))


def _stream(results: ResultSet, dataset: str, check: Mapping[str, Any], spec: Mapping[str, Any]) -> CheckResult:
    key, op, n_B = check["value"], check["op"], check["n_B"]
    desc = f"{check['cell']}.{key} at n_B = {n_B} {op} each baseline at the nearest budget"
    point = stream_point(results, dataset, check["cell"], n_B)
    if point is None or point.stat(key).mean is None or stream_time(point) is None:
        return CheckResult(desc, NOT_RUN, f"no {check['cell']} run at n_B = {n_B} with {key} and timings")
    t = stream_time(point)
    parts, failed, absent, nearest, counts = [], False, [], [], [point.stat(key).n]
    for baseline in check["baselines"]:
        near = nearest_point(results.curves.get(dataset, {}).get(baseline, []), t, key)
        if near is None:
            absent.append(baseline)
            continue
        nearest.append(near)
        ok = OPERATORS[op](point.stat(key).mean, near.stat(key).mean)
        failed |= not ok
        counts.append(near.stat(key).n)
        budget = near.config.get("budget_s")
        where = f"budget {budget:g} s, " if budget is not None else ""
        loaded = f", loaded: {', '.join(near.loaded)}" if near.loaded else ""
        parts.append(f"{baseline} ({where}median {time_of(near):.1f} s{loaded}): "
                     f"{_fmt(near.stat(key), key)}{'' if ok else ' (not exceeded)'}")
    if not parts:
        return CheckResult(desc, NOT_RUN, "no baseline has a trade-off point with timings "
                                          f"({', '.join(absent)})")
    loaded = f", loaded: {', '.join(point.loaded)}" if point.loaded else ""
    streamed = point.config.get("variant") == STREAM_VARIANT
    when = "after the stream's last frame" if streamed else "after acquisition"
    numbers = (f"{point.name if streamed else check['cell']} n_B = {n_B} at a median {t:.1f} s {when}{loaded}: "
               f"{_fmt(point.stat(key), key)} {op} " + "; ".join(parts))
    if absent:
        numbers += f" (undecided against {', '.join(absent)}: no trade-off point with timings)"
    status = FAILS if failed else PARTIAL if absent else HOLDS
    if check.get("interval"):
        status, numbers = _with_intervals(status, numbers, [(point, key, near, key) for near in nearest])
    return CheckResult(desc, status, numbers, min(counts))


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

"""Bootstrap intervals of the cells, for the tables and for the claims that one mAP beats another.

A cell's interval of a metric is (mean of its trials' low bounds, mean of their high bounds): the
test-set sampling error of one trial's mAP, which more trials on the same test set do not shrink.
A claim check marked `interval: disjoint` in claims.yaml ("A is higher than B") holds only if,
besides its test on the means, A's interval lies wholly above B's: otherwise the difference is
within what redrawing the test images moves an mAP, and no tolerance needs choosing. Where a cell
has no interval (files scored with --bootstrap 0, or the paper's numbers) the check is decided on
the means alone, and its numbers say so.
"""

from __future__ import annotations

from typing import Iterable

from fastsegm.reporting.cells import Cell

#: The values of a check's `interval` key.
INTERVAL_MODES = ("disjoint",)


def interval_of(cell: Cell, key: str) -> tuple[float, float] | None:
    """The (low, high) bootstrap interval of metric `key` of a cell, or None when it has none."""
    low, high = cell.stat(f"{key}_ci_low").mean, cell.stat(f"{key}_ci_high").mean
    return None if low is None or high is None else (low, high)


def separation(higher: Cell, higher_key: str, lower: Cell, lower_key: str) -> tuple[bool | None, str]:
    """Whether `higher`'s interval lies wholly above `lower`'s (None: one has no interval), and the
    sentence that says it with the bounds."""
    top, bottom = interval_of(higher, higher_key), interval_of(lower, lower_key)
    if top is None or bottom is None:
        missing = [c.name for c, bounds in ((higher, top), (lower, bottom)) if bounds is None]
        return None, f"no bootstrap interval for {' and '.join(missing)}: decided on the means"
    above = top[0] > bottom[1]
    return above, (f"intervals {higher.name} [{top[0]:.2f}, {top[1]:.2f}] "
                   f"{'above' if above else 'overlap'} {lower.name} [{bottom[0]:.2f}, {bottom[1]:.2f}]")


def disjointness(pairs: Iterable[tuple[Cell, str, Cell, str]]) -> tuple[bool, str]:
    """(True if any (higher, key, lower, key) pair's intervals are not disjoint in that direction,
    the sentences of every pair joined)."""
    overlap, texts = False, []
    for higher, higher_key, lower, lower_key in pairs:
        above, text = separation(higher, higher_key, lower, lower_key)
        overlap |= above is False
        texts.append(text)
    return overlap, "; ".join(texts)

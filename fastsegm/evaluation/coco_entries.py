"""Checks of single fields of COCO entries (ids, boxes, scores), each failing with the entry's name.

The loaders of ground truth and predictions share these. Many-entry checks run vectorised first and
look for the offending entry one by one only when something is wrong, so a valid file of 300 000
detections is checked in a fraction of a second.
"""

from __future__ import annotations

import math
from typing import Any, Callable, Mapping, Sequence

import numpy as np

#: Names an entry in an error message, given its index: e.g. "PRED.json: predictions[7] (...)".
EntryName = Callable[[int], str]


def is_integer(value: Any) -> bool:
    """True for a JSON integer (an int or a numpy integer, not a bool)."""
    return isinstance(value, (int, np.integer)) and not isinstance(value, bool)


def is_number(value: Any) -> bool:
    """True for a JSON number (int or float, numpy included, not a bool)."""
    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, bool)


def require_keys(entry: Any, keys: Sequence[str], name: str) -> None:
    """Raise ValueError naming `name` if entry is not a dict holding all `keys`."""
    if not isinstance(entry, Mapping):
        raise ValueError(f"{name}: expected a JSON object, got {type(entry).__name__}")
    missing = [key for key in keys if key not in entry]
    if missing:
        raise ValueError(f"{name}: missing key(s) {missing}")


def bbox_problem(bbox: Any) -> str | None:
    """What is wrong with a COCO `[x, y, w, h]` box, or None if it is valid (finite, w, h >= 0)."""
    if not isinstance(bbox, (list, tuple)) or len(bbox) != 4:
        return f"bbox must be a list [x, y, w, h] of 4 numbers, got {bbox!r}"
    if not all(is_number(v) for v in bbox):
        return f"bbox must hold 4 numbers, got {bbox!r}"
    if not all(math.isfinite(v) for v in bbox):
        return f"bbox {list(bbox)} is not finite"
    if bbox[2] < 0 or bbox[3] < 0:
        return f"bbox {list(bbox)} has a negative size (w = {bbox[2]}, h = {bbox[3]})"
    return None


def boxes_array(bboxes: Sequence[Any], name: EntryName) -> np.ndarray:
    """Check a list of COCO `[x, y, w, h]` boxes; returns them as (N, 4) float64.

    Raises ValueError naming the first bad entry (not 4 numbers, not finite, negative w or h).
    """
    try:
        array = np.asarray(bboxes) if len(bboxes) else np.zeros((0, 4))
        fast_ok = (array.ndim == 2 and array.shape[1] == 4 and array.dtype.kind in "iuf"
                   and bool(np.isfinite(array).all()) and bool((array[:, 2:] >= 0).all()))
    except (ValueError, TypeError):
        fast_ok = False
    if not fast_ok:
        for i, bbox in enumerate(bboxes):
            problem = bbox_problem(bbox)
            if problem is not None:
                raise ValueError(f"{name(i)}: {problem}")
        raise AssertionError("vectorised and entry-wise box checks disagree")
    return array.astype(np.float64, copy=False)


def scores_array(scores: Sequence[Any], name: EntryName) -> np.ndarray:
    """Check a list of detection scores; returns (N,) float64. Raises ValueError naming the first
    score that is not a finite number."""
    array = np.asarray(scores) if len(scores) else np.zeros(0)
    if array.ndim == 1 and array.dtype.kind in "iuf" and bool(np.isfinite(array).all()):
        return array.astype(np.float64, copy=False)
    for i, score in enumerate(scores):
        if not is_number(score) or not math.isfinite(score):
            raise ValueError(f"{name(i)}: score must be a finite number, got {score!r}")
    raise AssertionError("vectorised and entry-wise score checks disagree")

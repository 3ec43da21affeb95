"""PASCAL VOC 2007 average precision: the 11-point interpolated AP.

AP = (1/11) * sum over t in {0, 0.1, ..., 1} of p(t), where p(t) is the highest precision at any
point of the ranked list whose recall is >= t, and 0 if no point reaches recall t. Recall >= k/10
is decided in integers (10 * TP >= k * n_gt), so a recall of exactly 0.3 reaches t = 0.3; the devkit
and its Python ports compare with `np.arange(0, 1.1, 0.1)`, whose 0.30000000000000004,
0.6000000000000001 and 0.7000000000000001 miss a recall of exactly 3/10, 6/10 or 7/10. This only
matters when a class has a multiple of 10 instances.
"""

from __future__ import annotations

import numpy as np

#: The recall levels k / 10 of the 11-point AP, as integers k.
RECALL_STEPS = np.arange(11)


def eleven_point_ap(is_tp: np.ndarray, num_gt: int) -> float | None:
    """The VOC07 11-point AP of one class, as a fraction in [0, 1].

    is_tp: (D,) bool, the class's detections in rank order, True for a true positive. num_gt: the
    class's ground-truth instances. Returns None when num_gt is 0 (AP undefined: the class is left
    out of the mean), 0.0 when there are instances but no detection.
    """
    if num_gt < 0:
        raise ValueError(f"num_gt must be >= 0, got {num_gt}")
    if num_gt == 0:
        return None
    is_tp = np.asarray(is_tp, dtype=bool).reshape(-1)
    if is_tp.size == 0:
        return 0.0
    tp = np.cumsum(is_tp, dtype=np.int64)
    if tp[-1] > num_gt:
        raise ValueError(f"{int(tp[-1])} true positives but only {num_gt} ground-truth instances")
    precision = tp / np.arange(1, is_tp.size + 1, dtype=np.float64)
    # Best precision at or beyond each rank: the interpolated precision of that rank's recall.
    envelope = np.maximum.accumulate(precision[::-1])[::-1]
    # First rank whose recall reaches k/10 (tp is non-decreasing, so a binary search finds it).
    first = np.searchsorted(10 * tp, RECALL_STEPS * num_gt, side="left")
    reached = first < is_tp.size
    return float(envelope[first[reached]].sum() / 11.0)

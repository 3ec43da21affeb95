"""Bootstrap intervals over test images: how much an mAP moves when the test set is redrawn.

A resample draws as many images as the test set has, uniformly with replacement (seeded); an image
drawn w times counts w times, its detections and its ground truth alike. Its mAP is computed with
the same matches, rank order and recall convention as the point estimate, so nothing is matched or
sorted again: each image's true / false positives are fixed by its own detections and ground truth,
and a resample only reweights them. The copies of a detection are taken to sit next to each other in
the ranked list (equal scores keep the list's order), so the precision / recall curve of a resample
at each true positive is made of weighted running sums, and the 11-point AP of that curve is the AP
of the resampled test set (`voc_ap.curve_ap`). The 95 % interval is the 2.5th to 97.5th percentile
of the resampled mAPs (numpy's linear interpolation). A class absent from a resample's ground truth
is left out of that resample's mean, as a class without ground truth is left out of the mAP.

Every metrics file of one test set with the same seed and resample count uses the same resamples,
so the intervals of two methods on that test set come from the same redrawn test sets.

The unit redrawn is an image, or a whole video (`sequence`: a BOP scene, an HO-3D sequence): a
resample then draws as many videos as the test set has, with replacement, and each image counts as
often as its video was drawn. The frames of one video share its objects, background and light, so
they err together; redrawn one by one they look like independent draws and the interval comes out
too narrow (the cluster bootstrap's reason to exist).
"""

from __future__ import annotations

import numpy as np

from fastsegm.evaluation.voc_ap import interpolated_precision, points_ap

#: Resamples and seed of `fastsegm evaluate` unless told otherwise.
DEFAULT_RESAMPLES = 1000
DEFAULT_SEED = 0
#: The coverage of the intervals.
LEVEL = 0.95
#: What a resample redraws: single images, or the videos they come from.
UNITS = ("image", "sequence")
#: Elements of one (resamples x detections) block of running sums, to bound memory on large sets.
BLOCK_ELEMENTS = 1 << 22


def resample_weights(num_images: int, resamples: int, seed: int,
                     groups: np.ndarray | None = None) -> np.ndarray:
    """How often each image is drawn in each resample: (resamples, num_images) int64.

    groups: None to redraw images (rows sum to num_images), or (num_images,) the index 0..G-1 of
    each image's video, to redraw G videos with replacement (each image weighs as many as its
    video's draws). Raises ValueError for a negative count, no image, or groups of another length.
    """
    if resamples < 0:
        raise ValueError(f"bootstrap resamples must be >= 0, got {resamples}")
    if num_images < 1:
        raise ValueError("a bootstrap needs at least one test image")
    if groups is None:
        return _draw_counts(num_images, resamples, seed)
    groups = np.asarray(groups, np.int64)
    if groups.shape != (num_images,):
        raise ValueError(f"bootstrap groups: expected one per image ({num_images}), got shape {groups.shape}")
    return _draw_counts(int(groups.max()) + 1, resamples, seed)[:, groups]


def _draw_counts(num_units: int, resamples: int, seed: int) -> np.ndarray:
    # (resamples, num_units): how often each unit is drawn when each row draws num_units of them.
    rng = np.random.default_rng(seed)
    draws = rng.integers(0, num_units, size=(resamples, num_units))
    flat = draws + (np.arange(resamples) * num_units)[:, None]
    return np.bincount(flat.ravel(), minlength=resamples * num_units).reshape(resamples, num_units)


def sequence_groups(sequences: tuple[str, ...]) -> np.ndarray:
    """Each image's video as an index 0..G-1, videos numbered in order of first appearance."""
    index: dict[str, int] = {}
    return np.array([index.setdefault(name, len(index)) for name in sequences], np.int64)


def weighted_points(ranked_tp: np.ndarray, ranked_image: np.ndarray, num_gt: np.ndarray,
                    weights: np.ndarray, convention: str) -> np.ndarray:
    """The 11 interpolated precisions (fractions) of one class under each row of image weights.

    ranked_tp: (D,) bool, the class's detections in rank order, True for a true positive.
    ranked_image: (D,) the position of each one's image in the test set (0..I-1). num_gt: (R,) the
    class's ground truth under each row of weights (weights @ the class's per-image counts).
    weights: (R, I) integer image counts (a row of ones is the test set itself). Returns (R, 11)
    float64 (`voc_ap.interpolated_precision`), NaN rows where a row has no ground truth of the class.
    """
    positions = np.flatnonzero(ranked_tp)
    rows = weights.shape[0]
    if positions.size == 0:
        empty = np.zeros((rows, 0), np.int64)
        return interpolated_precision(empty, empty, num_gt, convention)
    tp_counts = np.cumsum(weights[:, ranked_image[positions]], axis=1)
    # Detections counted up to each true positive; nothing after the last one matters.
    images = ranked_image[:positions[-1] + 1]
    det_counts = np.empty_like(tp_counts)
    step = max(1, BLOCK_ELEMENTS // images.size)
    for start in range(0, rows, step):
        block = np.cumsum(weights[start:start + step][:, images], axis=1)
        det_counts[start:start + step] = block[:, positions]
    return interpolated_precision(tp_counts, det_counts, num_gt, convention)


def weighted_aps(ranked_tp: np.ndarray, ranked_image: np.ndarray, num_gt: np.ndarray,
                 weights: np.ndarray, convention: str) -> np.ndarray:
    """The 11-point AP (fraction) of one class under each row of image weights: (R,) float64, NaN
    where a row has no ground truth of the class. Arguments as `weighted_points`."""
    return points_ap(weighted_points(ranked_tp, ranked_image, num_gt, weights, convention), convention)


def class_means(aps: np.ndarray) -> np.ndarray:
    """Mean over the classes (columns) that are not NaN, per row; NaN for a row with none."""
    valid = ~np.isnan(aps)
    counts = valid.sum(axis=1)
    sums = np.where(valid, aps, 0.0).sum(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(counts > 0, sums / np.maximum(counts, 1), np.nan)


def percentile_interval(values: np.ndarray, level: float = LEVEL) -> list[float] | None:
    """[low, high]: the central `level` percentile interval of the finite values, or None if none."""
    finite = np.asarray(values, dtype=np.float64)
    finite = finite[np.isfinite(finite)]
    if finite.size == 0:
        return None
    tail = (100.0 - 100.0 * level) / 2.0   # 2.5 for 0.95, exactly
    low, high = np.percentile(finite, [tail, 100.0 - tail])
    return [float(low), float(high)]

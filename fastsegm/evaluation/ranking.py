"""The order in which detections claim ground truth and the order in which they are ranked.

Two orders drive the VOC evaluation: the *claim* order (which detection takes an instance first,
in `matching.true_positives`) and the *rank* order (the precision / recall curve of each class).

- `devkit` and `exact`: one order for both, descending score over the whole test set, equal scores
  in predictions-file order (a stable sort, as the MATLAB devkit's `sort`).
- `authors`: the authors' evaluator (chainercv's `calc_detection_voc_prec_rec`, copied into their
  code) sorts twice with numpy's default, unstable sort, reversed: per image and class, the
  detections (in file order) by `scores.argsort()[::-1]`, which is also the claim order; then per
  class, the concatenation of those per-image lists (images in ground-truth file order) again by
  `argsort()[::-1]`, which is the rank order. Scores are float32, as their network outputs them.
  Equal scores therefore come in whatever order numpy's sort leaves them, reversed: this module
  makes the same calls on the same arrays, so it gives the same order as their code on the same
  numpy (which may differ between numpy versions and CPUs, for them as for us).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from fastsegm.evaluation.ground_truth import GroundTruth
from fastsegm.evaluation.predictions import Detections


@dataclasses.dataclass(frozen=True)
class Orders:
    """claim: (D,) detection indices in claim order; rank: (D,) detection indices whose
    subsequence of each class is that class's ranked list."""

    claim: np.ndarray
    rank: np.ndarray


def stable_rank_order(dets: Detections) -> np.ndarray:
    """Detection indices by descending score, ties in file order (stable). Returns (D,) int64."""
    return np.argsort(-dets.scores, kind="stable")


def image_positions(gt: GroundTruth, image_id: np.ndarray) -> np.ndarray:
    """The position of each image id in the ground truth's image list, (N,) int64.

    Every id must be one of the ground truth's images (the loaders check that)."""
    sorter = np.argsort(gt.image_ids, kind="stable")
    return sorter[np.searchsorted(gt.image_ids, image_id, sorter=sorter)]


def authors_orders(gt: GroundTruth, dets: Detections) -> Orders:
    """The claim and rank orders of the authors' evaluator (see the module docstring)."""
    scores = dets.scores.astype(np.float32)
    image = image_positions(gt, dets.image_id)
    # Groups of one image and class, members in file order, groups by image then class.
    grouped = np.lexsort((dets.category_id, image))
    if grouped.size == 0:
        empty = np.zeros(0, np.int64)
        return Orders(empty, empty)
    keys_image, keys_class = image[grouped], dets.category_id[grouped]
    cuts = np.flatnonzero((keys_image[1:] != keys_image[:-1]) | (keys_class[1:] != keys_class[:-1])) + 1
    claim_chunks: list[np.ndarray] = []
    per_class: dict[int, list[np.ndarray]] = {}
    for members in np.split(grouped, cuts):
        members = members[scores[members].argsort()[::-1]]
        claim_chunks.append(members)
        per_class.setdefault(int(dets.category_id[members[0]]), []).append(members)
    rank_chunks = []
    for category in sorted(per_class):
        listed = np.concatenate(per_class[category])
        rank_chunks.append(listed[scores[listed].argsort()[::-1]])
    return Orders(np.concatenate(claim_chunks), np.concatenate(rank_chunks))


def orders(gt: GroundTruth, dets: Detections, ap_convention: str) -> Orders:
    """The claim and rank orders of an AP convention (`voc_ap.AP_CONVENTIONS`)."""
    if ap_convention == "authors":
        return authors_orders(gt, dets)
    order = stable_rank_order(dets)
    return Orders(order, order)

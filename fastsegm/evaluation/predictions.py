"""The detections of an evaluation: a checked COCO results list, held as arrays.

A COCO results entry is `{image_id, category_id, bbox: [x, y, w, h], score, segmentation: RLE}`,
the RLE of the full image's mask (`counts` a string, or a list of run lengths).
"""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from fastsegm.evaluation.coco_entries import boxes_array, is_integer, scores_array
from fastsegm.evaluation.ground_truth import GroundTruth
from fastsegm.evaluation.segmentations import check_compressed, rle_from_segmentation

#: Keys every COCO results entry must have.
RESULT_KEYS = ("image_id", "category_id", "bbox", "score", "segmentation")


@dataclasses.dataclass(frozen=True)
class Detections:
    """A checked COCO results list, D entries in file order.

    `image_id`, `category_id` (D,) int64; `scores` (D,) float64; `boxes_xywh` (D, 4) float64 COCO
    `[x, y, w, h]`; `rles` D compressed RLE dicts of the full image; `areas` (D,) int64 mask areas
    (None when not known: the authors' mask IoU needs them to tell two empty masks apart).
    """

    image_id: np.ndarray
    category_id: np.ndarray
    scores: np.ndarray
    boxes_xywh: np.ndarray
    rles: list[dict[str, Any]]
    areas: np.ndarray | None = None

    def __len__(self) -> int:
        return int(self.image_id.size)


def load_predictions(predictions: Sequence[Any] | str | os.PathLike, gt: GroundTruth) -> Detections:
    """Read and check a COCO results list (or JSON file) against the ground truth it is scored on.

    Raises FileNotFoundError for a missing file, ValueError naming the entry (index, image_id,
    category_id) for: a missing key, an image_id not in the ground truth, a category_id not among
    its categories, a bbox that is not 4 finite numbers or has a negative width or height, a
    score that is not a finite number, a segmentation that is not an RLE of the image's size or
    whose runs do not cover the image exactly.
    """
    from fastsegm.data.json_files import read_json

    if isinstance(predictions, (str, os.PathLike)):
        prefix, entries = f"{predictions}: ", read_json(Path(predictions), "predictions file")
    else:
        prefix, entries = "", predictions
    if not isinstance(entries, (list, tuple)):
        raise ValueError(f"{prefix}expected a list of COCO results entries, got "
                         f"{type(entries).__name__}")

    def entry_name(i: int) -> str:
        entry = entries[i]
        if not isinstance(entry, dict):
            return f"{prefix}predictions[{i}]"
        return (f"{prefix}predictions[{i}] (image_id {entry.get('image_id')!r}, "
                f"category_id {entry.get('category_id')!r})")

    sizes = gt.image_sizes()
    categories = set(gt.category_ids.tolist())
    n = len(entries)
    image_id = np.zeros(n, np.int64)
    category_id = np.zeros(n, np.int64)
    rles = []
    for i, entry in enumerate(entries):
        if not isinstance(entry, dict):
            raise ValueError(f"{entry_name(i)}: expected a JSON object, got {type(entry).__name__}")
        missing = [key for key in RESULT_KEYS if key not in entry]
        if missing:
            raise ValueError(f"{entry_name(i)}: missing key(s) {missing}")
        image, category = entry["image_id"], entry["category_id"]
        size = sizes.get(image) if is_integer(image) else None
        if size is None:
            raise ValueError(f"{entry_name(i)}: unknown image_id (not an image of {gt.source})")
        if not is_integer(category) or category not in categories:
            raise ValueError(f"{entry_name(i)}: unknown category_id (categories of {gt.source}: "
                             f"{sorted(categories)})")
        try:
            rles.append(rle_from_segmentation(entry["segmentation"], size[0], size[1],
                                              allow_polygons=False))
        except ValueError as exc:
            raise ValueError(f"{entry_name(i)}: {exc}") from None
        image_id[i], category_id[i] = image, category
    boxes = boxes_array([entry["bbox"] for entry in entries], entry_name)
    scores = scores_array([entry["score"] for entry in entries], entry_name)
    areas = check_compressed(rles, entry_name)
    return Detections(image_id=image_id, category_id=category_id, scores=scores,
                      boxes_xywh=boxes, rles=rles, areas=areas)

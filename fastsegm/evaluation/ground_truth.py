"""The ground truth of an evaluation: a checked COCO instances file, held as arrays.

Every annotation counts as ground truth, `iscrowd` or not (VOC-style, no "difficult" flag; the data
layer writes iscrowd = 0 everywhere). Only the pycocotools cross-check honours `iscrowd = 1`, as
COCO does, by ignoring what matches such a region.
"""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from fastsegm.evaluation.coco_entries import boxes_array, is_integer, require_keys
from fastsegm.evaluation.segmentations import check_compressed, rle_from_segmentation


@dataclasses.dataclass(frozen=True)
class GroundTruth:
    """A checked COCO instances file.

    Images: `image_ids`, `heights`, `widths` (I,) int64 in file order. Categories: `category_ids`
    (K,) int64 ascending and `category_names` (K names). Annotations, N of them, in file order:
    `image_id`, `category_id`, `iscrowd` (N,) int64; `boxes_xywh` (N, 4) float64 COCO
    `[x, y, w, h]`; `rles` N compressed RLE dicts of the full image; `areas` (N,) mask areas.
    `source` names the file (or "ground truth") in messages. `sequences`: the video of each image
    (its `sequence` entry, written by `fastsegm export-gt` for BOP and HO-3D), or None when the
    images name none.
    """

    image_ids: np.ndarray
    heights: np.ndarray
    widths: np.ndarray
    category_ids: np.ndarray
    category_names: tuple[str, ...]
    image_id: np.ndarray
    category_id: np.ndarray
    iscrowd: np.ndarray
    boxes_xywh: np.ndarray
    rles: list[dict[str, Any]]
    areas: np.ndarray
    source: str
    sequences: tuple[str, ...] | None = None

    def image_sizes(self) -> dict[int, tuple[int, int]]:
        """image id -> (height, width)."""
        return {int(i): (int(h), int(w)) for i, h, w in zip(self.image_ids, self.heights, self.widths)}


def load_ground_truth(gt: Mapping[str, Any] | str | os.PathLike) -> GroundTruth:
    """Read and check a COCO instances dict or JSON file (`images`, `annotations`, `categories`).

    Raises FileNotFoundError for a missing file, ValueError naming the entry for: a missing key, a
    duplicate image or category id, an annotation of an unknown image or category, a bad box
    (not 4 finite numbers, negative width or height), a segmentation that is malformed or whose
    size differs from its image's, or a file with no annotation at all (nothing to evaluate).
    """
    from fastsegm.data.json_files import read_json

    if isinstance(gt, (str, os.PathLike)):
        source, data = str(gt), read_json(Path(gt), "ground-truth file")
    else:
        source, data = "ground truth", gt
    if not isinstance(data, Mapping):
        raise ValueError(f"{source}: expected a COCO instances object, got {type(data).__name__}")
    for key in ("images", "annotations", "categories"):
        if not isinstance(data.get(key), list):
            raise ValueError(f"{source}: '{key}' must be a list (COCO instances format)")

    sizes: dict[int, tuple[int, int]] = {}
    for i, image in enumerate(data["images"]):
        name = f"{source}: images[{i}]"
        require_keys(image, ("id", "height", "width"), name)
        if not is_integer(image["id"]):
            raise ValueError(f"{name}: id must be an integer, got {image['id']!r}")
        if not all(is_integer(image[k]) and image[k] > 0 for k in ("height", "width")):
            raise ValueError(f"{name} (id {image['id']}): height and width must be positive "
                             f"integers, got {image['height']!r} x {image['width']!r}")
        if image["id"] in sizes:
            raise ValueError(f"{name}: duplicate image id {image['id']}")
        sizes[int(image["id"])] = (int(image["height"]), int(image["width"]))
    sequences = _image_sequences(data["images"], source)

    names: dict[int, str] = {}
    for i, category in enumerate(data["categories"]):
        name = f"{source}: categories[{i}]"
        require_keys(category, ("id", "name"), name)
        if not is_integer(category["id"]) or not isinstance(category["name"], str):
            raise ValueError(f"{name}: id must be an integer and name a string, got "
                             f"{category['id']!r}, {category['name']!r}")
        if category["id"] in names or category["name"] in names.values():
            raise ValueError(f"{name}: duplicate category id {category['id']} or name "
                             f"{category['name']!r}")
        names[int(category["id"])] = category["name"]

    annotations = data["annotations"]
    if not annotations:
        raise ValueError(f"{source}: no annotations: there is nothing to evaluate against")
    image_id = np.zeros(len(annotations), np.int64)
    category_id = np.zeros(len(annotations), np.int64)
    iscrowd = np.zeros(len(annotations), np.int64)
    rles = []

    def entry_name(i: int) -> str:
        ann = annotations[i]
        return (f"{source}: annotations[{i}] (image_id {ann.get('image_id')}, "
                f"category_id {ann.get('category_id')})")

    for i, ann in enumerate(annotations):
        require_keys(ann, ("image_id", "category_id", "bbox", "segmentation"), f"{source}: annotations[{i}]")
        if not is_integer(ann["image_id"]) or int(ann["image_id"]) not in sizes:
            raise ValueError(f"{entry_name(i)}: unknown image_id (not in 'images')")
        if not is_integer(ann["category_id"]) or int(ann["category_id"]) not in names:
            raise ValueError(f"{entry_name(i)}: unknown category_id (not in 'categories'; known: "
                             f"{sorted(names)})")
        crowd = ann.get("iscrowd", 0)
        if crowd not in (0, 1) or isinstance(crowd, bool):
            raise ValueError(f"{entry_name(i)}: iscrowd must be 0 or 1, got {crowd!r}")
        height, width = sizes[int(ann["image_id"])]
        try:
            rles.append(rle_from_segmentation(ann["segmentation"], height, width, allow_polygons=True))
        except ValueError as exc:
            raise ValueError(f"{entry_name(i)}: {exc}") from None
        image_id[i], category_id[i], iscrowd[i] = ann["image_id"], ann["category_id"], crowd
    boxes = boxes_array([ann["bbox"] for ann in annotations], entry_name)
    areas = check_compressed(rles, entry_name)

    order = sorted(names)
    return GroundTruth(
        image_ids=np.array(list(sizes), dtype=np.int64),
        heights=np.array([s[0] for s in sizes.values()], dtype=np.int64),
        widths=np.array([s[1] for s in sizes.values()], dtype=np.int64),
        category_ids=np.array(order, dtype=np.int64),
        category_names=tuple(names[c] for c in order),
        image_id=image_id, category_id=category_id, iscrowd=iscrowd, boxes_xywh=boxes,
        rles=rles, areas=areas.astype(np.float64),
        source=source, sequences=sequences)


def _image_sequences(images: list, source: str) -> tuple[str, ...] | None:
    # Every image names its video or none does: a test set half of whose images would be redrawn
    # as videos and half one by one has no single resampling unit.
    named = ["sequence" in image for image in images]
    if not any(named):
        return None
    if not all(named):
        i = named.index(False)
        raise ValueError(f"{source}: images[{i}] names no 'sequence' while images[{named.index(True)}] "
                         "does: every image names its video or none does")
    for i, image in enumerate(images):
        if not isinstance(image["sequence"], str) or not image["sequence"]:
            raise ValueError(f"{source}: images[{i}]: 'sequence' must be a non-empty string, "
                             f"got {image['sequence']!r}")
    return tuple(image["sequence"] for image in images)

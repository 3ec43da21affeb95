"""Builders of tiny hand-made COCO ground truth and results for the evaluation tests."""

from __future__ import annotations

from typing import Iterable, Sequence

import numpy as np
from pycocotools import mask as mask_utils

CATEGORIES = {1: "mug", 2: "banana", 3: "drill"}


def box_mask(height: int, width: int, box: Sequence[float]) -> np.ndarray:
    """(H, W) uint8 mask of the integer-aligned continuous box [x1, y1, x2, y2]."""
    mask = np.zeros((height, width), np.uint8)
    x1, y1, x2, y2 = (int(round(v)) for v in box)
    mask[y1:y2, x1:x2] = 1
    return mask


def rle(mask: np.ndarray) -> dict:
    """The COCO compressed RLE of a mask, counts as a JSON string."""
    encoded = mask_utils.encode(np.asfortranarray(mask.astype(np.uint8)))
    return {"size": [int(s) for s in encoded["size"]], "counts": encoded["counts"].decode("ascii")}


def xywh(box: Sequence[float]) -> list[float]:
    x1, y1, x2, y2 = box
    return [x1, y1, x2 - x1, y2 - y1]


def make_gt(annotations: Iterable[tuple[int, int, Sequence[float]]], image_ids: Sequence[int] = (1,),
            height: int = 40, width: int = 50, categories: dict[int, str] = CATEGORIES) -> dict:
    """COCO instances dict; annotations given as (image_id, category_id, box xyxy); the mask of each
    is its box."""
    anns = []
    for k, (image_id, category_id, box) in enumerate(annotations):
        anns.append({"id": k + 1, "image_id": image_id, "category_id": category_id,
                     "bbox": xywh(box), "segmentation": rle(box_mask(height, width, box)),
                     "area": float((box[2] - box[0]) * (box[3] - box[1])), "iscrowd": 0})
    return {"images": [{"id": i, "file_name": f"{i:06d}.png", "height": height, "width": width}
                       for i in image_ids],
            "annotations": anns,
            "categories": [{"id": c, "name": n} for c, n in categories.items()]}


def det(image_id: int, category_id: int, box: Sequence[float], score: float,
        mask_box: Sequence[float] | None = None, height: int = 40, width: int = 50) -> dict:
    """One COCO results entry; its mask is `mask_box` (default: its own box)."""
    return {"image_id": image_id, "category_id": category_id, "bbox": xywh(box), "score": score,
            "segmentation": rle(box_mask(height, width, box if mask_box is None else mask_box))}

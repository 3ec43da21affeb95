"""Builders of tiny hand-made COCO ground truth and results for the evaluation tests, and of a
random test set with tied scores (`tied_case`) for the AP conventions and the bootstrap."""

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


#: Image size of `tied_case`.
TIED_HEIGHT, TIED_WIDTH = 48, 64


def _noisy_box_mask(box: np.ndarray, rng: np.random.Generator, noise: float = 0.01) -> np.ndarray:
    x1, y1, x2, y2 = (int(round(float(v))) for v in box)
    mask = np.zeros((TIED_HEIGHT, TIED_WIDTH), np.uint8)
    mask[max(y1, 0):max(y2, 0), max(x1, 0):max(x2, 0)] = 1
    return mask ^ (rng.random((TIED_HEIGHT, TIED_WIDTH)) < noise)


def tied_case(seed: int, gt_counts: Sequence[int] = (10, 5, 20, 0), n_images: int = 12, tie_levels: int = 4):
    """A random test set with many tied scores, as COCO dicts and as the authors' arrays held it.

    Class c + 1 has gt_counts[c] instances spread over the images (give multiples of 5 and 10; the
    last class has detections only); one instance of class 1 is an empty mask, with an empty
    predicted mask on it (the authors' 0 / 0). Detections: a few jittered hits per instance and 40
    strays; scores take `tie_levels` float32 values, so most are tied. Boxes are float32 `[x1, y1,
    x2, y2]`, written as COCO `[x, y, w, h]` in float64 (x + w gives x2 back exactly).

    Returns (gt dict, predictions list, gts, dets): gts = [(image, label, box, mask)], dets = the
    same plus the float32 score, in predictions-file order.
    """
    rng = np.random.default_rng(seed)
    levels = rng.choice(np.arange(1, 10, dtype=np.float32) / np.float32(10), size=tie_levels, replace=False)
    gts, dets = [], []
    empty = np.zeros((TIED_HEIGHT, TIED_WIDTH), np.uint8)
    gts.append((1, 1, np.array([30, 30, 31, 31], np.float32), empty))
    dets.append((1, 1, np.array([30, 30, 31, 31], np.float32), empty, levels[0]))
    for label, count in enumerate(gt_counts, start=1):
        for _ in range(count - (label == 1)):
            image = int(rng.integers(1, n_images + 1))
            x, y = rng.uniform(0, 40), rng.uniform(0, 28)
            box = np.array([x, y, x + rng.uniform(6, 22), y + rng.uniform(6, 18)], np.float32)
            gts.append((image, label, box, _noisy_box_mask(box, rng, 0.0)))
            for _ in range(int(rng.integers(0, 4))):   # hits, duplicates, near misses
                moved = (box + rng.normal(0, 1.5, 4)).astype(np.float32)
                moved[2:] = np.maximum(moved[2:], moved[:2] + 1)
                dets.append((image, label, moved, _noisy_box_mask(moved, rng), rng.choice(levels)))
    for _ in range(40):   # strays, some of the detection-only class
        image, label = int(rng.integers(1, n_images + 1)), int(rng.integers(1, len(gt_counts) + 1))
        x, y = rng.uniform(0, 50), rng.uniform(0, 36)
        box = np.array([x, y, x + rng.uniform(4, 14), y + rng.uniform(4, 12)], np.float32)
        dets.append((image, label, box, _noisy_box_mask(box, rng), rng.choice(levels)))
    order = rng.permutation(len(dets))
    dets = [dets[i] for i in order]

    def coco_box(box: np.ndarray) -> list[float]:
        x1, y1, x2, y2 = box.astype(np.float64).tolist()
        return [x1, y1, x2 - x1, y2 - y1]

    gt = {"images": [{"id": i, "height": TIED_HEIGHT, "width": TIED_WIDTH} for i in range(1, n_images + 1)],
          "categories": [{"id": c, "name": f"class{c}"} for c in range(1, len(gt_counts) + 1)],
          "annotations": [{"id": k + 1, "image_id": g[0], "category_id": g[1], "bbox": coco_box(g[2]),
                           "segmentation": rle(g[3]), "iscrowd": 0} for k, g in enumerate(gts)]}
    preds = [{"image_id": d[0], "category_id": d[1], "bbox": coco_box(d[2]), "score": float(d[4]),
              "segmentation": rle(d[3])} for d in dets]
    return gt, preds, gts, dets

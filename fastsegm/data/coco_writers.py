"""COCO writers: a split's ground truth as COCO instances JSON, predictions as COCO results.

Ids (docs/workflow.md, contracts): image_id = the 1-based line number in the split file, file_name = that
line, category_id = the manifest's class id. Boxes are written `[x, y, w, h]` from the continuous
`[x1, y1, x2, y2]` box; masks as RLE (pycocotools) with `counts` decoded to str so it is JSON.
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np

from fastsegm.atomic import write_json


def _numpy(value: Any) -> np.ndarray:
    if hasattr(value, "detach"):
        value = value.detach().cpu().numpy()
    return np.asarray(value)


def encode_masks(masks: np.ndarray) -> list[dict[str, Any]]:
    """(N, H, W) binary masks -> N RLEs `{"size": [H, W], "counts": str}`.

    Same result as `pycocotools.mask.encode(np.asfortranarray(mask.astype(np.uint8)))` per mask,
    encoded in one call.
    """
    from pycocotools import mask as mask_utils

    masks = np.asarray(masks)
    if masks.ndim != 3:
        raise ValueError(f"masks must be (N, H, W), got shape {masks.shape}")
    if len(masks) == 0:
        return []
    stacked = np.asfortranarray(masks.astype(np.uint8).transpose(1, 2, 0))
    rles = mask_utils.encode(stacked)
    return [{"size": [int(s) for s in rle["size"]], "counts": rle["counts"].decode("ascii")}
            for rle in rles]


def xyxy_to_xywh(boxes: np.ndarray) -> list[list[float]]:
    """(N, 4) continuous `[x1, y1, x2, y2]` -> list of `[x, y, w, h]` (w = x2 - x1)."""
    boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    return [[float(x1), float(y1), float(x2 - x1), float(y2 - y1)] for x1, y1, x2, y2 in boxes]


def _binary_masks(masks: Any, count: int) -> np.ndarray:
    masks = _numpy(masks)
    if masks.ndim == 4 and masks.shape[1] == 1:
        masks = masks[:, 0]  # torchvision's (N, 1, H, W)
    if masks.ndim != 3 or len(masks) != count:
        raise ValueError(f"masks must be ({count}, H, W), got shape {masks.shape}")
    if masks.dtype.kind == "f":
        # Float masks are probabilities unless every value is 0 or 1: thresholding is the
        # caller's decision, not a silent default here.
        if not np.isin(masks, (0.0, 1.0)).all():
            raise ValueError("masks are not binary: threshold the mask probabilities first")
    return masks != 0


def prediction_records(image_id: int, boxes: Any, scores: Any, labels: Any, masks: Any
                       ) -> list[dict[str, Any]]:
    """Detections of one image as COCO results records.

    image_id: the 1-based line number of the image in the test split; boxes: (N, 4) continuous
    `[x1, y1, x2, y2]`; scores: (N,); labels: (N,) manifest class ids; masks: (N, H, W) or
    (N, 1, H, W) binary full-image masks (bool, integer non-zero = object, or float in {0, 1}).
    numpy arrays or torch tensors. Returns N dicts with image_id, category_id, bbox `[x, y, w, h]`,
    score, segmentation (RLE, str counts). Raises ValueError for inconsistent shapes or
    non-binary masks.
    """
    boxes = _numpy(boxes).reshape(-1, 4)
    scores = _numpy(scores).reshape(-1)
    labels = _numpy(labels).reshape(-1)
    count = len(boxes)
    if len(scores) != count or len(labels) != count:
        raise ValueError(f"image {image_id}: {count} boxes, {len(scores)} scores and "
                         f"{len(labels)} labels: they must match")
    if count == 0:
        return []
    rles = encode_masks(_binary_masks(masks, count))
    return [{"image_id": int(image_id), "category_id": int(label), "bbox": box,
             "score": float(score), "segmentation": rle}
            for box, score, label, rle in zip(xyxy_to_xywh(boxes), scores, labels, rles)]


def write_predictions(path: str | os.PathLike, records: list[dict[str, Any]]) -> None:
    """Write COCO results records (a JSON list) atomically."""
    write_json(path, list(records), indent=None)


def gt_document(dataset, progress: bool = True) -> dict[str, Any]:
    """The COCO instances document of a SplitDataset (every listed image, even without objects).

    An image of a video (a BOP scene, an HO-3D sequence) also names it, `"sequence": "000048"`, so
    that the bootstrap can redraw whole videos (docs/evaluation.md)."""
    from fastsegm.progress import tqdm

    sequence_of = getattr(dataset, "sequence_of", None)
    images, annotations = [], []
    for index in tqdm(range(len(dataset)), desc=f"export {dataset.split_file.name}",
                      unit="image", disable=not progress, leave=False, stage=True):
        sample = dataset[index]
        image = {"id": sample.image_id, "file_name": sample.file_name,
                 "width": sample.width, "height": sample.height}
        sequence = sequence_of(sample.image_id) if sequence_of is not None else None
        if sequence is not None:
            image["sequence"] = sequence
        images.append(image)
        rles = encode_masks(sample.masks)
        areas = sample.masks.sum(axis=(1, 2))
        for box, label, rle, area in zip(xyxy_to_xywh(sample.boxes), sample.labels, rles, areas):
            annotations.append({"id": len(annotations) + 1, "image_id": sample.image_id,
                                "category_id": int(label), "bbox": box, "segmentation": rle,
                                "area": int(area), "iscrowd": 0})
    return {"info": {"dataset": dataset.manifest.name, "split": str(dataset.split_file)},
            "images": images, "annotations": annotations,
            "categories": dataset.manifest.categories()}


def export_gt(dataset, root: str | os.PathLike, split_file: str | os.PathLike,
              out_path: str | os.PathLike, progress: bool = True) -> dict[str, int]:
    """Write the ground truth of a split as COCO instances JSON (atomically).

    dataset: manifest name, path or Manifest; root: the dataset folder; split_file: the list.
    The split is read with train=False: every listed image is kept, invisible instances are
    skipped. Returns counts {"images", "annotations", "skipped_instances"}. Raises as the readers.
    """
    from fastsegm.data.dataset import open_split

    split = open_split(dataset, root, split_file, train=False, progress=progress)
    document = gt_document(split, progress=progress)
    write_json(out_path, document, indent=None)
    return {"images": len(document["images"]), "annotations": len(document["annotations"]),
            "skipped_instances": split.skipped_instances}

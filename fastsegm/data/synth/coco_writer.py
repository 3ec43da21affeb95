"""Writes rendered FEATURE-TASK images as a COCO instances data set (docs/data_formats.md#coco).

images/{id:06d}.png and annotations.json (images, annotations with RLE segmentations whose
counts are str, bbox [x, y, w, h] continuous, area, iscrowd 0, categories). Ids start at 1.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from pycocotools import mask as mask_utils

from fastsegm.atomic import write_json
from fastsegm.data.synth.frames import Frame
from fastsegm.data.synth.image_files import save_png

ANNOTATIONS = "annotations.json"
IMAGES_DIR = "images"


def encode_mask(mask: np.ndarray) -> tuple[dict, list[float]]:
    """COCO RLE of a (H, W) mask with str counts (JSON-serialisable), and its COCO box
    [x, y, w, h] (continuous: a one-pixel mask has w = h = 1)."""
    rle = mask_utils.encode(np.asfortranarray(mask.astype(np.uint8)))
    bbox = [float(x) for x in mask_utils.toBbox(rle)]
    return {"size": [int(s) for s in rle["size"]], "counts": rle["counts"].decode("ascii")}, bbox


class CocoWriter:
    """Accumulates frames into a COCO data set rooted at `root`; `close()` writes the JSON.

    categories: {id: name}.
    """

    def __init__(self, root: Path, categories: dict[int, str]):
        self.root = Path(root)
        self.categories = categories
        self.images: list[dict] = []
        self.annotations: list[dict] = []
        (self.root / IMAGES_DIR).mkdir(parents=True, exist_ok=True)

    def add(self, frame: Frame) -> None:
        """Write `frame`'s image and record its visible instances as annotations."""
        image_id = len(self.images) + 1
        file_name = f"{image_id:06d}.png"
        height, width = frame.image.shape[:2]
        save_png(self.root / IMAGES_DIR / file_name, frame.image)
        self.images.append({"id": image_id, "file_name": file_name, "width": int(width), "height": int(height)})
        for inst in frame.instances:
            rle, bbox = encode_mask(inst.visible)
            self.annotations.append({
                "id": len(self.annotations) + 1, "image_id": image_id, "category_id": int(inst.class_id),
                "bbox": bbox, "area": int(inst.visible.sum()),
                "segmentation": rle, "iscrowd": 0})

    def close(self) -> dict[str, int]:
        """Write annotations.json; returns counts: images, instances."""
        write_json(self.root / ANNOTATIONS, {
            "info": {"description": "fastsegm synthetic FEATURE-TASK"},
            "images": self.images, "annotations": self.annotations,
            "categories": [{"id": i, "name": name, "supercategory": "synthetic"}
                           for i, name in sorted(self.categories.items())]})
        return {"images": len(self.images), "instances": len(self.annotations)}

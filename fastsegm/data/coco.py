"""COCO instances JSON (`images`, `annotations`, `categories`): index, one image -> Sample.

Split lines are image `file_name`s. Segmentations may be polygons, uncompressed RLE or compressed
RLE; they are decoded with pycocotools and the box is the tight box of the decoded mask (the one box
rule of every reader, not the JSON `bbox`). Crowd annotations and annotations whose mask is empty
are skipped and counted.
"""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import Any

import numpy as np

from fastsegm.data.image_files import read_rgb
from fastsegm.data.json_files import read_json
from fastsegm.data.manifest import Manifest
from fastsegm.data.sample import Sample, boxes_from_masks


def decode_segmentation(segmentation: Any, height: int, width: int) -> np.ndarray:
    """A COCO segmentation (polygons, uncompressed or compressed RLE) -> (H, W) bool mask.

    Raises ValueError if it is none of these or its RLE size is not (height, width).
    """
    from pycocotools import mask as mask_utils

    if isinstance(segmentation, list):
        if not segmentation or not all(isinstance(p, list) and len(p) >= 6 and len(p) % 2 == 0
                                       for p in segmentation):
            raise ValueError("polygons must be lists of at least 3 x, y pairs")
        rle = mask_utils.merge(mask_utils.frPyObjects(segmentation, height, width))
    elif isinstance(segmentation, dict) and "counts" in segmentation and "size" in segmentation:
        if list(segmentation["size"]) != [height, width]:
            raise ValueError(f"RLE size {segmentation['size']} differs from the image's "
                             f"[{height}, {width}]")
        counts = segmentation["counts"]
        if isinstance(counts, list):
            rle = mask_utils.frPyObjects(segmentation, height, width)
        elif isinstance(counts, (str, bytes)):
            rle = segmentation
        else:
            raise ValueError(f"RLE counts must be a list or a string, got {type(counts).__name__}")
    else:
        raise ValueError("segmentation must be polygons or an RLE dict with 'size' and 'counts'")
    with warnings.catch_warnings():
        # pycocotools' Cython decode trips a numpy-2 DeprecationWarning on every call; it is
        # theirs to fix and says nothing about the data.
        warnings.filterwarnings("ignore", category=DeprecationWarning, module="pycocotools")
        return mask_utils.decode(rle).astype(bool)


class CocoReader:
    """Reads images of a COCO instances dataset (`<root>/<annotations>`, `<root>/<images_dir>`).

    The annotation file is parsed on first use, not at construction.
    """

    def __init__(self, manifest: Manifest, root: str | Path):
        self.manifest = manifest
        self.root = Path(root)
        self.annotations_path = self.root / manifest.section["annotations"]
        self.images_dir = self.root / manifest.section["images_dir"]
        self._images: dict[str, dict] | None = None
        self._order: list[str] = []
        self._annotations: dict[int, list[dict]] = {}

    def _load(self) -> None:
        path = self.annotations_path
        content = read_json(path)
        if not isinstance(content, dict):
            raise ValueError(f"{path}: expected a COCO mapping with 'images' and 'annotations'")
        for key in ("images", "annotations"):
            if not isinstance(content.get(key), list):
                raise ValueError(f"{path}: key '{key}' must be a list")
        images: dict[str, dict] = {}
        ids: set[int] = set()
        for index, record in enumerate(content["images"]):
            if not (isinstance(record, dict) and isinstance(record.get("id"), int)
                    and isinstance(record.get("file_name"), str)
                    and isinstance(record.get("width"), int)
                    and isinstance(record.get("height"), int)):
                raise ValueError(f"{path}: images[{index}] needs integer id, width, height and a "
                                 f"string file_name, got {record!r}"[:300])
            if record["file_name"] in images:
                raise ValueError(f"{path}: images[{index}]: file_name "
                                 f"{record['file_name']!r} appears twice")
            if record["id"] in ids:
                raise ValueError(f"{path}: images[{index}]: image id {record['id']} appears twice")
            ids.add(record["id"])
            images[record["file_name"]] = record
        by_image: dict[int, list[dict]] = {}
        for index, ann in enumerate(content["annotations"]):
            if not isinstance(ann, dict) or not isinstance(ann.get("image_id"), int):
                raise ValueError(f"{path}: annotations[{index}] has no integer image_id")
            if ann["image_id"] not in ids:
                raise ValueError(f"{path}: annotations[{index}] (id {ann.get('id')}): image_id "
                                 f"{ann['image_id']} is not in 'images'")
            by_image.setdefault(ann["image_id"], []).append(ann)
        self._images, self._order, self._annotations = images, list(images), by_image

    def file_names(self) -> list[str]:
        """Image file names in the order of the JSON's `images` list."""
        if self._images is None:
            self._load()
        return list(self._order)

    def parse_line(self, line: str) -> str | None:
        return line if line.strip() == line and line else None

    def missing(self, key: str) -> str | None:
        """Why the image of a split line cannot be read, or None."""
        if self._images is None:
            self._load()
        if key not in self._images:
            return f"{self.annotations_path}: no image with file_name {key!r}"
        if not (self.images_dir / key).is_file():
            return f"{self.images_dir / key}: image file is missing"
        return None

    def read(self, key: str, image_id: int, file_name: str) -> tuple[Sample, int]:
        """Read one image. Returns (sample, number of annotations skipped: crowd or empty).

        Raises FileNotFoundError / ValueError naming the file for a missing or damaged image, a
        size that differs from the JSON's width/height, an unknown category_id or a bad
        segmentation.
        """
        if self._images is None:
            self._load()
        record = self._images.get(key)
        if record is None:
            raise ValueError(f"{self.annotations_path}: no image with file_name {key!r}")
        image_path = self.images_dir / key
        image = read_rgb(image_path)
        height, width = image.shape[:2]
        if (width, height) != (record["width"], record["height"]):
            raise ValueError(f"{image_path}: image is {width}x{height} but "
                             f"{self.annotations_path.name} says {record['width']}x"
                             f"{record['height']}")
        masks, labels, skipped = [], [], 0
        for ann in self._annotations.get(record["id"], []):
            where = f"{self.annotations_path}: annotation {ann.get('id')} of {key!r}"
            category = ann.get("category_id")
            if category not in self.manifest.classes:
                raise ValueError(f"{where}: unknown category_id {category!r} (manifest "
                                 f"{self.manifest.name} has {sorted(self.manifest.classes)})")
            if ann.get("iscrowd", 0):
                skipped += 1
                continue
            try:
                mask = decode_segmentation(ann.get("segmentation"), height, width)
            except ValueError as exc:
                raise ValueError(f"{where}: {exc}") from None
            if not mask.any():
                skipped += 1
                continue
            masks.append(mask)
            labels.append(category)
        mask_array = (np.stack(masks).view(np.uint8) if masks
                      else np.zeros((0, height, width), dtype=np.uint8))
        sample = Sample(image=image, boxes=boxes_from_masks(mask_array),
                        labels=np.asarray(labels, dtype=np.int64), masks=mask_array,
                        image_id=image_id, file_name=file_name, source=str(image_path))
        return sample, skipped

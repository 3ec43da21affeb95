"""COCO instances JSON (`images`, `annotations`, `categories`): index, one image -> Sample.

A COCO dataset is one annotation file with its image folder (the synthetic FEATURE-TASK), or
several *subsets*, each its own file and folder (COCO 2017: `train2017` =
annotations/instances_train2017.json + train2017/, `val2017` likewise). Split lines are image
`file_name`s, prefixed with the subset for subset datasets (`val2017/000000000139.jpg`), so a line
names its annotation file and only the files a split uses are parsed (COCO's training file is
~450 MB). Segmentations may be polygons, uncompressed RLE or compressed RLE; they are decoded with
pycocotools and the box is the tight box of the decoded mask (the one box rule of every reader,
not the JSON `bbox`). Crowd annotations and annotations whose mask is empty are skipped and
counted.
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


class CocoIndex:
    """One annotation file and its image folder: `<root>/<annotations>`, `<root>/<images_dir>`.

    The annotation file is parsed on first use, not at construction.
    """

    def __init__(self, manifest: Manifest, root: str | Path, annotations: str, images_dir: str):
        self.manifest = manifest
        self.root = Path(root)
        self.annotations_path = self.root / annotations
        self.images_dir = self.root / images_dir
        self._images: dict[str, dict] | None = None
        self._order: list[str] = []
        self._annotations: dict[int, list[dict]] = {}
        self._categories: list = []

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
        categories = content.get("categories", [])
        self._categories = categories if isinstance(categories, list) else []

    def file_names(self) -> list[str]:
        """Image file names in the order of the JSON's `images` list."""
        if self._images is None:
            self._load()
        return list(self._order)

    def categories(self) -> list:
        """The JSON's `categories` entries (an empty list when it has none)."""
        if self._images is None:
            self._load()
        return list(self._categories)

    def has_image(self, key: str) -> bool:
        """Whether the JSON's `images` has one with file_name `key`."""
        if self._images is None:
            self._load()
        return key in self._images

    def has_instances(self, key: str) -> bool:
        """Whether image `key` has an annotation that is not a crowd (from the JSON alone)."""
        if self._images is None:
            self._load()
        record = self._images[key]
        return any(not ann.get("iscrowd", 0) for ann in self._annotations.get(record["id"], []))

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


class CocoReader:
    """Reads a COCO dataset: one CocoIndex per subset, or one for a single-file dataset.

    Keys are (subset, file_name), subset None for a single-file dataset, whose split lines are the
    file names themselves; a subset dataset's lines are `<subset>/<file_name>`. `line_format` says
    which, for error messages.
    """

    def __init__(self, manifest: Manifest, root: str | Path):
        self.manifest = manifest
        self.root = Path(root)
        subsets = manifest.section.get("subsets") or {}
        if subsets:
            self.indices: dict[str | None, CocoIndex] = {
                name: CocoIndex(manifest, root, spec["annotations"], spec["images_dir"])
                for name, spec in subsets.items()}
            self.line_format = f"'<subset>/<file_name>' with subset {' or '.join(subsets)}"
        else:
            self.indices = {None: CocoIndex(manifest, root, manifest.section["annotations"],
                                            manifest.section["images_dir"])}
            self.line_format = "an image file_name"

    @staticmethod
    def line(subset: str | None, file_name: str) -> str:
        """The split line of an image."""
        return file_name if subset is None else f"{subset}/{file_name}"

    def lines(self, subset: str | None = None, drop_empty: bool = False) -> list[str]:
        """The split lines of a subset's images in its JSON's `images` order; drop_empty leaves
        out the images without a non-crowd annotation (read from the JSON, no image opened)."""
        index = self.indices[subset]
        names = index.file_names()
        if drop_empty:
            names = [name for name in names if index.has_instances(name)]
        return [self.line(subset, name) for name in names]

    def parse_line(self, line: str) -> tuple[str | None, str] | None:
        if not line or line.strip() != line:
            return None
        if None in self.indices:
            return None, line
        subset, separator, name = line.partition("/")
        if not separator or not name or subset not in self.indices:
            return None
        return subset, name

    def sequence_of(self, key: tuple[str | None, str]) -> None:
        """COCO images are independent photographs: none belongs to a video."""
        return None

    def missing(self, key: tuple[str | None, str]) -> str | None:
        """Why the image of a split line cannot be read, or None."""
        subset, name = key
        return self.indices[subset].missing(name)

    def read(self, key: tuple[str | None, str], image_id: int, line: str) -> tuple[Sample, int]:
        """Read one image (see CocoIndex.read); the sample's file_name is the split line."""
        subset, name = key
        return self.indices[subset].read(name, image_id, line)

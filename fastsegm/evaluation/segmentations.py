"""COCO segmentations -> compressed RLE of the full image, checked against the image size.

Ground truth may hold polygons, uncompressed RLE (`counts` a list of run lengths) or compressed RLE
(`counts` a string); predictions hold RLE. Everything is turned into compressed RLE dicts
(`{"size": [h, w], "counts": bytes}`), the form pycocotools' `iou` reads without decoding a mask.
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np

from fastsegm.evaluation.coco_entries import EntryName, is_integer, is_number
from fastsegm.evaluation.rle_counts import MalformedRLE, foreground_areas


def rle_from_segmentation(segmentation: Any, height: int, width: int,
                          allow_polygons: bool) -> dict[str, Any]:
    """One COCO segmentation -> a compressed RLE dict with bytes counts.

    Polygons (a list of `[x1, y1, x2, y2, ...]`, each with >= 3 points) are rasterised at
    (height, width) and merged; uncompressed RLE is checked (non-negative integer runs summing to
    height * width) and compressed. Compressed strings are returned as they are: check them in bulk
    with `check_compressed`. Raises ValueError with the reason (the caller adds the entry's name).
    """
    if isinstance(segmentation, list):
        if not allow_polygons:
            raise ValueError("segmentation must be an RLE dict {size, counts}, got a list (polygons "
                             "are accepted in the ground truth only)")
        if not segmentation:
            raise ValueError("segmentation is an empty polygon list")
        for polygon in segmentation:
            if (not isinstance(polygon, list) or len(polygon) < 6 or len(polygon) % 2
                    or not all(is_number(v) and np.isfinite(v) for v in polygon)):
                raise ValueError(f"segmentation polygon must be a flat list of >= 3 finite (x, y) "
                                 f"points, got {str(polygon)[:80]}")
        from pycocotools import mask as mask_utils

        return _as_bytes(mask_utils.merge(mask_utils.frPyObjects(segmentation, height, width)))
    if not isinstance(segmentation, dict) or "counts" not in segmentation or "size" not in segmentation:
        raise ValueError(f"segmentation must be an RLE dict with 'size' and 'counts', got "
                         f"{str(segmentation)[:80]}")
    size = segmentation["size"]
    if not (isinstance(size, (list, tuple)) and len(size) == 2 and is_integer(size[0])
            and is_integer(size[1]) and size[0] == height and size[1] == width):
        raise ValueError(f"segmentation size {size!r} does not match the image's "
                         f"[height, width] = [{height}, {width}]")
    counts = segmentation["counts"]
    if isinstance(counts, str):
        try:
            return {"size": [height, width], "counts": counts.encode("ascii")}
        except UnicodeEncodeError:
            raise ValueError("segmentation RLE counts hold a non-ASCII character") from None
    if isinstance(counts, bytes):
        return {"size": [height, width], "counts": counts}
    if isinstance(counts, list):
        if not all(is_integer(c) and c >= 0 for c in counts):
            raise ValueError("segmentation RLE counts must be non-negative integers")
        total = sum(counts)
        if total != height * width:
            raise ValueError(f"segmentation RLE counts cover {total} pixels, but the image has "
                             f"height * width = {height * width}")
        from pycocotools import mask as mask_utils

        return _as_bytes(mask_utils.frPyObjects({"size": [height, width], "counts": counts},
                                                height, width))
    raise ValueError(f"segmentation RLE counts must be a string or a list, got "
                     f"{type(counts).__name__}")


def check_compressed(rles: Sequence[dict[str, Any]], name: EntryName) -> np.ndarray:
    """Check that every compressed RLE decodes to exactly height * width pixels.

    Returns the mask area (foreground pixels) of each, (N,) int64. Raises ValueError naming the
    first malformed entry and what is wrong with it.
    """
    totals = np.fromiter((r["size"][0] * r["size"][1] for r in rles), dtype=np.int64, count=len(rles))
    try:
        return foreground_areas([r["counts"] for r in rles], totals)
    except MalformedRLE as exc:
        raise ValueError(f"{name(exc.index)}: malformed segmentation RLE: {exc.reason}") from None


def _as_bytes(rle: dict[str, Any]) -> dict[str, Any]:
    counts = rle["counts"]
    return {"size": [int(rle["size"][0]), int(rle["size"][1])],
            "counts": counts if isinstance(counts, bytes) else counts.encode("ascii")}

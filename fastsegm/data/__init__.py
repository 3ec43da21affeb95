"""Datasets: one sample type, readers for BOP / HO-3D / COCO, synthetic sets, splits, COCO writers."""

from fastsegm.data.sample import Sample, boxes_from_masks
from fastsegm.lazy import lazy_getattr

# Public names -> defining module, imported on first access (fastsegm.lazy).
_LAZY = {
    "Manifest": "fastsegm.data.manifest",
    "load_manifest": "fastsegm.data.manifest",
    "SplitDataset": "fastsegm.data.dataset",
    "open_split": "fastsegm.data.dataset",
    "read_split_file": "fastsegm.data.dataset",
    "write_splits": "fastsegm.data.splits",
    "split_lines": "fastsegm.data.splits",
    "read_keyframes": "fastsegm.data.splits",
    "export_gt": "fastsegm.data.coco_writers",
    "prediction_records": "fastsegm.data.coco_writers",
    "write_predictions": "fastsegm.data.coco_writers",
    "encode_masks": "fastsegm.data.coco_writers",
    "Problem": "fastsegm.data.validate",
    "validate_dataset": "fastsegm.data.validate",
}

__getattr__ = lazy_getattr(__name__, _LAZY, globals())


__all__ = ["Sample", "boxes_from_masks", *_LAZY]

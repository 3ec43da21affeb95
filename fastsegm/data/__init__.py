"""Datasets: one sample type, readers for BOP / HO-3D / COCO, synthetic sets, splits, COCO writers."""

import importlib

from fastsegm.data.sample import Sample, boxes_from_masks

# Public names -> defining module. Imported on first access (PEP 562) so that importing
# `fastsegm.data.commands` for `fastsegm --help` does not pull in torch and pycocotools.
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


def __getattr__(name):
    if name in _LAZY:
        value = getattr(importlib.import_module(_LAZY[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = ["Sample", "boxes_from_masks", *_LAZY]

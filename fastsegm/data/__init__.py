"""Datasets: one sample type, readers for BOP / HO-3D / COCO, synthetic sets, splits, COCO writers."""

from fastsegm.data.sample import Sample, boxes_from_masks

__all__ = ["Sample", "boxes_from_masks"]

"""Evaluation: VOC07 11-point mAP at IoU 0.5 / 0.7 for boxes and masks, with a pycocotools cross-check.

`evaluate(gt, predictions, box_convention="continuous", meta=None)` -> the METRICS.json dict;
`fastsegm evaluate --gt GT.json --pred PRED.json --out METRICS.json` on the command line.
"""

from fastsegm.evaluation.box_iou import BOX_CONVENTIONS, box_iou
from fastsegm.evaluation.evaluate import IOU_THRESHOLDS, METRIC_KEYS, evaluate
from fastsegm.evaluation.voc_ap import eleven_point_ap

__all__ = ["BOX_CONVENTIONS", "IOU_THRESHOLDS", "METRIC_KEYS", "box_iou", "eleven_point_ap", "evaluate"]

"""Evaluation: VOC07 11-point mAP at IoU 0.5 / 0.7 for boxes and masks, with a pycocotools cross-check.

`evaluate(gt, predictions, ap_convention="devkit", bootstrap=1000, meta=None)` -> the METRICS.json
dict; `fastsegm evaluate --gt GT.json --pred PRED.json --out METRICS.json` on the command line.
What each number means: docs/evaluation.md.
"""

from fastsegm.evaluation.box_iou import BOX_CONVENTIONS, box_iou
from fastsegm.evaluation.evaluate import IOU_THRESHOLDS, METRIC_KEYS, evaluate
from fastsegm.evaluation.voc_ap import AP_CONVENTIONS, eleven_point_ap

__all__ = ["AP_CONVENTIONS", "BOX_CONVENTIONS", "IOU_THRESHOLDS", "METRIC_KEYS", "box_iou", "eleven_point_ap",
           "evaluate"]

"""Synthetic data sets in the real formats: a FEATURE-TASK (COCO JSON), a YCB-like TARGET-TASK
(BOP layout) and an HO-3D-like TARGET-TASK (HO-3D v2 layout), written by `fastsegm synth`."""

from fastsegm.data.synth.generate import DATASETS, write_synthetic
from fastsegm.data.synth.scales import SCALES, Scale, get_scale

__all__ = ["DATASETS", "SCALES", "Scale", "get_scale", "write_synthetic"]

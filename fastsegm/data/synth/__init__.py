"""Synthetic data sets in the real formats: a FEATURE-TASK (COCO JSON), a YCB-like TARGET-TASK
(BOP layout) and an HO-3D-like TARGET-TASK (HO-3D v2 layout), written by `fastsegm synth`."""

from fastsegm.lazy import lazy_getattr

# Public names -> defining module, imported on first access (fastsegm.lazy).
_LAZY = {
    "DATASETS": "fastsegm.data.synth.generate",
    "write_synthetic": "fastsegm.data.synth.generate",
    "SCALES": "fastsegm.data.synth.scales",
    "Scale": "fastsegm.data.synth.scales",
    "get_scale": "fastsegm.data.synth.scales",
}

__getattr__ = lazy_getattr(__name__, _LAZY, globals())

__all__ = list(_LAZY)

"""torchvision Mask R-CNN presets, their feature taps, FEATURE-TASK pre-training, model files."""

from fastsegm.models.taps import FeatureTaps, get_submodule

__all__ = ["FeatureTaps", "get_submodule"]

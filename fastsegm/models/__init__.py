"""torchvision Mask R-CNN presets, their feature taps, FEATURE-TASK pre-training, model files."""

from fastsegm.lazy import lazy_getattr

# Public names -> defining module, imported on first access (fastsegm.lazy).
_LAZY = {
    "FeatureTaps": "fastsegm.models.taps",
    "get_submodule": "fastsegm.models.taps",
    "PRESETS": "fastsegm.models.presets",
    "register_preset": "fastsegm.models.presets",
    "build_preset": "fastsegm.models.presets",
    "load_pretrained": "fastsegm.models.presets",
    "ModelFile": "fastsegm.models.model_file",
    "save_model_file": "fastsegm.models.model_file",
    "load_model_file": "fastsegm.models.model_file",
    "PretrainConfig": "fastsegm.models.pretrain",
}
# The function `pretrain` is imported from `fastsegm.models.pretrain`: a package attribute of that
# name is the submodule once it has been imported.

__getattr__ = lazy_getattr(__name__, _LAZY, globals())


__all__ = list(_LAZY)

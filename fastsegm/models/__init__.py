"""torchvision Mask R-CNN presets, their feature taps, FEATURE-TASK pre-training, model files."""

import importlib

# Public names -> defining module, imported on first access (PEP 562) so that importing
# `fastsegm.models.commands` for `fastsegm --help` does not pull in torch.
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


def __getattr__(name):
    if name in _LAZY:
        value = getattr(importlib.import_module(_LAZY[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = list(_LAZY)

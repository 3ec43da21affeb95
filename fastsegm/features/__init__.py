"""Feature extraction of F_r, F_d, F_s with the sampling of SPEC.md s2, and the feature cache."""

import importlib

# Public names -> defining module, imported on first access (PEP 562) so that importing
# `fastsegm.features.commands` for `fastsegm --help` does not pull in torch.
_LAZY = {
    "ClassifierData": "fastsegm.features.training_set",
    "ModuleData": "fastsegm.features.training_set",
    "TrainingSet": "fastsegm.features.training_set",
    "extract_features": "fastsegm.features.extract",
    "negative_quota": "fastsegm.features.extract",
    "build_training_set": "fastsegm.features.training_set_builder",
    "CacheManifest": "fastsegm.features.cache",
    "load_cache": "fastsegm.features.cache",
}


def __getattr__(name):
    if name in _LAZY:
        value = getattr(importlib.import_module(_LAZY[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = list(_LAZY)

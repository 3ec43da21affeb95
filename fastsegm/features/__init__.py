"""Feature extraction of F_r, F_d, F_s with the sampling of docs/method.md#sampling, and the
feature cache."""

from fastsegm.lazy import lazy_getattr

# Public names -> defining module, imported on first access (fastsegm.lazy).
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

__getattr__ = lazy_getattr(__name__, _LAZY, globals())


__all__ = list(_LAZY)

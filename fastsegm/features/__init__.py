"""Feature extraction of F_r, F_d, F_s with the sampling of SPEC.md s2, and the feature cache."""

from fastsegm.features.training_set import ClassifierData, ModuleData, TrainingSet

__all__ = ["ClassifierData", "ModuleData", "TrainingSet"]

"""Mask R-CNN baselines (docs/method.md#baselines): full, output layers, store features; time
budgets; stream order.

finetune(baseline, pretrained_path, dataset, out_dir, num_classes, ...) -> FinetuneResult;
FinetuneConfig / resolve_config (schedule); configure_trainable (freezing); SplitValidator
(epoch selection); FinetunedPredictor (inference); `fastsegm finetune` on the command line.
"""

from fastsegm.lazy import lazy_getattr

# Public names -> defining module, imported on first access (fastsegm.lazy).
_LAZY = {
    "BASELINES": "fastsegm.baselines.freezing",
    "TrainableSet": "fastsegm.baselines.freezing",
    "configure_trainable": "fastsegm.baselines.freezing",
    "stem_and_first_stage": "fastsegm.baselines.freezing",
    "FinetuneConfig": "fastsegm.baselines.schedule",
    "resolve_config": "fastsegm.baselines.schedule",
    "learning_rate": "fastsegm.baselines.schedule",
    "epoch_order": "fastsegm.baselines.schedule",
    "StoredMaps": "fastsegm.baselines.stored_maps",
    "FinetunedPredictor": "fastsegm.baselines.inference",
    "SplitValidator": "fastsegm.baselines.validation",
    "predict_records": "fastsegm.baselines.validation",
    "FinetuneResult": "fastsegm.baselines.finetune",
    "build_target_model": "fastsegm.baselines.training_step",
    "finetune": "fastsegm.baselines.finetune",
}

__getattr__ = lazy_getattr(__name__, _LAZY, globals())


__all__ = list(_LAZY)

"""Fitting the three on-line modules from a `TrainingSet` (Alg. 1 Stage 3,
docs/method.md#minibootstrap).

Per module: the normaliser is fitted on the module's normalisation sample (timed as phase
"statistics"); then, timed as the module's phase ("rpn", "detection", "segmentation"):
- RPN, detection: per key a head trained by the Minibootstrap on normalised features, and 4 RLS
  regressors (RPN on normalised F_r, lambda 0.01; detection on raw F_d, lambda 1000);
- segmentation: per class one fit on all its positive and negative pixels (no Minibootstrap).
Nothing else runs inside a timer.
"""

from __future__ import annotations

from typing import Any, Callable, Mapping

import torch
from fastsegm.progress import tqdm

from fastsegm.features.training_set import ClassifierData, ModuleData, TrainingSet
from fastsegm.heads.config import MODULE_NAMES, classifier_seed, resolve_config
from fastsegm.heads.modules import OnlineModule, OnlineModules
from fastsegm.heads.registry import make_classifier
from fastsegm.timing import timed


def _check_module_data(data: ModuleData, expected: str) -> None:
    if data.name != expected:
        raise ValueError(f"TrainingSet.{expected} holds module data named {data.name!r}")
    if data.norm_sample.ndim != 2 or data.norm_sample.shape[0] == 0:
        raise ValueError(f"TrainingSet.{expected}: the normalisation sample is empty or not (n, d) "
                         f"(shape {tuple(data.norm_sample.shape)})")
    if data.norm_sample.shape[1] != data.feature_dim:
        raise ValueError(f"TrainingSet.{expected}: norm_sample has {data.norm_sample.shape[1]} columns, "
                         f"feature_dim is {data.feature_dim}")
    for key, item in data.classifiers.items():
        tensors = [("positives", item.positives)] + [
            (f"negative_batches[{i}]", b) for i, b in enumerate(item.negative_batches)]
        if item.reg_features is not None:
            tensors.append(("reg_features", item.reg_features))
        for field, tensor in tensors:
            if tensor.ndim != 2 or tensor.shape[1] != data.feature_dim:
                raise ValueError(f"TrainingSet.{expected} key {key}: {field} has shape "
                                 f"{tuple(tensor.shape)}, expected (n, {data.feature_dim})")
        if item.reg_features is not None:
            targets = item.reg_targets
            if targets is None or tuple(targets.shape) != (item.reg_features.shape[0], 4):
                raise ValueError(f"TrainingSet.{expected} key {key}: reg_targets must be "
                                 f"({item.reg_features.shape[0]}, 4), got "
                                 f"{None if targets is None else tuple(targets.shape)}")


def _fit_normalizer(data: ModuleData, normalization: Mapping[str, Any]) -> Any:
    from fastsegm.kernels import FeatureNormalizer

    normalizer = FeatureNormalizer(target_norm=float(normalization["target_norm"]),
                                   centred=bool(normalization["centred"]))
    return normalizer.fit(data.norm_sample.to(torch.float32))


def _classifier_factory(module: str, module_config: Mapping[str, Any], base_seed: int | None,
                        key: int) -> Callable[[], Any]:
    head_config = dict(module_config, seed=classifier_seed(base_seed, module, key))
    return lambda: make_classifier(module_config["classifier"], head_config)


def _fit_regressor(item: ClassifierData, normalizer: Any, on_normalized: bool, penalty: float) -> Any:
    from fastsegm.kernels import RLSRefiner

    if item.reg_features is None or item.reg_features.shape[0] == 0:
        return None
    features = item.reg_features.to(torch.float32)
    if on_normalized:
        features = normalizer.transform(features)
    return RLSRefiner(penalty=penalty).fit(features, item.reg_targets.to(torch.float32))


def _json_stats(stats: Any) -> dict[str, Any]:
    """Minibootstrap statistics (one dict per iteration) as plain JSON values."""
    def plain(value: Any) -> Any:
        if isinstance(value, torch.Tensor):
            return value.tolist()
        if isinstance(value, Mapping):
            return {str(k): plain(v) for k, v in value.items()}
        if isinstance(value, (list, tuple)):
            return [plain(v) for v in value]
        return value if isinstance(value, (int, float, str, bool)) or value is None else repr(value)

    return {"iterations": plain(stats)} if isinstance(stats, (list, tuple)) else plain(dict(stats or {}))


def _fit_bootstrapped_module(name: str, data: ModuleData, normalizer: Any, module_config: Mapping[str, Any],
                             base_seed: int | None, progress: bool) -> OnlineModule:
    from fastsegm.kernels.minibootstrap import fit_once, minibootstrap

    on_normalized = name == "rpn"
    classifiers: dict[int, Any] = {}
    regressors: dict[int, Any] = {}
    stats: dict[int, dict[str, Any]] = {}
    for key in tqdm(sorted(data.classifiers), desc=f"fit {name}", unit="class",
                    disable=not progress, leave=False, stage=True):
        item = data.classifiers[key]
        if item.positives.shape[0] > 0:
            positives = normalizer.transform(item.positives.to(torch.float32))
            batches = [normalizer.transform(b.to(torch.float32)) for b in item.negative_batches]
            make = _classifier_factory(name, module_config, base_seed, key)
            # A head may mine no hard negatives (`minibootstrap = False`: a training-free memory).
            fit = minibootstrap if getattr(make(), "minibootstrap", True) else fit_once
            model, key_stats = fit(
                make, positives, batches,
                easy_threshold=float(module_config["easy_threshold"]),
                hard_threshold=float(module_config["hard_threshold"]))
            stats[int(key)] = _json_stats(key_stats)
            if model is not None:
                classifiers[int(key)] = model
        regressor = _fit_regressor(item, normalizer, on_normalized, float(module_config["reg_lambda"]))
        if regressor is not None:
            regressors[int(key)] = regressor
    return OnlineModule(name=name, feature_dim=int(data.feature_dim), normalizer=normalizer,
                        classifiers=classifiers, regressors=regressors, regress_on_normalized=on_normalized,
                        classifier_name=str(module_config["classifier"]),
                        keys=sorted(int(k) for k in data.classifiers), stats=stats)


def _fit_segmentation(data: ModuleData, normalizer: Any, module_config: Mapping[str, Any],
                      base_seed: int | None, progress: bool) -> OnlineModule:
    classifiers: dict[int, Any] = {}
    stats: dict[int, dict[str, Any]] = {}
    for key in tqdm(sorted(data.classifiers), desc="fit segmentation", unit="class",
                    disable=not progress, leave=False, stage=True):
        item = data.classifiers[key]
        n_pos, n_neg = int(item.positives.shape[0]), item.num_negatives
        stats[int(key)] = {"positives": n_pos, "negatives": n_neg}
        if n_pos == 0:
            continue  # no positives: no model, the class scores -2 (NO_MODEL_SCORE)
        features = torch.cat([item.positives, *item.negative_batches]).to(torch.float32)
        labels = torch.cat([torch.ones(n_pos), -torch.ones(n_neg)]).to(torch.float32)
        head = _classifier_factory("segmentation", module_config, base_seed, key)()
        classifiers[int(key)] = head.fit(normalizer.transform(features), labels)
    return OnlineModule(name="segmentation", feature_dim=int(data.feature_dim), normalizer=normalizer,
                        classifiers=classifiers, regressors={}, regress_on_normalized=False,
                        classifier_name=str(module_config["classifier"]),
                        keys=sorted(int(k) for k in data.classifiers), stats=stats)


def fit_online_modules(training_set: TrainingSet, config: Mapping[str, Any] | None = None,
                       timer: Any = None, progress: bool = True) -> OnlineModules:
    """Fit On-line RPN, Detection and Segmentation on one (trial, n_B) training set.

    Takes: the `TrainingSet` (a module that is None there stays None), a heads config (see
    fastsegm.heads.config; None = defaults), an optional `fastsegm.timing.PhaseTimer` that
    receives the phases "statistics", "rpn", "detection", "segmentation" (n_images from
    training_set.meta["num_images"]), and whether to show progress bars.
    Returns: `OnlineModules` holding the fitted modules and the resolved config.
    Raises: ValueError for a bad config, an unknown classifier name, or inconsistent shapes.
    """
    resolved = resolve_config(config)
    n_images = training_set.meta.get("num_images") if isinstance(training_set.meta, Mapping) else None
    fitted: dict[str, OnlineModule | None] = {}
    for name in MODULE_NAMES:
        data = getattr(training_set, name)
        if data is None:
            fitted[name] = None
            continue
        _check_module_data(data, name)
        make_classifier(resolved[name]["classifier"], resolved[name])  # fail on a bad name before timing
        with timed(timer, "statistics", n_images):
            normalizer = _fit_normalizer(data, resolved["normalization"])
        with timed(timer, name, n_images):
            if name == "segmentation":
                fitted[name] = _fit_segmentation(data, normalizer, resolved[name], resolved["seed"], progress)
            else:
                fitted[name] = _fit_bootstrapped_module(name, data, normalizer, resolved[name],
                                                        resolved["seed"], progress)
    return OnlineModules(rpn=fitted["rpn"], detection=fitted["detection"],
                         segmentation=fitted["segmentation"], config=resolved)

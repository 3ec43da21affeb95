"""One Mask R-CNN training step, split where the store-features baseline cuts it.

torchvision's `GeneralizedRCNN.forward` in training mode, written out from the model's own parts:
transform (normalise, resize images and targets) -> backbone -> RPN -> RoI heads -> the five
losses. Splitting it lets `store_features` feed stored backbone maps to the same RPN and RoI
heads, and lets every baseline re-seed torch's generator right before the RPN, so the anchor and
RoI samplers draw the same samples whether the maps were just computed or read back.
"""

from __future__ import annotations

from collections import OrderedDict
import os
from typing import Any, Mapping, Sequence

import torch
from torch import nn
from torchvision.models.detection.image_list import ImageList

from fastsegm.models.model_file import load_model_file
from fastsegm.models.presets import build_preset, preset_record
from fastsegm.models.pretrain_data import training_pair


def transformed_batch(model: nn.Module, images: Sequence[torch.Tensor],
                      targets: Sequence[dict[str, torch.Tensor]]) -> tuple[ImageList, list[dict[str, Any]]]:
    """The model's transform on a batch: (ImageList of normalised, resized, padded images,
    targets with boxes `[x1, y1, x2, y2]` and masks in the resized frame).

    The transform runs in eval mode: with one training size that is the same resize, and it
    does not draw from torch's generator (torchvision's training-mode resize always does).
    Raises ValueError naming the image when a box has no area after the resize.
    """
    transform = model.transform
    was_training = transform.training
    transform.eval()
    try:
        image_list, out_targets = transform(list(images), [dict(t) for t in targets])
    finally:
        transform.train(was_training)
    for index, target in enumerate(out_targets):
        boxes = target["boxes"]
        if boxes.numel() and bool((boxes[:, 2:] <= boxes[:, :2]).any()):
            raise ValueError(f"image {target.get('image_id', index)}: a box has no width or height "
                             f"after the model's resize: {boxes.tolist()}")
    return image_list, out_targets


def backbone_maps(model: nn.Module, image_list: ImageList, trainable: bool) -> "OrderedDict[str, torch.Tensor]":
    """The backbone's feature maps as an OrderedDict of (B, C, H_l, W_l) tensors (a single map,
    as C4 backbones return, is named "0", as torchvision does). trainable=False runs it without
    autograd (its parameters are frozen and nothing before it trains)."""
    with torch.set_grad_enabled(trainable and torch.is_grad_enabled()):
        features = model.backbone(image_list.tensors)
    if isinstance(features, torch.Tensor):
        features = OrderedDict([("0", features)])
    return features


def head_losses(model: nn.Module, image_list: ImageList, features: "OrderedDict[str, torch.Tensor]",
                targets: list[dict[str, Any]], sampler_seed: int) -> dict[str, torch.Tensor]:
    """RPN and RoI-head losses (torchvision's five: loss_objectness, loss_rpn_box_reg,
    loss_classifier, loss_box_reg, loss_mask) of one batch.

    The RPN and RoI heads must be in training mode. sampler_seed seeds torch's global generator
    just before the RPN: the positive / negative samplers draw from it.
    """
    torch.manual_seed(int(sampler_seed))
    proposals, rpn_losses = model.rpn(image_list, features, targets)
    _, roi_losses = model.roi_heads(features, proposals, image_list.image_sizes, targets)
    return {**rpn_losses, **roi_losses}


def sampler_seed(seed: int, step: int) -> int:
    """The generator seed of 0-based training `step` of a run seeded with `seed`."""
    return (int(seed) * 1_000_003 + int(step) * 7_919 + 29) % (2 ** 63)


def build_target_model(pretrained_path: str | os.PathLike, num_classes: int, seed: int,
                       network_options: Mapping[str, Any] | None = None):
    """The pre-trained preset rebuilt for `num_classes` (with background), FEATURE-TASK weights
    loaded (class-count-dependent output layers left new). Returns (model, taps, preset record).

    network_options: preset options that replace the pre-trained network's, e.g.
    `FinetuneConfig.network_options()` (the training-mode proposal selection and the box NMS of
    docs/method.md#baselines); they go into the returned record, so a fine-tuned model file
    rebuilds with them. Raises FileNotFoundError / ValueError naming the file, or ValueError
    naming the setting when the preset takes no such option."""
    from fastsegm.models.presets import unsupported_options

    metadata = load_model_file(pretrained_path, expected_kind="pretrained").metadata
    record = metadata.get("preset")
    if not isinstance(record, Mapping) or "name" not in record:
        raise ValueError(f"{pretrained_path}: metadata has no 'preset' record; cannot rebuild the network")
    network_options = dict(network_options or {})
    unsupported = unsupported_options(record["name"], network_options)
    if unsupported:
        raise ValueError(f"finetune config: preset {record['name']!r} has no option "
                         f"{', '.join(unsupported)}; set {', '.join(unsupported)} to null to keep the "
                         f"network's own")
    options = {**dict(record.get("options") or {}), **network_options}
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(int(seed))
        model, taps = build_preset(record["name"], num_classes, pretrained_path, **options)
    return model, taps, preset_record(record["name"], num_classes, options)


def _check_labels(targets: Sequence[dict[str, torch.Tensor]], num_classes: int, where: Any) -> None:
    for target in targets:
        labels = target["labels"]
        if labels.numel() and (int(labels.min()) < 1 or int(labels.max()) >= num_classes):
            raise ValueError(f"{where}: image {int(target['image_id'])} has labels {labels.tolist()}; "
                             f"the model has classes 1..{num_classes - 1}")


def batch_losses(model, baseline: str, dataset: Any, indices: Sequence[int], store: Any,
                num_classes: int, seed: int, step: int, device: torch.device) -> dict[str, torch.Tensor]:
    """The five losses of training `step` on the dataset items `indices`: from the images
    (backbone trained for "full", run without autograd otherwise), or from `store` (a
    StoredMaps, store_features). Raises ValueError for labels outside 1..num_classes-1."""
    if store is not None:
        image_list, features, targets = store.batch(indices, device)
    else:
        pairs = [training_pair(dataset[i], False, device) for i in indices]
        image_list, targets = transformed_batch(model, [p[0] for p in pairs], [p[1] for p in pairs])
        features = backbone_maps(model, image_list, trainable=baseline == "full")
    _check_labels(targets, num_classes, getattr(dataset, "split_file", "training set"))
    return head_losses(model, image_list, features, targets, sampler_seed(seed, step))

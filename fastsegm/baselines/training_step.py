"""One Mask R-CNN training step, split where the store-features baseline cuts it.

torchvision's `GeneralizedRCNN.forward` in training mode, written out from the model's own parts:
transform (normalise, resize images and targets) -> backbone -> RPN -> RoI heads -> the five
losses. Splitting it lets `store_features` feed stored backbone maps to the same RPN and RoI
heads, and lets every baseline re-seed torch's generator right before the RPN, so the anchor and
RoI samplers draw the same samples whether the maps were just computed or read back.
"""

from __future__ import annotations

from collections import OrderedDict
from typing import Any, Sequence

import torch
from torch import nn
from torchvision.models.detection.image_list import ImageList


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

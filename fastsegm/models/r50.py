"""ResNet-50 presets: `r50_fpn` (torchvision's COCO Mask R-CNN) and `r50_c4` (the paper's layout).

Both use FrozenBatchNorm2d and freeze the stem and res2, as torchvision does for pre-trained
detection backbones; the test-mode proposal selection is the authors' (pre-NMS 1000, NMS 0.7,
post-NMS 300; docs/method.md#network-and-feature-taps). The training-mode selection (pre-NMS 2000
per level with FPN, post-NMS 2000 per image) and the box predictor's NMS (0.5) stay torchvision's
for the FEATURE-TASK network; the fine-tuning baselines pass the authors' 1000 / 300 and 0.3 as
options (`rpn_pre_nms_top_n_train`, `rpn_post_nms_top_n_train`, `box_nms_thresh`,
docs/method.md#baselines). `weights=None` builds them randomly initialised without touching the
network.
"""

from __future__ import annotations

from collections import OrderedDict
from typing import Any, Sequence

from torch import nn
from torchvision.models import ResNet50_Weights, resnet50
from torchvision.models.detection import MaskRCNN, MaskRCNN_ResNet50_FPN_Weights
from torchvision.models.detection.backbone_utils import resnet_fpn_backbone
from torchvision.ops.misc import FrozenBatchNorm2d

from fastsegm.models.c4 import build_c4_mask_rcnn, c4_taps
from fastsegm.models.taps import FeatureTaps
from fastsegm.models.weights import fetch_torchvision_weights, load_state_dict_into

#: Proposal selection in test mode (authors' config).
_TEST_PROPOSALS = {"rpn_pre_nms_top_n_test": 1000, "rpn_post_nms_top_n_test": 300, "rpn_nms_thresh": 0.7}
#: Shorter side 600 at the paper scale (800x600 for 640x480 images).
_PAPER_SIZE = {"min_size": 600, "max_size": 1000}

C4_ANCHOR_SIZES = (32, 64, 128, 256, 512)
C4_ASPECT_RATIOS = (0.5, 1.0, 2.0)


def _check_weights(weights: str | None, allowed: str, preset: str) -> None:
    if weights not in (allowed, None):
        raise ValueError(f"{preset}: weights must be {allowed!r} or None, got {weights!r}")


def _zero_frozen_bn_eps(model: nn.Module) -> None:
    # The COCO_V1 weights were trained with eps = 0 in the frozen norms (torchvision does the same).
    for module in model.modules():
        if isinstance(module, FrozenBatchNorm2d):
            module.eps = 0.0


def build_r50_fpn(num_classes: int, weights: str | None = "coco", progress: bool = True,
                  **maskrcnn_kwargs: Any) -> tuple[MaskRCNN, FeatureTaps]:
    """torchvision's `maskrcnn_resnet50_fpn` architecture, with its COCO weights by default.

    num_classes: including background; with another count than COCO's 91 the box predictor and
    the mask logits stay freshly initialised (the on-line modules replace them anyway).
    weights: "coco" (MaskRCNN_ResNet50_FPN_Weights.COCO_V1 from torch's hub cache, downloaded
    when missing) or None (random). A `weights_path` given to `build_preset` replaces them.
    maskrcnn_kwargs: torchvision `MaskRCNN` options (sizes, RPN / box settings) over the defaults.
    Taps: F_r 256-d on 5 levels with 3 anchor types each (anchor type = (level, ratio)), F_d the
    1024-d TwoMLPHead output, F_s 28x28x256 after `conv5_mask` + ReLU.
    Raises FileNotFoundError (how to get the file) when the COCO weights cannot be fetched.
    """
    _check_weights(weights, "coco", "r50_fpn")
    backbone = resnet_fpn_backbone(backbone_name="resnet50", weights=None,
                                   norm_layer=FrozenBatchNorm2d, trainable_layers=3)
    options = {**_PAPER_SIZE, **_TEST_PROPOSALS, **maskrcnn_kwargs}
    model = MaskRCNN(backbone, num_classes=num_classes, **options)
    _zero_frozen_bn_eps(model)
    taps = FeatureTaps(num_anchor_types=3, num_levels=5)
    if weights == "coco":
        state = fetch_torchvision_weights(MaskRCNN_ResNet50_FPN_Weights.COCO_V1, "r50_fpn", progress)
        load_state_dict_into(model, taps, state, "torchvision COCO_V1 weights")
    return model, taps


def build_r50_c4(num_classes: int, weights: str | None = "imagenet", progress: bool = True,
                 anchor_sizes: Sequence[int] = C4_ANCHOR_SIZES,
                 aspect_ratios: Sequence[float] = C4_ASPECT_RATIOS,
                 **maskrcnn_kwargs: Any) -> tuple[MaskRCNN, FeatureTaps]:
    """The paper's R-50-C4 Mask R-CNN: ResNet-50 up to res4 (stride 16, 1024 channels) for the RPN
    and RoIAlign 14x14, res5 (torchvision's `layer4`) + average pool as the box head (F_d 2048-d),
    the same res5 + 2x2 deconvolution as the mask head (F_s 14x14x256), 15 anchor types at one level.

    No COCO weights exist for it in torchvision: pre-train it with `fastsegm pretrain` (on COCO for
    the paper's setting) and load the result with `load_pretrained` or `weights_path`.
    weights: "imagenet" (the backbone starts from ResNet50_Weights.IMAGENET1K_V1, via torch's hub
    cache) or None (random). maskrcnn_kwargs: torchvision `MaskRCNN` options over the defaults.
    Raises FileNotFoundError (how to get the file) when the ImageNet weights cannot be fetched.
    """
    _check_weights(weights, "imagenet", "r50_c4")
    resnet = resnet50(weights=None, norm_layer=FrozenBatchNorm2d)
    if weights == "imagenet":
        state = fetch_torchvision_weights(ResNet50_Weights.IMAGENET1K_V1, "r50_c4", progress)
        resnet.load_state_dict(state)
    body = nn.Sequential(OrderedDict(
        (name, getattr(resnet, name))
        for name in ("conv1", "bn1", "relu", "maxpool", "layer1", "layer2", "layer3")))
    body.out_channels = 1024
    for name in ("conv1", "layer1"):  # frozen, as with torchvision's trainable_layers=3
        for parameter in getattr(resnet, name).parameters():
            parameter.requires_grad_(False)
    options = {**_PAPER_SIZE, **_TEST_PROPOSALS, **maskrcnn_kwargs}
    model = build_c4_mask_rcnn(body, resnet.layer4, 2048, num_classes, 256, anchor_sizes,
                               aspect_ratios, box_pool_size=14, sampling_ratio=0, **options)
    return model, c4_taps(anchor_sizes, aspect_ratios)

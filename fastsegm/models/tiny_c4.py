"""`tiny_c4`: a small C4-style Mask R-CNN for 160x120 images on a CPU (the tiny scale).

The shape of the paper's R-50-C4 network at a fraction of its cost:
- backbone: seven 3x3 conv + GroupNorm + ReLU layers, stride 8, `width` channels (a 160x120 image
  gives a 20x15 map); the RPN's shared 3x3 conv + ReLU on it is F_r (`width`-d per location);
- one feature level with 5 sizes x 3 ratios = 15 anchor types (sizes 16-80 px for objects of about
  15-80 px; the anchor-type index is `ratio_index * 5 + size_index`, torchvision's order);
- a "res5" bottleneck block (stride 2) shared by the box and the mask head (`fastsegm.models.c4`):
  box head = RoIAlign 8x8 -> res5 -> 4x4 -> fully connected + ReLU -> F_d (`head_width`-d)
  (`box_head="pool"`: a global average pool as in R-50-C4 instead; on the synthetic FEATURE-TASK
  it learned the classes more slowly: RoI classifier val loss 0.68 vs 0.61 after 300 steps);
  mask head = RoIAlign 14x14 -> res5 -> 7x7 -> 2x2 deconvolution + ReLU -> F_s
  (14 x 14 x `mask_width`) -> 1x1 per-class logits.
GroupNorm everywhere: the network is trained from scratch with a few images per batch, where
BatchNorm statistics would be noise. All parts are torchvision's except the backbone, res5 and,
by default, the RoI pooler (`GridRoIAlign`, the same values as torchvision's RoIAlign with one
sample per bin, four times faster to train on a CPU; `roi_align="torchvision"` restores theirs).
"""

from __future__ import annotations

from collections import OrderedDict
from typing import Sequence

import torch
from torch import nn
from torchvision.models.detection import MaskRCNN

from fastsegm.models.c4 import FlattenedBoxHead, build_c4_mask_rcnn, c4_taps
from fastsegm.models.grid_roi_align import GridRoIAlign
from fastsegm.models.taps import FeatureTaps

#: Anchor sizes (pixels, at the network's input scale) and aspect ratios (height / width).
TINY_ANCHOR_SIZES = (16, 24, 36, 54, 80)
TINY_ASPECT_RATIOS = (0.5, 1.0, 2.0)
#: Total stride of `TinyBackbone`.
TINY_STRIDE = 8
#: Test-mode post-NMS proposals per image: the paper's 300. The paper keeps 300 of the ~18,000
#: anchors of a 640x480 image; a 160x120 image has 4,500, and the same share would be 75. 100 was
#: measured on the tiny run: a fine-tuned baseline predicted 2.3x faster with its mAP50 within 0.5
#: points, but Ours lost about 3 points of mAP50 segm on synth_ho3d (its On-line RPN ranks the
#: held objects lower), so the paper's value stays. Extraction, the On-line RPN and prediction
#: all read the value from the network (`rpn_post_nms_top_n_test` sets it).
TINY_TEST_PROPOSALS = 300


def _conv_gn_relu(in_channels: int, out_channels: int, stride: int = 1, kernel_size: int = 3,
                  groups: int = 8) -> nn.Sequential:
    return nn.Sequential(
        nn.Conv2d(in_channels, out_channels, kernel_size, stride=stride,
                  padding=kernel_size // 2, bias=False),
        nn.GroupNorm(groups, out_channels),
        nn.ReLU(inplace=True),
    )


class TinyBackbone(nn.Sequential):
    """Stride-8 conv stack: (B, 3, H, W) -> (B, width, H/8, W/8). `out_channels` as torchvision wants."""

    def __init__(self, width: int = 128) -> None:
        quarter, half = width // 4, width // 2
        super().__init__(OrderedDict([
            ("stem", nn.Sequential(_conv_gn_relu(3, quarter, stride=2), _conv_gn_relu(quarter, quarter))),
            ("stage2", nn.Sequential(_conv_gn_relu(quarter, half, stride=2), _conv_gn_relu(half, half))),
            ("stage3", nn.Sequential(_conv_gn_relu(half, width, stride=2), _conv_gn_relu(width, width),
                                     _conv_gn_relu(width, width))),
        ]))
        self.out_channels = width


class Res5Block(nn.Module):
    """A ResNet bottleneck block with stride 2: (R, C_in, S, S) -> (R, C_out, S/2, S/2).

    The C4 network's res5 stage in miniature; the box and the mask head share one instance.
    """

    def __init__(self, in_channels: int, bottleneck: int, out_channels: int, groups: int = 8) -> None:
        super().__init__()
        self.reduce = _conv_gn_relu(in_channels, bottleneck, kernel_size=1, groups=groups)
        self.spatial = _conv_gn_relu(bottleneck, bottleneck, stride=2, groups=groups)
        self.expand = nn.Sequential(nn.Conv2d(bottleneck, out_channels, 1, bias=False),
                                    nn.GroupNorm(groups, out_channels))
        self.shortcut = nn.Sequential(nn.Conv2d(in_channels, out_channels, 1, stride=2, bias=False),
                                      nn.GroupNorm(groups, out_channels))
        self.relu = nn.ReLU(inplace=True)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.relu(self.expand(self.spatial(self.reduce(x))) + self.shortcut(x))


def _init_convs(module: nn.Module) -> None:
    for layer in module.modules():
        if isinstance(layer, nn.Conv2d):
            nn.init.kaiming_normal_(layer.weight, mode="fan_out", nonlinearity="relu")


def build_tiny_c4(num_classes: int, width: int = 128, head_width: int = 256, bottleneck: int = 64,
                  mask_width: int = 64, anchor_sizes: Sequence[int] = TINY_ANCHOR_SIZES,
                  aspect_ratios: Sequence[float] = TINY_ASPECT_RATIOS, min_size: int = 120,
                  max_size: int = 160, box_pool_size: int = 8, rpn_pre_nms_top_n_train: int = 1000,
                  rpn_post_nms_top_n_train: int = 500,
                  rpn_post_nms_top_n_test: int = TINY_TEST_PROPOSALS,
                  box_batch_size_per_image: int = 128, box_detections_per_img: int = 100,
                  box_nms_thresh: float = 0.5,
                  roi_align: str = "grid", box_head: str = "flatten") -> tuple[MaskRCNN, FeatureTaps]:
    """A randomly initialised tiny C4 Mask R-CNN and its feature taps.

    num_classes: including background. width: backbone / RPN channels (C_r). head_width: res5
    output channels (C_d). bottleneck: res5's inner width. mask_width: C_s of F_s (14 x 14).
    min_size / max_size: torchvision's resize (120 / 160 keeps a 160x120 image as it is).
    box_pool_size: RoIAlign bins of the box head (res5 halves them before the average pool).
    Test-mode proposals: pre-NMS 1000 and NMS 0.7 as in the paper, post-NMS
    `rpn_post_nms_top_n_test` (default TINY_TEST_PROPOSALS, the paper's 300; see
    docs/method.md#network-and-feature-taps); training samples fewer proposals and RoIs than torchvision's defaults
    because the images hold few objects (pre-NMS `rpn_pre_nms_top_n_train` 1000, post-NMS
    `rpn_post_nms_top_n_train` 500 per image). box_nms_thresh: the box predictor's test-time
    per-class NMS IoU (torchvision's 0.5). The fine-tuning baselines replace the training
    selection and the box NMS with their settings (docs/method.md#baselines: the authors'
    1000 / 300 and 0.3).
    roi_align: "grid" (`GridRoIAlign`) or "torchvision" (`MultiScaleRoIAlign`, sampling_ratio 1).
    box_head: "flatten" (res5 -> fully connected + ReLU) or "pool" (res5 -> global average pool).
    Raises ValueError for an unknown roi_align / box_head, or widths GroupNorm (8 groups) cannot split.
    """
    if roi_align not in ("grid", "torchvision"):
        raise ValueError(f"tiny_c4: roi_align must be 'grid' or 'torchvision', got {roi_align!r}")
    for name, value, multiple in (("width", width, 32), ("head_width", head_width, 8),
                                  ("bottleneck", bottleneck, 8)):
        if value < multiple or value % multiple:
            raise ValueError(f"tiny_c4: {name} must be a positive multiple of {multiple} "
                             f"(GroupNorm with 8 groups), got {value}")
    backbone = TinyBackbone(width)
    res5 = Res5Block(width, bottleneck, head_width)
    _init_convs(backbone)
    _init_convs(res5)
    if box_head not in ("pool", "flatten"):
        raise ValueError(f"tiny_c4: box_head must be 'pool' or 'flatten', got {box_head!r}")
    head = FlattenedBoxHead(res5, head_width * (box_pool_size // 2) ** 2, head_width) \
        if box_head == "flatten" else None
    model = build_c4_mask_rcnn(
        backbone, res5, head_width, num_classes, mask_width, anchor_sizes, aspect_ratios,
        box_pool_size=box_pool_size, box_head=head, box_features=head_width,
        sampling_ratio=1,  # RoIs span few stride-8 pixels: one sample per bin already oversamples
        min_size=min_size,
        max_size=max_size,
        size_divisible=TINY_STRIDE,  # 160x120 needs no padding
        rpn_pre_nms_top_n_train=int(rpn_pre_nms_top_n_train),
        rpn_post_nms_top_n_train=int(rpn_post_nms_top_n_train),
        rpn_pre_nms_top_n_test=1000,
        rpn_post_nms_top_n_test=int(rpn_post_nms_top_n_test),
        rpn_nms_thresh=0.7,
        box_batch_size_per_image=box_batch_size_per_image,
        box_detections_per_img=box_detections_per_img,
        box_nms_thresh=float(box_nms_thresh),
    )
    if roi_align == "grid":
        # Swapped after construction: MaskRCNN's constructor only accepts its own pooler type.
        model.roi_heads.box_roi_pool = GridRoIAlign("0", box_pool_size, TINY_STRIDE)
        model.roi_heads.mask_roi_pool = GridRoIAlign("0", 14, TINY_STRIDE)
    return model, c4_taps(anchor_sizes, aspect_ratios)

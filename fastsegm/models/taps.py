"""Where the three feature sets (docs/method.md#network-and-feature-taps) are read from a
torchvision Mask R-CNN.

A preset returns a `MaskRCNN` and a `FeatureTaps` naming, by dotted module path, the layers whose
outputs are F_r, F_d, F_s and the output layers the on-line modules replace. Feature extraction
reaches them with forward hooks; nothing subclasses torchvision's model.
"""

from __future__ import annotations

import dataclasses

from torch import nn


@dataclasses.dataclass(frozen=True)
class FeatureTaps:
    """Dotted module paths inside a torchvision `MaskRCNN`.

    rpn_features: module whose output, per feature level, is F_r: a list of (B, C_r, H_l, W_l)
        maps (the RPN's shared 3x3 conv + ReLU; in torchvision `rpn.head.conv`).
    rpn_objectness / rpn_deltas: the RPN output convs the On-line RPN replaces
        (`rpn.head.cls_logits`, `rpn.head.bbox_pred`), A and 4A channels.
    box_features: module whose output is F_d, (R, C_d) per RoI (`roi_heads.box_head`).
    box_predictor: the layer the On-line Detection replaces (`roi_heads.box_predictor`).
    mask_features: module whose output is F_s, (R, C_s, s, s) per RoI: the layer just before the
        per-class 1x1 mask logits (in torchvision's predictor `roi_heads.mask_predictor.relu`).
    mask_logits: the per-class 1x1 conv the On-line Segmentation replaces.
    num_anchor_types: A, anchor types per location (sizes x ratios at one level for C4;
        ratios per level for FPN, where an anchor type is (level, ratio)).
    num_levels: feature levels of the RPN (1 for C4, 5 for FPN).
    """

    rpn_features: str = "rpn.head.conv"
    rpn_objectness: str = "rpn.head.cls_logits"
    rpn_deltas: str = "rpn.head.bbox_pred"
    box_features: str = "roi_heads.box_head"
    box_predictor: str = "roi_heads.box_predictor"
    mask_features: str = "roi_heads.mask_predictor.relu"
    mask_logits: str = "roi_heads.mask_predictor.mask_fcn_logits"
    num_anchor_types: int = 15
    num_levels: int = 1

    @property
    def anchor_types_total(self) -> int:
        """Number of On-line RPN classifiers: A per level times levels for FPN (one level for C4)."""
        return self.num_anchor_types * self.num_levels


def get_submodule(model: nn.Module, path: str) -> nn.Module:
    """`model.get_submodule(path)` with an error that names the missing path."""
    try:
        return model.get_submodule(path)
    except AttributeError as exc:
        raise ValueError(f"model has no submodule {path!r} (feature tap): {exc}") from None

"""The frozen network's forward pieces, run the way torchvision runs them at inference.

Images go through the model's own `GeneralizedRCNNTransform` (normalisation, the inference
resize, padding); GT boxes are mapped into the resized frame as torchvision does in training.
The RPN is the model's `rpn` (whatever is installed in it: the pre-trained one, or an On-line
RPN for Ours Serial's second pass) with the test-mode proposal selection of
docs/method.md#network-and-feature-taps.
F_d and F_s are read at the taps with `run_to_tap`, on any boxes the caller chooses.
"""

from __future__ import annotations

import contextlib
import dataclasses
from collections import OrderedDict
from typing import Iterator

import torch
from torch import nn
from torchvision.models.detection.image_list import ImageList

from fastsegm.features.hooks import record_outputs, run_to_tap
from fastsegm.models.taps import FeatureTaps, get_submodule


@contextlib.contextmanager
def frozen(model: nn.Module) -> Iterator[nn.Module]:
    """Eval mode and no autograd inside the block; each module's training flag is restored after."""
    modes = [(module, module.training) for module in model.modules()]
    model.eval()
    try:
        with torch.no_grad():
            yield model
    finally:
        for module, mode in modes:
            module.training = mode


def rpn_test_selection(rpn: nn.Module, **given: int | float | None) -> dict[str, int | float]:
    """A torchvision RPN's test-mode proposal selection: {pre_nms_top_n, post_nms_top_n, nms_thresh},
    with the values `given` (not None) in place of the RPN's own.

    The selection belongs to the network (its preset sets it): extraction, the On-line RPN and
    prediction use these values unless told otherwise, so the proposals that train a classifier
    and those it is tested on are picked alike. Raises ValueError for another kind of RPN."""
    if not all(hasattr(rpn, name) for name in ("_pre_nms_top_n", "_post_nms_top_n", "nms_thresh")):
        raise ValueError(f"model.rpn is a {type(rpn).__name__}, expected torchvision's RegionProposalNetwork")
    own = {"pre_nms_top_n": int(rpn._pre_nms_top_n["testing"]),
           "post_nms_top_n": int(rpn._post_nms_top_n["testing"]), "nms_thresh": float(rpn.nms_thresh)}
    unknown = set(given) - set(own)
    if unknown:
        raise ValueError(f"unknown proposal selection setting(s) {sorted(unknown)}; expected {sorted(own)}")
    return {**own, **{key: value for key, value in given.items() if value is not None}}


@contextlib.contextmanager
def proposal_settings(rpn: nn.Module, pre_nms_top_n: int, post_nms_top_n: int,
                      nms_thresh: float) -> Iterator[None]:
    """Temporarily set a torchvision RPN's test-mode pre-NMS / post-NMS top-n and NMS threshold."""
    saved = (dict(rpn._pre_nms_top_n), dict(rpn._post_nms_top_n), rpn.nms_thresh)
    rpn._pre_nms_top_n = {**rpn._pre_nms_top_n, "testing": int(pre_nms_top_n)}
    rpn._post_nms_top_n = {**rpn._post_nms_top_n, "testing": int(post_nms_top_n)}
    rpn.nms_thresh = float(nms_thresh)
    try:
        yield
    finally:
        rpn._pre_nms_top_n, rpn._post_nms_top_n, rpn.nms_thresh = saved


@dataclasses.dataclass
class RpnOutput:
    """proposals: per image (R_i, 4) or None; f_r: per level (B, C_r, H_l, W_l); anchors: per
    image (N, 4); anchors_per_location: A_l per level; grid_sizes: (H_l, W_l) per level."""

    proposals: list[torch.Tensor] | None
    f_r: list[torch.Tensor]
    anchors: list[torch.Tensor]
    anchors_per_location: list[int]
    grid_sizes: list[tuple[int, int]]


class NetworkPass:
    """Forward pieces of a torchvision `MaskRCNN` with its `FeatureTaps`; call inside `frozen`."""

    def __init__(self, model: nn.Module, taps: FeatureTaps) -> None:
        self.model = model
        self.taps = taps
        self.rpn_tap = get_submodule(model, taps.rpn_features)
        self.box_tap = get_submodule(model, taps.box_features)
        self.mask_tap = get_submodule(model, taps.mask_features)
        self.device = next(model.parameters()).device

    def prepare(self, images: list[torch.Tensor],
                boxes: list[torch.Tensor]) -> tuple[ImageList, list[torch.Tensor]]:
        """images: float (3, H, W) in [0, 1]; boxes: (G, 4) in the original frames.

        Returns the transformed `ImageList` (image_sizes = resized, unpadded (h, w)) and the
        boxes scaled into the resized frames.
        """
        targets = [{"boxes": b.to(self.device, torch.float32).reshape(-1, 4)} for b in boxes]
        image_list, targets = self.model.transform([im.to(self.device) for im in images], targets)
        return image_list, [t["boxes"] for t in targets]

    def backbone(self, image_list: ImageList) -> "OrderedDict[str, torch.Tensor]":
        features = self.model.backbone(image_list.tensors)
        if isinstance(features, torch.Tensor):
            features = OrderedDict([("0", features)])
        return features

    def rpn(self, image_list: ImageList, features: "OrderedDict[str, torch.Tensor]",
            with_proposals: bool) -> RpnOutput:
        """F_r and anchors, and the proposals when asked (the full RPN forward in test mode)."""
        rpn = self.model.rpn
        maps = list(features.values())
        with record_outputs(self.rpn_tap) as f_r, record_outputs(rpn.anchor_generator) as generated:
            if with_proposals:
                proposals, _ = rpn(image_list, features)
            else:
                proposals = None
                rpn.head(maps)
            anchors = generated[0] if generated else rpn.anchor_generator(image_list, maps)
        if len(f_r) == 1 and isinstance(f_r[0], (list, tuple)):  # a tap that sees all levels at once
            f_r = list(f_r[0])
        grid_sizes = [(int(f.shape[-2]), int(f.shape[-1])) for f in f_r]
        return RpnOutput(proposals, list(f_r), anchors,
                         list(rpn.anchor_generator.num_anchors_per_location()), grid_sizes)

    def box_features(self, features: "OrderedDict[str, torch.Tensor]", boxes: list[torch.Tensor],
                     image_sizes: list[tuple[int, int]]) -> torch.Tensor:
        """F_d of the given boxes: (sum_i R_i, C_d), rows in image order."""
        heads = self.model.roi_heads
        pooled = heads.box_roi_pool(features, boxes, image_sizes)
        out = run_to_tap([heads.box_head, heads.box_predictor], self.box_tap, pooled,
                         self.taps.box_features)
        return out.flatten(1)

    def mask_features(self, features: "OrderedDict[str, torch.Tensor]", boxes: list[torch.Tensor],
                      image_sizes: list[tuple[int, int]]) -> torch.Tensor:
        """F_s of the given boxes: (sum_i G_i, C_s, s, s), rows in image order."""
        heads = self.model.roi_heads
        pooled = heads.mask_roi_pool(features, boxes, image_sizes)
        return run_to_tap([heads.mask_head, heads.mask_predictor], self.mask_tap, pooled,
                          self.taps.mask_features)

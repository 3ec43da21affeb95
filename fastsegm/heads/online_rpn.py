"""On-line RPN: kernel objectness and RLS deltas per anchor type inside torchvision's RPN.

`OnlineRPNHead` replaces `rpn.head` (torchvision's `RPNHead`): it runs the original shared conv
(F_r), normalises each location's vector and, per anchor type, outputs the On-line RPN's raw
objectness (in place of `cls_logits`) and RLS deltas (in place of `bbox_pred`), in exactly
RPNHead's layout: per level (B, A, H, W) and (B, 4A, H, W), channel a * 4 + k for coordinate k of
anchor type a. torchvision's `RegionProposalNetwork` then decodes (weights 1, clamp log(1000/16)),
ranks through a sigmoid and selects proposals as usual (docs/method.md#on-line-rpn).
"""

from __future__ import annotations

from typing import Any

import torch
from torch import nn
from torchvision.models.detection.rpn import RegionProposalNetwork

from fastsegm.features.network_pass import rpn_test_selection
from fastsegm.heads.modules import OnlineModule
from fastsegm.models.taps import FeatureTaps, get_submodule


class OnlineRPNHead(nn.Module):
    """Drop-in replacement of torchvision's `RPNHead` whose output layers are the On-line RPN.

    conv: the pre-trained module mapping one level's backbone map (B, C_in, H, W) to F_r
        (B, C_r, H, W) (torchvision's `rpn.head.conv`; the attribute keeps that name so the F_r
        tap path stays valid after installation).
    online_rpn: the fitted RPN `OnlineModule` (keys = level * num_anchor_types + anchor index).
    num_anchor_types: A per level; num_levels: number of levels the RPN sees.
    """

    def __init__(self, conv: nn.Module, online_rpn: OnlineModule, num_anchor_types: int,
                 num_levels: int = 1) -> None:
        super().__init__()
        self.conv = conv
        self.online_rpn = online_rpn
        self.num_anchor_types = int(num_anchor_types)
        self.num_levels = int(num_levels)

    def forward(self, x: list[torch.Tensor]) -> tuple[list[torch.Tensor], list[torch.Tensor]]:
        """x: per level (B, C_in, H, W) -> ([(B, A, H, W)] objectness, [(B, 4A, H, W)] deltas)."""
        if len(x) != self.num_levels:
            raise ValueError(f"On-line RPN was installed for {self.num_levels} feature level(s), "
                             f"the backbone gave {len(x)}")
        logits, deltas = [], []
        anchors = self.num_anchor_types
        for level, feature in enumerate(x):
            f_r = self.conv(feature)
            batch, channels, height, width = f_r.shape
            flat = f_r.permute(0, 2, 3, 1).reshape(-1, channels)
            self.online_rpn.check_features(flat, "On-line RPN")
            keys = [level * anchors + a for a in range(anchors)]
            normalized = self.online_rpn.normalize(flat)
            scores = self.online_rpn.classifier_scores(normalized, keys)
            boxes = self.online_rpn.regression_deltas(flat, normalized, keys)
            logits.append(scores.to(feature.dtype).reshape(batch, height, width, anchors).permute(0, 3, 1, 2))
            deltas.append(boxes.to(feature.dtype).reshape(batch, height, width, anchors * 4).permute(0, 3, 1, 2))
        return logits, deltas


def proposal_network(model: nn.Module, head: nn.Module, pre_nms_top_n: int | None = None,
                     post_nms_top_n: int | None = None,
                     nms_thresh: float | None = None) -> RegionProposalNetwork:
    """A new torchvision RPN sharing `model.rpn`'s anchor generator, with `head` and the test-mode
    selection given (None: `model.rpn`'s own, `rpn_test_selection`; training-mode values and matcher
    settings copied from `model.rpn`).

    The model itself is not modified.
    """
    rpn = model.rpn
    selection = rpn_test_selection(rpn, pre_nms_top_n=pre_nms_top_n, post_nms_top_n=post_nms_top_n,
                                   nms_thresh=nms_thresh)
    new = RegionProposalNetwork(
        rpn.anchor_generator, head,
        fg_iou_thresh=float(rpn.proposal_matcher.high_threshold),
        bg_iou_thresh=float(rpn.proposal_matcher.low_threshold),
        batch_size_per_image=int(rpn.fg_bg_sampler.batch_size_per_image),
        positive_fraction=float(rpn.fg_bg_sampler.positive_fraction),
        pre_nms_top_n=dict(training=rpn._pre_nms_top_n["training"], testing=int(selection["pre_nms_top_n"])),
        post_nms_top_n=dict(training=rpn._post_nms_top_n["training"], testing=int(selection["post_nms_top_n"])),
        nms_thresh=float(selection["nms_thresh"]), score_thresh=float(rpn.score_thresh))
    return new.train(rpn.training)


def _original_conv(model: nn.Module, taps: FeatureTaps) -> nn.Module:
    head = model.rpn.head
    if isinstance(head, OnlineRPNHead):
        return head.conv
    return get_submodule(model, taps.rpn_features)


def check_online_rpn(online_rpn: OnlineModule | None, taps: FeatureTaps) -> None:
    """Raise ValueError unless `online_rpn` is a fitted RPN module whose keys fit the taps' anchors."""
    if online_rpn is None:
        raise ValueError("no On-line RPN was trained (the modules have rpn=None); "
                         "use the pre-trained RPN (use_online_rpn=False) instead")
    if online_rpn.name != "rpn":
        raise ValueError(f"expected the rpn module, got the {online_rpn.name!r} module")
    total = taps.anchor_types_total
    bad = [k for k in (*online_rpn.classifiers, *online_rpn.regressors) if not 0 <= k < total]
    if bad:
        raise ValueError(f"On-line RPN has anchor types {sorted(set(bad))} outside 0..{total - 1} "
                         f"(the model has {taps.num_levels} level(s) x {taps.num_anchor_types} anchor types)")


def online_rpn_head(model: nn.Module, taps: FeatureTaps, online_rpn: OnlineModule) -> OnlineRPNHead:
    """The `OnlineRPNHead` for `model` (reusing its F_r conv), after checking the anchor layout;
    the module's tensors are copied to the conv's device."""
    check_online_rpn(online_rpn, taps)
    objectness = model.rpn.head if isinstance(model.rpn.head, OnlineRPNHead) else get_submodule(
        model, taps.rpn_objectness)
    channels = getattr(objectness, "num_anchor_types", getattr(objectness, "out_channels", None))
    if channels is not None and channels != taps.num_anchor_types:
        raise ValueError(f"{taps.rpn_objectness} has {channels} anchor channels, "
                         f"the taps say {taps.num_anchor_types}")
    conv = _original_conv(model, taps)
    # The heads run where F_r is computed (modules fitted on the CPU serve a GPU model).
    device = next(iter(conv.parameters()), torch.empty(0)).device
    return OnlineRPNHead(conv, online_rpn.to(device), taps.num_anchor_types, taps.num_levels)


def install_online_rpn(model: nn.Module, taps: FeatureTaps, online_rpn: OnlineModule,
                       **selection: Any) -> nn.Module:
    """Put the On-line RPN in place of `model.rpn` (in place) and return the model.

    The new `model.rpn` is torchvision's RegionProposalNetwork with the model's anchors, an
    `OnlineRPNHead` and the test-mode selection of the model's RPN (or the `pre_nms_top_n` /
    `post_nms_top_n` / `nms_thresh` given). Installing twice replaces the
    first On-line RPN. Raises ValueError when the module does not match the model's anchors.
    """
    model.rpn = proposal_network(model, online_rpn_head(model, taps, online_rpn), **selection)
    return model

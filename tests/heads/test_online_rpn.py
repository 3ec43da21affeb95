"""The On-line RPN inside torchvision's RPN: layout, -2 / zero-delta rule, proposal selection."""

from __future__ import annotations

import dataclasses

import pytest
import torch

from fastsegm.features.network_pass import rpn_test_selection
from fastsegm.heads import NO_MODEL_SCORE, OnlineRPNHead, install_online_rpn
from tiny_heads_setup import C_R, build_tiny_maskrcnn, sample_images


def _backbone_features(model, images):
    image_list, _ = model.transform(images)
    return image_list, [model.backbone(image_list.tensors)]


@torch.no_grad()
def test_outputs_match_the_replaced_head_and_the_classifiers(fitted_modules):
    model, taps = build_tiny_maskrcnn()
    image_list, features = _backbone_features(model, sample_images())
    original_logits, original_deltas = model.rpn.head(features)
    f_r = model.rpn.head.conv(features[0])

    install_online_rpn(model, taps, fitted_modules.rpn)
    assert isinstance(model.rpn.head, OnlineRPNHead)
    logits, deltas = model.rpn.head(features)
    assert [t.shape for t in logits] == [t.shape for t in original_logits]
    assert [t.shape for t in deltas] == [t.shape for t in original_deltas]
    assert logits[0].shape[1] == 15 and deltas[0].shape[1] == 60

    rpn = fitted_modules.rpn
    vector = f_r[1, :, 2, 3][None]  # image 1, row 2, column 3
    normalized = rpn.normalize(vector)
    for anchor_type in (0, 7, 11):
        expected = rpn.classifiers[anchor_type].predict(normalized).reshape(())
        torch.testing.assert_close(logits[0][1, anchor_type, 2, 3], expected.to(torch.float32))
        expected_deltas = rpn.regressors[anchor_type].predict(normalized)[0]
        torch.testing.assert_close(deltas[0][1, 4 * anchor_type: 4 * anchor_type + 4, 2, 3],
                                   expected_deltas.to(torch.float32))
    # 12: negatives only; 13, 14: no samples at all -> no model: score -2, zero deltas.
    assert 12 not in rpn.classifiers and 13 not in rpn.classifiers
    for anchor_type in (12, 13, 14):
        assert torch.all(logits[0][:, anchor_type] == NO_MODEL_SCORE)
        assert torch.all(deltas[0][:, 4 * anchor_type: 4 * anchor_type + 4] == 0)


@torch.no_grad()
def test_torchvision_proposal_selection_runs_with_test_settings(fitted_modules):
    model, taps = build_tiny_maskrcnn()
    own = rpn_test_selection(model.rpn)
    install_online_rpn(model, taps, fitted_modules.rpn)
    model.eval()
    # The On-line RPN keeps the network's own test-mode selection (the preset's).
    assert rpn_test_selection(model.rpn) == own
    assert model.rpn.pre_nms_top_n() == 1000 and model.rpn.post_nms_top_n() == own["post_nms_top_n"]
    assert model.rpn.nms_thresh == 0.7
    image_list, features = _backbone_features(model, sample_images())
    boxes, losses = model.rpn(image_list, {"0": features[0]})
    assert losses == {} and len(boxes) == 2
    for proposals, (height, width) in zip(boxes, image_list.image_sizes):
        assert proposals.ndim == 2 and proposals.shape[1] == 4 and 0 < proposals.shape[0]
        assert proposals.shape[0] <= own["post_nms_top_n"]
        assert torch.all(proposals[:, 0] >= 0) and torch.all(proposals[:, 2] <= width)
        assert torch.all(proposals[:, 1] >= 0) and torch.all(proposals[:, 3] <= height)

    # filter_proposals itself on the head's outputs (what RegionProposalNetwork.forward does).
    from torchvision.models.detection.rpn import concat_box_prediction_layers

    logits, deltas = model.rpn.head(features)
    anchors = model.rpn.anchor_generator(image_list, features)
    objectness, flat_deltas = concat_box_prediction_layers(logits, deltas)
    proposals = model.rpn.box_coder.decode(flat_deltas, anchors).view(2, -1, 4)
    per_level = [logits[0][0].numel()]
    final_boxes, final_scores = model.rpn.filter_proposals(proposals, objectness, image_list.image_sizes,
                                                           per_level)
    for expected, got, scores in zip(boxes, final_boxes, final_scores):
        torch.testing.assert_close(got, expected)
        assert torch.all((scores > 0) & (scores < 1))  # ranked through the sigmoid


def test_proposal_selection_given_overrides_the_networks(fitted_modules):
    model, taps = build_tiny_maskrcnn()
    install_online_rpn(model, taps, fitted_modules.rpn, pre_nms_top_n=500, post_nms_top_n=300, nms_thresh=0.6)
    assert rpn_test_selection(model.rpn) == {"pre_nms_top_n": 500, "post_nms_top_n": 300, "nms_thresh": 0.6}


def test_proposal_selection_of_something_else_than_an_rpn_is_refused():
    with pytest.raises(ValueError, match="RegionProposalNetwork"):
        rpn_test_selection(torch.nn.Identity())


@torch.no_grad()
def test_installing_twice_replaces_the_first(fitted_modules):
    model, taps = build_tiny_maskrcnn()
    conv = model.rpn.head.conv
    install_online_rpn(model, taps, fitted_modules.rpn)
    install_online_rpn(model, taps, fitted_modules.rpn)
    assert model.rpn.head.conv is conv
    image_list, features = _backbone_features(model, sample_images())
    model.rpn(image_list, {"0": features[0]})


def test_bad_inputs(fitted_modules):
    model, taps = build_tiny_maskrcnn()
    with pytest.raises(ValueError, match="no On-line RPN"):
        install_online_rpn(model, taps, None)
    few_anchors = dataclasses.replace(taps, num_anchor_types=6)
    with pytest.raises(ValueError, match="outside 0..5"):
        install_online_rpn(model, few_anchors, fitted_modules.rpn)
    with pytest.raises(ValueError, match="expected the rpn module"):
        install_online_rpn(model, taps, fitted_modules.detection)
    install_online_rpn(model, taps, fitted_modules.rpn)
    with pytest.raises(ValueError, match="1 feature level"):
        model.rpn.head([torch.zeros(1, C_R, 2, 2), torch.zeros(1, C_R, 1, 1)])
    with pytest.raises(ValueError, match="16-d"):
        model.rpn.head.online_rpn.check_features(torch.zeros(3, 5), "test")


def test_proposal_selection_names_an_unknown_setting():
    model, _ = build_tiny_maskrcnn()
    with pytest.raises(ValueError, match="post_nms_top"):
        rpn_test_selection(model.rpn, post_nms_topn=100)
    assert rpn_test_selection(model.rpn, post_nms_top_n=None) == rpn_test_selection(model.rpn)

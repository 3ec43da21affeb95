"""Anchor labelling of docs/method.md#sampling on hand-made cases."""

import pytest
import torch
from torchvision.models.detection.anchor_utils import AnchorGenerator
from torchvision.models.detection.image_list import ImageList

from fastsegm.features.anchors import anchor_layout, label_anchors, sample_rpn
from fastsegm.features.box_deltas import decode_deltas, encode_deltas
from fastsegm.features.sampling import generator_for

IMAGE = (100, 100)  # (height, width)


def boxes(*rows):
    return torch.tensor(rows, dtype=torch.float32)


def test_threshold_positive_negative_and_ignored():
    gt = boxes([10, 10, 50, 50])
    anchors = boxes([10, 10, 50, 50],   # IoU 1 -> positive
                    [12, 10, 50, 50],   # IoU 0.95 -> positive
                    [10, 10, 50, 30],   # IoU 0.5 -> neither
                    [60, 60, 90, 90])   # IoU 0 -> negative
    labels = label_anchors(anchors, IMAGE, gt)
    assert labels.positive.tolist() == [True, True, False, False]
    assert labels.negative.tolist() == [False, False, False, True]
    assert labels.regression.tolist() == labels.positive.tolist()


def test_best_anchor_per_gt_with_all_ties():
    gt = boxes([0, 0, 40, 40])
    # Two anchors tie for the best IoU (0.5) with the GT, none exceeds 0.7: both are positives.
    anchors = boxes([0, 0, 40, 20], [0, 20, 40, 40], [0, 0, 40, 10], [50, 50, 90, 90])
    labels = label_anchors(anchors, IMAGE, gt)
    assert labels.positive.tolist() == [True, True, False, False]
    assert labels.negative.tolist() == [False, False, True, True]


def test_every_gt_gets_its_best_anchor_even_when_it_matches_another_gt():
    gt = boxes([0, 0, 40, 40], [0, 0, 10, 40])
    # Anchor 0 is GT 1's best (IoU 0.385) but its arg-max GT is GT 0 (IoU 0.65, not GT 0's best,
    # which is anchor 1): positive only through GT 1's best-anchor rule; its regression target
    # points at its arg-max GT.
    anchors = boxes([0, 0, 26, 40], [0, 0, 40, 40], [60, 60, 99, 99])
    labels = label_anchors(anchors, IMAGE, gt)
    assert labels.positive.tolist() == [True, True, False]
    assert labels.matched_gt[:2].tolist() == [0, 0]


def test_best_anchor_rule_ignores_a_gt_no_anchor_overlaps():
    gt = boxes([0, 0, 10, 10], [80, 80, 100, 100])
    anchors = boxes([0, 0, 10, 10], [20, 20, 30, 30], [40, 40, 50, 50])
    labels = label_anchors(anchors, IMAGE, gt)
    assert labels.positive.tolist() == [True, False, False]  # GT 1 adds no zero-IoU "best" anchors
    assert labels.negative.tolist() == [False, True, True]


def test_only_anchors_fully_inside_the_image_are_labelled():
    gt = boxes([60, 60, 100, 100])
    anchors = boxes([60, 60, 100, 100], [61, 61, 101, 101], [-1, 0, 20, 20], [0, 0, 20, 20])
    labels = label_anchors(anchors, IMAGE, gt)
    assert labels.positive.tolist() == [True, False, False, False]
    assert labels.negative.tolist() == [False, False, False, True]
    assert labels.matched_gt.tolist()[1:3] == [-1, -1]


def test_image_without_gt_has_only_negatives():
    labels = label_anchors(boxes([0, 0, 10, 10], [5, 5, 200, 20]), IMAGE, torch.zeros(0, 4))
    assert labels.negative.tolist() == [True, False]
    assert not labels.positive.any()


def test_regression_threshold_option():
    gt = boxes([0, 0, 40, 40])
    anchors = boxes([0, 0, 40, 40], [0, 0, 40, 26], [0, 0, 40, 10])  # IoU 1, 0.65, 0.25
    labels = label_anchors(anchors, IMAGE, gt, reg_iou=0.6)
    assert labels.positive.tolist() == [True, False, False]
    assert labels.regression.tolist() == [True, True, False]


def test_anchor_layout_matches_torchvision_order():
    sizes, ratios = (8, 16), (0.5, 1.0, 2.0)
    generator = AnchorGenerator((sizes,), (ratios,))
    feature = torch.zeros(1, 1, 2, 3)
    anchors = generator(ImageList(torch.zeros(1, 3, 16, 24), [(16, 24)]), [feature])[0]
    types, locations = anchor_layout([6], [(2, 3)])
    widths, heights = anchors[:, 2] - anchors[:, 0], anchors[:, 3] - anchors[:, 1]
    centres_x, centres_y = (anchors[:, 0] + anchors[:, 2]) / 2, (anchors[:, 1] + anchors[:, 3]) / 2
    candidates = torch.tensor([(r, z) for r in ratios for z in sizes])  # torchvision: ratio-major
    for j in range(anchors.shape[0]):
        # Base anchors are rounded to whole pixels: compare with the nearest (ratio, size) pair.
        distance = ((heights[j] / widths[j]).log() - candidates[:, 0].log()).abs() \
            + ((widths[j] * heights[j]).sqrt().log() - candidates[:, 1].log()).abs()
        assert int(distance.argmin()) == int(types[j])
        y, x = divmod(int(locations[j]), 3)
        assert (centres_x[j].item(), centres_y[j].item()) == pytest.approx((x * 8, y * 8), abs=0.51)


def test_anchor_layout_of_fpn_levels():
    types, locations = anchor_layout([3, 3], [(2, 2), (1, 1)])
    assert types.tolist() == [0, 1, 2] * 4 + [3, 4, 5]  # type = level * A + ratio
    assert locations.tolist() == [0] * 3 + [1] * 3 + [2] * 3 + [3] * 3 + [4] * 3


def test_sample_rpn_quota_rows_and_targets():
    generator_grid = AnchorGenerator(((16, 32),), ((0.5, 1.0, 2.0),))
    anchors = generator_grid(ImageList(torch.zeros(1, 3, 64, 64), [(64, 64)]), [torch.zeros(1, 1, 8, 8)])[0]
    types, locations = anchor_layout([6], [(8, 8)])
    gt = boxes([10, 12, 40, 36], [30, 30, 60, 62])
    samples = sample_rpn(anchors, types, locations, (64, 64), gt, 5, generator_for(0))
    labels = label_anchors(anchors, (64, 64), gt)
    assert samples.pos_row.numel() == int(labels.positive.sum())  # all positives kept
    negatives_per_type = torch.bincount(samples.neg_type, minlength=6)
    candidates = torch.bincount(types[labels.negative], minlength=6)
    assert negatives_per_type.tolist() == torch.clamp(candidates, max=5).tolist()
    assert samples.locations.unique().numel() == samples.locations.numel()
    # Rows point at the locations of the chosen anchors; targets decode back onto the GT.
    pos = torch.nonzero(labels.positive).squeeze(1)
    assert torch.equal(samples.locations[samples.pos_row], locations[pos])
    decoded = decode_deltas(anchors[pos], samples.pos_target)
    assert torch.allclose(decoded, gt[labels.matched_gt[pos]], atol=1e-4)


def test_encode_deltas_matches_torchvision_box_coder():
    from torchvision.models.detection._utils import BoxCoder

    b = boxes([0, 0, 10, 20], [5, 5, 30, 15])
    g = boxes([1, 2, 12, 18], [0, 0, 40, 20])
    assert torch.allclose(encode_deltas(b, g), BoxCoder((1.0, 1.0, 1.0, 1.0)).encode_single(g, b), atol=1e-6)

"""RoI labelling of docs/method.md#sampling (F_d): positives need their arg-max GT, per-class
negatives, buffer."""

import torch

from fastsegm.features.rois import label_rois, sample_rois
from fastsegm.features.sampling import generator_for


def boxes(*rows):
    return torch.tensor(rows, dtype=torch.float32)


GT = boxes([0, 0, 40, 40], [30, 0, 70, 40])  # classes 1 and 2, overlapping (IoU 1/7)
LABELS = torch.tensor([1, 2])


def test_positive_needs_the_argmax_gt_of_its_class():
    rois = boxes([0, 0, 40, 40],      # the GT of class 1 itself
                 [8, 0, 48, 40],      # IoU 0.67 with GT 0 (arg-max) -> class 1
                 [24, 0, 64, 40],     # IoU 0.25 with GT 0, 0.74 with GT 1 -> class 2 only
                 [0, 0, 40, 20])      # IoU 0.5 with GT 0 -> no positive
    labels = label_rois(rois, GT, LABELS)
    assert labels.positive_class.tolist() == [1, 1, 2, 0]
    assert labels.matched_gt.tolist()[:3] == [0, 0, 1]


def test_arg_max_decides_even_when_another_gt_passes_the_threshold():
    gt = boxes([0, 0, 40, 40], [2, 0, 42, 40])  # classes 1, 2, heavily overlapping
    roi = boxes([3, 0, 43, 40])                 # IoU 0.86 with GT 0, 0.95 with GT 1
    labels = label_rois(roi, gt, torch.tensor([1, 2]))
    assert labels.positive_class.tolist() == [2]


def test_negatives_per_present_class_need_low_iou_to_every_gt_of_that_class():
    rois = boxes([0, 0, 40, 20],     # IoU 0.5 with class-1 GT: not a class-1 negative; class 2: 0.09
                 [100, 100, 120, 120],
                 [30, 0, 70, 40])
    labels = label_rois(rois, GT, LABELS)
    assert labels.present_classes.tolist() == [1, 2]
    assert labels.negative_of.tolist() == [[False, True], [True, True], [True, False]]


def test_sample_rois_quota_buffer_and_rows():
    torch.manual_seed(0)
    xy = torch.rand(60, 2) * 80
    proposals = torch.cat([xy, xy + 10 + torch.rand(60, 2) * 30], dim=1)
    rois = torch.cat([proposals, GT])
    samples = sample_rois(rois, GT, LABELS, 4, generator_for(0))
    labels = label_rois(rois, GT, LABELS)
    # All positives, GT RoIs included, with zero deltas for the GT RoIs.
    assert samples.pos_row.numel() == int((labels.positive_class > 0).sum())
    gt_rows = [int((samples.rois == rois.shape[0] - 2 + g).nonzero()) for g in range(2)]
    for g, row in enumerate(gt_rows):
        hit = (samples.pos_row == row).nonzero().squeeze(1)
        assert samples.pos_class[hit].tolist() == [g + 1]
        assert torch.allclose(samples.pos_target[hit], torch.zeros(1, 4), atol=1e-6)
    assert torch.bincount(samples.neg_class, minlength=3).tolist()[1:] == [4, 4]
    for c in (1, 2):  # each sampled negative is a candidate of its class, drawn without replacement
        chosen = samples.rois[samples.neg_row[samples.neg_class == c]]
        assert chosen.unique().numel() == 4
        assert labels.negative_of[chosen, c - 1].all()
    assert samples.buffer_row.numel() == 4 and samples.rois[samples.buffer_row].unique().numel() == 4
    assert samples.rois.unique().numel() == samples.rois.numel()  # each RoI's F_d stored once


def test_image_without_gt_has_only_a_buffer():
    rois = boxes([0, 0, 10, 10], [5, 5, 20, 20], [1, 1, 30, 30])
    samples = sample_rois(rois, torch.zeros(0, 4), torch.zeros(0, dtype=torch.int64), 2, generator_for(1))
    assert samples.pos_row.numel() == 0 and samples.neg_row.numel() == 0
    assert samples.buffer_row.numel() == 2


def test_gt_positives_keep_the_iou_rule_for_the_regressors():
    """det_positives 'gt' (the authors' code): the classifier positives are the GT boxes only; the
    regression samples and every negative draw are those of the paper's IoU rule."""
    import pytest

    torch.manual_seed(0)
    xy = torch.rand(60, 2) * 80
    proposals = torch.cat([xy, xy + 10 + torch.rand(60, 2) * 30], dim=1)
    rois = torch.cat([proposals, boxes([8, 0, 48, 40]), GT])  # one proposal at IoU 0.67 to GT 0
    by_iou = sample_rois(rois, GT, LABELS, 4, generator_for(0))
    by_gt = sample_rois(rois, GT, LABELS, 4, generator_for(0), positives="gt")
    assert by_iou.reg_row is None and by_gt.reg_row is not None
    gt_rows = torch.arange(rois.shape[0] - 2, rois.shape[0])
    assert torch.equal(by_gt.rois[by_gt.pos_row], gt_rows) and by_gt.pos_class.tolist() == [1, 2]
    assert by_iou.pos_row.numel() > 2  # the IoU rule has more positives than the GT boxes
    # Regression samples = the IoU rule's positives, with the same targets.
    assert torch.equal(by_gt.rois[by_gt.reg_row], by_iou.rois[by_iou.pos_row])
    assert torch.equal(by_gt.reg_class, by_iou.pos_class) and torch.equal(by_gt.reg_target, by_iou.pos_target)
    # The same negatives and buffer (row indices may differ: the stored RoI sets are the same).
    assert torch.equal(by_gt.rois, by_iou.rois)
    assert torch.equal(by_gt.rois[by_gt.neg_row], by_iou.rois[by_iou.neg_row])
    assert torch.equal(by_gt.neg_class, by_iou.neg_class)
    assert torch.equal(by_gt.rois[by_gt.buffer_row], by_iou.rois[by_iou.buffer_row])
    with pytest.raises(ValueError, match="det_positives must be one of \\['iou', 'gt'\\], got 'all'"):
        sample_rois(rois, GT, LABELS, 4, generator_for(0), positives="all")

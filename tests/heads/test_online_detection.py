"""Box decoding with weights 1 and the On-line Detection post-processing rules (hand cases)."""

from __future__ import annotations

import math

import pytest
import torch

from fastsegm.heads import NO_MODEL_SCORE, decode_boxes, postprocess_online_detections


def test_decode_with_unit_weights_on_a_known_delta():
    box = torch.tensor([[10.0, 20.0, 30.0, 60.0]])  # centre (20, 40), size 20 x 40
    delta = torch.tensor([[0.5, -0.25, math.log(2.0), 0.0]])
    # centre moves by (0.5 * 20, -0.25 * 40) = (10, -10); width doubles to 40, height stays 40.
    expected = torch.tensor([[10.0, 10.0, 50.0, 50.0]])
    torch.testing.assert_close(decode_boxes(delta, box), expected)
    # torchvision's RoI-head weights (10, 10, 5, 5) would give a different box: not used here.
    assert not torch.allclose(decode_boxes(delta / torch.tensor([10.0, 10.0, 5.0, 5.0]), box), expected)


def test_decode_zero_delta_is_identity_and_size_is_clamped():
    boxes = torch.tensor([[0.0, 0.0, 4.0, 2.0], [5.0, 5.0, 6.0, 9.0]])
    torch.testing.assert_close(decode_boxes(torch.zeros(2, 4), boxes), boxes)
    huge = decode_boxes(torch.tensor([[0.0, 0.0, 50.0, 0.0]]), boxes[:1])
    assert float(huge[0, 2] - huge[0, 0]) == pytest.approx(4.0 * 1000.0 / 16, rel=1e-4)


def test_decode_rejects_mismatched_shapes():
    with pytest.raises(ValueError, match="must both be"):
        decode_boxes(torch.zeros(2, 4), torch.zeros(3, 4))


def _run(proposals, scores, deltas=None, class_ids=(1, 2), size=(100, 100), **kw):
    proposals = torch.as_tensor(proposals, dtype=torch.float32)
    scores = torch.as_tensor(scores, dtype=torch.float32)
    if deltas is None:
        deltas = torch.zeros(scores.shape[0], scores.shape[1], 4)
    return postprocess_online_detections(proposals, scores, deltas, list(class_ids), size, **kw)


def test_per_class_nms_at_0_3():
    # Boxes 0 and 1 overlap with IoU 60 / 140 = 0.43 > 0.3; box 2 overlaps box 0 with IoU 30 / 170 < 0.3.
    boxes, scores, labels = _run([[0, 0, 10, 10], [0, 4, 10, 14], [0, 7, 10, 17]],
                                 [[0.9, NO_MODEL_SCORE], [0.8, NO_MODEL_SCORE], [0.7, NO_MODEL_SCORE]],
                                 class_ids=(1, 2))
    assert labels.tolist() == [1, 1]
    torch.testing.assert_close(scores, torch.tensor([0.9, 0.7]))
    torch.testing.assert_close(boxes, torch.tensor([[0.0, 0.0, 10.0, 10.0], [0.0, 7.0, 10.0, 17.0]]))


def test_nms_is_per_class():
    # The same box for two classes: both kept, sorted by raw score.
    boxes, scores, labels = _run([[0, 0, 10, 10]], [[0.3, 1.5]], class_ids=(4, 7))
    assert labels.tolist() == [7, 4]
    torch.testing.assert_close(scores, torch.tensor([1.5, 0.3]))
    assert boxes.shape == (2, 4)


def test_score_must_exceed_minus_two_and_raw_scores_are_kept():
    boxes, scores, labels = _run([[0, 0, 10, 10], [50, 50, 60, 60]],
                                 [[NO_MODEL_SCORE, -1.99], [-2.5, 3.25]], class_ids=(1, 2))
    assert sorted(zip(labels.tolist(), scores.tolist())) == [(2, pytest.approx(-1.99)), (2, 3.25)]


def test_at_most_100_detections_sorted_by_score():
    generator = torch.Generator().manual_seed(0)
    corners = torch.arange(150, dtype=torch.float32)[:, None] * 20  # disjoint boxes: NMS keeps all
    proposals = torch.cat([corners, torch.zeros(150, 1), corners + 10, torch.full((150, 1), 10.0)], 1)
    scores = torch.rand(150, 1, generator=generator)
    boxes, kept, labels = _run(proposals, scores, class_ids=(1,), size=(20, 4000))
    assert boxes.shape == (100, 4) and kept.shape == (100,) and labels.dtype == torch.int64
    assert torch.all(kept[:-1] >= kept[1:])
    torch.testing.assert_close(kept, torch.sort(scores[:, 0], descending=True).values[:100])


def test_boxes_are_decoded_per_class_and_clipped():
    deltas = torch.zeros(1, 2, 4)
    deltas[0, 1] = torch.tensor([0.5, 0.0, 0.0, 0.0])  # class 2 shifts right by half a width
    boxes, _, labels = _run([[80, 10, 100, 30]], [[1.0, 0.5]], deltas=deltas, size=(50, 100))
    by_label = dict(zip(labels.tolist(), boxes.tolist()))
    assert by_label[1] == [80.0, 10.0, 100.0, 30.0]
    assert by_label[2] == [90.0, 10.0, 100.0, 30.0]  # [90, 110] clipped to the 100 px width


def test_mismatched_inputs_raise():
    with pytest.raises(ValueError, match="do not match"):
        postprocess_online_detections(torch.zeros(3, 4), torch.zeros(3, 2), torch.zeros(3, 1, 4), [1, 2], (9, 9))
    with pytest.raises(ValueError, match="class ids"):
        postprocess_online_detections(torch.zeros(3, 4), torch.zeros(3, 2), torch.zeros(3, 2, 4), [1], (9, 9))

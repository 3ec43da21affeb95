"""Box IoU in float64 under the three pixel conventions."""

from __future__ import annotations

import numpy as np
import pytest

from fastsegm.evaluation.box_iou import box_iou, xywh_to_xyxy


@pytest.mark.parametrize("convention, expected", [
    ("continuous", 50 / 150),    # widths 10: overlap 5 x 10
    ("voc", 66 / 176),           # widths 11: overlap 6 x 11, union 121 + 121 - 66
    ("authors", 84 / 204),       # widths 12: overlap 7 x 12, union 144 + 144 - 84
])
def test_the_three_conventions_on_a_hand_case(convention, expected):
    iou = box_iou(np.array([[0.0, 0.0, 10.0, 10.0]]), np.array([[5.0, 0.0, 15.0, 10.0]]), convention)
    assert iou.dtype == np.float64 and iou.shape == (1, 1)
    assert iou[0, 0] == pytest.approx(expected, abs=1e-15)


def test_pairwise_shape_disjoint_and_identical_boxes():
    a = np.array([[0.0, 0.0, 4.0, 4.0], [10.0, 10.0, 12.0, 14.0]])
    b = np.array([[0.0, 0.0, 4.0, 4.0], [4.0, 0.0, 8.0, 4.0], [10.0, 10.0, 12.0, 14.0]])
    iou = box_iou(a, b)
    np.testing.assert_array_equal(iou, [[1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    # Touching boxes overlap by one pixel column under "voc" (x2 - x1 + 1).
    assert box_iou(a[:1], b[1:2], "voc")[0, 0] == pytest.approx(5 / (25 + 25 - 5))


def test_exact_threshold_values_are_exact_in_float64():
    gt = np.array([[0.0, 0.0, 10.0, 10.0]])
    assert box_iou(np.array([[0.0, 0.0, 10.0, 5.0]]), gt)[0, 0] == 0.5
    assert box_iou(np.array([[0.0, 0.0, 10.0, 7.0]]), gt)[0, 0] == 0.7


def test_zero_area_boxes_have_iou_zero_and_empty_sets_give_empty_matrices():
    point = np.array([[3.0, 3.0, 3.0, 3.0]])
    assert box_iou(point, point)[0, 0] == 0.0
    assert box_iou(np.zeros((0, 4)), point).shape == (0, 1)


def test_xywh_conversion_and_unknown_convention():
    np.testing.assert_array_equal(xywh_to_xyxy([[1, 2, 3, 4]]), [[1.0, 2.0, 4.0, 6.0]])
    with pytest.raises(ValueError, match="unknown box convention 'pixel'"):
        box_iou(np.zeros((1, 4)), np.zeros((1, 4)), "pixel")

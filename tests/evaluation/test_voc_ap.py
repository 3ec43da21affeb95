"""The VOC07 11-point AP on ranked lists whose AP is worked out by hand, under each convention."""

from __future__ import annotations

import numpy as np
import pytest

from fastsegm.evaluation.voc_ap import AP_CONVENTIONS, curve_ap, eleven_point_ap


def test_one_true_positive_is_perfect():
    assert eleven_point_ap([True], 1) == pytest.approx(1.0)


def test_duplicate_between_two_hits():
    # precision 1, 1/2, 2/3 at recall 1/2, 1/2, 1: t = 0..0.5 -> 1 (6 points), t = 0.6..1 -> 2/3.
    assert eleven_point_ap([True, False, True], 2) == pytest.approx((6 + 5 * 2 / 3) / 11)


def test_interpolation_takes_the_best_precision_at_higher_recall():
    # precision 1, .5, .33, .5, .6 at recall .25, .25, .25, .5, .75 (4 instances):
    # t = 0, .1, .2 -> 1; t = .3, .4, .5 -> .6 (not the .5 of recall .5); t = .6, .7 -> .6; t >= .8 -> 0.
    assert eleven_point_ap([True, False, False, True, True], 4) == pytest.approx(6 / 11)


def test_false_positive_first_halves_the_precision():
    assert eleven_point_ap([False, True], 1) == pytest.approx(0.5)


def test_recall_exactly_three_tenths_reaches_t_equal_three_tenths_only_when_exact():
    # 3 of 10 found at precision 1: exactly, t = 0, .1, .2, .3 -> 1 (4/11); the devkit's
    # np.arange(0, 1.1, 0.1) has 0.30000000000000004, which recall 0.3 misses (3/11).
    assert eleven_point_ap([True, True, True], 10, "exact") == pytest.approx(4 / 11)
    assert eleven_point_ap([True, True, True], 10) == pytest.approx(3 / 11)
    assert eleven_point_ap([True, True, True], 10, "authors") == eleven_point_ap([True] * 3, 10, "devkit")


@pytest.mark.parametrize("found, num_gt, exact_points, devkit_points", [
    (3, 5, 7, 6),     # recall 3/5 = 0.6 misses 0.6000000000000001
    (6, 10, 7, 6),
    (7, 10, 8, 7),    # 0.7 misses 0.7000000000000001
    (4, 5, 9, 9),     # 0.8 = 8 * 0.1 exactly: no difference
    (5, 10, 6, 6),
    (3, 7, 5, 5),     # not a multiple of 5: no recall equals a threshold that differs
])
def test_devkit_thresholds_differ_only_at_three_tenths_six_and_seven(found, num_gt, exact_points, devkit_points):
    ranked = [True] * found
    assert eleven_point_ap(ranked, num_gt, "exact") == pytest.approx(exact_points / 11)
    assert eleven_point_ap(ranked, num_gt, "devkit") == pytest.approx(devkit_points / 11)


def test_authors_sum_threshold_by_threshold_the_others_divide_the_sum():
    # The authors' ap += p / 11 fixes the last bit: a perfect class scores 1 + 2**-52 there, exactly 1
    # under devkit and exact.
    assert eleven_point_ap([True], 1, "authors") == 1.0000000000000002
    assert eleven_point_ap([True], 1, "devkit") == 1.0 == eleven_point_ap([True], 1, "exact")
    ranked = [True, False, True, False, False, True, True]
    precision = np.cumsum(ranked) / np.arange(1, 8)
    recall = np.cumsum(ranked) / 6
    expected = 0.0
    for t in np.arange(0.0, 1.1, 0.1):
        expected += (np.max(precision[recall >= t]) if np.sum(recall >= t) else 0) / 11
    assert eleven_point_ap(ranked, 6, "authors") == expected
    assert eleven_point_ap(ranked, 6, "devkit") == pytest.approx(expected, abs=1e-15)


def test_weighted_curves_score_each_row():
    # Row 0: the list itself; row 1: image weights double every point (same AP); row 2: no GT.
    tp, dets = np.array([[1, 2], [2, 4], [1, 1]]), np.array([[1, 3], [2, 6], [1, 2]])
    aps = curve_ap(tp, dets, np.array([2, 4, 0]))
    assert aps[0] == pytest.approx((6 + 5 * 2 / 3) / 11) and aps[1] == aps[0] and np.isnan(aps[2])
    assert curve_ap(np.zeros((1, 0), int), np.zeros((1, 0), int), np.array([3]))[0] == 0.0


@pytest.mark.parametrize("call", [lambda: eleven_point_ap([True], 1, "rational"),
                                  lambda: curve_ap(np.ones((1, 1)), np.ones((1, 1)), np.ones(1), "voc12")])
def test_unknown_convention_is_an_error(call):
    with pytest.raises(ValueError, match="unknown AP convention .* expected one of"):
        call()
    assert AP_CONVENTIONS == ("devkit", "exact", "authors")


def test_no_detection_scores_zero_and_no_ground_truth_is_undefined():
    assert eleven_point_ap([], 3) == 0.0
    assert eleven_point_ap([False, False], 3) == 0.0
    assert eleven_point_ap([False], 0) is None
    assert eleven_point_ap([], 0) is None


def test_more_true_positives_than_instances_and_negative_counts_are_errors():
    with pytest.raises(ValueError, match="true positives"):
        eleven_point_ap([True, True], 1)
    with pytest.raises(ValueError, match="num_gt must be >= 0"):
        eleven_point_ap([True], -1)

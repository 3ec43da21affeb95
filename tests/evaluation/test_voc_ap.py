"""The VOC07 11-point AP on ranked lists whose AP is worked out by hand."""

from __future__ import annotations

import pytest

from fastsegm.evaluation.voc_ap import eleven_point_ap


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


def test_recall_exactly_three_tenths_reaches_t_equal_three_tenths():
    # 3 of 10 found at precision 1: t = 0, .1, .2, .3 -> 1. np.arange(0, 1.1, 0.1)'s
    # 0.30000000000000004 would miss recall 0.3 and give 3/11.
    assert eleven_point_ap([True, True, True], 10) == pytest.approx(4 / 11)


def test_no_detection_scores_zero_and_no_ground_truth_is_undefined():
    assert eleven_point_ap([], 3) == 0.0
    assert eleven_point_ap([False, False], 3) == 0.0
    assert eleven_point_ap([False], 0) is None
    assert eleven_point_ap([], 0) is None


def test_more_true_positives_than_instances_is_an_error():
    with pytest.raises(ValueError, match="true positives"):
        eleven_point_ap([True, True], 1)

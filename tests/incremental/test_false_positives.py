"""The false-positive experiment of Sec. VIII: the matching rule that counts a false positive, the
old detectors put back exactly as they were, the normaliser's inverse, and the CSV's checks."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from fastsegm.data.sample import Sample
from fastsegm.heads.modules import moved_estimator
from fastsegm.heads.online_detection import detection_outputs
from fastsegm.incremental.false_positives import (COUNTS, FALSE_POSITIVE_COLUMNS, Renormalized,
                                                  count_false_positives, count_mislabelled, false_positive_counts,
                                                  read_false_positive_csv, without_old_retraining,
                                                  write_false_positive_csv)
from fastsegm.incremental.learner import IncrementalLearner
from fastsegm.incremental.views import SeenClassView
from fastsegm.kernels.normalization import FeatureNormalizer

from .conftest import sequence


def _sample(boxes, labels):
    return Sample(image=np.zeros((40, 40, 3), dtype=np.uint8), boxes=np.array(boxes, dtype=np.float32).reshape(-1, 4),
                  labels=np.array(labels, dtype=np.int64), masks=np.zeros((len(labels), 40, 40), dtype=np.uint8),
                  image_id=1, file_name="x", source="hand-made")


def _output(boxes, scores, labels):
    return {"boxes": torch.tensor(boxes, dtype=torch.float32).reshape(-1, 4), "scores": torch.tensor(scores),
            "labels": torch.tensor(labels)}


def test_false_positives_are_old_class_detections_matching_no_object_of_their_class():
    sample = _sample([[0, 0, 10, 10], [20, 20, 30, 30]], [1, 3])  # class 1 is old, class 3 is new
    output = _output(
        [[0, 0, 10, 10],     # class 1 on its own object: true
         [1, 1, 10, 10],     # class 1 again on the same object: the object is taken, false
         [20, 20, 30, 30],   # class 1 on the new object (Fig. 10's error): false
         [20, 20, 30, 30],   # class 3, not an old class: not counted
         [0, 20, 10, 30],    # class 2 (old) on nothing, but its score is below the threshold
         [0, 20, 10, 30]],   # class 2 on nothing: false
        [0.9, 0.8, 0.7, 0.95, -0.1, 0.2], [1, 1, 1, 3, 2, 2])
    assert count_false_positives([output], [sample], classes=[1, 2]) == 3
    assert count_false_positives([output], [sample], classes=[1, 2], score_threshold=-0.5) == 4
    assert count_false_positives([output], [sample], classes=[3]) == 0
    # Highest score first: the weaker duplicate is the false one, whatever the order given.
    order = [1, 0, 2, 3, 4, 5]
    shuffled = {key: value[order] for key, value in output.items()}
    assert count_false_positives([shuffled], [sample], classes=[1]) == 2


def test_a_new_object_is_mislabelled_when_its_best_detection_is_an_old_class():
    sample = _sample([[0, 0, 10, 10], [20, 20, 30, 30], [0, 20, 10, 30]], [3, 3, 1])  # two new objects, one old
    output = _output([[0, 0, 10, 10], [1, 1, 10, 10],       # new object 1: old class 1 (0.7) beats class 3 (0.6)
                      [20, 20, 30, 30], [20, 20, 29, 29],   # new object 2: class 3 (0.9) beats class 2 (0.5)
                      [0, 20, 10, 30]],                     # the old object's own detection
                     [0.7, 0.6, 0.9, 0.5, 0.8], [1, 3, 3, 2, 1])
    assert count_mislabelled([output], [sample], new_classes=[3], old_classes=[1, 2]) == 1
    # Detections below the score threshold do not count: at 0.75 object 1 has none left, and an
    # object no detection overlaps is missed, not mislabelled.
    assert count_mislabelled([output], [sample], [3], [1, 2], score_threshold=0.75) == 0
    assert count_mislabelled([_output([], [], [])], [sample], [3], [1, 2]) == 0


def test_the_normaliser_inverts_and_a_renormalised_head_scores_as_it_did():
    generator = torch.Generator().manual_seed(0)
    raw = torch.randn(50, 6, generator=generator) * 3 + 1
    first, second = FeatureNormalizer().fit(raw[:25]), FeatureNormalizer().fit(raw[25:] * 2)
    assert torch.allclose(second.inverse_transform(second.transform(raw)), raw, atol=1e-5)

    class Linear:  # a head: scores are a fixed projection of its (first-normalised) input
        def predict(self, x):
            return x @ torch.arange(1.0, 7.0)

        def get_params(self):
            return {}

        def state_dict(self):
            return {}

        @classmethod
        def from_state(cls, params, state):
            return cls()

    wrapped = Renormalized(Linear(), source=second, target=first)
    expected = Linear().predict(first.transform(raw))
    assert torch.allclose(wrapped.predict(second.transform(raw)), expected, atol=1e-4)
    moved = moved_estimator(wrapped, "cpu")  # what OnlinePredictor does with every head
    assert torch.allclose(moved.predict(second.transform(raw)), expected, atol=1e-4)


@pytest.fixture
def two_updates(tiny_network, settings, tmp_path):
    model, taps = tiny_network
    learner = IncrementalLearner(settings, tmp_path / "state")
    learner.learn(model, taps, sequence(1, 3, 0), name="class 1", save=False)
    before = learner.modules
    learner.learn(model, taps, sequence(2, 3, 3), name="class 2", save=False)
    return before, learner.modules, learner.store["detection.features"][:20].to(torch.float32)


def test_without_retraining_the_old_detectors_score_as_before_the_update(two_updates):
    before, after, features = two_updates
    ablated = without_old_retraining(after, before)
    assert sorted(ablated.detection.classifiers) == [1, 2]
    assert ablated.rpn is after.rpn and ablated.segmentation is after.segmentation
    assert ablated.detection.classifiers[2] is after.detection.classifiers[2]
    then_scores, then_deltas = detection_outputs(before.detection, features, [1])
    now_scores, now_deltas = detection_outputs(ablated.detection, features, [1, 2])
    assert torch.allclose(now_scores[:, 0], then_scores[:, 0], atol=1e-4)
    assert torch.allclose(now_deltas[:, 0], then_deltas[:, 0], atol=1e-4)
    assert torch.equal(now_scores[:, 1], detection_outputs(after.detection, features, [2])[0][:, 0])
    # The retrained detector is another function of the same features.
    assert not torch.allclose(detection_outputs(after.detection, features, [1])[0], then_scores)


def test_the_counts_of_the_three_models(two_updates, tiny_network):
    before, after, _ = two_updates
    test = sequence(2, 2, 10) + sequence(1, 2, 12)
    labels = [[int(c) for c in s.labels] for s in test]
    view = SeenClassView(test, labels, seen=[1, 2], shown=[2])
    assert len(view) == 2
    counts = false_positive_counts(tiny_network, before, after, view, old_classes=[1], device=torch.device("cpu"))
    assert set(counts) == {"objects", *COUNTS} and counts["objects"] == 2
    assert all(isinstance(v, int) and v >= 0 for v in counts.values())
    assert all(counts[f"mislabelled_{m}"] <= 2 for m in ("before", "after", "after_no_retrain"))


def test_the_csv_round_trips_and_names_a_bad_file(tmp_path):
    row = {"run": "micro", "dataset": "synth_ho3d", "trial": 0, "seed": 0, "n_B": 2, "step": 1, "new_classes": [2],
           "old_classes": [1], "images": 4, "objects": 4, "score_threshold": 0.0, "iou_threshold": 0.5,
           "fp_before": 3, "fp_after": 1, "fp_after_no_retrain": None, "mislabelled_before": 4,
           "mislabelled_after": 0, "mislabelled_after_no_retrain": None}
    path = tmp_path / "false_positives.csv"
    write_false_positive_csv(path, [row])
    assert read_false_positive_csv(path) == [row]
    path.write_text(path.read_text().replace(",3,1,,", ",-3,1,,"))
    with pytest.raises(ValueError, match="false_positives.csv, line 2: a negative count"):
        read_false_positive_csv(path)
    path.write_text("step,fp\n1,2\n")
    with pytest.raises(ValueError, match="false-positive CSV header"):
        read_false_positive_csv(path)
    assert FALSE_POSITIVE_COLUMNS[0] == "run"

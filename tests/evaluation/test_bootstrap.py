"""Bootstrap intervals over test images: a weighted row is the AP of the redrawn test set, the
intervals are seeded and stored, bad options are named."""

from __future__ import annotations

import json

import numpy as np
import pytest

from evaluation_cases import tied_case
from fastsegm.cli import main
from fastsegm.evaluation import evaluate
from fastsegm.evaluation.bootstrap import class_means, percentile_interval, resample_weights
from fastsegm.evaluation.evaluate import METRIC_KEYS, class_aps
from fastsegm.evaluation.ground_truth import load_ground_truth
from fastsegm.evaluation.matching import best_matches
from fastsegm.evaluation.predictions import load_predictions


def redrawn(gt: dict, preds: list, counts: np.ndarray) -> tuple[dict, list]:
    """The test set with image i present counts[i] times (new ids), each detection's copies next to
    each other in file order: what a weighted row stands for."""
    images = gt["images"]
    copies = {image["id"]: [] for image in images}
    new_images = []
    for image, count in zip(images, counts):
        for _ in range(int(count)):
            new_id = len(new_images) + 1
            new_images.append({**image, "id": new_id})
            copies[image["id"]].append(new_id)
    annotations = [{**a, "id": k, "image_id": new_id} for k, (a, new_id) in enumerate(
        ((a, i) for a in gt["annotations"] for i in copies[a["image_id"]]), start=1)]
    new_preds = [{**p, "image_id": i} for p in preds for i in copies[p["image_id"]]]
    return {**gt, "images": new_images, "annotations": annotations}, new_preds


@pytest.mark.parametrize("convention", ["devkit", "exact"])
def test_a_weighted_row_is_the_map_of_the_redrawn_test_set(convention):
    gt, preds, _, _ = tied_case(4, gt_counts=(10, 5, 20, 0))
    counts = resample_weights(len(gt["images"]), 3, seed=7)
    truth = load_ground_truth(gt)
    dets = load_predictions(preds, truth)
    aps = class_aps(truth, dets, best_matches(truth, dets, progress=False), convention,
                    np.vstack([np.ones((1, counts.shape[1]), np.int64), counts]))
    for row, count in enumerate(counts, start=1):
        again_gt, again_preds = redrawn(gt, preds, count)
        direct = evaluate(again_gt, again_preds, ap_convention=convention, coco=False, progress=False,
                          bootstrap=0)
        for key in METRIC_KEYS:
            assert 100 * class_means(aps[key[1:]])[row] == pytest.approx(direct[key], abs=1e-9), (row, key)


def test_intervals_are_seeded_bracket_the_estimate_and_are_stored():
    gt, preds, _, _ = tied_case(5, gt_counts=(20, 10, 10, 0), n_images=20)
    first = evaluate(gt, preds, coco=False, progress=False, bootstrap=300, bootstrap_seed=3)
    again = evaluate(gt, preds, coco=False, progress=False, bootstrap=300, bootstrap_seed=3)
    other = evaluate(gt, preds, coco=False, progress=False, bootstrap=300, bootstrap_seed=4)
    assert first["bootstrap"] == again["bootstrap"] and first["bootstrap"] != other["bootstrap"]
    assert {k: first["bootstrap"][k] for k in ("resamples", "seed", "level")} == {
        "resamples": 300, "seed": 3, "level": 0.95}
    for key in METRIC_KEYS:
        low, high = first["bootstrap"]["intervals"][key]
        assert low < first[key] < high, key
    assert evaluate(gt, preds, coco=False, progress=False, bootstrap=0)["bootstrap"] is None


def test_one_image_has_no_sampling_spread():
    gt, preds, _, _ = tied_case(6, gt_counts=(5, 5, 5, 0), n_images=1)
    metrics = evaluate(gt, preds, coco=False, progress=False, bootstrap=50)
    for key in METRIC_KEYS:
        assert metrics["bootstrap"]["intervals"][key] == [pytest.approx(metrics[key])] * 2


def test_resample_weights_and_intervals():
    weights = resample_weights(7, 40, seed=1)
    assert weights.shape == (40, 7) and (weights.sum(axis=1) == 7).all()
    assert (weights == resample_weights(7, 40, seed=1)).all()
    assert resample_weights(7, 0, seed=1).shape == (0, 7)
    assert percentile_interval(np.arange(101.0)) == [2.5, 97.5]
    assert percentile_interval(np.array([np.nan, np.nan])) is None
    assert np.isnan(class_means(np.array([[np.nan, np.nan], [1.0, np.nan]]))[0])


@pytest.mark.parametrize("call, message", [
    (lambda: resample_weights(0, 10, 0), "at least one test image"),
    (lambda: resample_weights(3, -1, 0), "resamples must be >= 0"),
])
def test_bad_resampling_arguments_are_named(call, message):
    with pytest.raises(ValueError, match=message):
        call()


@pytest.mark.parametrize("options, message", [
    ({"bootstrap": -2}, "bootstrap resamples must be an integer >= 0, got -2"),
    ({"bootstrap": 2.5}, "bootstrap resamples must be an integer >= 0, got 2.5"),
    ({"bootstrap_seed": -1}, "bootstrap seed must be an integer >= 0, got -1"),
    ({"ap_convention": "voc12"}, "unknown AP convention 'voc12'"),
    ({"box_convention": "pixels"}, "unknown box convention 'pixels'"),
])
def test_bad_scoring_options_are_errors(options, message):
    gt, preds, _, _ = tied_case(0)
    with pytest.raises(ValueError, match=message):
        evaluate(gt, preds, coco=False, progress=False, **options)


@pytest.fixture
def files(tmp_path):
    gt, preds, _, _ = tied_case(1, gt_counts=(5, 10, 5, 0))
    (tmp_path / "gt.json").write_text(json.dumps(gt))
    (tmp_path / "pred.json").write_text(json.dumps(preds))
    return tmp_path


def _run(files, *extra):
    return main(["-q", "evaluate", "--gt", str(files / "gt.json"), "--pred", str(files / "pred.json"),
                 "--out", str(files / "m.json"), "--no-coco", *extra])


def test_cli_records_conventions_and_intervals(files):
    assert _run(files, "--ap-convention", "exact", "--bootstrap", "100", "--bootstrap-seed", "9") == 0
    metrics = json.loads((files / "m.json").read_text())
    assert (metrics["ap_convention"], metrics["box_convention"]) == ("exact", "continuous")
    assert metrics["bootstrap"]["resamples"] == 100 and metrics["bootstrap"]["seed"] == 9
    assert set(metrics["bootstrap"]["intervals"]) == set(METRIC_KEYS)
    assert _run(files, "--ap-convention", "authors") == 0
    metrics = json.loads((files / "m.json").read_text())
    assert (metrics["ap_convention"], metrics["box_convention"]) == ("authors", "authors")
    assert metrics["bootstrap"]["resamples"] == 1000


@pytest.mark.parametrize("extra, message", [
    (["--bootstrap", "-3"], "--bootstrap -3: expected a number of resamples >= 0"),
    (["--ap-convention", "authors", "--box-convention", "voc"], "box convention 'voc' cannot go with it"),
])
def test_cli_bad_scoring_options_exit_with_the_reason(files, capsys, extra, message):
    assert _run(files, *extra) == 2
    assert message in capsys.readouterr().err
    assert not (files / "m.json").exists()


def test_cli_choices_are_the_modules():
    from fastsegm.evaluation import bootstrap, commands, voc_ap
    from fastsegm.evaluation.box_iou import BOX_CONVENTIONS

    assert commands.AP_CHOICES == voc_ap.AP_CONVENTIONS
    assert commands.BOX_CHOICES == tuple(BOX_CONVENTIONS)
    assert (commands.BOOTSTRAP_RESAMPLES, commands.BOOTSTRAP_SEED) == (bootstrap.DEFAULT_RESAMPLES,
                                                                       bootstrap.DEFAULT_SEED)
    assert commands.BOOTSTRAP_UNITS == bootstrap.UNITS

"""The bootstrap that redraws whole videos: weights constant within a video, the same resamples
as the image bootstrap when every image is its own video, a video of copies of one image as wide
as that image alone, and ground truth without videos named as the reason it cannot run."""

from __future__ import annotations

import json

import numpy as np
import pytest

from evaluation_cases import tied_case
from fastsegm.cli import main
from fastsegm.evaluation import evaluate
from fastsegm.evaluation.bootstrap import resample_weights, sequence_groups
from fastsegm.evaluation.evaluate import METRIC_KEYS
from fastsegm.evaluation.ground_truth import load_ground_truth
from test_bootstrap import redrawn


def _with_sequences(gt: dict, names: list[str]) -> dict:
    return {**gt, "images": [{**image, "sequence": name} for image, name in zip(gt["images"], names)]}


def test_video_weights_are_constant_within_a_video():
    groups = sequence_groups(("b", "b", "a", "c", "a", "b"))
    assert groups.tolist() == [0, 0, 1, 2, 1, 0]
    weights = resample_weights(6, 200, seed=2, groups=groups)
    assert weights.shape == (200, 6)
    assert (weights[:, 0] == weights[:, 1]).all() and (weights[:, 2] == weights[:, 4]).all()
    # Each row draws three videos: the weights of one image per video sum to 3.
    assert (weights[:, [0, 2, 3]].sum(axis=1) == 3).all()
    # Every image its own video: the image bootstrap's resamples exactly.
    assert (resample_weights(6, 50, 4, groups=np.arange(6)) == resample_weights(6, 50, 4)).all()
    with pytest.raises(ValueError, match=r"one per image \(6\), got shape \(5,\)"):
        resample_weights(6, 10, 0, groups=np.zeros(5, np.int64))


def test_a_video_of_copies_is_as_uncertain_as_its_one_image():
    gt, preds, _, _ = tied_case(5, gt_counts=(20, 10, 10, 0), n_images=12)
    alone = evaluate(gt, preds, coco=False, progress=False, bootstrap=200, bootstrap_seed=1)
    # Each image four times over, the four copies one video: redrawing videos redraws the original
    # images (same count, same seed), and four copies of everything leave every AP as it was.
    copies_gt, copies_preds = redrawn(gt, preds, np.full(12, 4))
    names = [f"video{k // 4}" for k in range(48)]
    as_videos = evaluate(_with_sequences(copies_gt, names), copies_preds, coco=False, progress=False,
                         bootstrap=200, bootstrap_seed=1, bootstrap_unit="sequence")
    as_images = evaluate(_with_sequences(copies_gt, names), copies_preds, coco=False, progress=False,
                         bootstrap=200, bootstrap_seed=1)
    assert (as_videos["bootstrap"]["unit"], as_videos["bootstrap"]["units"]) == ("sequence", 12)
    assert (as_images["bootstrap"]["unit"], as_images["bootstrap"]["units"]) == ("image", 48)
    for key in METRIC_KEYS:
        assert as_videos[key] == pytest.approx(alone[key])
        assert as_videos["bootstrap"]["intervals"][key] == pytest.approx(alone["bootstrap"]["intervals"][key])
    # Redrawn one by one, the copies look like 48 independent images: a narrower interval.
    width = {name: np.diff(m["bootstrap"]["intervals"]["mAP50_segm"])[0]
             for name, m in (("videos", as_videos), ("images", as_images))}
    assert width["images"] < width["videos"]


def test_ground_truth_without_videos_cannot_redraw_them():
    gt, preds, _, _ = tied_case(0)
    with pytest.raises(ValueError, match=r"ground truth: its images name no 'sequence'.*export-gt"):
        evaluate(gt, preds, coco=False, progress=False, bootstrap_unit="sequence")
    # Without resamples there is nothing to redraw, and no reason to fail.
    unscored = evaluate(gt, preds, coco=False, progress=False, bootstrap=0, bootstrap_unit="sequence")
    assert unscored["bootstrap"] is None
    with pytest.raises(ValueError, match=r"bootstrap unit must be one of \('image', 'sequence'\), got 'scene'"):
        evaluate(gt, preds, coco=False, progress=False, bootstrap_unit="scene")


@pytest.mark.parametrize("edit, message", [
    (lambda images: images[0].pop("sequence"), r"images\[0\] names no 'sequence' while images\[1\] does"),
    (lambda images: images[1].update(sequence=7), r"images\[1\]: 'sequence' must be a non-empty string, got 7"),
    (lambda images: images[2].update(sequence=""), r"images\[2\]: 'sequence' must be a non-empty string"),
])
def test_bad_sequence_entries_are_named(edit, message):
    gt, _, _, _ = tied_case(0)
    gt = _with_sequences(gt, ["s"] * len(gt["images"]))
    edit(gt["images"])
    with pytest.raises(ValueError, match=message):
        load_ground_truth(gt)


def test_cli_redraws_videos(tmp_path):
    gt, preds, _, _ = tied_case(1, gt_counts=(5, 10, 5, 0))
    gt = _with_sequences(gt, [f"v{k % 2}" for k in range(len(gt["images"]))])
    (tmp_path / "gt.json").write_text(json.dumps(gt))
    (tmp_path / "pred.json").write_text(json.dumps(preds))
    args = ["-q", "evaluate", "--gt", str(tmp_path / "gt.json"), "--pred", str(tmp_path / "pred.json"),
            "--out", str(tmp_path / "m.json"), "--no-coco", "--bootstrap", "50"]
    assert main([*args, "--bootstrap-unit", "sequence"]) == 0
    stored = json.loads((tmp_path / "m.json").read_text())["bootstrap"]
    assert (stored["unit"], stored["units"], stored["resamples"]) == ("sequence", 2, 50)
    with pytest.raises(SystemExit):
        main([*args, "--bootstrap-unit", "scene"])


def test_folder_mode_names_the_ground_truth_before_any_model(tmp_path):
    from fastsegm.evaluation.folder import evaluate_folder

    gt, preds, _, _ = tied_case(1, gt_counts=(5, 10, 5, 0))
    (tmp_path / "gt.json").write_text(json.dumps(gt))
    (tmp_path / "models").mkdir()
    (tmp_path / "predictions").mkdir()
    (tmp_path / "models" / "m.pt").write_bytes(b"")
    (tmp_path / "predictions" / "m.json").write_text(json.dumps(preds))
    (tmp_path / "models" / "models.json").write_text(json.dumps({
        "kind": "fastsegm.models_index", "version": 1,
        "models": [{"name": "m", "file": "m.pt", "model_kind": "kernel_heads", "meta": {}}]}))
    with pytest.raises(ValueError, match=r"^\S*gt\.json: its images name no 'sequence'"):
        evaluate_folder(tmp_path / "gt.json", tmp_path / "models" / "models.json", tmp_path / "predictions",
                        tmp_path / "metrics", coco=False, progress=False, bootstrap=10,
                        bootstrap_unit="sequence")
    assert not (tmp_path / "metrics").exists()

"""OnlinePredictor end to end on a tiny Mask R-CNN: shapes, dtypes, O-OS mode, mask rules."""

from __future__ import annotations

import pytest
import torch

from fastsegm.heads import OnlineModules, OnlinePredictor, mask_probabilities, mask_scores
from tiny_heads_setup import C_S, build_tiny_maskrcnn, sample_images


def _check_prediction(prediction, image):
    height, width = image.shape[-2:]
    n = prediction["boxes"].shape[0]
    assert prediction["boxes"].shape == (n, 4) and prediction["boxes"].dtype == torch.float32
    assert prediction["scores"].shape == (n,) and prediction["labels"].shape == (n,)
    assert prediction["labels"].dtype == torch.int64
    assert prediction["masks"].shape == (n, height, width) and prediction["masks"].dtype == torch.uint8
    assert set(prediction["masks"].unique().tolist()) <= {0, 1}
    assert n <= 100 and torch.all(prediction["scores"] > -2.0)
    assert set(prediction["labels"].tolist()) <= {1, 2}  # class 3 has no model
    assert torch.all(prediction["boxes"][:, [0, 2]] <= width) and torch.all(prediction["boxes"] >= 0)
    assert torch.all(prediction["boxes"][:, [1, 3]] <= height)
    return n


@pytest.mark.parametrize("use_online_rpn", [True, False])
def test_predict_shapes_and_dtypes(fitted_modules, use_online_rpn):
    model, taps = build_tiny_maskrcnn()
    images = sample_images()
    predictions = OnlinePredictor(model, taps, fitted_modules, use_online_rpn=use_online_rpn).predict(images)
    assert len(predictions) == 2
    counts = [_check_prediction(p, image) for p, image in zip(predictions, images)]
    assert sum(counts) > 0  # the random network's features score ~0 > -2: detections exist
    assert OnlinePredictor(model, taps, fitted_modules).predict([]) == []


def test_pretrained_rpn_is_left_untouched(fitted_modules):
    model, taps = build_tiny_maskrcnn()
    head = model.rpn.head
    OnlinePredictor(model, taps, fitted_modules, use_online_rpn=True).predict(sample_images()[:1])
    assert model.rpn.head is head and model.rpn._post_nms_top_n["testing"] == 1000  # torchvision's default


def test_without_any_detection_masks_are_empty(fitted_modules):
    model, taps = build_tiny_maskrcnn()
    predictor = OnlinePredictor(model, taps, fitted_modules, detections_per_image=0)
    (prediction,) = predictor.predict(sample_images()[:1])
    assert prediction["boxes"].shape == (0, 4) and prediction["masks"].shape == (0, 64, 80)


def test_mask_scores_use_the_detected_class_and_minus_two_without_model(fitted_modules):
    segmentation = fitted_modules.segmentation
    features = torch.randn(3, C_S, 4, 4)
    labels = torch.tensor([2, 3, 1])
    scores = mask_scores(segmentation, features, labels)
    assert scores.shape == (3, 1, 4, 4)
    assert torch.all(scores[1] == -2.0)  # class 3 has no segmentation model
    pixels = features[0].permute(1, 2, 0).reshape(-1, C_S)
    expected = segmentation.classifiers[2].predict(segmentation.normalize(pixels)).reshape(4, 4)
    torch.testing.assert_close(scores[0, 0], expected.to(torch.float32))
    probabilities = mask_probabilities(segmentation, features, labels)
    torch.testing.assert_close(probabilities, torch.sigmoid(scores))
    assert torch.all(probabilities[1] < 0.5)  # sigmoid(-2) ~ 0.12: an empty mask
    assert torch.all(mask_scores(None, features, labels) == -2.0)


def test_bad_inputs(fitted_modules):
    model, taps = build_tiny_maskrcnn()
    no_rpn = OnlineModules(rpn=None, detection=fitted_modules.detection,
                           segmentation=fitted_modules.segmentation, config=fitted_modules.config)
    with pytest.raises(ValueError, match="no On-line RPN"):
        OnlinePredictor(model, taps, no_rpn, use_online_rpn=True)
    OnlinePredictor(model, taps, no_rpn, use_online_rpn=False)  # O-OS: fine
    no_detection = OnlineModules(rpn=fitted_modules.rpn, detection=None, segmentation=None, config={})
    with pytest.raises(ValueError, match="no detection module"):
        OnlinePredictor(model, taps, no_detection)
    predictor = OnlinePredictor(model, taps, fitted_modules)
    with pytest.raises(ValueError, match=r"image 0: expected a \(3, H, W\)"):
        predictor.predict([torch.zeros(1, 8, 8)])
    with pytest.raises(ValueError, match="fitted on 8-d"):
        mask_scores(fitted_modules.segmentation, torch.zeros(1, 5, 2, 2), torch.tensor([1]))


def test_modules_moved_to_a_device_predict_the_same(fitted_modules):
    model, taps = build_tiny_maskrcnn()
    images = sample_images()
    reference = OnlinePredictor(model, taps, fitted_modules).predict(images)
    moved = OnlinePredictor(model, taps, fitted_modules.to("cpu")).predict(images)
    for first, second in zip(reference, moved):
        assert all(torch.equal(first[key], second[key]) for key in first)


@pytest.mark.cuda
@pytest.mark.skipif(not torch.cuda.is_available(), reason="needs a CUDA device")
def test_gpu_inference_matches_cpu(fitted_modules, monkeypatch):
    monkeypatch.setattr(torch.backends.cudnn, "allow_tf32", False)  # keep the convs in float32
    model, taps = build_tiny_maskrcnn()
    images = sample_images()
    reference = OnlinePredictor(model, taps, fitted_modules).predict(images)
    gpu = OnlinePredictor(model.cuda(), taps, fitted_modules.to("cuda")).predict(images)
    for first, second in zip(reference, gpu):
        assert second["boxes"].device.type == "cpu" and second["masks"].dtype == torch.uint8
        assert abs(first["boxes"].shape[0] - second["boxes"].shape[0]) <= 5
        # Same best detections up to float rounding (NMS may flip near-ties further down).
        torch.testing.assert_close(second["scores"][:3], first["scores"][:3], atol=1e-3, rtol=1e-3)

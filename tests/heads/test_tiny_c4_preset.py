"""The heads on the project's own tiny_c4 preset (random weights): fit, predict, install, reload."""

from __future__ import annotations

import pytest
import torch

from fastsegm.heads import (OnlinePredictor, OnlineRPNHead, fit_online_modules, install_online_rpn,
                            load_online_modules)
from fastsegm.models import presets
from tiny_heads_setup import SMALL_CONFIG, network_training_set

SMALL_TINY_C4 = {"width": 32, "head_width": 64, "bottleneck": 16, "mask_width": 16}


def _images(seed):
    generator = torch.Generator().manual_seed(seed)
    return [torch.rand(3, 120, 160, generator=generator) for _ in range(2)]


@pytest.fixture(scope="module")
def tiny_c4():
    torch.manual_seed(0)
    model, taps = presets.build_preset("tiny_c4", num_classes=4, **SMALL_TINY_C4)
    training_set = network_training_set(model.eval(), taps, _images(1))
    modules = fit_online_modules(training_set, SMALL_CONFIG, progress=False)
    return model, taps, modules


@torch.no_grad()
def test_predict_install_and_reload(tiny_c4, tmp_path):
    model, taps, modules = tiny_c4
    assert modules.rpn.feature_dim == 32 and modules.detection.feature_dim == 64
    assert modules.segmentation.feature_dim == 16
    images = _images(2)
    for use_online_rpn in (True, False):
        predictions = OnlinePredictor(model, taps, modules, use_online_rpn=use_online_rpn).predict(images)
        for prediction in predictions:
            n = prediction["boxes"].shape[0]
            assert 0 < n <= 100
            assert prediction["masks"].shape == (n, 120, 160) and prediction["masks"].dtype == torch.uint8
            assert set(prediction["labels"].tolist()) <= {1, 2}

    path = tmp_path / "heads.pt"
    modules.save(path, {"preset": "tiny_c4"})
    reloaded = OnlinePredictor(model, taps, load_online_modules(path)).predict(images)
    original = OnlinePredictor(model, taps, modules).predict(images)
    for first, second in zip(original, reloaded):
        assert all(torch.equal(first[key], second[key]) for key in first)

    # Serial's second pass: the feature extraction runs model.rpn with the On-line RPN installed.
    from fastsegm.features.network_pass import NetworkPass

    image_list, _ = model.transform(images)
    features = NetworkPass(model, taps).backbone(image_list)
    reference_logits, _ = model.rpn.head(list(features.values()))
    install_online_rpn(model, taps, modules.rpn)
    assert isinstance(model.rpn.head, OnlineRPNHead)
    rpn = NetworkPass(model, taps).rpn(image_list, features, with_proposals=True)
    assert len(rpn.proposals) == 2 and all(0 < p.shape[0] <= 300 for p in rpn.proposals)
    assert rpn.f_r[0].shape[1] == 32
    logits, _ = model.rpn.head(list(features.values()))
    assert [t.shape for t in logits] == [t.shape for t in reference_logits]

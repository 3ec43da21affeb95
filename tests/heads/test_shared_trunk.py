"""SharedTrunkPredictor: one trunk per batch for several models on one network, same outputs."""

from __future__ import annotations

import pytest
import torch

from fastsegm.heads import OnlinePredictor, fit_online_modules
from fastsegm.heads.inference import SharedTrunkPredictor
from tiny_heads_setup import SMALL_CONFIG, build_tiny_maskrcnn, network_training_set, sample_images


@pytest.fixture(scope="module")
def other_modules():
    """Modules fitted on other images with another seed: a second model on the same network."""
    model, taps = build_tiny_maskrcnn()
    return fit_online_modules(network_training_set(model, taps, sample_images(seed=2), seed=3),
                              {**SMALL_CONFIG, "seed": 5}, progress=False)


def _same(left, right):
    assert len(left) == len(right)
    for a, b in zip(left, right):
        assert a.keys() == b.keys()
        for key in a:
            assert a[key].dtype == b[key].dtype and torch.equal(a[key], b[key]), key


def test_shared_outputs_equal_each_predictor_alone(fitted_modules, other_modules):
    model, taps = build_tiny_maskrcnn()
    predictors = [OnlinePredictor(model, taps, modules, use_online_rpn=online)
                  for modules in (fitted_modules, other_modules) for online in (True, False)]
    images = sample_images(seed=4)
    alone = [p.predict(images) for p in predictors]
    shared = SharedTrunkPredictor(predictors).predict(images)
    assert len(shared) == 4 and sum(int(o["boxes"].shape[0]) for outs in shared for o in outs) > 0
    for mine, theirs in zip(shared, alone):
        _same(mine, theirs)
    assert SharedTrunkPredictor(predictors).predict([]) == [[], [], [], []]


def test_pretrained_proposals_are_computed_once_per_batch(fitted_modules, other_modules):
    model, taps = build_tiny_maskrcnn()
    oos = [OnlinePredictor(model, taps, modules, use_online_rpn=False) for modules in (fitted_modules, other_modules)]
    ours = OnlinePredictor(model, taps, fitted_modules, use_online_rpn=True)
    assert oos[0].proposal_key == oos[1].proposal_key and ours.proposal_key is None
    calls = []
    for predictor in (*oos, ours):
        forward = predictor.rpn.forward
        predictor.rpn.forward = lambda *a, _f=forward, **k: (calls.append(1), _f(*a, **k))[1]
    backbone_calls = []
    handle = model.backbone.register_forward_hook(lambda *_: backbone_calls.append(1))
    try:
        SharedTrunkPredictor([*oos, ours]).predict(sample_images())
    finally:
        handle.remove()
    assert len(backbone_calls) == 1 and len(calls) == 2  # one pre-trained RPN pass, one On-line RPN pass


def test_predictors_on_different_networks_are_refused(fitted_modules):
    first, taps = build_tiny_maskrcnn()
    second, _ = build_tiny_maskrcnn()
    with pytest.raises(ValueError, match="2 different networks"):
        SharedTrunkPredictor([OnlinePredictor(first, taps, fitted_modules),
                              OnlinePredictor(second, taps, fitted_modules)])
    with pytest.raises(ValueError, match="at least one predictor"):
        SharedTrunkPredictor([])


def test_a_bad_image_is_named(fitted_modules):
    model, taps = build_tiny_maskrcnn()
    shared = SharedTrunkPredictor([OnlinePredictor(model, taps, fitted_modules)])
    with pytest.raises(ValueError, match=r"image 1: expected a \(3, H, W\) tensor"):
        shared.predict([torch.rand(3, 64, 64), torch.rand(1, 64, 64)])

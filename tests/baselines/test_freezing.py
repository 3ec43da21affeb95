"""What each baseline trains, for every preset, and what it re-initialises."""

from __future__ import annotations

import pytest
import torch
from torch import nn

from baseline_fixtures import SMALL_OPTIONS


def _tiny(num_classes=8):
    from fastsegm.models import build_preset

    torch.manual_seed(0)
    return build_preset("tiny_c4", num_classes, **SMALL_OPTIONS)


@pytest.fixture(scope="module")
def r50_fpn():
    from fastsegm.models import build_preset

    return build_preset("r50_fpn", 4, weights=None)


def test_stem_and_first_stage_of_each_preset(r50_fpn):
    from fastsegm.baselines import stem_and_first_stage
    from fastsegm.models import build_preset

    model, _ = _tiny()
    assert stem_and_first_stage(model) == ["backbone.stem", "backbone.stage2"]
    resnet_stem = ["conv1", "bn1", "relu", "maxpool", "layer1"]
    assert stem_and_first_stage(r50_fpn[0]) == [f"backbone.body.{n}" for n in resnet_stem]
    c4, _ = build_preset("r50_c4", 4, weights=None)
    assert stem_and_first_stage(c4) == [f"backbone.{n}" for n in resnet_stem]


def test_a_backbone_without_stages_is_refused():
    from fastsegm.baselines import stem_and_first_stage

    model, _ = _tiny()
    model.backbone = nn.Sequential(nn.Conv2d(3, 8, 3))
    with pytest.raises(ValueError, match="no recognisable stem"):
        stem_and_first_stage(model)


def test_full_trains_all_but_stem_first_stage_and_norms():
    from fastsegm.baselines import configure_trainable

    model, taps = _tiny()
    rpn_before = model.rpn.head.cls_logits.weight.detach().clone()
    trained = configure_trainable(model, taps, "full", seed=0)
    modules = dict(model.named_modules())
    for name, parameter in model.named_parameters():
        owner = modules[name.rsplit(".", 1)[0]]
        expected = not (name.startswith(("backbone.stem.", "backbone.stage2.")) or isinstance(owner, nn.GroupNorm))
        assert parameter.requires_grad == expected, name
        assert (name in trained.trainable) == expected
    assert any(n.startswith("backbone.stage3.") for n in trained.trainable)
    assert "roi_heads.box_head.res5.reduce.0.weight" in trained.trainable
    assert torch.equal(model.rpn.head.cls_logits.weight, rpn_before)  # warm-started
    assert trained.reinitialised == ("roi_heads.box_predictor", "roi_heads.mask_predictor.mask_fcn_logits")


@pytest.mark.parametrize("baseline", ["output_layers", "store_features"])
def test_output_layers_train_only_the_reinitialised_layers(baseline):
    from fastsegm.baselines import configure_trainable

    model, taps = _tiny()
    rpn_before = model.rpn.head.cls_logits.weight.detach().clone()
    trained = configure_trainable(model, taps, baseline, seed=0)
    prefixes = tuple(p + "." for p in (taps.rpn_objectness, taps.rpn_deltas, taps.box_predictor, taps.mask_logits))
    assert trained.trainable and all(n.startswith(prefixes) for n in trained.trainable)
    assert {n for n, p in model.named_parameters() if p.requires_grad} == set(trained.trainable)
    assert len(trained.trainable) == 10  # weight + bias: 2 RPN convs, 2 box-predictor linears, mask logits
    assert not torch.equal(model.rpn.head.cls_logits.weight, rpn_before)
    assert float(model.rpn.head.cls_logits.weight.detach().std()) == pytest.approx(0.01, rel=0.3)
    assert not model.rpn.head.cls_logits.bias.any()


def test_reinitialisation_depends_on_the_seed_only():
    from fastsegm.baselines import configure_trainable

    weights = []
    for seed in (5, 5, 6):
        model, taps = _tiny()
        torch.manual_seed(seed * 11)  # the caller's random state must not matter
        configure_trainable(model, taps, "output_layers", seed=seed)
        weights.append(model.roi_heads.box_predictor.cls_score.weight.detach().clone())
    assert torch.equal(weights[0], weights[1]) and not torch.equal(weights[0], weights[2])


def test_every_preset_gets_its_output_layers_from_its_taps(r50_fpn):
    from fastsegm.baselines import configure_trainable

    model, taps = r50_fpn
    trained = configure_trainable(model, taps, "output_layers", seed=0)
    assert {n.rsplit(".", 1)[0] for n in trained.trainable} == {
        "rpn.head.cls_logits", "rpn.head.bbox_pred", "roi_heads.box_predictor.cls_score",
        "roi_heads.box_predictor.bbox_pred", "roi_heads.mask_predictor.mask_fcn_logits"}
    full = configure_trainable(model, taps, "full", seed=0)
    assert not any(n.startswith(("backbone.body.conv1", "backbone.body.layer1.")) for n in full.trainable)
    assert any(n.startswith("backbone.fpn.") for n in full.trainable)
    assert any(n.startswith("backbone.body.layer2.") for n in full.trainable)


def test_training_modes_freeze_the_backbone_of_the_output_layer_baselines():
    from fastsegm.baselines.freezing import set_training_modes

    model, _ = _tiny()
    set_training_modes(model, "output_layers")
    assert not model.backbone.training and model.rpn.training and model.roi_heads.training
    set_training_modes(model, "full")
    assert model.backbone.training
    assert all(not m.training for m in model.modules() if isinstance(m, nn.GroupNorm))


def test_unknown_baseline_is_refused():
    from fastsegm.baselines import configure_trainable

    model, taps = _tiny()
    with pytest.raises(ValueError, match="unknown baseline 'partial'"):
        configure_trainable(model, taps, "partial", seed=0)

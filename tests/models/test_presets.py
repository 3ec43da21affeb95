"""Presets build, run, and expose the feature taps with the documented shapes."""

from __future__ import annotations

import urllib.error

import pytest
import torch
from torchvision.models.detection import MaskRCNN

from fastsegm.models import PRESETS, build_preset, get_submodule, register_preset
from fastsegm.models.presets import preset_record
from fastsegm.models.tiny_c4 import TINY_TEST_PROPOSALS

from model_fixtures import MICRO_OPTIONS


def _capture(model, taps):
    """Forward hooks on the three taps: lists of outputs, one entry per call."""
    seen = {"rpn": [], "box": [], "mask": []}
    for key, path in (("rpn", taps.rpn_features), ("box", taps.box_features), ("mask", taps.mask_features)):
        get_submodule(model, path).register_forward_hook(
            lambda _m, _i, out, key=key: seen[key].append(out.detach().clone()))
    return seen


def _targets(height, width):
    masks = torch.zeros(2, height, width, dtype=torch.uint8)
    masks[0, 10:40, 8:50] = 1
    masks[1, height // 2:height - 4, width // 2:width - 6] = 1
    boxes = torch.tensor([[8.0, 10, 50, 40], [width // 2, height // 2, width - 6, height - 4]])
    return [{"boxes": boxes, "labels": torch.tensor([1, 2]), "masks": masks}]


def test_tiny_c4_runs_in_train_and_eval_mode_and_taps_have_documented_shapes():
    torch.manual_seed(0)
    model, taps = build_preset("tiny_c4", num_classes=4)
    assert isinstance(model, MaskRCNN)
    assert (taps.num_anchor_types, taps.num_levels) == (15, 1)
    images = [torch.rand(3, 120, 160), torch.rand(3, 120, 160)]
    model.train()
    losses = model(images, _targets(120, 160) * 2)
    assert set(losses) == {"loss_classifier", "loss_box_reg", "loss_mask", "loss_objectness", "loss_rpn_box_reg"}
    assert all(torch.isfinite(v) for v in losses.values())
    model.eval()
    seen = _capture(model, taps)
    with torch.no_grad():
        detections = model(images)
    assert len(detections) == 2 and {"boxes", "labels", "scores", "masks"} <= set(detections[0])
    # F_r: one call per level, (B, C_r, H/8, W/8); the RPN output layers have A and 4A channels.
    assert [tuple(t.shape) for t in seen["rpn"]] == [(2, 128, 15, 20)]
    assert get_submodule(model, taps.rpn_objectness).out_channels == 15
    assert get_submodule(model, taps.rpn_deltas).out_channels == 60
    # F_d: (R, 256) for the test-mode proposals of each image (TINY_TEST_PROPOSALS each).
    assert tuple(seen["box"][0].shape) == (2 * TINY_TEST_PROPOSALS, 256)
    # F_s: (R, 64, 14, 14) for the detections; the logits conv maps it to one map per class.
    n_det = sum(len(d["boxes"]) for d in detections)
    assert n_det > 0 and tuple(seen["mask"][0].shape) == (n_det, 64, 14, 14)
    logits = get_submodule(model, taps.mask_logits)
    assert (logits.in_channels, logits.out_channels) == (64, 4)
    assert get_submodule(model, taps.box_predictor).cls_score.out_features == 4


def test_tiny_c4_variants_build_and_run():
    torch.manual_seed(0)
    model, taps = build_preset("tiny_c4", 3, roi_align="torchvision", box_head="pool", **MICRO_OPTIONS)
    model.train()
    seen = _capture(model, taps)
    losses = model([torch.rand(3, 64, 96)], _targets(64, 96))
    assert torch.isfinite(sum(losses.values()))
    assert seen["box"][0].shape[1] == MICRO_OPTIONS["head_width"]
    assert seen["mask"][0].shape[1:] == (MICRO_OPTIONS["mask_width"], 14, 14)
    with pytest.raises(ValueError, match="roi_align"):
        build_preset("tiny_c4", 3, roi_align="bilinear")
    with pytest.raises(ValueError, match="box_head"):
        build_preset("tiny_c4", 3, box_head="mlp")


@pytest.mark.parametrize("name, expected", [
    ("r50_fpn", {"levels": 5, "channels": 256, "A": 3, "box": 1024, "mask": (256, 28, 28)}),
    ("r50_c4", {"levels": 1, "channels": 1024, "A": 15, "box": 2048, "mask": (256, 14, 14)}),
])
def test_r50_presets_build_without_weights_and_taps_have_documented_shapes(name, expected):
    torch.manual_seed(0)
    model, taps = build_preset(name, 5, weights=None, min_size=64, max_size=64,
                               rpn_post_nms_top_n_test=4, box_detections_per_img=2, box_score_thresh=0.0)
    assert (taps.num_levels, taps.num_anchor_types) == (expected["levels"], expected["A"])
    model.eval()
    seen = _capture(model, taps)
    with torch.no_grad():
        detections = model([torch.rand(3, 64, 64)])
    assert len(seen["rpn"]) == expected["levels"]
    assert all(t.shape[:2] == (1, expected["channels"]) for t in seen["rpn"])
    assert get_submodule(model, taps.rpn_objectness).out_channels == expected["A"]
    assert tuple(seen["box"][0].shape) == (4, expected["box"])
    n_det = len(detections[0]["boxes"])
    assert n_det > 0 and tuple(seen["mask"][0].shape) == (n_det, *expected["mask"])
    assert get_submodule(model, taps.mask_logits).out_channels == 5


def test_r50_fpn_offline_without_file_says_how_to_get_the_weights(monkeypatch, tmp_path):
    import torchvision.models._api as api

    def offline(*args, **kwargs):
        raise urllib.error.URLError("no network")

    monkeypatch.setattr(api, "load_state_dict_from_url", offline)
    with pytest.raises(FileNotFoundError) as info:
        build_preset("r50_fpn", 91)
    message = str(info.value)
    assert "maskrcnn_resnet50_fpn_coco" in message and "weights_path" in message and "no network" in message


def test_r50_fpn_loads_the_enum_weights_and_skips_class_dependent_layers(monkeypatch):
    import torchvision.models._api as api

    torch.manual_seed(1)
    coco, taps = build_preset("r50_fpn", 91, weights=None)
    state = coco.state_dict()
    monkeypatch.setattr(api, "load_state_dict_from_url", lambda *a, **k: state)
    model, _ = build_preset("r50_fpn", 4)
    own = model.state_dict()
    assert torch.equal(own["rpn.head.cls_logits.weight"], state["rpn.head.cls_logits.weight"])
    assert torch.equal(own["roi_heads.mask_predictor.conv5_mask.weight"],
                       state["roi_heads.mask_predictor.conv5_mask.weight"])
    assert own["roi_heads.box_predictor.cls_score.weight"].shape[0] == 4
    assert own["roi_heads.mask_predictor.mask_fcn_logits.weight"].shape[0] == 4


def test_weights_path_loads_into_another_class_count_and_rejects_other_architectures(tmp_path):
    torch.manual_seed(0)
    source, _ = build_preset("tiny_c4", 6, **MICRO_OPTIONS)
    path = tmp_path / "tiny_state.pth"
    torch.save(source.state_dict(), path)
    model, _ = build_preset("tiny_c4", 3, weights_path=path, **MICRO_OPTIONS)
    mine, theirs = model.state_dict(), source.state_dict()
    assert torch.equal(mine["backbone.stem.0.0.weight"], theirs["backbone.stem.0.0.weight"])
    assert torch.equal(mine["roi_heads.mask_head.reduce.0.weight"], theirs["roi_heads.mask_head.reduce.0.weight"])
    assert mine["roi_heads.box_predictor.cls_score.weight"].shape[0] == 3
    with pytest.raises(ValueError, match="tiny_state.pth"):
        build_preset("tiny_c4", 6, weights_path=path, **{**MICRO_OPTIONS, "width": 64})
    with pytest.raises(FileNotFoundError, match="missing.pth"):
        build_preset("tiny_c4", 6, weights_path=tmp_path / "missing.pth")
    broken = tmp_path / "broken.pth"
    broken.write_bytes(path.read_bytes()[:1000])
    with pytest.raises(ValueError, match="broken.pth"):
        build_preset("tiny_c4", 6, weights_path=broken, **MICRO_OPTIONS)


def test_registry_errors_and_team_presets(monkeypatch):
    with pytest.raises(ValueError, match="unknown preset 'r101'"):
        build_preset("r101", 3)
    with pytest.raises(ValueError, match="no option"):
        build_preset("tiny_c4", 3, depth=5)
    with pytest.raises(ValueError, match="num_classes"):
        build_preset("tiny_c4", 1)
    with pytest.raises(ValueError, match="width must be a positive multiple of 32"):
        build_preset("tiny_c4", 3, width=48)
    monkeypatch.setattr("fastsegm.models.presets.PRESETS", dict(PRESETS))
    from fastsegm.models import presets

    @register_preset("narrow_c4")
    def narrow(num_classes, width=32):
        return presets.build_tiny_c4(num_classes, width=width, head_width=64, bottleneck=16, mask_width=16)

    model, taps = build_preset("narrow_c4", 3)
    assert get_submodule(model, taps.rpn_features)[0][0].out_channels == 32
    assert preset_record("narrow_c4", 3, {"width": 16}) == {"name": "narrow_c4", "num_classes": 3,
                                                             "options": {"width": 16}}
    with pytest.raises(ValueError, match="already registered"):
        register_preset("narrow_c4")(lambda num_classes: None)


def test_tiny_c4_test_proposals_are_an_option_that_every_step_reads():
    from fastsegm.features.network_pass import rpn_test_selection

    default, _ = build_preset("tiny_c4", 3, **MICRO_OPTIONS)
    spec, _ = build_preset("tiny_c4", 3, rpn_post_nms_top_n_test=300, **MICRO_OPTIONS)
    assert rpn_test_selection(default.rpn) == {"pre_nms_top_n": 1000, "post_nms_top_n": TINY_TEST_PROPOSALS,
                                               "nms_thresh": 0.7}
    assert rpn_test_selection(spec.rpn)["post_nms_top_n"] == 300

"""The authors' settings of the fine-tuned baselines where the paper is silent
(docs/method.md#baselines): the RPN's training-mode selection (1000 / 300 per image), the box
predictor's NMS (0.3) and the bias parameter groups, each taking effect in the model or the run."""

from __future__ import annotations

import pytest

from baseline_fixtures import SMALL_OPTIONS, TARGET_CLASSES, train_split


def _selection(model):
    rpn = model.rpn
    return (rpn._pre_nms_top_n["training"], rpn._post_nms_top_n["training"], model.roi_heads.nms_thresh)


def test_a_fine_tuning_model_takes_the_authors_selection_and_nms(pretrained, tmp_path):
    from fastsegm.baselines import FinetuneConfig, build_target_model
    from fastsegm.baselines.outputs import save_finetuned
    from fastsegm.models.tiny_c4 import TINY_TEST_PROPOSALS
    from fastsegm.predict import load_finetuned

    model, _, record = build_target_model(pretrained, TARGET_CLASSES, 0, FinetuneConfig().network_options())
    assert _selection(model) == (1000, 300, 0.3)
    # Test-mode proposals stay the network's.
    assert (model.rpn._pre_nms_top_n["testing"], model.rpn._post_nms_top_n["testing"]) == (1000, TINY_TEST_PROPOSALS)
    assert record["options"] == {**SMALL_OPTIONS, "rpn_pre_nms_top_n_train": 1000,
                                 "rpn_post_nms_top_n_train": 300, "box_nms_thresh": 0.3}
    # The fine-tuned file rebuilds with them: prediction uses NMS 0.3.
    path = save_finetuned(tmp_path / "model.pt", model, {"preset": record, "meta": {"method": "full"}})
    loaded, _, _ = load_finetuned(path)
    assert _selection(loaded) == (1000, 300, 0.3)


def test_null_keeps_the_networks_own(pretrained):
    from fastsegm.baselines import FinetuneConfig, build_target_model

    config = FinetuneConfig(rpn_pre_nms_top_n_train=None, rpn_post_nms_top_n_train=None, box_nms_thresh=None)
    model, _, record = build_target_model(pretrained, TARGET_CLASSES, 0, config.network_options())
    assert _selection(model) == (1000, SMALL_OPTIONS["rpn_post_nms_top_n_train"], 0.5)  # tiny_c4's
    assert record["options"] == SMALL_OPTIONS
    assert _selection(build_target_model(pretrained, TARGET_CLASSES, 0)[0]) == _selection(model)


def test_r50_presets_take_them_as_torchvision_options():
    from fastsegm.baselines import FinetuneConfig
    from fastsegm.models.presets import build_preset

    plain, _ = build_preset("r50_fpn", 3, weights=None)
    assert _selection(plain) == (2000, 2000, 0.5)  # torchvision's
    model, _ = build_preset("r50_fpn", 3, weights=None, **FinetuneConfig().network_options())
    assert _selection(model) == (1000, 300, 0.3)


def test_a_preset_without_the_options_names_the_setting(pretrained, tmp_path, monkeypatch):
    from fastsegm.baselines import FinetuneConfig, build_target_model
    from fastsegm.models import presets
    from fastsegm.models.model_file import load_model_file, save_model_file

    def fixed_preset(num_classes: int, width: int = 32):  # a plugin builder with its own options only
        raise AssertionError("not built")

    monkeypatch.setitem(presets.PRESETS, "fixed_preset", fixed_preset)
    saved = load_model_file(pretrained)
    other = tmp_path / "fixed.pt"
    save_model_file(other, "pretrained", saved.tensors,
                    {"preset": {"name": "fixed_preset", "num_classes": 11, "options": {}}})
    with pytest.raises(ValueError, match="box_nms_thresh.*to null"):
        build_target_model(other, TARGET_CLASSES, 0, FinetuneConfig(rpn_pre_nms_top_n_train=None,
                                                                    rpn_post_nms_top_n_train=None).network_options())


def test_finetune_trains_with_the_groups_and_saves_the_settings(micro_data, pretrained, tmp_path, monkeypatch):
    """A short run: its optimizer has the bias group at 2x the warm-up rate without decay, its
    model the authors' selection, and its model file rebuilds with NMS 0.3."""
    import sys

    from fastsegm.baselines import FinetuneConfig, finetune, learning_rate
    from fastsegm.predict import load_finetuned

    finetune_module = sys.modules[finetune.__module__]

    made = []

    def spy(named_parameters, config):
        optimizer = original(named_parameters, config)
        made.append(optimizer)
        return optimizer

    original = finetune_module.make_optimizer
    monkeypatch.setattr(finetune_module, "make_optimizer", spy)
    data = train_split(micro_data)
    config = FinetuneConfig(epochs=1)
    result = finetune("output_layers", pretrained, data, tmp_path, TARGET_CLASSES, config=config,
                      progress=False, device="cpu")
    weights, biases = made[0].param_groups
    last = learning_rate(config, len(data) - 1, config.warmup_length(len(data)))
    assert weights["lr"] == pytest.approx(last) and biases["lr"] == pytest.approx(2 * last)
    assert (weights["weight_decay"], biases["weight_decay"]) == (1e-4, 0.0)
    trained_biases = [name for name in result.trainable.trainable if name.endswith(".bias")]
    assert len(biases["params"]) == len(trained_biases) > 0
    assert len(weights["params"]) == len(result.trainable.trainable) - len(trained_biases)
    loaded, _, metadata = load_finetuned(result.model_path)
    assert _selection(loaded) == (1000, 300, 0.3)
    assert metadata["config"]["bias_lr_factor"] == 2.0 and metadata["config"]["box_nms_thresh"] == 0.3

"""One model file of kind "kernel_heads": round trip and the errors for damaged or wrong files."""

from __future__ import annotations

import pytest
import torch

from fastsegm.heads import OnlinePredictor, load_online_modules
from tiny_heads_setup import build_tiny_maskrcnn, sample_images


def test_round_trip_gives_identical_predictions(fitted_modules, tmp_path):
    path = tmp_path / "heads.pt"
    fitted_modules.save(path, {"run": "micro", "trial": 0})
    loaded = load_online_modules(path, require=("rpn", "detection", "segmentation"), class_ids=(1, 2))
    assert loaded.metadata == {"run": "micro", "trial": 0}
    assert loaded.config == fitted_modules.config
    assert loaded.rpn.keys == fitted_modules.rpn.keys and loaded.detection.stats == {
        int(k): v for k, v in fitted_modules.detection.stats.items()}
    model, taps = build_tiny_maskrcnn()
    images = sample_images()
    before = OnlinePredictor(model, taps, fitted_modules).predict(images)
    after = OnlinePredictor(model, taps, loaded).predict(images)
    for first, second in zip(before, after):
        assert first.keys() == second.keys()
        for key in first:
            assert torch.equal(first[key], second[key]), key


def _saved(fitted_modules, tmp_path):
    path = tmp_path / "heads.pt"
    fitted_modules.save(path)
    return path


def test_missing_class_is_named(fitted_modules, tmp_path):
    path = _saved(fitted_modules, tmp_path)
    with pytest.raises(ValueError, match=r"detection module has no classifier for class\(es\) \[3\]"):
        load_online_modules(path, class_ids=(1, 2, 3))


def test_missing_module_is_named(fitted_modules, tmp_path):
    from fastsegm.heads import OnlineModules

    path = tmp_path / "oos.pt"
    OnlineModules(None, fitted_modules.detection, fitted_modules.segmentation, fitted_modules.config).save(path)
    assert load_online_modules(path).rpn is None
    with pytest.raises(ValueError, match=r"module\(s\) \['rpn'\] missing"):
        load_online_modules(path, require=("rpn",))


def test_a_file_missing_a_class_tensor_is_named(fitted_modules, tmp_path):
    from fastsegm.models.model_file import load_model_file, save_model_file

    path = _saved(fitted_modules, tmp_path)
    model_file = load_model_file(path)
    tensors = {k: v for k, v in model_file.tensors.items() if not k.startswith("detection/classifier/2/")}
    damaged = tmp_path / "damaged.pt"
    save_model_file(damaged, model_file.kind, tensors, model_file.metadata)
    with pytest.raises(ValueError, match=r"damaged.pt.*'detection/classifier/2/.*' is missing"):
        load_online_modules(damaged)


def test_wrong_kind_and_missing_file(tmp_path):
    from fastsegm.models.model_file import save_model_file

    other = tmp_path / "checkpoint.pt"
    save_model_file(other, "finetuned", {"w": torch.zeros(2)}, {"config": {}})
    with pytest.raises(ValueError, match="kernel_heads"):
        load_online_modules(other)
    with pytest.raises(FileNotFoundError):
        load_online_modules(tmp_path / "absent.pt")


def test_unregistered_classifier_is_named(fitted_modules, tmp_path):
    from fastsegm.models.model_file import load_model_file, save_model_file

    path = _saved(fitted_modules, tmp_path)
    model_file = load_model_file(path)
    metadata = dict(model_file.metadata)
    metadata["modules"]["segmentation"]["classifier"] = "team_head"
    renamed = tmp_path / "renamed.pt"
    save_model_file(renamed, model_file.kind, model_file.tensors, metadata)
    with pytest.raises(ValueError, match="unknown classifier 'team_head'"):
        load_online_modules(renamed)

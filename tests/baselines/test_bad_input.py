"""Bad input to the baselines and to `fastsegm predict`: clear errors naming what is wrong."""

from __future__ import annotations

import pytest
import torch

from baseline_fixtures import TARGET_CLASSES, train_split


def _finetune(*args, **kwargs):
    from fastsegm.baselines import FinetuneConfig, finetune

    kwargs.setdefault("config", FinetuneConfig(epochs=1))
    return finetune(*args, progress=False, **kwargs)


def test_unknown_baseline(micro_data, pretrained, tmp_path):
    with pytest.raises(ValueError, match="unknown baseline 'everything'"):
        _finetune("everything", pretrained, train_split(micro_data), tmp_path, TARGET_CLASSES)


@pytest.mark.parametrize("budgets", [[0.0], [5.0, -1.0]])
def test_non_positive_budgets(micro_data, pretrained, tmp_path, budgets):
    with pytest.raises(ValueError, match="time budgets must be > 0"):
        _finetune("full", pretrained, train_split(micro_data), tmp_path, TARGET_CLASSES, budgets=budgets)


def test_empty_training_set(pretrained, tmp_path):
    with pytest.raises(ValueError, match="training dataset is empty"):
        _finetune("full", pretrained, [], tmp_path, TARGET_CLASSES)


def test_model_file_of_another_kind_or_missing(micro_data, pretrained, tmp_path):
    from fastsegm.models.model_file import load_model_file, save_model_file

    finetuned = tmp_path / "finetuned.pt"
    saved = load_model_file(pretrained)
    save_model_file(finetuned, "finetuned", saved.tensors, saved.metadata)
    with pytest.raises(ValueError, match="holds a 'finetuned' model, expected 'pretrained'"):
        _finetune("full", finetuned, train_split(micro_data), tmp_path / "a", TARGET_CLASSES)
    with pytest.raises(FileNotFoundError, match="does not exist"):
        _finetune("full", tmp_path / "none.pt", train_split(micro_data), tmp_path / "b", TARGET_CLASSES)
    bare = tmp_path / "bare.pt"
    save_model_file(bare, "pretrained", saved.tensors, {})
    with pytest.raises(ValueError, match="no 'preset' record"):
        _finetune("full", bare, train_split(micro_data), tmp_path / "c", TARGET_CLASSES)


def test_labels_outside_the_model_classes(micro_data, pretrained, tmp_path):
    with pytest.raises(ValueError, match=r"has labels .* the model has classes 1\.\.2"):
        _finetune("output_layers", pretrained, train_split(micro_data), tmp_path, 3)


def test_store_features_cannot_batch_mixed_sizes():
    from collections import OrderedDict

    from fastsegm.baselines import StoredMaps

    store = StoredMaps()
    store.records_ = {i: {"maps": OrderedDict(x=torch.zeros(2, 3, 4)), "padded": torch.tensor(size),
                          "size": torch.tensor(size), "target": {}}
                      for i, size in enumerate([(24, 32), (32, 32)])}
    with pytest.raises(ValueError, match="mixes padded image sizes"):
        store.batch([0, 1], torch.device("cpu"))
    with pytest.raises(ValueError, match="index 7 was not stored"):
        store.batch([7], torch.device("cpu"))


def test_cli_rejects_bad_budgets_and_trials(micro_data, pretrained, tmp_path, capsys):
    from fastsegm.cli import main

    common = ["finetune", "--baseline", "full", "--model", str(pretrained), "--dataset", "synth_ycbv",
              "--root", str(micro_data["root"]), "--train-split", str(micro_data["train"]), "--out", str(tmp_path)]
    with pytest.raises(SystemExit) as exit_info:
        main(common + ["--time-budget", "5,x"])
    assert exit_info.value.code == 2 and "comma-separated seconds" in capsys.readouterr().err
    assert main(common + ["--trial", "-1"]) == 2
    assert "--trial must be >= 0" in capsys.readouterr().err
    assert main(common + ["--config", str(tmp_path / "missing.yaml")]) == 2
    assert "missing.yaml does not exist" in capsys.readouterr().err


def test_predict_refuses_models_that_cannot_predict(micro_data, pretrained, tmp_path, capsys):
    from fastsegm.cli import main

    args = ["predict", "--dataset", "synth_ycbv", "--root", str(micro_data["root"]),
            "--split", str(micro_data["test"]), "--out", str(tmp_path / "p.json")]
    assert main(args + ["--model", str(pretrained)]) == 2
    assert "a 'pretrained' model file cannot predict" in capsys.readouterr().err
    assert main(args + ["--model", str(tmp_path / "none.pt")]) == 2
    assert "does not exist" in capsys.readouterr().err
    assert not (tmp_path / "p.json").exists()


def test_predict_refuses_an_unfinished_checkpoint(micro_data, pretrained, tmp_path):
    from fastsegm.models.model_file import load_model_file, save_model_file
    from fastsegm.predict import predict_split

    saved = load_model_file(pretrained)
    checkpoint = tmp_path / "checkpoint.pt"
    save_model_file(checkpoint, "finetuned", saved.tensors, {**saved.metadata, "checkpoint": True})
    with pytest.raises(ValueError, match="resumable fine-tuning checkpoint"):
        predict_split(checkpoint, "synth_ycbv", micro_data["root"], micro_data["test"], tmp_path / "p.json",
                      progress=False)


def test_finetune_is_the_function_whichever_name_is_imported_first():
    """The submodule fastsegm.baselines.finetune shares its name with the function it exports:
    importing it through another name must not leave the package's `finetune` a module."""
    import subprocess
    import sys

    code = ("import types, fastsegm.baselines as b; b.FinetuneResult; b.build_target_model; "
            "from fastsegm.baselines import finetune; "
            "raise SystemExit(isinstance(finetune, types.ModuleType) or not callable(finetune))")
    assert subprocess.run([sys.executable, "-c", code]).returncode == 0

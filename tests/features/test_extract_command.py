"""`fastsegm extract` end to end on a 3-image COCO-format dataset and a tiny_c4 model file."""

import json

import numpy as np
import pytest
import torch

from fastsegm.cli import main


@pytest.fixture()
def inputs(tmp_path):
    from PIL import Image

    from fastsegm.models.model_file import MODEL_PREFIX, save_model_file
    from fastsegm.models.presets import build_preset, preset_record

    root = tmp_path / "data"
    (root / "images").mkdir(parents=True)
    rng = np.random.default_rng(0)
    images, annotations = [], []
    for i in range(3):
        name = f"im{i}.png"
        Image.fromarray(rng.integers(0, 255, (60, 80, 3), dtype=np.uint8)).save(root / "images" / name)
        images.append({"id": i + 1, "file_name": name, "width": 80, "height": 60})
        x, y = 10 + 5 * i, 8 + 3 * i
        annotations.append({"id": i + 1, "image_id": i + 1, "category_id": 1 + i % 2, "iscrowd": 0,
                            "segmentation": [[x, y, x + 30, y, x + 30, y + 25, x, y + 25]],
                            "bbox": [x, y, 30, 25], "area": 750})
    (root / "annotations.json").write_text(json.dumps(
        {"images": images, "annotations": annotations,
         "categories": [{"id": 1, "name": "a"}, {"id": 2, "name": "b"}]}))
    manifest = tmp_path / "mini.yaml"
    manifest.write_text("name: mini\nformat: coco\ndescription: test\nclasses:\n  1: a\n  2: b\n"
                        "coco:\n  annotations: annotations.json\n  images_dir: images\n"
                        "splits:\n  train:\n    all: true\n")
    split = tmp_path / "train.txt"
    split.write_text("".join(f"im{i}.png\n" for i in range(3)))
    torch.manual_seed(0)
    model, _ = build_preset("tiny_c4", num_classes=3)
    model_file = tmp_path / "pretrained.pt"
    save_model_file(model_file, "pretrained", {MODEL_PREFIX + k: v for k, v in model.state_dict().items()},
                    {"preset": preset_record("tiny_c4", 3)})
    return {"model": model_file, "manifest": manifest, "root": root, "split": split}


def test_extract_command_writes_a_cache(inputs, tmp_path):
    out = tmp_path / "cache"
    args = ["-q", "extract", "--model", str(inputs["model"]), "--dataset", str(inputs["manifest"]),
            "--root", str(inputs["root"]), "--train-split", str(inputs["split"]), "--out", str(out),
            "--n-b", "1,2", "--seed", "4", "--bs", "30", "--shard-size", "2", "--device", "cpu"]
    assert main(args) == 0
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["complete"] and manifest["config"]["quota"] == 20 and manifest["classes"] == [1, 2]
    assert manifest["config"]["dataset"] == str(inputs["manifest"]) and len(manifest["shards"]) == 2
    from fastsegm.features import build_training_set

    ts = build_training_set(out, n_B=2, BS=30, seed=0)
    assert set(ts.detection.classifiers) == {1, 2} and ts.meta["num_images"] == 3


def test_extract_command_reports_bad_input(inputs, tmp_path, capsys):
    args = ["extract", "--model", str(inputs["model"]), "--dataset", str(inputs["manifest"]),
            "--root", str(inputs["root"]), "--train-split", str(tmp_path / "nope.txt"), "--out", str(tmp_path),
            "--n-b", "2", "--seed", "0"]
    assert main(args) == 2
    assert "nope.txt" in capsys.readouterr().err
    args[args.index("--train-split") + 1] = str(inputs["split"])
    args[args.index("--n-b") + 1] = "0"
    with pytest.raises(SystemExit) as exit_info:  # a usage error, before anything is read
        main(args)
    assert exit_info.value.code == 2 and "--n-b: expected positive integers" in capsys.readouterr().err

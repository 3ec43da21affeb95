"""Helpers of the baselines tests."""

from __future__ import annotations

from pathlib import Path

import torch

#: A tiny_c4 small enough for a few training steps per test on one CPU thread.
SMALL_OPTIONS = {"width": 32, "head_width": 64, "bottleneck": 16, "mask_width": 16,
                 "min_size": 96, "max_size": 128, "rpn_post_nms_top_n_train": 200,
                 "box_batch_size_per_image": 64}
#: synth_feature's class count (10 + background): the FEATURE-TASK the file pretends to come from.
FEATURE_CLASSES = 11
TARGET_CLASSES = 8  # synth_ycbv: 7 classes + background


def micro_ycbv_data(folder: Path) -> dict[str, Path]:
    """Micro synth_ycbv (10 train images) with its splits, a 4-image val list and the test list."""
    from fastsegm.data import write_splits
    from fastsegm.data.synth.generate import write_synthetic

    roots = write_synthetic(folder, scale="micro", seed=0, only=["synth_ycbv"], progress=False)
    root = Path(roots["synth_ycbv"])
    splits = folder / "splits"
    write_splits("synth_ycbv", root, splits)
    val_lines = (splits / "val.txt").read_text().splitlines()[:4]
    (splits / "val4.txt").write_text("".join(f"{line}\n" for line in val_lines))
    return {"root": root, "train": splits / "train.txt", "val": splits / "val4.txt",
            "test": splits / "test.txt"}


def pretrained_file(path: Path, seed: int = 0) -> Path:
    """A "pretrained" model file of a randomly initialised small tiny_c4 (FEATURE_CLASSES)."""
    from fastsegm.models.model_file import MODEL_PREFIX, save_model_file
    from fastsegm.models.presets import build_preset, preset_record

    torch.manual_seed(seed)
    model, _ = build_preset("tiny_c4", FEATURE_CLASSES, **SMALL_OPTIONS)
    save_model_file(path, "pretrained", {MODEL_PREFIX + k: v for k, v in model.state_dict().items()},
                    {"preset": preset_record("tiny_c4", FEATURE_CLASSES, SMALL_OPTIONS)})
    return path


def train_split(micro_data: dict[str, Path], train: bool = True):
    from fastsegm.data import open_split

    return open_split("synth_ycbv", micro_data["root"], micro_data["train"], train=train, progress=False)


def model_tensors(path: Path) -> dict[str, torch.Tensor]:
    """The Mask R-CNN state dict held by a model file."""
    from fastsegm.models.model_file import MODEL_PREFIX, load_model_file

    return load_model_file(path).prefixed(MODEL_PREFIX)

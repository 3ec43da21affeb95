"""A randomly initialised twin of a pre-trained model file: the control of "the features matter".

The protocols run on it exactly as on the pre-trained network (same preset, options and class
count, so the same model-file kind and loading path); the gap between the two is what the
FEATURE-TASK contributes, as COCO pre-training does in the paper.
"""

from __future__ import annotations

import os
from pathlib import Path

import torch

from fastsegm.models.model_file import MODEL_PREFIX, load_model_file, save_model_file
from fastsegm.models.presets import build_from_record


def write_random_init(like: str | os.PathLike, out: str | os.PathLike, seed: int = 0) -> Path:
    """Write a "pretrained" model file of `like`'s preset with seeded random weights; returns `out`.

    The global RNG is left as it was. Raises FileNotFoundError / ValueError naming `like` when it
    is not a pretrained model file.
    """
    record = load_model_file(like, expected_kind="pretrained").metadata["preset"]
    with torch.random.fork_rng():
        torch.manual_seed(seed)
        model, _taps = build_from_record(record, str(like))
    tensors = {MODEL_PREFIX + name: value for name, value in model.state_dict().items()}
    save_model_file(out, "pretrained", tensors,
                    {"preset": record, "seed": int(seed), "random_init": True, "like": str(like)})
    return Path(out)

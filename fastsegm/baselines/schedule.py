"""The baselines' optimiser and learning-rate schedule, and their settings
(docs/method.md#baselines).

Paper defaults (authors' config): SGD with momentum 0.9, LR 5e-4, weight decay 1e-4, a linear
warm-up over 500 iterations from LR / 3, no decay, batch 1 image, shuffled; epochs per dataset
(YCB-Video: full 3, output layers 8; HO-3D: full 1, output layers 6). The workflow's values are
the `baseline_settings` of workflow/config/default.yaml (tiny) and paper.yaml; it writes them, per
dataset and baseline, to the settings file `fastsegm finetune --config` reads. A config file may
give `epochs` per dataset and baseline.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any, Iterable, Mapping

import torch

from fastsegm.config_files import dataclass_from_mapping, read_yaml_mapping


@dataclasses.dataclass(frozen=True)
class FinetuneConfig:
    """Fine-tuning settings (the defaults are the paper's, for YCB-Video's output layers)."""

    lr: float = 5e-4
    momentum: float = 0.9
    weight_decay: float = 1e-4
    batch_size: int = 1
    # Linear warm-up from warmup_start_factor * lr to lr. Either a number of iterations, or
    # (when warmup_epochs is set, it wins) a fraction of one epoch's iterations.
    warmup_iterations: int = 500
    warmup_epochs: float | None = None
    warmup_start_factor: float = 1.0 / 3.0
    # Maximum epochs; the epoch with the best validation mAP50 segm is kept.
    epochs: int = 8
    # Epoch cap of a time-budget run (it normally stops at its last budget first).
    budget_max_epochs: int = 100
    # Gradient-norm clipping (None: off, as in the paper).
    grad_clip_norm: float | None = None
    # A resumable checkpoint every this many iterations (and at every epoch end).
    checkpoint_every: int = 500
    # store_features: dtype of the stored maps (float16 halves the memory, changes the losses slightly).
    store_dtype: str = "float32"

    def __post_init__(self) -> None:
        for name in ("batch_size", "epochs", "budget_max_epochs", "checkpoint_every"):
            if int(getattr(self, name)) < 1:
                raise ValueError(f"finetune config: {name} must be >= 1, got {getattr(self, name)}")
        if not self.lr > 0 or self.momentum < 0 or self.weight_decay < 0:
            raise ValueError(f"finetune config: need lr > 0, momentum >= 0, weight_decay >= 0; got "
                             f"{self.lr}, {self.momentum}, {self.weight_decay}")
        if self.warmup_iterations < 0 or (self.warmup_epochs is not None and self.warmup_epochs < 0):
            raise ValueError("finetune config: warm-up lengths must be >= 0")
        if not 0 < self.warmup_start_factor <= 1:
            raise ValueError(f"finetune config: warmup_start_factor must be in (0, 1], got "
                             f"{self.warmup_start_factor}")
        if self.store_dtype not in ("float32", "float16", "bfloat16"):
            raise ValueError(f"finetune config: store_dtype must be float32, float16 or bfloat16, "
                             f"got {self.store_dtype!r}")

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any], source: str = "finetune config") -> "FinetuneConfig":
        """A config from field values. Raises ValueError naming `source` and the unknown key."""
        return dataclass_from_mapping(cls, values, source, "finetune")

    def warmup_length(self, iterations_per_epoch: int) -> int:
        """Warm-up iterations for an epoch of `iterations_per_epoch` iterations."""
        if self.warmup_epochs is not None:
            return int(round(self.warmup_epochs * iterations_per_epoch))
        return int(self.warmup_iterations)


def learning_rate(config: FinetuneConfig, step: int, warmup: int) -> float:
    """LR of 0-based `step`: linear from warmup_start_factor * lr to lr over `warmup` steps, then
    constant (no decay), as torchvision's and maskrcnn-benchmark's linear warm-up."""
    if step >= warmup:
        return config.lr
    alpha = step / warmup
    return config.lr * (config.warmup_start_factor * (1 - alpha) + alpha)


def make_optimizer(parameters: Iterable[torch.nn.Parameter], config: FinetuneConfig) -> torch.optim.SGD:
    """SGD with the config's momentum and weight decay over the trainable parameters.
    Raises ValueError when there is nothing to train."""
    parameters = [p for p in parameters if p.requires_grad]
    if not parameters:
        raise ValueError("finetune: no trainable parameters")
    return torch.optim.SGD(parameters, lr=config.lr, momentum=config.momentum,
                           weight_decay=config.weight_decay)


def iterations_per_epoch(num_images: int, batch_size: int) -> int:
    """Steps of one pass over `num_images` images (the last batch may be smaller)."""
    return max(1, math.ceil(num_images / batch_size))


def read_config_file(path: str | Path) -> dict[str, Any]:
    """The mapping in a finetune YAML file. Raises FileNotFoundError / ValueError naming the file."""
    return read_yaml_mapping(path, "finetune config")


#: Keys a finetune config file may hold beside FinetuneConfig's fields (read by the workflow).
CONFIG_EXTRAS = ("time_budgets",)


def resolve_config(values: Mapping[str, Any], dataset: str | None, baseline: str,
                   source: str = "finetune config", **overrides: Any) -> tuple[FinetuneConfig, dict[str, Any]]:
    """A FinetuneConfig for one dataset and baseline from a config mapping.

    values: FinetuneConfig fields, where `epochs` may be a number or a table
    `{dataset: {baseline: N} | N, default: N}`, plus the workflow's keys of CONFIG_EXTRAS (e.g.
    `time_budgets`), returned as extras. overrides: fields that win
    (None values are ignored). Returns (config, extras). Raises ValueError naming `source` for
    an unknown field or an epochs table without an entry for this dataset and baseline.
    """
    extras = {k: v for k, v in values.items() if k in CONFIG_EXTRAS}
    chosen = {k: v for k, v in values.items() if k not in CONFIG_EXTRAS}
    epochs = chosen.get("epochs")
    if isinstance(epochs, Mapping):
        entry = epochs.get(dataset, epochs.get("default"))
        if isinstance(entry, Mapping):
            entry = entry.get(baseline, entry.get("default"))
        if entry is None:
            raise ValueError(f"{source}: epochs has no entry for dataset {dataset!r} and baseline "
                             f"{baseline!r} (and no 'default')")
        chosen["epochs"] = int(entry)
    chosen.update({k: v for k, v in overrides.items() if v is not None})
    return FinetuneConfig.from_mapping(chosen, source), extras


def epoch_order(num_images: int, seed: int, epoch: int, shuffle: bool) -> list[int]:
    """Dataset indices in the order 0-based `epoch` visits them.

    shuffle=False: the split order (stream order: scene by scene, one object after another);
    shuffle=True: a permutation seeded by (seed, epoch) only, so a resumed run sees the same order.
    """
    if not shuffle:
        return list(range(num_images))
    generator = torch.Generator().manual_seed(int(seed) * 104_729 + int(epoch) * 7_907 + 3)
    return torch.randperm(num_images, generator=generator).tolist()

"""FEATURE-TASK pre-training of a preset with torchvision's own Mask R-CNN losses.

`model.train()` makes torchvision's `MaskRCNN` return its five losses (RPN objectness and box,
RoI classifier and box, mask); their sum is minimised with AdamW. Why AdamW and not the SGD of
the paper's COCO schedule: at the tiny scale the network starts from random weights and has a few
hundred steps; Adam's per-parameter step sizes make that work with one learning rate for five
losses of different scales and for GroupNorm / conv layers alike, where SGD needed a longer
schedule and a per-preset learning-rate search to get as far.

Reproducible and resumable: the image order of each epoch and each image's flip come from
generators seeded by (seed, epoch) and (seed, step), and torch's global generator (which
torchvision's anchor / RoI samplers draw from) is re-seeded from (seed, step) before every step.
A run interrupted after step K and resumed from its checkpoint therefore ends with the same
weights as an uninterrupted one (on the same device and thread count). Checkpoints are "pretrained"
model files at `<out>.ckpt` holding the optimizer state too; the final file holds the weights only.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import os
import time
from pathlib import Path
from typing import Any, Mapping, Sequence

import torch

from fastsegm.config_files import dataclass_from_mapping
from fastsegm.models.checkpoint import optimizer_from_tensors, optimizer_to_tensors
from fastsegm.models.model_file import MODEL_PREFIX, load_model_file, save_model_file
from fastsegm.models.pretrain_data import EpochOrder, training_pair
from fastsegm.models.presets import build_preset, preset_record

log = logging.getLogger(__name__)


@dataclasses.dataclass(frozen=True)
class PretrainConfig:
    """Pre-training settings. The defaults are the tiny scale's: tiny_c4 on synth_feature, 2 CPU cores."""

    # Optimizer steps. The tiny scale's 1400 (with 64 RoIs per image: workflow/config/default.yaml)
    # take about 10 minutes on 2 cores; at 700 the validation loss was still falling fast.
    iterations: int = 1400
    # When set, replaces `iterations` by ceil(epochs * len(dataset) / batch_size).
    epochs: float | None = None
    # Images per step. 4 keeps the torchvision samplers' RoI batches varied at little cost.
    batch_size: int = 4
    # AdamW learning rate after the warm-up (from-scratch tiny_c4; lower it for pre-trained backbones).
    lr: float = 2e-3
    # AdamW's decoupled weight decay.
    weight_decay: float = 1e-4
    # Linear warm-up steps, from warmup_start_factor * lr up to lr: the first steps' RPN and RoI
    # losses are large and noisy.
    warmup_iterations: int = 50
    warmup_start_factor: float = 0.1
    # After the warm-up the learning rate follows a cosine down to final_lr_factor * lr.
    final_lr_factor: float = 0.05
    # Gradient-norm clipping (None: off); guards the from-scratch start against rare spikes.
    grad_clip_norm: float | None = 10.0
    # Random horizontal flip with p = 0.5 (FEATURE-TASK only; target tasks are never flipped).
    hflip: bool = True
    # Seed of the weight initialisation, the image order, the flips and torchvision's samplers.
    seed: int = 0
    # A resumable checkpoint every this many steps (and the final file at the end).
    checkpoint_every: int = 100
    # Loss averages are recorded (and shown on the progress bar) every this many steps.
    log_every: int = 10
    # Mean validation losses every this many steps as well as at the end (with a validation
    # split): the learning curve that shows whether pre-training has plateaued. None: at the end
    # only. Validation is outside the training clock and draws nothing the steps draw.
    val_every: int | None = None

    def __post_init__(self) -> None:
        positive = ("iterations", "batch_size", "checkpoint_every", "log_every")
        if self.val_every is not None and int(self.val_every) < 1:
            raise ValueError(f"pretrain config: val_every must be >= 1 or null, got {self.val_every}")
        for name in positive:
            if int(getattr(self, name)) < 1:
                # Pre-training always steps; a weights file used as it is goes through import.
                hint = (" (a weights file as the feature model with no training step: "
                        "`fastsegm import-weights`)" if name == "iterations" else "")
                raise ValueError(f"pretrain config: {name} must be >= 1, got "
                                 f"{getattr(self, name)}{hint}")
        if self.epochs is not None and self.epochs <= 0:
            raise ValueError(f"pretrain config: epochs must be > 0, got {self.epochs}")
        if self.lr <= 0 or self.warmup_iterations < 0:
            raise ValueError(f"pretrain config: need lr > 0 and warmup_iterations >= 0, got "
                             f"{self.lr}, {self.warmup_iterations}")

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any], source: str = "pretrain config") -> "PretrainConfig":
        """A config from a mapping of field values. Raises ValueError naming `source` and the key."""
        return dataclass_from_mapping(cls, values, source, "pretrain")

    def resolved(self, num_images: int) -> "PretrainConfig":
        """The config with `iterations` computed from `epochs` (if set) for `num_images` images."""
        if self.epochs is None:
            return self
        return dataclasses.replace(self, iterations=max(1, math.ceil(self.epochs * num_images / self.batch_size)))


def learning_rate(config: PretrainConfig, step: int) -> float:
    """Learning rate of 0-based `step`: linear warm-up, then cosine to final_lr_factor * lr."""
    if step < config.warmup_iterations:
        fraction = step / config.warmup_iterations
        return config.lr * (config.warmup_start_factor + (1 - config.warmup_start_factor) * fraction)
    span = max(1, config.iterations - config.warmup_iterations)
    progress = min(1.0, (step - config.warmup_iterations) / span)
    floor = config.final_lr_factor
    return config.lr * (floor + (1 - floor) * 0.5 * (1 + math.cos(math.pi * progress)))


def checkpoint_path(out_path: str | os.PathLike) -> Path:
    """Where `pretrain` keeps its resumable checkpoint for `out_path`."""
    out_path = Path(out_path)
    return out_path.with_name(out_path.name + ".ckpt")


def _step_seed(seed: int, step: int) -> int:
    return (int(seed) * 1_000_003 + int(step) * 7_919 + 17) % (2 ** 63)


# Fields that may change between an interrupted run and its resumption.
_RESUME_FREE_FIELDS = ("checkpoint_every", "log_every", "val_every")


def _resume_identity(metadata: Mapping[str, Any]) -> dict[str, Any]:
    config = {k: v for k, v in (metadata.get("config") or {}).items() if k not in _RESUME_FREE_FIELDS}
    return {"preset": metadata.get("preset"), "config": config,
            "dataset_size": (metadata.get("dataset") or {}).get("size")}


def _mean_losses(sums: dict[str, float], count: int, step: int) -> dict[str, float]:
    return {"iteration": step, **{k: v / count for k, v in sums.items()}}


def _validation_losses(model: torch.nn.Module, dataset: Any, config: PretrainConfig,
                       device: torch.device) -> dict[str, float]:
    """Mean losses over `dataset` (no flip, no gradients, fixed sampler seed). BatchNorm layers, if
    a preset has trainable ones, are put in eval mode so validation does not move their statistics."""
    sums: dict[str, float] = {}
    count = 0
    for module in model.modules():
        if isinstance(module, torch.nn.modules.batchnorm._BatchNorm):
            module.eval()
    with torch.no_grad():
        for start in range(0, len(dataset), config.batch_size):
            torch.manual_seed(_step_seed(config.seed, -1 - start))
            pairs = [training_pair(dataset[i], False, device)
                     for i in range(start, min(len(dataset), start + config.batch_size))]
            losses = model([p[0] for p in pairs], [p[1] for p in pairs])
            n = len(pairs)
            for name, value in losses.items():
                sums[name] = sums.get(name, 0.0) + float(value) * n
            sums["loss"] = sums.get("loss", 0.0) + float(sum(losses.values())) * n
            count += n
    model.train()
    return {k: v / max(count, 1) for k, v in sums.items()}


def pretrain(preset: str, dataset: Any, num_classes: int, out_path: str | os.PathLike,
             config: PretrainConfig | None = None, *, resume: bool = True, progress: bool = True,
             val_dataset: Any = None, weights_path: str | os.PathLike | None = None,
             preset_options: Mapping[str, Any] | None = None,
             classes: Mapping[int, str] | None = None, dataset_name: str | None = None,
             device: str | torch.device | None = None, **config_overrides: Any) -> Path:
    """Pre-train `preset` on a FEATURE-TASK and write a "pretrained" model file to `out_path`.

    dataset / val_dataset: indexable datasets of `fastsegm.data.Sample` (labels in 1..num_classes-1).
    num_classes: including background. config: a PretrainConfig (default: the tiny defaults);
    config_overrides: its fields by keyword (iterations=, epochs=, lr=, batch_size=, seed=, ...).
    resume: continue from `<out>.ckpt` when it exists (it must come from the same preset, config
    and dataset size); False starts over. weights_path / preset_options: passed to `build_preset`.
    classes / dataset_name: recorded in the metadata. device: default CUDA when available.
    The file's metadata: preset record (for `load_pretrained`), resolved config, seed, losses
    (averages every log_every steps), val_losses (at the end), val_curve (every val_every steps
    and at the end: {iteration, loss, <component>...}), train_seconds, provenance.
    Returns out_path. Raises ValueError for a bad config, a mismatched checkpoint, an empty
    dataset, a non-Sample item or a diverged (non-finite) loss.
    """
    from fastsegm.progress import tqdm

    from fastsegm import provenance

    out_path = Path(out_path)
    num_images = len(dataset)
    if num_images == 0:
        raise ValueError("pretrain: the training dataset is empty")
    base = config or PretrainConfig()
    config = PretrainConfig.from_mapping({**dataclasses.asdict(base), **config_overrides},
                                         "pretrain arguments").resolved(num_images)
    device = torch.device(device) if device is not None else torch.device(
        "cuda" if torch.cuda.is_available() else "cpu")
    options = dict(preset_options or {})
    metadata: dict[str, Any] = {
        "preset": preset_record(preset, num_classes, options),
        "config": dataclasses.asdict(config),
        "seed": config.seed,
        "dataset": {"name": dataset_name, "size": num_images,
                    "classes": {str(k): v for k, v in (classes or {}).items()} or None},
        "weights_path": str(weights_path) if weights_path is not None else None,
    }
    cuda_devices = [device.index if device.index is not None else torch.cuda.current_device()] \
        if device.type == "cuda" else []
    with torch.random.fork_rng(devices=cuda_devices):  # the caller's generator state is left alone
        torch.manual_seed(config.seed)  # the weight initialisation
        model, _ = build_preset(preset, num_classes, weights_path, **options)
        model.to(device).train()
        parameters = [p for p in model.parameters() if p.requires_grad]
        optimizer = torch.optim.AdamW(parameters, lr=config.lr, weight_decay=config.weight_decay)

        ckpt = checkpoint_path(out_path)
        start, losses, train_seconds, resumed_from, val_curve = 0, [], 0.0, [], []
        sums: dict[str, float] = {}  # the loss window being averaged, and its length
        window = 0
        if resume and ckpt.exists():
            saved = load_model_file(ckpt, expected_kind="pretrained")
            if _resume_identity(saved.metadata) != _resume_identity(metadata):
                raise ValueError(f"{ckpt}: checkpoint of another run (preset, config or dataset size "
                                 f"differ: {_resume_identity(saved.metadata)} vs {_resume_identity(metadata)}); "
                                 "delete it or pass resume=False (CLI: --no-resume)")
            model.load_state_dict(saved.prefixed(MODEL_PREFIX))
            optimizer_from_tensors(optimizer, saved.tensors, saved.metadata["optimizer"], str(ckpt))
            start = int(saved.metadata["iteration"])
            losses = list(saved.metadata.get("losses", []))
            train_seconds = float(saved.metadata.get("train_seconds", 0.0))
            resumed_from = list(saved.metadata.get("resumed_from", [])) + [start]
            val_curve = list(saved.metadata.get("val_curve", []))
            sums = dict(saved.metadata.get("loss_window", {}).get("sums", {}))
            window = int(saved.metadata.get("loss_window", {}).get("count", 0))
            log.info("resuming %s from step %d of %d (%s)", preset, start, config.iterations, ckpt)

        validating = val_dataset is not None and len(val_dataset) > 0

        def validate(step: int) -> dict[str, float]:
            """Mean validation losses after `step` steps, also added to the curve."""
            values = _validation_losses(model, val_dataset, config, device)
            if not val_curve or val_curve[-1]["iteration"] != step:
                val_curve.append({"iteration": step, **values})
            return values

        def save(step: int, final: bool) -> None:
            tensors = {MODEL_PREFIX + k: v for k, v in model.state_dict().items()}
            record = {**metadata, "iteration": step, "complete": final, "losses": losses,
                      "train_seconds": train_seconds, "resumed_from": resumed_from, "val_curve": val_curve}
            if final:
                record["val_losses"] = validate(step) if validating else None
                record["provenance"] = provenance.collect(record["config"], config.seed, device)
                save_model_file(out_path, "pretrained", tensors, record)
            else:
                record["loss_window"] = {"sums": sums, "count": window}
                optimizer_tensors, record["optimizer"] = optimizer_to_tensors(optimizer)
                save_model_file(ckpt, "pretrained", {**tensors, **optimizer_tensors}, record)

        order = EpochOrder(num_images, config.seed)
        bar = tqdm(total=config.iterations, initial=start, desc=f"pretrain {preset}", unit="step",
                   disable=not progress)
        for step in range(start, config.iterations):
            began = time.perf_counter()
            torch.manual_seed(_step_seed(config.seed, step))
            flips = torch.rand(config.batch_size, generator=torch.Generator().manual_seed(
                _step_seed(config.seed + 1, step))) < 0.5
            indices = order.batch(step, config.batch_size)
            pairs = [training_pair(dataset[i], bool(flip) and config.hflip, device)
                     for i, flip in zip(indices, flips)]
            for group in optimizer.param_groups:
                group["lr"] = learning_rate(config, step)
            loss_dict = model([p[0] for p in pairs], [p[1] for p in pairs])
            loss = sum(loss_dict.values())
            if not torch.isfinite(loss):
                raise ValueError(f"pretrain {preset}: non-finite loss at step {step} "
                                 f"({ {k: float(v) for k, v in loss_dict.items()} }); lower lr "
                                 f"({config.lr}) or lengthen the warm-up")
            optimizer.zero_grad(set_to_none=True)
            loss.backward()
            if config.grad_clip_norm is not None:
                torch.nn.utils.clip_grad_norm_(parameters, config.grad_clip_norm)
            optimizer.step()
            train_seconds += time.perf_counter() - began
            for name, value in loss_dict.items():
                sums[name] = sums.get(name, 0.0) + value.item()
            sums["loss"] = sums.get("loss", 0.0) + loss.item()
            window += 1
            done = step + 1
            if window == config.log_every or done == config.iterations:
                losses.append(_mean_losses(sums, window, done))
                bar.set_postfix(loss=f"{losses[-1]['loss']:.3f}")
                sums, window = {}, 0
            bar.update(1)
            if validating and config.val_every and done % config.val_every == 0 and done < config.iterations:
                validate(done)
            if done % config.checkpoint_every == 0 and done < config.iterations:
                save(done, final=False)
        bar.close()
        save(config.iterations, final=True)
        ckpt.unlink(missing_ok=True)
    return out_path


def losses_summary(losses: Sequence[Mapping[str, float]]) -> str:
    """'first -> last' total loss of a run's recorded loss windows (for logs and reports)."""
    if not losses:
        return "no losses recorded"
    return f"loss {losses[0]['loss']:.3f} (steps 1-{losses[0]['iteration']}) -> " \
           f"{losses[-1]['loss']:.3f} (to step {losses[-1]['iteration']})"

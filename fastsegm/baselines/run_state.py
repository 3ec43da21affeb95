"""Where a fine-tuning run stands, and its resumable checkpoint (a "finetuned" model file).

The checkpoint holds the model's and the optimizer's tensors, the best epoch's weights so far
(prefix `best/`), and as JSON the run's identity (what must not change on resume: baseline,
pretrained file, config, seed, shuffle, budgets, training images) and its `RunState`. The image
order of an epoch and the samplers' seeds depend only on (seed, epoch, step), so a resumed run
continues exactly where the interrupted one stopped.
"""

from __future__ import annotations

import dataclasses
import logging
from pathlib import Path
from typing import Any, Mapping

import torch
from torch import nn

from fastsegm.models.checkpoint import optimizer_from_tensors, optimizer_to_tensors
from fastsegm.models.model_file import MODEL_PREFIX, load_model_file, save_model_file

log = logging.getLogger(__name__)

BEST_PREFIX = "best/"
CHECKPOINT_NAME = "checkpoint.pt"
#: Config fields that may change between an interrupted run and its resumption.
RESUME_FREE_FIELDS = ("checkpoint_every",)


@dataclasses.dataclass
class RunState:
    """Progress of a run. step: optimizer steps done; epoch: epochs completed; train_seconds: the
    training clock (steps only); train_cpu_seconds: the process CPU time of those steps (None
    when resumed from a checkpoint that did not record it); threads: the most torch threads a
    step ran with; store_seconds / store_cpu_seconds: the stored-map pass (store_features);
    epoch_rows: one dict per completed epoch (epoch, iteration, train_seconds, train_cpu_seconds,
    loss, mAPs); best_epoch / best_score: the selected epoch so far; budgets_done: {budget:
    {train_seconds, train_cpu_seconds, iteration, images}}; one_epoch: the same for the one-epoch
    snapshot; loss_sum / loss_count: the running epoch's loss average; images_seen: images trained
    on; resumed_from: steps it was resumed at."""

    step: int = 0
    epoch: int = 0
    train_seconds: float = 0.0
    train_cpu_seconds: float | None = 0.0
    threads: int | None = None
    store_seconds: float | None = None
    store_cpu_seconds: float | None = None
    epoch_rows: list[dict[str, Any]] = dataclasses.field(default_factory=list)
    best_epoch: int | None = None
    best_score: float | None = None
    budgets_done: dict[str, dict[str, float]] = dataclasses.field(default_factory=dict)
    one_epoch: dict[str, float] | None = None
    loss_sum: float = 0.0
    loss_count: int = 0
    images_seen: int = 0
    resumed_from: list[int] = dataclasses.field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, values: Mapping[str, Any]) -> "RunState":
        """The state of a checkpoint's record; one written before CPU time was recorded has an
        unknown (None) CPU time once it has trained."""
        known = {f.name for f in dataclasses.fields(cls)}
        state = cls(**{k: v for k, v in values.items() if k in known})
        if "train_cpu_seconds" not in values and state.train_seconds > 0:
            state.train_cpu_seconds = None
        return state


def resume_identity(identity: Mapping[str, Any]) -> dict[str, Any]:
    """The part of a run's identity a checkpoint must match to be resumed."""
    config = {k: v for k, v in (identity.get("config") or {}).items() if k not in RESUME_FREE_FIELDS}
    return {**identity, "config": config}


def save_checkpoint(path: Path, model: nn.Module, optimizer: torch.optim.Optimizer, state: RunState,
                    identity: Mapping[str, Any], best: Mapping[str, torch.Tensor] | None) -> None:
    """Write the resumable checkpoint (atomically)."""
    tensors = {MODEL_PREFIX + k: v for k, v in model.state_dict().items()}
    optimizer_tensors, optimizer_record = optimizer_to_tensors(optimizer)
    tensors.update(optimizer_tensors)
    if best is not None:
        tensors.update({BEST_PREFIX + k: v for k, v in best.items()})
    save_model_file(path, "finetuned", tensors, {
        "checkpoint": True, "complete": False, "identity": dict(identity), "state": state.to_dict(),
        "optimizer": optimizer_record, "iteration": state.step, "epoch": state.epoch,
        "config": identity.get("config"), "seed": identity.get("seed")})


def checkpoint_state(path: Path) -> RunState:
    """The progress recorded in a checkpoint, without restoring anything. Raises ValueError naming
    the file when it is not a fine-tuning checkpoint."""
    saved = load_model_file(path, expected_kind="finetuned")
    if not saved.metadata.get("checkpoint"):
        raise ValueError(f"{path}: not a fine-tuning checkpoint")
    return RunState.from_dict(saved.metadata["state"])


def load_checkpoint(path: Path, model: nn.Module, optimizer: torch.optim.Optimizer,
                    identity: Mapping[str, Any]) -> tuple[RunState, dict[str, torch.Tensor] | None]:
    """Restore a checkpoint into `model` and `optimizer`; return (state, best weights or None).

    Raises ValueError naming the file when it belongs to another run (identity differs) or its
    tensors do not fit the model / optimizer.
    """
    saved = load_model_file(path, expected_kind="finetuned")
    if not saved.metadata.get("checkpoint"):
        raise ValueError(f"{path}: not a fine-tuning checkpoint")
    theirs, ours = resume_identity(saved.metadata.get("identity") or {}), resume_identity(identity)
    if theirs != ours:
        differ = sorted(k for k in set(theirs) | set(ours) if theirs.get(k) != ours.get(k))
        raise ValueError(f"{path}: checkpoint of another run ({', '.join(differ)} differ: "
                         f"{ {k: theirs.get(k) for k in differ} } vs { {k: ours.get(k) for k in differ} }); "
                         "delete it or pass --no-resume")
    try:
        model.load_state_dict(saved.prefixed(MODEL_PREFIX))
    except RuntimeError as exc:
        raise ValueError(f"{path}: the checkpoint's weights do not fit the model: {exc}") from None
    optimizer_from_tensors(optimizer, saved.tensors, saved.metadata["optimizer"], str(path))
    state = RunState.from_dict(saved.metadata["state"])
    state.resumed_from = list(state.resumed_from) + [state.step]
    best = saved.prefixed(BEST_PREFIX) or None
    log.info("resuming from %s at step %d (epoch %d, %.1f s trained)", path, state.step, state.epoch,
             state.train_seconds)
    return state, best

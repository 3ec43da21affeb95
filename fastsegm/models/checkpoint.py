"""Optimizer state as named tensors plus JSON, so training checkpoints are ordinary model files."""

from __future__ import annotations

from typing import Any, Mapping

import torch

OPTIMIZER_PREFIX = "optimizer/"


def optimizer_to_tensors(optimizer: torch.optim.Optimizer) -> tuple[dict[str, torch.Tensor], dict[str, Any]]:
    """Split `optimizer.state_dict()` into tensors `optimizer/<param index>/<key>` and a JSON record
    (param_groups and any non-tensor per-parameter state)."""
    state = optimizer.state_dict()
    tensors: dict[str, torch.Tensor] = {}
    other: dict[str, dict[str, Any]] = {}
    for index, parameter_state in state["state"].items():
        for key, value in parameter_state.items():
            if isinstance(value, torch.Tensor):
                tensors[f"{OPTIMIZER_PREFIX}{index}/{key}"] = value
            else:
                other.setdefault(str(index), {})[key] = value
    return tensors, {"param_groups": state["param_groups"], "non_tensor_state": other}


def optimizer_from_tensors(optimizer: torch.optim.Optimizer, tensors: Mapping[str, torch.Tensor],
                           record: Mapping[str, Any], source: str) -> None:
    """Restore what `optimizer_to_tensors` split. tensors: all of a file's tensors (others are
    ignored). Raises ValueError naming `source` when the state does not fit the optimizer."""
    state: dict[int, dict[str, Any]] = {}
    try:
        for name, value in tensors.items():
            if name.startswith(OPTIMIZER_PREFIX):
                index, key = name[len(OPTIMIZER_PREFIX):].split("/", 1)
                state.setdefault(int(index), {})[key] = value
        for index, values in (record.get("non_tensor_state") or {}).items():
            state.setdefault(int(index), {}).update(values)
        optimizer.load_state_dict({"state": state, "param_groups": list(record["param_groups"])})
    except (KeyError, ValueError, TypeError) as exc:
        raise ValueError(f"{source}: the optimizer state does not fit this optimizer: {exc}") from None

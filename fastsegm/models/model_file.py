"""One file format for every trained model: named tensors plus JSON metadata, no pickled objects.

Kinds: "pretrained" (FEATURE-TASK Mask R-CNN weights, also the resumable pre-training
checkpoints), "finetuned" (the Mask R-CNN baselines), "kernel_heads" (the fitted on-line modules).
On disk: `torch.save` of a plain dict {format, version, kind, metadata (a JSON string),
tensors (name -> tensor)}, read back with `torch.load(weights_only=True)`, which refuses anything
but tensors and plain containers: opening a model file cannot run code. Writes are atomic.
"""

from __future__ import annotations

import dataclasses
import json
import os
from pathlib import Path
from typing import Any, Iterable, Mapping

import torch

from fastsegm.atomic import atomic_path

FORMAT = "fastsegm-model-file"
FORMAT_VERSION = 1
KINDS = ("pretrained", "finetuned", "kernel_heads")
#: Prefix of a Mask R-CNN's state-dict entries inside "pretrained" / "finetuned" files.
MODEL_PREFIX = "model/"


@dataclasses.dataclass
class ModelFile:
    """The content of a model file: kind (one of KINDS), tensors (name -> CPU tensor), metadata."""

    kind: str
    tensors: dict[str, torch.Tensor]
    metadata: dict[str, Any]

    def prefixed(self, prefix: str) -> dict[str, torch.Tensor]:
        """The tensors whose names start with `prefix`, with the prefix removed."""
        return {name[len(prefix):]: t for name, t in self.tensors.items() if name.startswith(prefix)}


def _check_kind(kind: str, where: str) -> None:
    if kind not in KINDS:
        raise ValueError(f"{where}: unknown model-file kind {kind!r}; expected one of {KINDS}")


def _compact(tensor: torch.Tensor) -> torch.Tensor:
    """A CPU tensor that does not drag a larger storage along (torch.save writes whole storages)."""
    tensor = tensor.detach().cpu()
    if tensor.untyped_storage().nbytes() != tensor.numel() * tensor.element_size():
        tensor = tensor.clone()
    return tensor


def save_model_file(path: str | os.PathLike, kind: str, tensors: Mapping[str, torch.Tensor],
                    metadata: Mapping[str, Any]) -> Path:
    """Write a model file atomically.

    kind: one of KINDS. tensors: name -> tensor (moved to CPU; tensors sharing a storage stay
    shared). metadata: JSON-serialisable mapping (config, seed, provenance, ...).
    Returns the path. Raises ValueError for an unknown kind, a non-tensor value or metadata
    that JSON cannot encode.
    """
    path = Path(path)
    _check_kind(kind, str(path))
    for name, value in tensors.items():
        if not isinstance(name, str) or not isinstance(value, torch.Tensor):
            raise ValueError(f"{path}: tensors must map str -> Tensor; entry {name!r} is {type(value).__name__}")
    try:
        metadata_json = json.dumps(dict(metadata), allow_nan=True)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{path}: metadata is not JSON-serialisable: {exc}") from None
    payload = {
        "format": FORMAT,
        "version": FORMAT_VERSION,
        "kind": kind,
        "metadata": metadata_json,
        "tensors": {name: _compact(t) for name, t in tensors.items()},
    }
    with atomic_path(path) as tmp:
        torch.save(payload, tmp)
    return path


def load_model_file(path: str | os.PathLike,
                    expected_kind: str | Iterable[str] | None = None) -> ModelFile:
    """Read a model file onto the CPU.

    expected_kind: a kind or several; None accepts any. Raises FileNotFoundError when the file is
    missing, ValueError naming the file when it is corrupt or truncated, not a model file, of a
    newer format version, or of another kind.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"model file {path} does not exist")
    try:
        payload = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # torch raises RuntimeError, EOFError, UnpicklingError, ... by damage
        raise ValueError(f"{path}: cannot read the model file (corrupt or truncated?): "
                         f"{type(exc).__name__}: {exc}") from None
    if not isinstance(payload, dict) or payload.get("format") != FORMAT:
        raise ValueError(f"{path}: not a fastsegm model file (no format field {FORMAT!r}); "
                         "a plain torchvision state dict is read by fastsegm.models.weights")
    version = payload.get("version")
    if not isinstance(version, int) or version > FORMAT_VERSION:
        raise ValueError(f"{path}: model-file format version {version!r} is newer than this "
                         f"fastsegm reads ({FORMAT_VERSION})")
    kind = payload.get("kind")
    _check_kind(kind, str(path))
    if expected_kind is not None:
        expected = (expected_kind,) if isinstance(expected_kind, str) else tuple(expected_kind)
        if kind not in expected:
            wanted = repr(expected[0]) if len(expected) == 1 else f"one of {expected}"
            raise ValueError(f"{path}: holds a {kind!r} model, expected {wanted}")
    tensors = payload.get("tensors")
    if not isinstance(tensors, dict) or not all(isinstance(t, torch.Tensor) for t in tensors.values()):
        raise ValueError(f"{path}: the 'tensors' entry is not a dict of tensors")
    try:
        metadata = json.loads(payload.get("metadata", ""))
    except (TypeError, json.JSONDecodeError) as exc:
        raise ValueError(f"{path}: the metadata is not valid JSON: {exc}") from None
    if not isinstance(metadata, dict):
        raise ValueError(f"{path}: the metadata is not a JSON object")
    return ModelFile(kind=kind, tensors=tensors, metadata=metadata)

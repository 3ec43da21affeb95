"""`predict_split`: any trained model file + a split -> COCO results JSON (DESIGN.md step 6).

One entry point for both kinds of trained model, keyed on the model file's `kind`:
- "finetuned" (the Mask R-CNN baselines): the preset is rebuilt from the file's `preset` record
  and predicts with torchvision's own inference (fastsegm.baselines.inference);
- "kernel_heads" (Ours, Ours Serial, O-OS): the on-line modules are loaded with
  `fastsegm.heads.load_online_modules`, the pre-trained network they sit on is the "pretrained"
  model file their metadata names (KERNEL_HEADS_MODEL_KEYS; or the `pretrained` argument), and
  `fastsegm.heads.OnlinePredictor` predicts (On-line RPN unless the metadata says otherwise).
image_id = the 1-based line number of the image in the split file; every listed image is read
(train=False), so the ids match `fastsegm export-gt` of the same split.
"""

from __future__ import annotations

import logging
import os
from pathlib import Path
from typing import Any, Mapping

import torch

log = logging.getLogger(__name__)

#: Metadata keys of a "kernel_heads" file that may name its pre-trained model file, in the order
#: they are tried (the protocols write `pretrained_model`).
KERNEL_HEADS_MODEL_KEYS = ("pretrained_model", "pretrained", "model")


def load_finetuned(path: str | os.PathLike):
    """(model in eval mode on the CPU, taps, metadata) of a "finetuned" model file.

    Raises FileNotFoundError / ValueError naming the file (wrong kind, no preset record, a
    checkpoint rather than a finished model, weights that do not fit)."""
    from fastsegm.models.model_file import MODEL_PREFIX, load_model_file
    from fastsegm.models.presets import build_from_record

    model_file = load_model_file(path, expected_kind="finetuned")
    metadata = model_file.metadata
    if metadata.get("checkpoint"):
        raise ValueError(f"{path}: is a resumable fine-tuning checkpoint, not a finished model "
                         "(resume `fastsegm finetune` to finish it)")
    if "preset" not in metadata:
        raise ValueError(f"{path}: metadata has no 'preset' record; cannot rebuild the network")
    model, taps = build_from_record(metadata["preset"], str(path))
    try:
        model.load_state_dict(model_file.prefixed(MODEL_PREFIX))
    except RuntimeError as exc:
        raise ValueError(f"{path}: the weights do not fit preset {metadata['preset']}: {exc}") from None
    return model.eval(), taps, metadata


def _pretrained_of(modules_metadata: Mapping[str, Any], path: Path, pretrained: Any) -> Path:
    if pretrained is not None:
        return Path(pretrained)
    for key in KERNEL_HEADS_MODEL_KEYS:
        value = modules_metadata.get(key)
        if isinstance(value, str) and value:
            candidate = Path(value)
            # A relative path is taken as written (from the working directory), then beside the file.
            if not candidate.is_absolute() and not candidate.exists() and (path.parent / candidate).exists():
                candidate = path.parent / candidate
            return candidate
    raise ValueError(f"{path}: the kernel_heads metadata names no pre-trained model file (none of "
                     f"{list(KERNEL_HEADS_MODEL_KEYS)}); pass it explicitly (CLI: --pretrained FILE)")


def _uses_online_rpn(modules: Any) -> bool:
    metadata = modules.metadata or {}
    if "use_online_rpn" in metadata:
        return bool(metadata["use_online_rpn"])
    method = (metadata.get("meta") or {}).get("method")
    if method == "oos":
        return False  # O-OS keeps the pre-trained RPN (SPEC.md s6)
    return modules.rpn is not None


def load_predictor(model_path: str | os.PathLike, device: torch.device,
                   pretrained: str | os.PathLike | None = None) -> tuple[Any, str]:
    """(predictor with `.predict(images)`, kind) for a "finetuned" or "kernel_heads" model file."""
    from fastsegm.models.model_file import load_model_file

    path = Path(model_path)
    kind = load_model_file(path).kind
    if kind == "finetuned":
        from fastsegm.baselines.inference import FinetunedPredictor

        model, _taps, _metadata = load_finetuned(path)
        return FinetunedPredictor(model.to(device)), kind
    if kind == "kernel_heads":
        from fastsegm.heads import OnlinePredictor, load_online_modules
        from fastsegm.models import load_pretrained

        modules = load_online_modules(path, require=("detection",))
        model, taps, _metadata = load_pretrained(_pretrained_of(modules.metadata or {}, path, pretrained))
        return OnlinePredictor(model.to(device), taps, modules, use_online_rpn=_uses_online_rpn(modules)), kind
    raise ValueError(f"{path}: a {kind!r} model file cannot predict; expected 'finetuned' or 'kernel_heads'")


def predict_split(model_path: str | os.PathLike, dataset: Any, root: str | os.PathLike,
                  split_file: str | os.PathLike, out_json: str | os.PathLike,
                  device: str | torch.device | None = None, progress: bool = True,
                  pretrained: str | os.PathLike | None = None, batch_size: int = 1) -> dict[str, Any]:
    """Predict every image of a split and write COCO results JSON (atomically).

    model_path: a "finetuned" or "kernel_heads" model file. dataset: manifest name, path or
    Manifest; root: the dataset folder; split_file: the list. device: default CUDA when available.
    pretrained: the pre-trained model file under kernel heads, when their metadata does not name it.
    Returns {"kind", "images", "detections"}. Raises FileNotFoundError / ValueError naming the
    file for a missing or unusable model, split or dataset.
    """
    from fastsegm.baselines.validation import predict_records
    from fastsegm.data import open_split, write_predictions

    device = torch.device(device) if device is not None else torch.device(
        "cuda" if torch.cuda.is_available() else "cpu")
    split = open_split(dataset, root, split_file, train=False, progress=progress)
    predictor, kind = load_predictor(model_path, device, pretrained)
    records = predict_records(predictor, split, device, batch_size, progress,
                              desc=f"predict {Path(split_file).name}")
    write_predictions(out_json, records)
    log.info("%s: %d detections on %d images (%s model %s)", out_json, len(records), len(split), kind,
             model_path)
    return {"kind": kind, "images": len(split), "detections": len(records)}

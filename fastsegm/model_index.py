"""The index of a training folder: `models.json`, one entry per model file in it (torch-free).

`fastsegm train --out DIR` and `fastsegm finetune --out DIR` end by writing DIR/models.json,
after every model file it lists exists; `fastsegm predict --models DIR/models.json` predicts all
of them in one process, and the workflow reads it to name each model's predictions and metrics::

    {"kind": "fastsegm.models_index", "version": 1,
     "models": [{"name": "model_nB2", "file": "model_nB2.pt", "model_kind": "kernel_heads",
                 "meta": {RunMeta fields}}, ...]}

name: the file's stem (unique in the folder); file: its name relative to DIR; model_kind:
"kernel_heads" (the protocols) or "finetuned" (the Mask R-CNN baselines); meta: its RunMeta.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any, Iterable, Mapping

from fastsegm.atomic import write_json
from fastsegm.provenance import RunMeta

INDEX_NAME = "models.json"
INDEX_KIND = "fastsegm.models_index"
INDEX_VERSION = 1
MODEL_KINDS = ("kernel_heads", "finetuned")
ENTRY_KEYS = ("name", "file", "model_kind", "meta")



def budget_label(budget: float) -> str:
    """File-name form of a time budget in seconds (model `budget_{label}s`): 5 -> "5", 2.5 -> "2.5"."""
    return f"{float(budget):g}"

def index_path(out_dir: str | os.PathLike) -> Path:
    """DIR/models.json."""
    return Path(out_dir) / INDEX_NAME


def model_entry(out_dir: str | os.PathLike, model_file: str | os.PathLike, model_kind: str,
                meta: RunMeta | Mapping[str, Any]) -> dict[str, Any]:
    """The index entry of `model_file` (a file inside `out_dir`): name = its stem.

    Raises ValueError when the file is not inside `out_dir` or the kind is unknown.
    """
    out_dir, model_file = Path(out_dir), Path(model_file)
    try:
        relative = model_file.resolve().relative_to(out_dir.resolve())
    except ValueError:
        raise ValueError(f"model file {model_file} is not inside the folder {out_dir} it is indexed in") from None
    if model_kind not in MODEL_KINDS:
        raise ValueError(f"{model_file}: model_kind {model_kind!r}; expected one of {list(MODEL_KINDS)}")
    meta = meta.to_dict() if isinstance(meta, RunMeta) else RunMeta.from_dict(meta).to_dict()
    return {"name": model_file.stem, "file": relative.as_posix(), "model_kind": model_kind, "meta": meta}


def _check_entries(entries: list[Any], where: Path, out_dir: Path) -> list[dict[str, Any]]:
    checked, names = [], set()
    for position, entry in enumerate(entries):
        at = f"{where}: models[{position}]"
        if not isinstance(entry, dict):
            raise ValueError(f"{at}: expected an object, got {type(entry).__name__}")
        missing = [key for key in ENTRY_KEYS if key not in entry]
        if missing:
            raise ValueError(f"{at}: missing key(s) {missing}; every entry has {list(ENTRY_KEYS)}")
        for key in ("name", "file"):
            if not isinstance(entry[key], str) or not entry[key]:
                raise ValueError(f"{at}: {key} = {entry[key]!r}: expected a non-empty string")
        if Path(entry["file"]).is_absolute() or ".." in Path(entry["file"]).parts:
            raise ValueError(f"{at}: file {entry['file']!r} must be a path inside {out_dir}")
        if entry["name"] in names:
            raise ValueError(f"{at}: name {entry['name']!r} is listed twice")
        names.add(entry["name"])
        if entry["model_kind"] not in MODEL_KINDS:
            raise ValueError(f"{at}: model_kind {entry['model_kind']!r}; expected one of {list(MODEL_KINDS)}")
        if not isinstance(entry["meta"], dict):
            raise ValueError(f"{at}: meta must be an object of RunMeta fields")
        try:
            meta = RunMeta.from_dict(entry["meta"]).to_dict()
        except (TypeError, ValueError) as exc:
            raise ValueError(f"{at}: meta: {exc}") from None
        if not (out_dir / entry["file"]).is_file():
            raise FileNotFoundError(f"{at}: model file {out_dir / entry['file']} does not exist")
        checked.append({"name": entry["name"], "file": entry["file"], "model_kind": entry["model_kind"],
                        "meta": meta})
    return checked


def write_models_index(out_dir: str | os.PathLike, entries: Iterable[Mapping[str, Any]]) -> Path:
    """Write DIR/models.json atomically (after checking every entry, and that its file exists).

    entries: dicts of ENTRY_KEYS (see `model_entry`). Returns the index path. Raises ValueError /
    FileNotFoundError as `read_models_index` does, before anything is written.
    """
    out_dir = Path(out_dir)
    path = index_path(out_dir)
    checked = _check_entries([dict(e) for e in entries], path, out_dir)
    write_json(path, {"kind": INDEX_KIND, "version": INDEX_VERSION, "models": checked})
    return path


def read_models_index(path: str | os.PathLike) -> list[dict[str, Any]]:
    """The entries of a models.json, each with `path` added (the model file, beside the index).

    Raises FileNotFoundError for a missing index or listed model file; ValueError naming the file
    and the problem for bad JSON, another kind or version, a missing key or a bad value.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"models index {path} does not exist (written by `fastsegm train` / "
                                "`fastsegm finetune` at the end of a run)")
    try:
        with open(path, encoding="utf-8") as handle:
            data = json.load(handle)
    except json.JSONDecodeError as exc:
        raise ValueError(f"{path}: not valid JSON ({exc})") from None
    if not isinstance(data, dict):
        raise ValueError(f"{path}: expected a JSON object, got {type(data).__name__}")
    for key in ("kind", "version", "models"):
        if key not in data:
            raise ValueError(f"{path}: missing key {key!r}; a models index has kind, version and models")
    if data["kind"] != INDEX_KIND:
        raise ValueError(f"{path}: kind {data['kind']!r}; expected {INDEX_KIND!r}")
    if data["version"] != INDEX_VERSION:
        raise ValueError(f"{path}: version {data['version']!r}; this fastsegm reads version {INDEX_VERSION}")
    if not isinstance(data["models"], list):
        raise ValueError(f"{path}: models must be a list, got {type(data['models']).__name__}")
    entries = _check_entries(data["models"], path, path.parent)
    return [{**entry, "path": path.parent / entry["file"]} for entry in entries]

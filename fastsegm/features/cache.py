"""The on-disk feature cache: sharded tensor files plus a JSON manifest.

Layout of a cache folder:
  manifest.json         format, version, the extraction config, per-shard records (file, image
                        range, sha256, bytes, rows per tensor, seconds), tensor dtypes and
                        trailing shapes, classes, timing, complete flag
  shard_00000.pt ...    `torch.save` of a flat dict name -> tensor (no other objects: it loads
                        with `weights_only=True`)

Tensor names are `<part>.<field>`: parts `image` (index, id), `gt` (image, label), `rpn`
(features, row_image, location, pos_row/type/target, neg_row/type, optional reg_*), `detection`
(features, row_image, box in the resized frame, pos_row/class/target, neg_row/class, buffer_row,
optional reg_row/class/target when the positives are the GT boxes only),
`segmentation` (features, row_image, class, instance, pixel = y * s + x, positive).
A field ending in `_row` holds row indices into the same part's `features`, local to its shard
(or to its image while one image's record is built); `concat_records` shifts them when it joins
records, so one function serves shard assembly and cache loading.

Writes are atomic (shard first, then the manifest that lists it), so an interrupted extraction
leaves only complete shards behind and resumes after the last one listed.
"""

from __future__ import annotations

import dataclasses
import hashlib
import io
import json
from pathlib import Path
from typing import Any

import torch

from fastsegm.atomic import atomic_open, write_json

MANIFEST_NAME = "manifest.json"
CACHE_FORMAT = "fastsegm-feature-cache"
CACHE_VERSION = 1


def shard_name(index: int) -> str:
    return f"shard_{index:05d}.pt"


def _cat_rows(tensors: list[torch.Tensor]) -> torch.Tensor:
    non_empty = [t for t in tensors if t.shape[0] > 0]
    if not non_empty:
        return tensors[0]
    # Empty pieces may lack the trailing shape (a part with no rows in an image): leave them out.
    return torch.cat(non_empty) if len(non_empty) > 1 else non_empty[0]


def concat_records(records: list[dict[str, torch.Tensor]]) -> dict[str, torch.Tensor]:
    """Join records (per-image or per-shard dicts) row-wise, shifting `*_row` indices.

    Each `<part>.<field>_row` tensor of record j is offset by the number of `<part>.features`
    rows in records 0..j-1. Returns one dict with every key of any record.
    """
    pieces: dict[str, list[torch.Tensor]] = {}
    offsets: dict[str, int] = {}
    for record in records:
        for key, value in record.items():
            part = key.split(".", 1)[0]
            if key.endswith("_row") and offsets.get(part, 0):
                value = value + offsets[part]
            pieces.setdefault(key, []).append(value)
        for key, value in record.items():
            if key.endswith(".features"):
                part = key.split(".", 1)[0]
                offsets[part] = offsets.get(part, 0) + int(value.shape[0])
    return {key: _cat_rows(values) for key, values in pieces.items()}


def _sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def write_shard(directory: Path, index: int, tensors: dict[str, torch.Tensor]) -> dict[str, Any]:
    """Write one shard atomically; returns its manifest record (file, sha256, bytes, rows)."""
    buffer = io.BytesIO()
    torch.save({k: v.contiguous() for k, v in tensors.items()}, buffer)
    data = buffer.getvalue()
    name = shard_name(index)
    with atomic_open(directory / name, "wb") as handle:
        handle.write(data)
    return {"file": name, "sha256": _sha256(data), "bytes": len(data),
            "rows": {k: int(v.shape[0]) for k, v in tensors.items()}}


def read_shard(directory: Path, record: dict[str, Any], verify: bool = True) -> dict[str, torch.Tensor]:
    """Load one shard; raises ValueError naming the file when it is missing or corrupt."""
    path = directory / record["file"]
    if not path.is_file():
        raise ValueError(f"feature cache {directory}: shard {path.name} listed in {MANIFEST_NAME} is missing")
    data = path.read_bytes()
    if verify and _sha256(data) != record["sha256"]:
        raise ValueError(f"feature cache {directory}: shard {path.name} is corrupt (sha256 "
                         f"{_sha256(data)[:12]}... != {record['sha256'][:12]}... in {MANIFEST_NAME}); "
                         "delete the cache folder and extract again")
    try:
        tensors = torch.load(io.BytesIO(data), map_location="cpu", weights_only=True)
    except Exception as exc:  # an unreadable file is the same failure as a bad checksum
        raise ValueError(f"feature cache {directory}: shard {path.name} cannot be read: {exc}") from None
    if not isinstance(tensors, dict):
        raise ValueError(f"feature cache {directory}: shard {path.name} does not hold a tensor dict")
    return tensors


def json_normal(value: Any) -> Any:
    """`value` as it reads back from JSON (tuples become lists), for exact config comparisons."""
    return json.loads(json.dumps(value))


@dataclasses.dataclass
class CacheManifest:
    """What a cache folder holds. `config` is everything the sampled content depends on.

    shards: per-shard records {file, images: [start, end), sha256, bytes, rows, labels, seconds,
    cpu_seconds, threads} (the last two absent in caches written before they were recorded).
    tensors: name -> {"dtype", "shape"} with shape[0] the total rows over all shards.
    classes: the target task's class ids (given, or the labels seen) once complete.
    timing: {"phase", "seconds", "n_images", "device", "cpu_seconds", "threads"} of the
    extraction (summed over resumes; CPU time and threads None in older caches).
    """

    directory: Path
    config: dict[str, Any]
    shards: list[dict[str, Any]] = dataclasses.field(default_factory=list)
    tensors: dict[str, dict[str, Any]] = dataclasses.field(default_factory=dict)
    classes: list[int] | None = None
    timing: dict[str, Any] = dataclasses.field(default_factory=dict)
    complete: bool = False
    provenance: dict[str, Any] | None = None

    @property
    def num_images(self) -> int:
        return int(self.config["num_images"])

    @property
    def quota(self) -> int:
        return int(self.config["quota"])

    @property
    def images_done(self) -> int:
        return int(self.shards[-1]["images"][1]) if self.shards else 0

    @property
    def seconds(self) -> float:
        return float(sum(s.get("seconds", 0.0) for s in self.shards))

    @property
    def cpu_seconds(self) -> float | None:
        """Process CPU time of the pass, summed over shards; None if a shard lacks it (written
        before CPU time was recorded)."""
        values = [s.get("cpu_seconds") for s in self.shards]
        return None if not values or any(v is None for v in values) else float(sum(values))

    @property
    def threads(self) -> int | None:
        """The most torch threads a shard ran with; None if no shard records it."""
        values = [s["threads"] for s in self.shards if s.get("threads") is not None]
        return max(values) if values else None

    @property
    def total_bytes(self) -> int:
        return int(sum(s["bytes"] for s in self.shards))

    @property
    def bytes_per_image(self) -> float:
        return self.total_bytes / max(self.images_done, 1)

    def rows(self, name: str) -> int:
        """Total rows of tensor `name` over all shards (0 if absent)."""
        return int(sum(s["rows"].get(name, 0) for s in self.shards))

    def add_timing(self, timer: Any) -> None:
        """Add the extraction's phase to a `fastsegm.timing.PhaseTimer` (phase, seconds, n_images,
        CPU seconds and threads where recorded)."""
        if not self.timing:
            raise ValueError(f"feature cache {self.directory} has no timing (extraction incomplete)")
        timer.add(self.timing["phase"], self.timing["seconds"], self.timing["n_images"],
                  self.timing.get("cpu_seconds"), self.timing.get("threads"))

    def to_dict(self) -> dict[str, Any]:
        return {"format": CACHE_FORMAT, "version": CACHE_VERSION, "complete": self.complete,
                "config": self.config, "classes": self.classes, "timing": self.timing,
                "tensors": self.tensors, "shards": self.shards, "provenance": self.provenance}

    def save(self) -> None:
        write_json(self.directory / MANIFEST_NAME, self.to_dict())

    def add_shard(self, record: dict[str, Any], tensors: dict[str, torch.Tensor]) -> None:
        """Append a written shard's record and fold its tensors into `tensors` (dtype, shape)."""
        self.shards.append(record)
        for name, value in tensors.items():
            entry = self.tensors.get(name)
            # A shard without rows of a tensor may store it without its trailing shape.
            if entry is None or (value.shape[0] and entry["shape"][1:] != list(value.shape[1:])):
                entry = {"dtype": str(value.dtype).replace("torch.", ""), "shape": [0, *value.shape[1:]]}
                self.tensors[name] = entry
            entry["shape"][0] = self.rows(name)

    @classmethod
    def load(cls, directory: str | Path) -> "CacheManifest":
        """Read `directory/manifest.json`; FileNotFoundError / ValueError name the problem."""
        directory = Path(directory)
        path = directory / MANIFEST_NAME
        if not path.is_file():
            raise FileNotFoundError(f"feature cache {directory}: no {MANIFEST_NAME} (not extracted yet?)")
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
        except json.JSONDecodeError as exc:
            raise ValueError(f"feature cache {path}: not valid JSON: {exc}") from None
        if data.get("format") != CACHE_FORMAT or data.get("version") != CACHE_VERSION:
            raise ValueError(f"feature cache {path}: format {data.get('format')!r} version "
                             f"{data.get('version')!r}, expected {CACHE_FORMAT!r} version {CACHE_VERSION}")
        return cls(directory, data["config"], data["shards"], data["tensors"], data.get("classes"),
                   data.get("timing", {}), bool(data["complete"]), data.get("provenance"))

    def check_config(self, config: dict[str, Any]) -> None:
        """Raise ValueError naming the cache and every setting that differs from `config`."""
        wanted = json_normal(config)
        differences = [f"{key}: {self.config.get(key)!r} in the cache, {wanted.get(key)!r} requested"
                       for key in sorted(set(wanted) | set(self.config))
                       if self.config.get(key) != wanted.get(key)]
        if differences:
            raise ValueError(f"feature cache {self.directory} was extracted with another configuration "
                             f"({'; '.join(differences)}); use another folder or extract again "
                             "without resuming")

    def verify(self) -> None:
        """Check that every listed shard exists and matches its checksum (ValueError names it)."""
        for record in self.shards:
            read_shard(self.directory, record, verify=True)


def remove_cache_files(directory: Path) -> None:
    """Delete a cache's manifest and shard files (only files this module names)."""
    for path in [directory / MANIFEST_NAME, *directory.glob("shard_[0-9][0-9][0-9][0-9][0-9].pt")]:
        if path.is_file():
            path.unlink()


def load_cache(directory: str | Path, verify: bool = True,
               parts: tuple[str, ...] | None = None) -> tuple[CacheManifest, dict[str, torch.Tensor]]:
    """Load a complete cache: its manifest and all shards joined (`concat_records`).

    parts: keep only these parts' tensors (plus `image` and `gt`); None keeps all.
    Raises FileNotFoundError (no manifest) or ValueError (incomplete, missing or corrupt shard,
    each named).
    """
    manifest = CacheManifest.load(directory)
    if not manifest.complete:
        raise ValueError(f"feature cache {manifest.directory} is incomplete "
                         f"({manifest.images_done}/{manifest.num_images} images): resume the extraction")
    keep = None if parts is None else {"image", "gt", *parts}
    shards = []
    for record in manifest.shards:
        tensors = read_shard(manifest.directory, record, verify)
        if keep is not None:
            tensors = {k: v for k, v in tensors.items() if k.split(".", 1)[0] in keep}
        shards.append(tensors)
    return manifest, concat_records(shards)

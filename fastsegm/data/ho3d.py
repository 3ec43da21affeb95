"""HO-3D v2 layout (`train/<SEQ>/{rgb,seg,meta}`): sequences, object masks, one frame -> Sample.

Rules (docs/data_formats.md#ho-3d-v2): the object mask is the rendered segmentation resized to
the rgb size (bilinear) with blue channel >= the manifest's `mask_threshold` (100); the box is its
tight box; the class is the sequence name's alphabetic prefix, matched exactly. A frame with an empty mask has no
object (kept in evaluation, dropped in training by the dataset). Split lines are `{SEQ}/{fid:04d}`.
"""

from __future__ import annotations

import os
import pickle
import re
from pathlib import Path
from typing import Any

import numpy as np

from fastsegm.data.image_files import image_size, read_channel, read_rgb
from fastsegm.data.manifest import Manifest
from fastsegm.data.sample import Sample, boxes_from_masks

_LINE = re.compile(r"^([A-Za-z0-9_-]+)/(\d+)$")
_PREFIX = re.compile(r"^([A-Za-z]+)")


def ho3d_line(sequence: str, fid: int) -> str:
    """The split line of one HO-3D frame: `{SEQ}/{fid:04d}`."""
    return f"{sequence}/{fid:04d}"


def parse_ho3d_line(line: str) -> tuple[str, int] | None:
    """`'ABF10/0042'` -> ('ABF10', 42); None if the line is not in that format."""
    match = _LINE.match(line)
    return (match.group(1), int(match.group(2))) if match else None


def sequence_class(manifest: Manifest, sequence: str) -> int:
    """Class id of a sequence from its alphabetic prefix ('SMu41' -> 'SMu' -> 025_mug).

    The prefix is matched exactly ('SM' and 'SMu' are different objects), never as a substring.
    Raises ValueError naming the sequence for an unknown prefix.
    """
    match = _PREFIX.match(sequence)
    prefixes = manifest.section["prefix_classes"]
    prefix = match.group(1) if match else ""
    if prefix not in prefixes:
        raise ValueError(f"sequence {sequence!r}: unknown class prefix {prefix!r} "
                         f"(manifest {manifest.name} knows {', '.join(sorted(prefixes))})")
    return manifest.class_ids[prefixes[prefix]]


def read_meta(path: str | os.PathLike) -> dict[str, Any]:
    """Load a meta pickle (written by Python 2, hence encoding='latin1').

    Raises FileNotFoundError if missing, ValueError naming the file if it cannot be unpickled
    or is not a dict.
    """
    path = Path(path)
    try:
        with open(path, "rb") as handle:
            meta = pickle.load(handle, encoding="latin1")
    except FileNotFoundError:
        raise FileNotFoundError(f"{path}: meta pickle is missing") from None
    except Exception as exc:  # unpickling can raise almost anything on a damaged file
        raise ValueError(f"{path}: unreadable pickle: {type(exc).__name__}: {exc}") from None
    if not isinstance(meta, dict):
        raise ValueError(f"{path}: meta pickle must hold a dict, got {type(meta).__name__}")
    return meta


class Ho3dSequence:
    """One sequence folder: frame list and first-frame size, each read on first use and cached."""

    def __init__(self, folder: Path):
        self.folder = Path(folder)
        self.name = self.folder.name
        self._frames: list[int] | None = None
        self._frame_set: frozenset[int] | None = None
        self.reference: tuple[tuple[int, int], Path] | None = None

    def rgb_path(self, fid: int) -> Path:
        return self.folder / "rgb" / f"{fid:04d}.png"

    def seg_path(self, fid: int) -> Path:
        return self.folder / "seg" / f"{fid:04d}.jpg"

    def meta_path(self, fid: int) -> Path:
        return self.folder / "meta" / f"{fid:04d}.pkl"

    def check_folders(self) -> None:
        """Raises FileNotFoundError naming the sequence folder if rgb/, seg/ or meta/ is missing."""
        for sub, hint in (("rgb", ""), ("seg", " (unpack HO3D_v2_segmentations_rendered.zip "
                                                "into the dataset)"), ("meta", "")):
            if not (self.folder / sub).is_dir():
                raise FileNotFoundError(f"{self.folder}: sequence folder has no {sub}/{hint}")

    def frame_ids(self) -> list[int]:
        """Ids of the frames in `rgb/` (`<digits>.png`), ascending; no image is opened."""
        if self._frames is None:
            self.check_folders()
            self._frames = sorted(int(n[:-4]) for n in os.listdir(self.folder / "rgb")
                                  if n.endswith(".png") and n[:-4].isdigit())
        return self._frames

    def has_frame(self, fid: int) -> bool:
        if self._frame_set is None:
            self._frame_set = frozenset(self.frame_ids())
        return fid in self._frame_set

    def reference_size(self) -> tuple[tuple[int, int], Path]:
        """((width, height), path) of the first frame: the size every frame must have."""
        if self.reference is None:
            frames = self.frame_ids()
            if not frames:
                raise FileNotFoundError(f"{self.folder / 'rgb'}: no .png frames")
            first = self.rgb_path(frames[0])
            self.reference = (image_size(first), first)
        return self.reference


class Ho3dReader:
    """Reads frames of an HO-3D v2 root (`<root>/<train_dir>/<SEQ>`) as Samples."""

    def __init__(self, manifest: Manifest, root: str | Path):
        self.manifest = manifest
        self.root = Path(root)
        self.folder = self.root / manifest.section["train_dir"]
        self.threshold = int(manifest.section["mask_threshold"])
        self._sequences: dict[str, Ho3dSequence] = {}

    def sequence(self, name: str) -> Ho3dSequence:
        """The sequence folder `name`. Raises FileNotFoundError if it does not exist."""
        if name not in self._sequences:
            folder = self.folder / name
            if not folder.is_dir():
                raise FileNotFoundError(f"{folder}: sequence folder not found")
            self._sequences[name] = Ho3dSequence(folder)
        return self._sequences[name]

    def parse_line(self, line: str) -> tuple[str, int] | None:
        return parse_ho3d_line(line)

    def sequence_of(self, key: tuple[str, int]) -> str:
        """The video a frame belongs to: its sequence (`BX14`)."""
        return key[0]

    def missing(self, key: tuple[str, int]) -> str | None:
        """Why the frame of a split line cannot be read (no sequence, no such frame), or None."""
        name, fid = key
        try:
            sequence = self.sequence(name)
            present = sequence.has_frame(fid)
        except FileNotFoundError as exc:
            return str(exc)
        return None if present else f"{sequence.rgb_path(fid)}: frame is missing"

    def object_mask(self, sequence: Ho3dSequence, fid: int, size: tuple[int, int]) -> np.ndarray:
        """(H, W) bool object mask of a frame at `size` = (width, height) of its rgb image."""
        blue = read_channel(sequence.seg_path(fid), "B", size=size)
        return blue >= self.threshold

    def is_empty(self, key: tuple[str, int]) -> bool:
        """Whether the frame's object mask is empty (reads the rgb header and the seg file only)."""
        name, fid = key
        sequence = self.sequence(name)
        sequence.check_folders()
        size = image_size(sequence.rgb_path(fid))
        return not self.object_mask(sequence, fid, size).any()

    def read(self, key: tuple[str, int], image_id: int, file_name: str) -> tuple[Sample, int]:
        """Read one frame. Returns (sample with 0 or 1 instance, 0 instances skipped).

        Raises FileNotFoundError / ValueError naming the file for a missing folder or file, a
        damaged image or pickle, an unknown prefix, an objName that contradicts the prefix, or an
        image size that differs from the sequence's first frame.
        """
        name, fid = key
        return self.read_frame(self.sequence(name), fid, image_id, file_name)

    def read_frame(self, sequence: Ho3dSequence, fid: int, image_id: int, file_name: str
                   ) -> tuple[Sample, int]:
        """`read` for a given sequence folder (the validator walks folders, not split lines)."""
        name = sequence.name
        sequence.check_folders()
        try:
            label = sequence_class(self.manifest, name)
        except ValueError as exc:
            raise ValueError(f"{sequence.folder}: {exc}") from None
        meta = read_meta(sequence.meta_path(fid))
        obj_name = meta.get("objName")
        expected = self.manifest.classes[label]
        if isinstance(obj_name, str) and obj_name != expected:
            raise ValueError(f"{sequence.meta_path(fid)}: objName {obj_name!r} contradicts the "
                             f"class {expected!r} of the sequence prefix of {name!r}")
        rgb_path = sequence.rgb_path(fid)
        image = read_rgb(rgb_path)
        height, width = image.shape[:2]
        (ref_w, ref_h), ref_path = sequence.reference_size()
        if (width, height) != (ref_w, ref_h):
            raise ValueError(f"{rgb_path}: image is {width}x{height} but the sequence's images "
                             f"are {ref_w}x{ref_h} (as {ref_path.name})")
        mask = self.object_mask(sequence, fid, (width, height))
        masks = mask[None].view(np.uint8) if mask.any() else np.zeros((0, height, width), np.uint8)
        labels = np.full(len(masks), label, dtype=np.int64)
        sample = Sample(image=image, boxes=boxes_from_masks(masks), labels=labels, masks=masks,
                        image_id=image_id, file_name=file_name, source=str(rgb_path))
        return sample, 0

"""BOP layout (YCB-Video `train_real` / `test`): scene folders, their annotations, one frame -> Sample.

Layout and rules: docs/data_formats.md#bop-ycb-video. The mask of an instance is its *visible*
mask (`mask_visib/{im:06d}_{gt:06d}.png`, 0/255); the box is the tight box of that mask; an
instance with no visible pixel (`px_count_visib == 0`, `bbox_visib == [-1, -1, -1, -1]`, or an
empty mask file) is skipped and counted. Split lines are `{scene:06d} {im:06d}`.
"""

from __future__ import annotations

import logging
import os
import re
from pathlib import Path

import numpy as np

from fastsegm.data.image_files import image_size, read_mask, read_rgb
from fastsegm.data.json_files import read_json
from fastsegm.data.manifest import Manifest
from fastsegm.data.sample import Sample, boxes_from_masks

log = logging.getLogger(__name__)

_LINE = re.compile(r"^(\d+) (\d+)$")


def bop_line(scene: int, im: int) -> str:
    """The split line of one BOP frame: `{scene:06d} {im:06d}`."""
    return f"{scene:06d} {im:06d}"


def parse_bop_line(line: str) -> tuple[int, int] | None:
    """`'000048 000001'` -> (48, 1); None if the line is not in that format."""
    match = _LINE.match(line)
    return (int(match.group(1)), int(match.group(2))) if match else None


def scene_ids(folder: Path) -> list[int]:
    """Ids of the scene folders (all-digit names) under `folder`, ascending."""
    return sorted(int(p.name) for p in folder.iterdir() if p.is_dir() and p.name.isdigit())


class BopScene:
    """One scene folder: its frame list and annotations, each loaded on first use and cached.

    Only what the readers need is kept per frame (obj_ids, visibility), so that the annotations of
    all 92 YCB-Video scenes fit in little memory.
    """

    def __init__(self, folder: Path, image_ext: str = "png"):
        self.folder = Path(folder)
        self.image_ext = image_ext
        self.gt_path = self.folder / "scene_gt.json"
        self.info_path = self.folder / "scene_gt_info.json"
        self._frames: list[int] | None = None
        self._frame_set: frozenset[int] | None = None
        self._gt: dict[str, list] | None = None
        self._info: dict[str, list] | None = None
        self.reference: tuple[tuple[int, int], Path] | None = None

    @property
    def scene_id(self) -> int:
        return int(self.folder.name)

    def rgb_path(self, im: int) -> Path:
        return self.folder / "rgb" / f"{im:06d}.{self.image_ext}"

    def mask_path(self, im: int, gt: int) -> Path:
        return self.folder / "mask_visib" / f"{im:06d}_{gt:06d}.png"

    def frame_ids(self) -> list[int]:
        """Ids of the frames in `rgb/` (files `<digits>.<image_ext>`), ascending; no image is opened.

        Raises FileNotFoundError if the scene has no `rgb/` folder.
        """
        if self._frames is None:
            rgb = self.folder / "rgb"
            if not rgb.is_dir():
                raise FileNotFoundError(f"{rgb}: scene has no rgb/ folder")
            suffix = f".{self.image_ext}"
            self._frames = sorted(int(p[: -len(suffix)]) for p in os.listdir(rgb)
                                  if p.endswith(suffix) and p[: -len(suffix)].isdigit())
        return self._frames

    def has_frame(self, im: int) -> bool:
        """Whether `rgb/` holds frame `im` (a set lookup: split files have thousands of lines)."""
        if self._frame_set is None:
            self._frame_set = frozenset(self.frame_ids())
        return im in self._frame_set

    def reference_size(self) -> tuple[tuple[int, int], Path]:
        """((width, height), path) of the scene's first frame: the size every frame must have."""
        if self.reference is None:
            frames = self.frame_ids()
            if not frames:
                raise FileNotFoundError(f"{self.folder / 'rgb'}: no .{self.image_ext} frames")
            first = self.rgb_path(frames[0])
            self.reference = (image_size(first), first)
        return self.reference

    def load_annotations(self) -> None:
        """Parse scene_gt.json and scene_gt_info.json (done on first use by `instances`).

        Raises FileNotFoundError / ValueError naming the file if either is missing, malformed or
        not a mapping.
        """
        gt = read_json(self.gt_path)
        info = read_json(self.info_path)
        for path, content in ((self.gt_path, gt), (self.info_path, info)):
            if not isinstance(content, dict):
                raise ValueError(f"{path}: expected a mapping image id -> instance list, "
                                 f"got {type(content).__name__}")
        # Keep obj_ids and visibility only: the poses and boxes are not used.
        self._gt = {key: _obj_ids(value) for key, value in gt.items()}
        self._info = {key: _visibility(value) for key, value in info.items()}

    def annotated_frames(self) -> set[int]:
        """Frame ids that scene_gt.json has an entry for."""
        if self._gt is None:
            self.load_annotations()
        return {int(key) for key in self._gt if key.isdigit()}

    def instances(self, im: int) -> tuple[list, list[bool]]:
        """(obj_ids, visible flags) of frame `im`, checked against each other.

        Raises ValueError naming the file if the frame is absent from either JSON, if the lists
        differ in length, or if an entry has no integer obj_id.
        """
        if self._gt is None:
            self.load_annotations()
        key = str(im)
        if key not in self._gt:
            raise ValueError(f"{self.gt_path}: no entry for image '{key}' "
                             f"(frame {self.rgb_path(im).name} exists)")
        if key not in self._info:
            raise ValueError(f"{self.info_path}: no entry for image '{key}' "
                             f"that {self.gt_path.name} lists")
        obj_ids, visible = self._gt[key], self._info[key]
        if obj_ids is None:
            raise ValueError(f"{self.gt_path}: image '{key}': expected a list of instances")
        if visible is None:
            raise ValueError(f"{self.info_path}: image '{key}': expected a list of instances")
        if len(obj_ids) != len(visible):
            raise ValueError(
                f"{self.gt_path}: image '{key}' lists {len(obj_ids)} instances but "
                f"{self.info_path} lists {len(visible)}: the two files must list the same instances")
        for gt, obj_id in enumerate(obj_ids):
            if not isinstance(obj_id, int) or isinstance(obj_id, bool):
                raise ValueError(f"{self.gt_path}: image '{key}' instance {gt}: "
                                 f"obj_id must be an integer, got {obj_id!r}")
        return obj_ids, visible


def _obj_ids(value) -> list | None:
    if not isinstance(value, list):
        return None
    return [entry.get("obj_id") if isinstance(entry, dict) else None for entry in value]


def _visibility(value) -> list[bool] | None:
    if not isinstance(value, list):
        return None
    flags = []
    for entry in value:
        entry = entry if isinstance(entry, dict) else {}
        count = entry.get("px_count_visib")
        box = entry.get("bbox_visib")
        hidden = (count is not None and count <= 0) or (box is not None and list(box) == [-1] * 4)
        flags.append(not hidden)
    return flags


class BopReader:
    """Reads frames of a BOP dataset root as Samples.

    manifest: a 'bop' manifest; root: the dataset folder (holding train_dir and test_dir);
    prefer_train: which folder a scene id is looked up in first (a split line names a scene, not
    its folder; YCB-Video's scene ids are disjoint, so this only matters for datasets whose
    train and test scene ids overlap).
    """

    def __init__(self, manifest: Manifest, root: str | Path, prefer_train: bool = False):
        self.manifest = manifest
        self.root = Path(root)
        section = manifest.section
        dirs = [section["train_dir"], section["test_dir"]]
        self.dirs = [self.root / d for d in (dirs if prefer_train else dirs[::-1])]
        self._scenes: dict[int, BopScene] = {}

    def scene(self, scene_id: int) -> BopScene:
        """The scene folder with this id. Raises FileNotFoundError naming the folders searched."""
        if scene_id not in self._scenes:
            found = [d / f"{scene_id:06d}" for d in self.dirs if (d / f"{scene_id:06d}").is_dir()]
            if not found:
                raise FileNotFoundError(
                    f"scene {scene_id:06d} not found in {' or '.join(map(str, self.dirs))}")
            if len(found) > 1:
                log.warning("scene %06d exists in %s; reading %s", scene_id,
                            " and ".join(map(str, found)), found[0])
            self._scenes[scene_id] = BopScene(found[0], self.manifest.section["image_ext"])
        return self._scenes[scene_id]

    def parse_line(self, line: str) -> tuple[int, int] | None:
        return parse_bop_line(line)

    def sequence_of(self, key: tuple[int, int]) -> str:
        """The video a frame belongs to: its scene id (`000048`)."""
        return f"{key[0]:06d}"

    def missing(self, key: tuple[int, int]) -> str | None:
        """Why the frame of a split line cannot be read (no scene, no such frame), or None."""
        scene_id, im = key
        try:
            scene = self.scene(scene_id)
            present = scene.has_frame(im)
        except FileNotFoundError as exc:
            return str(exc)
        if not present:
            return f"{scene.rgb_path(im)}: frame is missing"
        return None

    def read(self, key: tuple[int, int], image_id: int, file_name: str) -> tuple[Sample, int]:
        """Read one frame. Returns (sample, number of invisible instances skipped).

        Raises FileNotFoundError / ValueError naming the file for a missing or damaged image or
        mask, an unknown obj_id, annotation files that disagree, or a size that differs from the
        scene's first frame.
        """
        scene_id, im = key
        return self.read_frame(self.scene(scene_id), im, image_id, file_name)

    def read_frame(self, scene: BopScene, im: int, image_id: int, file_name: str
                   ) -> tuple[Sample, int]:
        """`read` for a given scene folder (the validator walks folders, not split lines)."""
        obj_ids, visible = scene.instances(im)
        rgb_path = scene.rgb_path(im)
        image = read_rgb(rgb_path)
        height, width = image.shape[:2]
        (ref_w, ref_h), ref_path = scene.reference_size()
        if (width, height) != (ref_w, ref_h):
            raise ValueError(f"{rgb_path}: image is {width}x{height} but the scene's images are "
                             f"{ref_w}x{ref_h} (as {ref_path.name})")
        classes = self.manifest.classes
        for gt, obj_id in enumerate(obj_ids):
            if obj_id not in classes:
                raise ValueError(f"{scene.gt_path}: image '{im}' instance {gt}: unknown obj_id "
                                 f"{obj_id} (manifest {self.manifest.name} has ids "
                                 f"{min(classes)}..{max(classes)})")
        candidates = [gt for gt, is_visible in enumerate(visible) if is_visible]
        skipped = len(obj_ids) - len(candidates)
        # One (N, H, W) block filled in place: no per-instance copies, no stacking.
        block = np.empty((len(candidates), height, width), dtype=bool)
        labels, kept = [], 0
        for gt in candidates:
            read_mask(scene.mask_path(im, gt), out=block[kept])
            if block[kept].any():
                labels.append(obj_ids[gt])
                kept += 1
            else:  # an empty mask file: invisible after all
                skipped += 1
        mask_array = block[:kept].view(np.uint8)
        sample = Sample(image=image, boxes=boxes_from_masks(mask_array),
                        labels=np.asarray(labels, dtype=np.int64), masks=mask_array,
                        image_id=image_id, file_name=file_name, source=str(rgb_path))
        return sample, skipped


"""A split list over a dataset folder as a torch Dataset of Samples, for every on-disk format.

Construction reads the split file and lists folders (no image is opened), so that a wrong line
fails at once with the file and line number. With `train=True` the training skip rules apply:
HO-3D frames whose object mask is empty are dropped; that check has to decode every listed seg
file, so it runs once, on the first call that needs the kept frames (`len`, `image_ids`,
`num_skipped`, indexing), and is cached. Invisible instances are always skipped and counted.
"""

from __future__ import annotations

import logging
import os
from pathlib import Path

import torch.utils.data

from fastsegm.data.bop import BopReader
from fastsegm.data.coco import CocoReader
from fastsegm.data.ho3d import Ho3dReader
from fastsegm.data.manifest import Manifest, load_manifest
from fastsegm.data.sample import Sample

log = logging.getLogger(__name__)

#: How many unreadable split lines one error message lists.
MAX_LISTED = 5


def make_reader(manifest: Manifest, root: str | Path, train: bool = False):
    """The reader of a manifest's format: BopReader, Ho3dReader or CocoReader."""
    if manifest.format == "bop":
        return BopReader(manifest, root, prefer_train=train)
    if manifest.format == "ho3d":
        return Ho3dReader(manifest, root)
    return CocoReader(manifest, root)


def read_split_file(path: str | os.PathLike) -> list[str]:
    """The lines of a split file (trailing blank lines ignored).

    Raises FileNotFoundError if missing, ValueError naming the file and line for a blank line
    inside the list (it would shift every later image id).
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise FileNotFoundError(f"{path}: split file is missing") from None
    lines = [line.strip() for line in text.splitlines()]
    while lines and not lines[-1]:
        lines.pop()
    for number, line in enumerate(lines, start=1):
        if not line:
            raise ValueError(f"{path}: line {number} is blank (image ids are line numbers)")
    return lines


class SplitDataset(torch.utils.data.Dataset):
    """Samples of the frames a split file lists; `image_id` = 1-based line number.

    manifest: the dataset manifest (name, path or Manifest); root: the dataset folder;
    split_file: the list (lines in the format's line format); train: apply the training skip
    rules; progress: show a progress bar during the HO-3D empty-mask scan.

    Attributes: lines (the split file's lines), image_ids (line numbers kept, in order),
    num_skipped (frames dropped by the training rules), skipped_instances (invisible / empty
    instances skipped by the samples read so far in this process).
    Raises ValueError / FileNotFoundError naming the split file and the lines that are malformed
    or name a missing scene, sequence or frame.
    """

    def __init__(self, manifest: Manifest | str, root: str | os.PathLike,
                 split_file: str | os.PathLike, train: bool = False, progress: bool = True):
        self.manifest = load_manifest(manifest)
        self.root = Path(root)
        self.split_file = Path(split_file)
        self.train = train
        self.progress = progress
        self.lines = read_split_file(self.split_file)
        self.reader = make_reader(self.manifest, self.root, train=train)
        self.keys = [self._parse(number, line) for number, line in enumerate(self.lines, 1)]
        self._check_present()
        self.skipped_instances = 0
        self._kept: list[int] | None = None
        self._dropped = 0
        spec = self.manifest.splits.get("train", {})
        self.drop_empty = train and self.manifest.format == "ho3d" and spec.get("drop_empty", True)
        if not self.drop_empty:
            self._kept = list(range(1, len(self.lines) + 1))

    def _parse(self, number: int, line: str):
        key = self.reader.parse_line(line)
        if key is None:
            expected = {"bop": "'{scene:06d} {im:06d}'", "ho3d": "'{SEQ}/{fid:04d}'"}.get(
                self.manifest.format) or self.reader.line_format
            raise ValueError(f"{self.split_file}: line {number} {line!r} is not {expected}")
        return key

    def _check_present(self) -> None:
        problems = []
        for number, (line, key) in enumerate(zip(self.lines, self.keys), start=1):
            why = self.reader.missing(key)
            if why is not None:
                problems.append(f"line {number} {line!r}: {why}")
        if problems:
            listed = "; ".join(problems[:MAX_LISTED])
            more = f" (and {len(problems) - MAX_LISTED} more)" if len(problems) > MAX_LISTED else ""
            raise FileNotFoundError(f"{self.split_file}: {len(problems)} lines name data that "
                                    f"does not exist under {self.root}: {listed}{more}")

    def _scan_empty(self) -> None:
        from fastsegm.progress import tqdm

        kept = []
        numbers = range(1, len(self.lines) + 1)
        for number in tqdm(numbers, desc=f"empty masks {self.split_file.name}", unit="frame",
                           disable=not self.progress, leave=False, stage=True):
            if self.reader.is_empty(self.keys[number - 1]):
                log.debug("%s line %d %s: empty object mask, dropped", self.split_file, number,
                          self.lines[number - 1])
            else:
                kept.append(number)
        self._dropped = len(self.lines) - len(kept)
        self._kept = kept
        log.info("%s: dropped %d of %d frames with an empty object mask (training rule), %d kept",
                 self.split_file, self._dropped, len(self.lines), len(kept))

    @property
    def image_ids(self) -> list[int]:
        """1-based line numbers of the frames this dataset yields, in split order."""
        if self._kept is None:
            self._scan_empty()
        return self._kept

    @property
    def num_skipped(self) -> int:
        """Number of listed frames dropped by the training rules (0 when train=False)."""
        if self._kept is None:
            self._scan_empty()
        return self._dropped

    def __len__(self) -> int:
        return len(self.image_ids)

    def __getitem__(self, index: int) -> Sample:
        return self.read_line(self.image_ids[index])

    def sequence_of(self, image_id: int) -> str | None:
        """The video (BOP scene, HO-3D sequence) of split line `image_id`, None for a format whose
        images are independent (COCO)."""
        return self.reader.sequence_of(self.keys[image_id - 1])

    def read_line(self, image_id: int) -> Sample:
        """The sample of split line `image_id` (1-based), whether or not the training rules keep it."""
        if not 1 <= image_id <= len(self.lines):
            raise IndexError(f"{self.split_file}: no line {image_id} (it has {len(self.lines)})")
        line = self.lines[image_id - 1]
        sample, skipped = self.reader.read(self.keys[image_id - 1], image_id, line)
        if skipped:
            self.skipped_instances += skipped
            log.debug("%s line %d: skipped %d invisible instances", self.split_file, image_id,
                      skipped)
        return sample


def open_split(dataset: Manifest | str, root: str | os.PathLike, split_file: str | os.PathLike,
               train: bool = False, progress: bool = True) -> SplitDataset:
    """A SplitDataset over `split_file` of the dataset at `root` (see SplitDataset)."""
    return SplitDataset(dataset, root, split_file, train=train, progress=progress)

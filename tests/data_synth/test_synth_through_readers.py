"""The micro synthetic sets read through the project's own readers and split rules."""

from __future__ import annotations

import json

import numpy as np
import pytest

from fastsegm.data import (boxes_from_masks, export_gt, load_manifest, open_split, validate_dataset,
                           write_splits)
from fastsegm.data.synth import catalogue as cat

# split sizes at the micro scale (see fastsegm/data/synth/scales.py)
EXPECTED = {
    "synth_feature": {"train": 24, "val": 24, "test": 24},
    "synth_ycbv": {"train": 10, "val": 40, "test": 6},
    "synth_ho3d": {"train": 13, "val": 4, "test": 15},
}


@pytest.fixture(scope="module")
def split_dir(micro_root, tmp_path_factory):
    out = tmp_path_factory.mktemp("synth_splits")
    counts = {name: write_splits(name, micro_root / name, out / name) for name in EXPECTED}
    assert counts == EXPECTED
    return out


@pytest.mark.filterwarnings("ignore::DeprecationWarning")  # pycocotools' decode under numpy 2
@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_samples_have_consistent_masks_boxes_and_labels(micro_root, split_dir, name):
    manifest = load_manifest(name)
    skipped = 0
    for split in ("train", "test"):
        dataset = open_split(name, micro_root / name, split_dir / name / f"{split}.txt",
                             train=split == "train", progress=False)
        for sample in dataset:
            width, height = sample.width, sample.height
            assert sample.image.shape == (height, width, 3) and sample.image.std() > 5
            assert len(sample.labels) >= 1
            assert set(sample.labels.tolist()) <= set(manifest.classes)
            np.testing.assert_array_equal(sample.boxes, boxes_from_masks(sample.masks))
            assert (sample.masks.reshape(len(sample.labels), -1).sum(1) >= 1).all()
        skipped += dataset.skipped_instances
        if name == "synth_ho3d" and split == "train":
            assert dataset.num_skipped == 1 and len(dataset) == 12  # BX10/0000: object not yet in view
    if name == "synth_ycbv":
        assert skipped > 0  # the hidden instances of the first scenes


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_validate_finds_no_problem(micro_root, name):
    assert validate_dataset(name, micro_root / name, progress=False) == []


# The video each test image comes from: the BOP scene, the HO-3D sequence; COCO images have none.
TEST_VIDEOS = {"synth_feature": None, "synth_ycbv": ["000048", "000049"],
               "synth_ho3d": sorted(cat.HO3D_TEST_SEQUENCES)}


@pytest.mark.parametrize("name", sorted(TEST_VIDEOS))
def test_exported_ground_truth_names_each_images_video(micro_root, split_dir, name, tmp_path):
    export_gt(name, micro_root / name, split_dir / name / "test.txt", tmp_path / "gt.json", progress=False)
    images = json.loads((tmp_path / "gt.json").read_text())["images"]
    videos = [image.get("sequence") for image in images]
    if TEST_VIDEOS[name] is None:
        assert set(videos) == {None}
    else:
        assert sorted(set(videos)) == TEST_VIDEOS[name]
        # A split line starts with its video: `000048 000001`, `BX14/0000`.
        assert all(image["file_name"].startswith(image["sequence"]) for image in images)

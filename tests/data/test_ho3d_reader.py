"""HO-3D reader: seg resized bilinear then blue >= 100, class by exact prefix, empty-mask rule."""

import logging

import numpy as np
import pytest
from PIL import Image

from fastsegm.data import boxes_from_masks, load_manifest, open_split
from fastsegm.data.ho3d import read_meta, sequence_class


def reference_mask(seg_path, size, threshold=100):
    """Slow reference: resize the whole RGB segmentation, then threshold its blue channel."""
    seg = Image.open(seg_path).convert("RGB").resize(size, Image.Resampling.BILINEAR)
    return np.asarray(seg)[:, :, 2] >= threshold


def test_mask_is_the_resized_blue_channel_and_box_its_tight_box(ho3d_root, tmp_path, writers):
    split = writers.write_lines(tmp_path / "test.txt", ["ABF10/0000", "SMu1/0004", "SM2/0002"])
    dataset = open_split("ho3d", ho3d_root, split)
    classes = load_manifest("ho3d").class_ids
    expected_labels = [classes["021_bleach_cleanser"], classes["025_mug"],
                       classes["006_mustard_bottle"]]
    for index, line in enumerate(dataset.lines):
        sample = dataset[index]
        sequence, fid = line.split("/")
        seg = ho3d_root / "train" / sequence / "seg" / f"{fid}.jpg"
        expected = reference_mask(seg, (writers.W, writers.H))
        assert sample.image.shape == (writers.H, writers.W, 3)
        assert sample.masks.shape == (1, writers.H, writers.W)
        np.testing.assert_array_equal(sample.masks[0], expected)
        np.testing.assert_array_equal(sample.boxes, boxes_from_masks(sample.masks))
        assert sample.labels.tolist() == [expected_labels[index]]
        # The red hand is never part of the object.
        assert not sample.masks[0][16:20, 20:28].any()


@pytest.mark.parametrize("sequence, expected", [
    ("SM2", "006_mustard_bottle"), ("SMu41", "025_mug"), ("SiS1", "004_sugar_box"),
    ("SS1", "004_sugar_box"), ("ShSu10", "004_sugar_box"), ("ND2", "035_power_drill"),
    ("GPMF10", "010_potted_meat_can"),
])
def test_class_is_the_exact_alphabetic_prefix(sequence, expected):
    manifest = load_manifest("ho3d")
    assert manifest.classes[sequence_class(manifest, sequence)] == expected


def test_prefix_is_not_matched_as_a_substring():
    manifest = load_manifest("ho3d")
    with pytest.raises(ValueError, match="sequence 'SMuX3': unknown class prefix 'SMuX'"):
        sequence_class(manifest, "SMuX3")


def test_training_drops_empty_masks_counts_and_logs_them(tmp_path, writers, caplog):
    root = writers.make_ho3d(tmp_path / "ho3d", sequences={"BB10": 4, "MC1": 3},
                             empty={"BB10": (1, 3), "MC1": (0,)})
    lines = [f"BB10/{f:04d}" for f in range(4)] + [f"MC1/{f:04d}" for f in range(3)]
    split = writers.write_lines(tmp_path / "train.txt", lines)
    with caplog.at_level(logging.INFO, logger="fastsegm.data.dataset"):
        train = open_split("ho3d", root, split, train=True, progress=False)
        assert train.num_skipped == 3
    assert train.image_ids == [1, 3, 6, 7] and len(train) == 4
    assert [train[i].image_id for i in range(4)] == [1, 3, 6, 7]
    assert all(len(train[i].labels) == 1 for i in range(4))
    assert "dropped 3 of 7 frames with an empty object mask" in caplog.text
    # Evaluation keeps every listed frame; an empty one has no instance.
    test = open_split("ho3d", root, split, train=False)
    assert len(test) == 7 and test.num_skipped == 0
    assert test[1].masks.shape == (0, writers.H, writers.W) and test[1].labels.shape == (0,)


def test_empty_mask_scan_is_lazy_and_runs_once(tmp_path, writers, monkeypatch):
    root = writers.make_ho3d(tmp_path / "ho3d", sequences={"BB10": 3}, empty={"BB10": (2,)})
    split = writers.write_lines(tmp_path / "t.txt", ["BB10/0000", "BB10/0001", "BB10/0002"])
    from fastsegm.data.ho3d import Ho3dReader

    calls = []
    original = Ho3dReader.is_empty
    monkeypatch.setattr(Ho3dReader, "is_empty",
                        lambda self, key: calls.append(key) or original(self, key))
    dataset = open_split("ho3d", root, split, train=True, progress=False)
    assert calls == []
    assert len(dataset) == 2 and dataset.num_skipped == 1 and dataset.image_ids == [1, 2]
    assert len(calls) == 3


def test_meta_pickles_are_read_as_python2_latin1(tmp_path, writers):
    path = tmp_path / "0000.pkl"
    writers.write_meta(path, "011_banana")
    assert read_meta(path) == {"objName": "011_banana", "note": "caf\xe9", "camMat": None}


def test_objname_that_contradicts_the_prefix_is_an_error(tmp_path, writers):
    root = writers.make_ho3d(tmp_path / "ho3d", sequences={"BB10": 1})
    meta = root / "train" / "BB10" / "meta" / "0000.pkl"
    writers.write_meta(meta, "025_mug")
    dataset = open_split("ho3d", root, writers.write_lines(tmp_path / "t.txt", ["BB10/0000"]))
    with pytest.raises(ValueError, match=r"0000\.pkl: objName '025_mug' contradicts"):
        dataset[0]


def test_reader_never_assumes_640x480(tmp_path, writers):
    root = tmp_path / "ho3d"
    writers.write_ho3d_sequence(root / "train" / "MC4", 2, "003_cracker_box", size=(48, 20))
    dataset = open_split("ho3d", root, writers.write_lines(tmp_path / "t.txt", ["MC4/0001"]))
    sample = dataset[0]
    assert sample.masks.shape == (1, 20, 48)
    seg = root / "train" / "MC4" / "seg" / "0001.jpg"
    np.testing.assert_array_equal(sample.masks[0], reference_mask(seg, (48, 20)))

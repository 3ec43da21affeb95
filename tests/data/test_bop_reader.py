"""BOP reader: visible masks, the one box rule, invisible instances skipped and counted."""

import numpy as np
import pytest
import torch

from fastsegm.data import boxes_from_masks, open_split


def test_sample_masks_boxes_and_labels_follow_the_bop_rules(tmp_path, writers):
    root = tmp_path / "bop"
    scene = root / "test" / "000048"
    one_px_wide = writers.rect_mask(7, 3, 8, 9)
    writers.write_bop_scene(scene, {1: [(4, writers.rect_mask(2, 4, 12, 10)), (21, None),
                                        (13, one_px_wide)]})
    split = writers.write_lines(tmp_path / "test.txt", ["000048 000001"])
    dataset = open_split("ycbv", root, split)
    sample = dataset[0]
    assert sample.image_id == 1 and sample.file_name == "000048 000001"
    assert sample.source == str(scene / "rgb" / "000001.png")
    assert sample.image.shape == (writers.H, writers.W, 3) and sample.image.dtype == np.uint8
    np.testing.assert_array_equal(sample.labels, [4, 13])  # the hidden obj 21 is skipped
    assert sample.masks.dtype == np.uint8 and set(np.unique(sample.masks)) == {0, 1}
    np.testing.assert_array_equal(sample.masks[1], one_px_wide)
    # Continuous box: x2 = max col + 1, so the one-pixel-wide object has width 1.
    np.testing.assert_array_equal(sample.boxes, [[2, 4, 12, 10], [7, 3, 8, 9]])
    np.testing.assert_array_equal(sample.boxes, boxes_from_masks(sample.masks))
    assert dataset.skipped_instances == 1
    np.testing.assert_array_equal(sample.image, writers.rgb_image(48 * 0 + 1))


def test_invisible_instances_need_no_mask_file_and_empty_masks_are_skipped(tmp_path, writers):
    root = tmp_path / "bop"
    scene = writers.write_bop_scene(root / "test" / "000050", {
        3: [(1, None), (2, writers.rect_mask(0, 0, 4, 4)), (3, writers.rect_mask(5, 5, 6, 6))]})
    (scene / "mask_visib" / "000003_000000.png").unlink()  # px_count_visib == 0: never read
    # An instance whose info claims pixels but whose mask file is empty: skipped too.
    import json

    info = json.loads((scene / "scene_gt_info.json").read_text())
    info["3"][1]["px_count_visib"] = 16
    info["3"][2]["px_count_visib"] = 1
    (scene / "scene_gt_info.json").write_text(json.dumps(info))
    from PIL import Image

    Image.fromarray(np.zeros((writers.H, writers.W), np.uint8)).save(
        scene / "mask_visib" / "000003_000001.png")
    dataset = open_split("ycbv", root, writers.write_lines(tmp_path / "s.txt", ["000050 000003"]))
    sample = dataset[0]
    np.testing.assert_array_equal(sample.labels, [3])
    np.testing.assert_array_equal(sample.boxes, [[5, 5, 6, 6]])
    assert dataset.skipped_instances == 2


def test_frame_without_visible_instance_is_kept_with_zero_instances(tmp_path, writers):
    root = tmp_path / "bop"
    writers.write_bop_scene(root / "train_real" / "000002", {7: [(1, None)]})
    dataset = open_split("ycbv", root, writers.write_lines(tmp_path / "t.txt", ["000002 000007"]),
                         train=True)
    sample = dataset[0]
    assert len(dataset) == 1 and dataset.num_skipped == 0
    assert sample.masks.shape == (0, writers.H, writers.W) and sample.boxes.shape == (0, 4)
    image, target = sample.to_torchvision()
    assert target["boxes"].shape == (0, 4) and target["labels"].dtype == torch.int64


def test_torchvision_targets_agree_with_masks(bop_root, tmp_path, writers):
    split = writers.write_lines(tmp_path / "train.txt", ["000000 000001", "000001 000004"])
    dataset = open_split("ycbv", bop_root, split, train=True)
    assert dataset.image_ids == [1, 2] and len(dataset) == 2
    for index in range(len(dataset)):
        image, target = dataset[index].to_torchvision()
        assert image.shape == (3, writers.H, writers.W) and image.dtype == torch.float32
        assert 0 <= float(image.min()) and float(image.max()) <= 1
        masks = target["masks"].numpy()
        np.testing.assert_array_equal(target["boxes"].numpy(), boxes_from_masks(masks))
        assert int(target["image_id"]) == index + 1


def test_scene_lookup_prefers_the_folder_of_the_split_kind(tmp_path, writers):
    root = tmp_path / "bop"
    writers.write_bop_scene(root / "train_real" / "000005", {1: [(1, writers.rect_mask(0, 0, 3, 3))]})
    writers.write_bop_scene(root / "test" / "000005", {1: [(2, writers.rect_mask(0, 0, 5, 5))]})
    split = writers.write_lines(tmp_path / "s.txt", ["000005 000001"])
    assert open_split("ycbv", root, split, train=True)[0].labels.tolist() == [1]
    assert open_split("ycbv", root, split, train=False)[0].labels.tolist() == [2]


def test_construction_opens_no_image(bop_root, tmp_path, writers, monkeypatch):
    import PIL.Image

    def refuse(*args, **kwargs):
        raise AssertionError("an image was opened")

    monkeypatch.setattr(PIL.Image, "open", refuse)
    split = writers.write_lines(tmp_path / "s.txt", ["000000 000001", "000048 000002"])
    dataset = open_split("ycbv", bop_root, split, train=True)
    assert len(dataset) == 2 and dataset.lines[1] == "000048 000002"
    with pytest.raises(AssertionError, match="an image was opened"):
        dataset[0]

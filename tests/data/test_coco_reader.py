"""COCO reader: polygons and RLE decoded, box from the mask, crowds skipped, lines = file names."""

import numpy as np
import pytest

from fastsegm.data import boxes_from_masks, open_split
from fastsegm.data.coco import decode_segmentation


def test_polygon_rle_crowd_and_unannotated_images(coco_root, coco_manifest, tmp_path, writers):
    split = writers.write_lines(tmp_path / "s.txt", ["img_1.png", "img_0.png", "img_2.png"])
    dataset = open_split(coco_manifest, coco_root, split)
    rle_sample, polygon_sample, empty_sample = (dataset[i] for i in range(3))
    assert rle_sample.image_id == 1 and rle_sample.file_name == "img_1.png"
    np.testing.assert_array_equal(rle_sample.labels, [2])  # the crowd annotation is skipped
    np.testing.assert_array_equal(rle_sample.masks[0], writers.rect_mask(20, 4, 28, 9))
    np.testing.assert_array_equal(rle_sample.boxes, [[20, 4, 28, 9]])
    assert dataset.skipped_instances == 1
    np.testing.assert_array_equal(polygon_sample.labels, [1])
    np.testing.assert_array_equal(polygon_sample.boxes, boxes_from_masks(polygon_sample.masks))
    assert empty_sample.masks.shape == (0, writers.H, writers.W)
    np.testing.assert_array_equal(polygon_sample.image, writers.rgb_image(0))


def test_uncompressed_rle_decodes():
    mask = decode_segmentation({"size": [3, 4], "counts": [1, 2, 9]}, 3, 4)
    assert mask.sum() == 2 and mask[1, 0] and mask[2, 0]


@pytest.mark.parametrize("segmentation, message", [
    ([[1, 2, 3]], "polygons"),
    ({"size": [5, 5], "counts": "abc"}, "RLE size"),
    ("nonsense", "segmentation must be"),
])
def test_bad_segmentations_are_rejected(segmentation, message):
    with pytest.raises(ValueError, match=message):
        decode_segmentation(segmentation, 24, 32)


def test_split_line_naming_an_unknown_file_is_an_error(coco_root, coco_manifest, tmp_path, writers):
    split = writers.write_lines(tmp_path / "s.txt", ["img_0.png", "img_9.png"])
    with pytest.raises(FileNotFoundError) as error:
        open_split(coco_manifest, coco_root, split)
    assert "s.txt" in str(error.value) and "line 2 'img_9.png'" in str(error.value)
    assert "annotations.json: no image with file_name 'img_9.png'" in str(error.value)

"""Damaged data (docs/data_formats.md#bad-data): each fault is one clear error that names the file."""

import json

import numpy as np
import pytest
from PIL import Image

from fastsegm.data import open_split, validate_dataset


def truncate(path):
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])


def bop_sample(tmp_path, writers, line="000048 000002"):
    root = writers.make_bop(tmp_path / "bop")
    return root, root / "test" / "000048", writers.write_lines(tmp_path / "s.txt", [line])


def read_error(dataset, kind=(ValueError, FileNotFoundError)):
    with pytest.raises(kind) as error:
        dataset[0]
    return str(error.value)


def test_missing_png_named_at_construction_and_at_read(tmp_path, writers):
    root, scene, split = bop_sample(tmp_path, writers)
    dataset = open_split("ycbv", root, split)
    (scene / "rgb" / "000002.png").unlink()
    assert f"{scene / 'rgb' / '000002.png'}: image file is missing" in read_error(dataset)
    with pytest.raises(FileNotFoundError) as error:
        open_split("ycbv", root, split)
    assert str(split) in str(error.value) and str(scene / "rgb" / "000002.png") in str(error.value)


def test_truncated_png(tmp_path, writers):
    root, scene, split = bop_sample(tmp_path, writers)
    truncate(scene / "rgb" / "000002.png")
    message = read_error(open_split("ycbv", root, split), ValueError)
    assert message.startswith(f"{scene / 'rgb' / '000002.png'}: image is damaged or truncated")


def test_scene_gt_longer_than_scene_gt_info(tmp_path, writers):
    root, scene, split = bop_sample(tmp_path, writers)
    gt = json.loads((scene / "scene_gt.json").read_text())
    gt["2"].append({"obj_id": 3, "cam_R_m2c": [0] * 9, "cam_t_m2c": [0] * 3})
    (scene / "scene_gt.json").write_text(json.dumps(gt))
    message = read_error(open_split("ycbv", root, split), ValueError)
    assert f"{scene / 'scene_gt.json'}: image '2' lists 4 instances" in message
    assert f"{scene / 'scene_gt_info.json'} lists 3" in message


def test_missing_mask_file_for_one_instance(tmp_path, writers):
    root, scene, split = bop_sample(tmp_path, writers)
    (scene / "mask_visib" / "000002_000001.png").unlink()
    message = read_error(open_split("ycbv", root, split), FileNotFoundError)
    assert message == f"{scene / 'mask_visib' / '000002_000001.png'}: mask file is missing"


def test_malformed_json(tmp_path, writers):
    root, scene, split = bop_sample(tmp_path, writers)
    (scene / "scene_gt_info.json").write_text('{"1": [{"bbox_visib": [1, 2, 3, 4]},]}')
    message = read_error(open_split("ycbv", root, split), ValueError)
    assert message.startswith(f"{scene / 'scene_gt_info.json'}: malformed JSON at line 1")


def test_unknown_obj_id(tmp_path, writers):
    root, scene, split = bop_sample(tmp_path, writers)
    gt = json.loads((scene / "scene_gt.json").read_text())
    gt["2"][1]["obj_id"] = 22
    (scene / "scene_gt.json").write_text(json.dumps(gt))
    message = read_error(open_split("ycbv", root, split), ValueError)
    assert message.startswith(f"{scene / 'scene_gt.json'}: image '2' instance 1: unknown obj_id 22")


def test_bop_image_whose_size_differs_from_the_scene(tmp_path, writers):
    root, scene, split = bop_sample(tmp_path, writers)
    Image.fromarray(writers.rgb_image(0, size=(30, 24))).save(scene / "rgb" / "000002.png")
    message = read_error(open_split("ycbv", root, split), ValueError)
    assert message == (f"{scene / 'rgb' / '000002.png'}: image is 30x24 but the scene's images "
                       f"are 32x24 (as 000001.png)")


def test_mask_whose_size_differs_from_its_image(tmp_path, writers):
    root, scene, split = bop_sample(tmp_path, writers)
    Image.fromarray(np.full((10, 10), 255, np.uint8)).save(scene / "mask_visib" / "000002_000000.png")
    message = read_error(open_split("ycbv", root, split), ValueError)
    assert message.startswith(f"{scene / 'mask_visib' / '000002_000000.png'}: mask is 10x10")


@pytest.mark.parametrize("line, expected", [
    ("000047 000001", "scene 000047 not found"),
    ("000048 000099", "rgb/000099.png: frame is missing"),
])
def test_split_line_naming_a_missing_scene_or_frame(tmp_path, writers, line, expected):
    root, scene, split = bop_sample(tmp_path, writers, line=line)
    with pytest.raises(FileNotFoundError) as error:
        open_split("ycbv", root, split)
    assert f"{split}: 1 lines name data that does not exist" in str(error.value)
    assert f"line 1 {line!r}" in str(error.value) and expected in str(error.value)


@pytest.mark.parametrize("lines, message", [
    (["000048 000001", "48 1 extra"], "line 2 '48 1 extra' is not '{scene:06d} {im:06d}'"),
    (["000048 000001", "", "000048 000002"], "line 2 is blank"),
])
def test_malformed_split_file(tmp_path, writers, lines, message):
    root = writers.make_bop(tmp_path / "bop")
    split = writers.write_lines(tmp_path / "s.txt", lines)
    with pytest.raises(ValueError) as error:
        open_split("ycbv", root, split)
    assert str(error.value).startswith(f"{split}: {message}")


def ho3d_sample(tmp_path, writers, line="SM2/0001"):
    root = writers.make_ho3d(tmp_path / "ho3d")
    sequence = root / "train" / line.split("/")[0]
    return root, sequence, writers.write_lines(tmp_path / "s.txt", [line])


def test_unreadable_pickle(tmp_path, writers):
    root, sequence, split = ho3d_sample(tmp_path, writers)
    truncate(sequence / "meta" / "0001.pkl")
    message = read_error(open_split("ho3d", root, split), ValueError)
    assert message.startswith(f"{sequence / 'meta' / '0001.pkl'}: unreadable pickle")


def test_sequence_folder_without_seg(tmp_path, writers):
    root, sequence, split = ho3d_sample(tmp_path, writers)
    dataset = open_split("ho3d", root, split)
    for path in (sequence / "seg").iterdir():
        path.unlink()
    (sequence / "seg").rmdir()
    message = read_error(dataset, FileNotFoundError)
    assert message.startswith(f"{sequence}: sequence folder has no seg/")
    with pytest.raises(FileNotFoundError, match="sequence folder has no seg/"):
        open_split("ho3d", root, split)


def test_truncated_segmentation_jpeg(tmp_path, writers):
    root, sequence, split = ho3d_sample(tmp_path, writers)
    truncate(sequence / "seg" / "0001.jpg")
    message = read_error(open_split("ho3d", root, split), ValueError)
    assert message.startswith(f"{sequence / 'seg' / '0001.jpg'}: ") and "truncated" in message


def test_ho3d_image_whose_size_differs_from_the_sequence(tmp_path, writers):
    root, sequence, split = ho3d_sample(tmp_path, writers)
    Image.fromarray(writers.rgb_image(0, size=(32, 20))).save(sequence / "rgb" / "0001.png")
    message = read_error(open_split("ho3d", root, split), ValueError)
    assert message.startswith(f"{sequence / 'rgb' / '0001.png'}: image is 32x20 but the "
                              f"sequence's images are 32x24")


def test_unknown_class_prefix(tmp_path, writers):
    root = tmp_path / "ho3d"
    writers.write_ho3d_sequence(root / "train" / "XYZ1", 1, "000_unknown")
    split = writers.write_lines(tmp_path / "s.txt", ["XYZ1/0000"])
    message = read_error(open_split("ho3d", root, split), ValueError)
    assert message.startswith(f"{root / 'train' / 'XYZ1'}: sequence 'XYZ1': unknown class "
                              f"prefix 'XYZ'")


def test_coco_faults_name_the_file(coco_root, coco_manifest, tmp_path, writers):
    split = writers.write_lines(tmp_path / "s.txt", ["img_0.png"])
    Image.fromarray(writers.rgb_image(0, size=(31, 24))).save(coco_root / "images" / "img_0.png")
    message = read_error(open_split(coco_manifest, coco_root, split), ValueError)
    assert message == (f"{coco_root / 'images' / 'img_0.png'}: image is 31x24 but "
                       f"annotations.json says 32x24")
    doc = json.loads((coco_root / "annotations.json").read_text())
    doc["annotations"][0]["category_id"] = 7
    (coco_root / "annotations.json").write_text(json.dumps(doc))
    writers.make_coco(tmp_path / "c2")
    (tmp_path / "c2" / "annotations.json").write_text(json.dumps(doc))
    message = read_error(open_split(coco_manifest, tmp_path / "c2", split), ValueError)
    assert message.startswith(f"{tmp_path / 'c2' / 'annotations.json'}: annotation 1 of "
                              f"'img_0.png': unknown category_id 7")
    (tmp_path / "c2" / "annotations.json").write_text('{"images": [')
    with pytest.raises(ValueError, match=r"c2/annotations\.json: malformed JSON"):
        open_split(coco_manifest, tmp_path / "c2", split)


def test_validate_reports_every_problem_of_a_bop_folder(tmp_path, writers):
    root = writers.make_bop(tmp_path / "bop")
    clean = writers.write_manifest(tmp_path, writers.bop_manifest(
        train={"dir": "train_real", "stride": 1}, test={"dir": "test", "scenes": [48]}))
    assert validate_dataset(clean, root, progress=False) == []
    manifest = writers.write_manifest(tmp_path, {**writers.bop_manifest(
        train={"dir": "train_real", "stride": 1}, test={"dir": "test", "scenes": [48, 49]}),
        "name": "tiny_bop_49"})
    scene0, scene1, scene48 = (root / "train_real" / "000000", root / "train_real" / "000001",
                               root / "test" / "000048")
    truncate(scene0 / "rgb" / "000002.png")
    (scene0 / "mask_visib" / "000003_000000.png").unlink()
    (scene1 / "scene_gt.json").write_text("{")
    Image.fromarray(writers.rgb_image(0, size=(16, 24))).save(scene48 / "rgb" / "000004.png")
    (scene48 / "rgb" / "000005.png").unlink()
    problems = [str(p) for p in validate_dataset(manifest, root, progress=False)]
    expected = [
        f"{scene0 / 'rgb' / '000002.png'}: image is damaged or truncated",
        f"{scene0 / 'mask_visib' / '000003_000000.png'}: mask file is missing",
        f"{scene1 / 'scene_gt.json'}: malformed JSON",
        f"{scene48 / 'rgb' / '000005.png'}: image is missing (listed in scene_gt.json)",
        f"{scene48 / 'rgb' / '000004.png'}: image is 16x24 but the scene's images are 32x24",
        f"{root / 'test'}: missing scenes 000049",
    ]
    assert len(problems) == len(expected), problems
    for problem, start in zip(problems, expected):
        assert problem.startswith(start), (problem, start)


def test_validate_reports_every_problem_of_an_ho3d_folder(tmp_path, writers):
    root = writers.make_ho3d(tmp_path / "ho3d")
    clean = [str(p) for p in validate_dataset("ho3d", root, progress=False)]
    assert len(clean) == 1 and "missing sequences ABF11" in clean[0]  # the fixture is 3 sequences
    for path in (root / "train" / "SM2" / "seg").iterdir():
        path.unlink()
    (root / "train" / "SM2" / "seg").rmdir()
    (root / "train" / "ABF10" / "meta" / "0002.pkl").write_bytes(b"not a pickle")
    Image.fromarray(np.zeros((10, 16, 3), np.uint8)).save(root / "train" / "SMu1" / "seg" / "0003.jpg")
    problems = [str(p) for p in validate_dataset("ho3d", root, progress=False)]
    assert problems[0].startswith(f"{root / 'train' / 'ABF10' / 'meta' / '0002.pkl'}: unreadable")
    assert problems[1].startswith(f"{root / 'train' / 'SM2'}: sequence folder has no seg/")
    assert problems[2].startswith(f"{root / 'train' / 'SMu1' / 'seg' / '0003.jpg'}: segmentation "
                                  f"is 16x10 but the sequence's are 16x12")
    assert "missing sequences ABF11" in problems[3] and len(problems) == 4

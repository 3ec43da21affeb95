"""The written files: names, JSON keys and contents follow docs/data_formats.md, masks agree with boxes."""

from __future__ import annotations

import json
import pickle
import re

import numpy as np
import pytest
from PIL import Image
from pycocotools import mask as mask_utils

from fastsegm.data.synth import catalogue as cat
from fastsegm.data.synth.generate import ho3d_frame_counts
from fastsegm.data.synth.scales import SCALES

MICRO = SCALES["micro"]


def _scenes(root, split):
    return sorted(p for p in (root / "synth_ycbv" / split).iterdir() if p.is_dir())


def _png(path) -> np.ndarray:
    return np.asarray(Image.open(path))


def test_bop_layout_and_keys(micro_root):
    train, test = _scenes(micro_root, "train_real"), _scenes(micro_root, "test")
    assert [p.name for p in train] == ["000000", "000001"]
    assert [p.name for p in test] == ["000048", "000049"]
    for scene, n_frames in [(s, MICRO.ycbv_train_frames) for s in train] + [(s, MICRO.ycbv_test_frames) for s in test]:
        gt = json.loads((scene / "scene_gt.json").read_text())
        info = json.loads((scene / "scene_gt_info.json").read_text())
        camera = json.loads((scene / "scene_camera.json").read_text())
        keys = [str(i) for i in range(1, n_frames + 1)]  # unpadded, 1-based
        assert list(gt) == keys and list(info) == keys and list(camera) == keys
        for im in keys:
            assert (scene / "rgb" / f"{int(im):06d}.png").is_file()
            assert len(gt[im]) == len(info[im])
            assert len(camera[im]["cam_K"]) == 9 and "depth_scale" in camera[im]
            obj_ids = [g["obj_id"] for g in gt[im]]
            assert len(set(obj_ids)) == len(obj_ids) and set(obj_ids) <= set(range(1, 8))
            for k, g in enumerate(gt[im]):
                assert len(g["cam_R_m2c"]) == 9 and len(g["cam_t_m2c"]) == 3
                for sub in ("mask_visib", "mask"):
                    assert (scene / sub / f"{int(im):06d}_{k:06d}.png").is_file()
                assert {"bbox_obj", "bbox_visib", "px_count_visib", "visib_fract"} <= set(info[im][k])
        assert _png(scene / "rgb" / "000001.png").shape == (MICRO.ycbv_size[1], MICRO.ycbv_size[0], 3)


def test_masks_agree_with_scene_gt_info(micro_root):
    hidden = {"train_real": 0, "test": 0}
    for split in hidden:
        for scene in _scenes(micro_root, split):
            info = json.loads((scene / "scene_gt_info.json").read_text())
            for im, entries in info.items():
                for k, entry in enumerate(entries):
                    visible = _png(scene / "mask_visib" / f"{int(im):06d}_{k:06d}.png")
                    full = _png(scene / "mask" / f"{int(im):06d}_{k:06d}.png")
                    assert set(np.unique(visible)) <= {0, 255} and set(np.unique(full)) <= {0, 255}
                    assert not (visible & ~full).any(), "visible pixels lie outside the silhouette"
                    count = int((visible > 0).sum())
                    assert entry["px_count_visib"] == count
                    if count == 0:
                        hidden[split] += 1
                        assert entry["bbox_visib"] == [-1, -1, -1, -1] and entry["visib_fract"] == 0.0
                        continue
                    rows, cols = np.flatnonzero(visible.any(1)), np.flatnonzero(visible.any(0))
                    expected = [cols[0], rows[0], cols[-1] - cols[0], rows[-1] - rows[0]]  # no +1
                    assert entry["bbox_visib"] == [int(x) for x in expected]
                    assert entry["visib_fract"] == pytest.approx(count / int((full > 0).sum()), abs=1e-5)
    # The first scene of each split starts with an object hidden behind another.
    assert hidden["train_real"] > 0 and hidden["test"] > 0


def test_hidden_instance_in_first_frame_of_first_scenes(micro_root):
    for scene in ("train_real/000000", "test/000048"):  # 000048/000001 is a keyframe
        info = json.loads((micro_root / "synth_ycbv" / scene / "scene_gt_info.json").read_text())
        assert any(entry["px_count_visib"] == 0 for entry in info["1"])
        assert all(entry["px_count_visib"] > 0 for entry in info["1"][:1])  # its occluder is seen


def test_keyframe_list_format(micro_root):
    lines = (micro_root / "synth_ycbv" / "keyframe.txt").read_text().splitlines()
    assert lines[:3] == ["0048/000001", "0048/000010", "0048/000019"]
    assert len(lines) == 6 and all(re.fullmatch(r"\d{4}/\d{6}", line) for line in lines)
    for line in lines:
        scene, im = line.split("/")
        assert (micro_root / "synth_ycbv" / "test" / f"{int(scene):06d}" / "rgb" / f"{im}.png").is_file()


def test_camera_moves_objects_smoothly(micro_root):
    scene = micro_root / "synth_ycbv" / "train_real" / "000001"
    n = MICRO.ycbv_train_frames
    centroids = []
    for im in range(1, n + 1):
        mask = _png(scene / "mask" / f"{im:06d}_000000.png") > 0
        ys, xs = np.nonzero(mask)
        centroids.append((xs.mean(), ys.mean(), mask.sum()))
    centroids = np.array(centroids)
    steps = np.hypot(*np.diff(centroids[:, :2], axis=0).T)
    assert steps.max() < 8.0, "objects jump between consecutive frames"
    assert np.hypot(*(centroids[-1, :2] - centroids[0, :2])) > 2.0 or np.ptp(centroids[:, 2]) > 20, \
        "the camera does not move"


def test_ho3d_layout_seg_and_meta(micro_root):
    root = micro_root / "synth_ho3d" / "train"
    expected = ho3d_frame_counts(MICRO)
    assert sorted(p.name for p in root.iterdir()) == sorted(expected)
    width, height = MICRO.ho3d_size
    for sequence, n_frames in expected.items():
        for fid in range(n_frames):
            rgb = _png(root / sequence / "rgb" / f"{fid:04d}.png")
            seg = Image.open(root / sequence / "seg" / f"{fid:04d}.jpg")
            assert rgb.shape == (height, width, 3)
            assert seg.format == "JPEG" and seg.size == (width // 2, height // 2)
            with open(root / sequence / "meta" / f"{fid:04d}.pkl", "rb") as handle:
                assert handle.read(2) == b"\x80\x02", "not a protocol-2 pickle"
                handle.seek(0)
                meta = pickle.load(handle, encoding="latin1")
            assert meta["objName"] == cat.sequence_class(sequence)
            assert cat.class_ids(cat.HO3D_CLASSES)[meta["objLabel"]] == meta["objName"]
            assert np.asarray(meta["camMat"]).shape == (3, 3)
            assert np.asarray(meta["handJoints3D"]).shape == (21, 3)
            assert np.asarray(meta["objCorners3D"]).shape == (8, 3)


def test_ho3d_empty_frames_only_where_planned(micro_root):
    root = micro_root / "synth_ho3d" / "train"
    width, height = MICRO.ho3d_size
    for sequence, n_frames in ho3d_frame_counts(MICRO).items():
        for fid in range(n_frames):
            seg = Image.open(root / sequence / "seg" / f"{fid:04d}.jpg").convert("RGB")
            blue = np.asarray(seg.resize((width, height), Image.BILINEAR))[..., 2] >= 100
            planned_empty = sequence == cat.HO3D_TRAIN_SEQUENCES[0] and fid < MICRO.ho3d_empty_frames
            assert blue.any() != planned_empty, f"{sequence}/{fid:04d}"


@pytest.mark.filterwarnings("ignore::DeprecationWarning")  # pycocotools' decode under numpy 2
def test_coco_annotations(micro_root):
    root = micro_root / "synth_feature"
    data = json.loads((root / "annotations.json").read_text())
    assert [c["id"] for c in data["categories"]] == list(range(1, 11))
    images = {image["id"]: image for image in data["images"]}
    assert sorted(images) == list(range(1, MICRO.feature_images + 1))
    ids = [a["id"] for a in data["annotations"]]
    assert min(ids) >= 1 and len(set(ids)) == len(ids)
    for ann in data["annotations"]:
        image = images[ann["image_id"]]
        assert (root / "images" / image["file_name"]).is_file()
        assert 1 <= ann["category_id"] <= 10 and ann["iscrowd"] == 0
        assert isinstance(ann["segmentation"]["counts"], str)
        mask = mask_utils.decode(ann["segmentation"])
        assert mask.shape == (image["height"], image["width"]) and mask.sum() == ann["area"] > 0
        rows, cols = np.flatnonzero(mask.any(1)), np.flatnonzero(mask.any(0))
        assert ann["bbox"] == [cols[0], rows[0], cols[-1] + 1 - cols[0], rows[-1] + 1 - rows[0]]

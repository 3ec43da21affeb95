"""Writers of tiny BOP / HO-3D / COCO dataset folders (a few 32x24 frames) for the reader tests."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml
from PIL import Image

W, H = 32, 24


def rgb_image(seed: int, size=(W, H)) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return rng.integers(0, 256, (size[1], size[0], 3), dtype=np.uint8)


def rect_mask(x1, y1, x2, y2, size=(W, H)) -> np.ndarray:
    """Bool mask with pixels [y1:y2, x1:x2] set (continuous box [x1, y1, x2, y2])."""
    mask = np.zeros((size[1], size[0]), dtype=bool)
    mask[y1:y2, x1:x2] = True
    return mask


def write_bop_scene(folder: Path, frames: dict[int, list[tuple[int, np.ndarray | None]]],
                    size=(W, H), ext="png", seed=0) -> Path:
    """A BOP scene folder. frames: im -> [(obj_id, visible mask or None for fully hidden)]."""
    for sub in ("rgb", "mask_visib", "mask"):
        (folder / sub).mkdir(parents=True, exist_ok=True)
    scene_gt, scene_info, scene_camera = {}, {}, {}
    for im, instances in frames.items():
        Image.fromarray(rgb_image(seed * 1000 + im, size)).save(folder / "rgb" / f"{im:06d}.{ext}")
        gts, infos = [], []
        for gt, (obj_id, mask) in enumerate(instances):
            visible = np.zeros((size[1], size[0]), bool) if mask is None else mask
            Image.fromarray(visible.astype(np.uint8) * 255).save(
                folder / "mask_visib" / f"{im:06d}_{gt:06d}.png")
            gts.append({"obj_id": obj_id, "cam_R_m2c": [1, 0, 0, 0, 1, 0, 0, 0, 1],
                        "cam_t_m2c": [0, 0, 500]})
            if visible.any():
                rows, cols = np.flatnonzero(visible.any(1)), np.flatnonzero(visible.any(0))
                box = [int(cols[0]), int(rows[0]), int(cols[-1] - cols[0]), int(rows[-1] - rows[0])]
            else:
                box = [-1, -1, -1, -1]
            infos.append({"bbox_obj": box, "bbox_visib": box, "px_count_all": int(visible.sum()),
                          "px_count_visib": int(visible.sum()),
                          "visib_fract": float(visible.any())})
        scene_gt[str(im)], scene_info[str(im)] = gts, infos
        scene_camera[str(im)] = {"cam_K": [1, 0, 16, 0, 1, 12, 0, 0, 1], "depth_scale": 0.1}
    (folder / "scene_gt.json").write_text(json.dumps(scene_gt))
    (folder / "scene_gt_info.json").write_text(json.dumps(scene_info))
    (folder / "scene_camera.json").write_text(json.dumps(scene_camera))
    return folder


def standard_frame(im: int) -> list[tuple[int, np.ndarray | None]]:
    """Two visible objects (obj ids 1 and 2 + im % 3) and one fully hidden (obj 5)."""
    return [(1, rect_mask(1 + im % 4, 2, 10, 12)), (2 + im % 3, rect_mask(15, 5, 30, 20)),
            (5, None)]


def make_bop(root: Path, train_scenes=None, test_scenes=None) -> Path:
    """A BOP root: scene id -> number of frames (ids 1..n) in train_real / test."""
    train_scenes = {0: 3, 1: 4} if train_scenes is None else train_scenes
    test_scenes = {48: 5} if test_scenes is None else test_scenes
    for dir_name, scenes in (("train_real", train_scenes), ("test", test_scenes)):
        for scene, count in scenes.items():
            write_bop_scene(root / dir_name / f"{scene:06d}",
                            {im: standard_frame(im) for im in range(1, count + 1)}, seed=scene)
    return root


def write_meta(path: Path, obj_name: str) -> None:
    """A meta pickle as Python 2 wrote them: protocol 2, byte strings (read with latin1)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    # objName as a Python 2 `str` (SHORT_BINSTRING) and a non-ASCII byte string, which only
    # encoding='latin1' decodes.
    def short_binstring(value: bytes, memo: int) -> bytes:
        return b"U" + bytes([len(value)]) + value + b"q" + bytes([memo])

    items = [b"objName", obj_name.encode("latin1"), b"note", b"caf\xe9"]
    payload = (b"\x80\x02}q\x00(" + b"".join(short_binstring(v, i + 1) for i, v in enumerate(items))
               + short_binstring(b"camMat", 5) + b"Nu.")
    path.write_bytes(payload)


def write_ho3d_sequence(folder: Path, n_frames: int, obj_name: str, size=(W, H),
                        empty=(), seed=0) -> Path:
    """An HO-3D v2 sequence: rgb at `size`, seg JPEG at half size (object blue, hand red), meta.

    Frames whose id is in `empty` have no object pixel in seg.
    """
    for sub in ("rgb", "seg", "meta"):
        (folder / sub).mkdir(parents=True, exist_ok=True)
    seg_w, seg_h = size[0] // 2, size[1] // 2
    for fid in range(n_frames):
        Image.fromarray(rgb_image(seed * 1000 + fid, size)).save(folder / "rgb" / f"{fid:04d}.png")
        seg = np.zeros((seg_h, seg_w, 3), np.uint8)
        if fid not in empty:
            seg[2:8, 2 + fid % 3:10, 2] = 255
        seg[6:10, 9:14] = (255, 0, 0)  # the hand, in front of the object
        Image.fromarray(seg).save(folder / "seg" / f"{fid:04d}.jpg", quality=95)
        write_meta(folder / "meta" / f"{fid:04d}.pkl", obj_name)
    return folder


def make_ho3d(root: Path, sequences=None, empty=None) -> Path:
    """An HO-3D root: sequence name -> number of frames."""
    from fastsegm.data import load_manifest

    manifest = load_manifest("ho3d")
    sequences = {"ABF10": 4, "SM2": 3, "SMu1": 5} if sequences is None else sequences
    empty = empty or {}
    for index, (name, count) in enumerate(sequences.items()):
        prefix = "".join(c for c in name if c.isalpha())
        write_ho3d_sequence(root / "train" / name, count,
                            manifest.section["prefix_classes"][prefix],
                            empty=empty.get(name, ()), seed=index)
    return root


def make_coco(root: Path) -> Path:
    """A COCO root with 3 images: polygons, compressed RLE + a crowd, and no annotation."""
    from pycocotools import mask as mask_utils

    (root / "images").mkdir(parents=True)
    images, annotations = [], []
    for index in range(3):
        name = f"img_{index}.png"
        Image.fromarray(rgb_image(index)).save(root / "images" / name)
        images.append({"id": 10 + index, "file_name": name, "width": W, "height": H})
    annotations.append({"id": 1, "image_id": 10, "category_id": 1, "iscrowd": 0, "area": 80,
                        "bbox": [2, 3, 10, 8], "segmentation": [[2, 3, 12, 3, 12, 11, 2, 11]]})
    rle = mask_utils.encode(np.asfortranarray(rect_mask(20, 4, 28, 9).astype(np.uint8)))
    annotations.append({"id": 2, "image_id": 11, "category_id": 2, "iscrowd": 0, "area": 40,
                        "bbox": [20, 4, 8, 5],
                        "segmentation": {"size": [H, W], "counts": rle["counts"].decode()}})
    annotations.append({"id": 3, "image_id": 11, "category_id": 1, "iscrowd": 1, "area": 10,
                        "bbox": [0, 0, 5, 2],
                        "segmentation": {"size": [H, W], "counts": [0, 10, H * W - 10]}})
    doc = {"images": images, "annotations": annotations,
           "categories": [{"id": 1, "name": "cube"}, {"id": 2, "name": "ball"}]}
    (root / "annotations.json").write_text(json.dumps(doc))
    return root


def write_manifest(folder: Path, content: dict, name: str | None = None) -> Path:
    path = folder / f"{name or content['name']}.yaml"
    path.write_text(yaml.safe_dump(content))
    return path


COCO_MANIFEST = {"name": "tiny_coco", "format": "coco", "classes": {1: "cube", 2: "ball"},
                 "coco": {"annotations": "annotations.json", "images_dir": "images"},
                 "splits": {"train": {"all": True}, "val": {"last": 1}}}


def bop_manifest(**splits) -> dict:
    """A ycbv-like manifest with the real classes and the given split specs."""
    from fastsegm.data import load_manifest

    ycbv = load_manifest("ycbv")
    return {"name": "tiny_bop", "format": "bop", "classes": dict(ycbv.classes),
            "bop": {"train_dir": "train_real", "test_dir": "test", "image_ext": "png"},
            "splits": splits}


@pytest.fixture
def bop_root(tmp_path):
    return make_bop(tmp_path / "bop")


@pytest.fixture
def ho3d_root(tmp_path):
    return make_ho3d(tmp_path / "ho3d", empty={"SM2": (1,)})


@pytest.fixture
def coco_root(tmp_path):
    return make_coco(tmp_path / "coco")


@pytest.fixture
def coco_manifest(tmp_path):
    return write_manifest(tmp_path, COCO_MANIFEST)


def write_lines(path: Path, lines) -> Path:
    path.write_text("".join(f"{line}\n" for line in lines))
    return path


@pytest.fixture
def writers():
    """The writers above, for tests (conftest modules are not imported by name)."""
    import types

    return types.SimpleNamespace(
        rgb_image=rgb_image, rect_mask=rect_mask, write_bop_scene=write_bop_scene,
        standard_frame=standard_frame, make_bop=make_bop, write_meta=write_meta,
        write_ho3d_sequence=write_ho3d_sequence, make_ho3d=make_ho3d, make_coco=make_coco,
        write_manifest=write_manifest, bop_manifest=bop_manifest, write_lines=write_lines,
        coco_manifest=COCO_MANIFEST, W=W, H=H)

"""The depth channel of the micro synth_ho3d set, the masks extracted from it scored against the
known ones, and the depth-masks copy of the dataset that `fastsegm train` reads."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest
from PIL import Image

from fastsegm.cli import main
from fastsegm.data.ho3d import Ho3dReader
from fastsegm.data import load_manifest
from fastsegm.depth import closest_blob, coherent, mask_iou, read_depth, write_depth_mask_dataset
from fastsegm.depth.overlay import SUMMARY_FILE


def _frames(root):
    reader = Ho3dReader(load_manifest("synth_ho3d"), root)
    for folder in sorted(reader.folder.iterdir()):
        sequence = reader.sequence(folder.name)
        yield reader, sequence, sequence.frame_ids()


def test_every_frame_has_an_ho3d_depth_file_of_its_size(micro_ho3d_root):
    count = 0
    for _, sequence, fids in _frames(micro_ho3d_root):
        for fid in fids:
            rgb = Image.open(sequence.rgb_path(fid))
            depth = Image.open(sequence.folder / "depth" / f"{fid:04d}.png")
            assert depth.mode == "RGB" and depth.size == rgb.size
            assert not np.asarray(depth)[..., 2].any()  # blue unused, as in HO-3D
            count += 1
    assert count == 100  # 25 training and 75 test frames (micro)


def test_depth_masks_score_against_the_known_masks(micro_ho3d_root):
    ious, noiseless = [], []
    for reader, sequence, fids in _frames(micro_ho3d_root):
        masks, truths = [], []
        for fid in fids:
            depth = read_depth(sequence.folder / "depth" / f"{fid:04d}.png")
            truth = reader.object_mask(sequence, fid, depth.shape[::-1])
            mask = closest_blob(depth)
            masks.append(mask)
            if truth.any():
                ious.append(mask_iou(mask, truth))
        assert len(coherent(masks)) == len(fids)
    # The fingers in front of the object are in every depth blob (as on the robot), about a
    # fifth of it; sensor glitches make a few frames much worse.
    assert np.mean(ious) > 0.6 and np.median(ious) > 0.65
    assert len(ious) == 99  # the one empty frame of the first training sequence has no truth


def test_depth_mask_dataset_trains_through_the_reader(micro_ho3d_root, tmp_path):
    from fastsegm.data import open_split
    from fastsegm.data.splits import write_splits

    out = tmp_path / "depth_ho3d"
    summary = write_depth_mask_dataset("synth_ho3d", micro_ho3d_root, out)
    assert summary["frames"] == 100 and summary["kept"] + summary["dropped"] + summary["no_blob"] == 100
    assert 0.55 < summary["mean_iou"] < 0.9 and summary["mean_iou_kept"] is not None
    assert json.loads((out / SUMMARY_FILE).read_text())["kept"] == summary["kept"]
    assert len((out / "depth_masks.csv").read_text().splitlines()) == 101
    # The same split file reads both roots; training keeps only the frames with a kept mask.
    splits = tmp_path / "splits"
    write_splits("synth_ho3d", micro_ho3d_root, splits)
    original = open_split("synth_ho3d", micro_ho3d_root, splits / "train.txt", train=True, progress=False)
    derived = open_split("synth_ho3d", out, splits / "train.txt", train=True, progress=False)
    assert 0 < len(derived) <= len(original)
    sample = derived[0]
    assert sample.masks.shape[0] == 1 and sample.image.shape[:2] == sample.masks.shape[1:]
    # Written again over its own folder: replaced; a foreign folder is refused.
    write_depth_mask_dataset("synth_ho3d", micro_ho3d_root, out, sequences=["BX11"])
    assert sorted(p.name for p in (out / "train").iterdir()) == ["BX11"]
    foreign = tmp_path / "foreign"
    foreign.mkdir()
    with pytest.raises(ValueError, match="was not written by `fastsegm depth-masks`"):
        write_depth_mask_dataset("synth_ho3d", micro_ho3d_root, foreign)


def test_bad_depth_files_are_named(micro_ho3d_root, tmp_path):
    root = tmp_path / "synth_ho3d"
    shutil.copytree(micro_ho3d_root, root)
    depth_dir = root / "train" / "BX11" / "depth"
    (depth_dir / "0001.png").unlink()
    with pytest.raises(FileNotFoundError, match=r"BX11/depth/0001\.png: depth file is missing"):
        write_depth_mask_dataset("synth_ho3d", root, tmp_path / "out", sequences=["BX11"])
    Image.fromarray(np.zeros((10, 12, 3), dtype=np.uint8)).save(depth_dir / "0001.png")
    code = main(["-q", "depth-masks", "--dataset", "synth_ho3d", "--root", str(root), "--out",
                 str(tmp_path / "out"), "--sequences", "BX11"])
    assert code == 2
    with pytest.raises(ValueError, match=r"0001\.png: depth image is 12x10 but its rgb image is 128x96"):
        write_depth_mask_dataset("synth_ho3d", root, tmp_path / "out", sequences=["BX11"])


def test_cli_writes_the_summary(micro_ho3d_root, tmp_path, capsys):
    code = main(["-q", "depth-masks", "--dataset", "synth_ho3d", "--root", str(micro_ho3d_root), "--out",
                 str(tmp_path / "dm"), "--coherence", "0.3"])
    assert code == 0
    assert "dropped by coherence" in capsys.readouterr().out
    assert json.loads((tmp_path / "dm" / SUMMARY_FILE).read_text())["coherence_threshold"] == 0.3

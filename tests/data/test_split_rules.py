"""Split rules (docs/data_formats.md#split-rules): global stride, keyframes, seeded validation,
listing only."""

import numpy as np
import pytest

from fastsegm.data import write_splits
from fastsegm.data.splits import global_stride, parse_keyframe_line, split_lines


def empty_bop_tree(root, dir_name, frames_per_scene):
    """Scene folders whose rgb/ holds empty files: the split step must only list names."""
    for scene, frame_ids in frames_per_scene.items():
        rgb = root / dir_name / f"{scene:06d}" / "rgb"
        rgb.mkdir(parents=True)
        for im in frame_ids:
            (rgb / f"{im:06d}.png").touch()
        (rgb / "notes.txt").touch()  # not a frame


def empty_ho3d_tree(root, frames_per_sequence):
    for name, count in frames_per_sequence.items():
        for sub in ("rgb", "seg", "meta"):
            (root / "train" / name / sub).mkdir(parents=True)
        for fid in range(count):
            (root / "train" / name / "rgb" / f"{fid:04d}.png").touch()


def read(path):
    return path.read_text().splitlines()


def test_global_stride_carries_the_phase_across_groups():
    groups = [[f"a{i}" for i in range(5)], [f"b{i}" for i in range(5)], ["c0"]]
    assert global_stride(groups, 3) == ["a0", "a3", "b1", "b4"]
    assert global_stride(groups, 1) == [x for g in groups for x in g]
    assert global_stride([["x"], [], ["y", "z"]], 2) == ["x", "z"]


@pytest.mark.parametrize("line, expected", [
    ("0048/000001", (48, 1)), ("000048 000001", (48, 1)), ("0059/001234", (59, 1234)),
    ("48-1", None), ("0048/", None), ("0048 / 000001", None), ("a/1", None)])
def test_keyframe_line_formats(line, expected):
    assert parse_keyframe_line(line) == expected


def test_bop_train_stride_over_scenes_in_the_given_order(tmp_path, writers):
    root = tmp_path / "ycb"
    # Unsorted frame creation and gaps: frames are ordered by id within a scene.
    empty_bop_tree(root, "train_real", {0: [3, 1, 2, 5], 2: [1, 2, 3], 7: [10, 20, 30, 40]})
    manifest = writers.write_manifest(tmp_path, writers.bop_manifest(
        train={"dir": "train_real", "scenes": [0, 2, 7], "stride": 3}))
    counts = write_splits(manifest, root, tmp_path / "out")
    assert counts == {"train": 4}
    # Concatenation: 0/1 0/2 0/3 0/5 2/1 2/2 2/3 7/10 7/20 7/30 7/40 -> indices 0, 3, 6, 9.
    assert read(tmp_path / "out" / "train.txt") == [
        "000000 000001", "000000 000005", "000002 000003", "000007 000030"]
    assert not (tmp_path / "out" / "val.txt").exists()


def test_scenes_all_is_ascending_and_missing_scenes_are_all_named(tmp_path, writers):
    root = tmp_path / "ycb"
    empty_bop_tree(root, "train_real", {5: [1], 3: [1, 2]})
    manifest = writers.write_manifest(tmp_path, writers.bop_manifest(train={"stride": 1}))
    assert split_lines(manifest, root)["train"] == ["000003 000001", "000003 000002",
                                                    "000005 000001"]
    manifest = writers.write_manifest(tmp_path, writers.bop_manifest(
        train={"scenes": [3, 4, 5, 6], "stride": 1}))
    with pytest.raises(FileNotFoundError, match=r"train_real: missing scenes 000004, 000006"):
        split_lines(manifest, root)


def ycb_like(tmp_path, writers, val=None):
    root = tmp_path / "ycb"
    empty_bop_tree(root, "train_real", {0: range(1, 6)})
    empty_bop_tree(root, "test", {48: range(1, 31), 49: range(1, 21)})
    val = val or {"dir": "test", "random": 10, "seed": 0, "exclude_keyframes": True}
    manifest = writers.write_manifest(tmp_path, writers.bop_manifest(
        train={"dir": "train_real", "stride": 2}, test={"dir": "test", "keyframes": True},
        val=val))
    return root, manifest


def test_test_is_the_keyframe_list_in_either_format_and_val_excludes_it(tmp_path, writers):
    root, manifest = ycb_like(tmp_path, writers)
    keyframes = ["0048/000001", "0048/000005", "000049 000002", "", "0049/000020"]
    (root / "image_sets").mkdir()
    writers.write_lines(root / "image_sets" / "keyframe.txt", keyframes)
    counts = write_splits(manifest, root, tmp_path / "out")
    assert counts == {"train": 3, "val": 10, "test": 4}
    test = read(tmp_path / "out" / "test.txt")
    assert test == ["000048 000001", "000048 000005", "000049 000002", "000049 000020"]
    val = read(tmp_path / "out" / "val.txt")
    assert len(set(val)) == 10 and not set(val) & set(test)
    assert val == sorted(val)  # written in (scene, frame) order
    assert all(line.split()[0] in ("000048", "000049") for line in val)
    # Seeded: the same draw again, another draw for another seed.
    assert split_lines(manifest, root)["val"] == val
    _, other = ycb_like(tmp_path / "b", writers, val={"dir": "test", "random": 10, "seed": 1})
    assert split_lines(other, root)["val"] != val


def test_val_draw_matches_the_documented_rule(tmp_path, writers):
    root, manifest = ycb_like(tmp_path, writers)
    writers.write_lines(root / "keyframe.txt", ["0048/000002"])
    pool = [f"{s:06d} {i:06d}" for s, n in ((48, 30), (49, 20)) for i in range(1, n + 1)]
    pool.remove("000048 000002")
    chosen = np.random.default_rng(0).choice(len(pool), 10, replace=False)
    assert split_lines(manifest, root)["val"] == [pool[i] for i in sorted(chosen)]


def test_given_keyframes_and_val_list_override_the_defaults(tmp_path, writers):
    root, manifest = ycb_like(tmp_path, writers)
    writers.write_lines(root / "keyframe.txt", ["0048/000001"])
    given = writers.write_lines(tmp_path / "kf.txt", ["000049 000003"])
    val_list = writers.write_lines(tmp_path / "val.txt", ["0048/000007", "000049 000001"])
    lines = split_lines(manifest, root, keyframes=given, val_list=val_list)
    assert lines["test"] == ["000049 000003"]
    assert lines["val"] == ["000048 000007", "000049 000001"]


def test_keyframe_errors_name_the_file(tmp_path, writers):
    root, manifest = ycb_like(tmp_path, writers)
    with pytest.raises(FileNotFoundError, match=r"keyframe list not found.*keyframe\.txt"):
        split_lines(manifest, root)
    bad = writers.write_lines(tmp_path / "kf.txt", ["0048/000001", "48_2"])
    with pytest.raises(ValueError, match=r"kf\.txt: line 2 '48_2' is not a keyframe"):
        split_lines(manifest, root, keyframes=bad)
    missing = writers.write_lines(tmp_path / "kf2.txt", ["0048/000001", "0048/000099",
                                                         "0050/000001"])
    with pytest.raises(FileNotFoundError, match=r"kf2\.txt: 2 listed frames do not exist.*"
                                                r"000048 000099, 000050 000001"):
        split_lines(manifest, root, keyframes=missing)


def test_a_failed_split_step_writes_nothing(tmp_path, writers):
    root, manifest = ycb_like(tmp_path, writers, val={"dir": "test", "random": 60, "seed": 0})
    writers.write_lines(root / "keyframe.txt", ["0048/000001"])
    with pytest.raises(ValueError, match=r"asks for 60 random frames but only 49"):
        write_splits(manifest, root, tmp_path / "out")
    assert not (tmp_path / "out").exists()


def ho3d_manifest(writers, tmp_path, **splits):
    from fastsegm.data import load_manifest

    ho3d = load_manifest("ho3d")
    return writers.write_manifest(tmp_path, {"name": "tiny_ho3d", "format": "ho3d",
                                             "classes": dict(ho3d.classes),
                                             "ho3d": dict(ho3d.section), "splits": splits})


def test_ho3d_lines_and_phase_follow_the_sequence_order(tmp_path, writers):
    root = tmp_path / "ho3d"
    empty_ho3d_tree(root, {"MC1": 3, "ABF10": 4, "BB10": 2})
    manifest = ho3d_manifest(writers, tmp_path,
                             train={"sequences": ["MC1", "ABF10", "BB10"], "stride": 2},
                             test={"sequences": "all", "stride": 5})
    counts = write_splits(manifest, root, tmp_path / "out")
    assert counts == {"train": 5, "test": 2}
    assert read(tmp_path / "out" / "train.txt") == [
        "MC1/0000", "MC1/0002", "ABF10/0001", "ABF10/0003", "BB10/0001"]
    # 'all' is alphabetical: ABF10 (4) BB10 (2) MC1 (3) -> indices 0 and 5.
    assert read(tmp_path / "out" / "test.txt") == ["ABF10/0000", "BB10/0001"]


def test_ho3d_missing_sequences_are_named(tmp_path, writers):
    root = tmp_path / "ho3d"
    empty_ho3d_tree(root, {"MC1": 3})
    manifest = ho3d_manifest(writers, tmp_path, test={"sequences": ["MC1", "SiS1", "SM5"],
                                                      "stride": 5})
    with pytest.raises(FileNotFoundError, match=r"missing sequences SiS1, SM5"):
        split_lines(manifest, root)
    with pytest.raises(ValueError, match="--keyframes applies to BOP"):
        split_lines(manifest, root, keyframes=tmp_path / "kf.txt")


def test_coco_splits_list_file_names(coco_root, coco_manifest, tmp_path):
    counts = write_splits(coco_manifest, coco_root, tmp_path / "out")
    assert counts == {"train": 3, "val": 1}
    assert read(tmp_path / "out" / "train.txt") == ["img_0.png", "img_1.png", "img_2.png"]
    assert read(tmp_path / "out" / "val.txt") == ["img_2.png"]

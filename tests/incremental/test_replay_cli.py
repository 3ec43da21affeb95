"""`fastsegm incremental` on the micro synth_ho3d set: one step per object, a row per step, the
final model usable by `fastsegm predict`, a stopped run resumed; and the step grouping rules."""

from __future__ import annotations

import pytest

from fastsegm.cli import main
from fastsegm.incremental.false_positives import COUNTS, read_false_positive_csv
from fastsegm.incremental.replay import (INCREMENTAL_COLUMNS, final_gap, read_incremental_csv,
                                         stream_steps)


def test_stream_steps_group_images_by_their_last_new_class():
    # HO-3D-like: one object per image, objects in sequence order.
    steps = stream_steps([[4], [4], [2], [2], [2], [7]])
    assert [(s.classes, s.indices) for s in steps] == [((4,), (0, 1)), ((2,), (2, 3, 4)), ((7,), (5,))]
    # Scenes of several objects: an image waits for its last object; class 3, whose only image
    # also shows class 5, is taught with 5 (several classes at once).
    steps = stream_steps([[1], [1, 3, 5], [5], [1, 2]])
    assert [(s.classes, s.indices) for s in steps] == [((1,), (0,)), ((3, 5), (1, 2)), ((2,), (3,))]
    with pytest.raises(ValueError, match="image 1 has no object"):
        stream_steps([[1], []])


def _argv(micro, out, *extra):
    return ["-q", "incremental", "--dataset", "synth_ho3d", "--root", str(micro["root"]),
            "--model", str(micro["pretrained"]), "--config", str(micro["method_config"]),
            "--train-split", str(micro["splits"] / "train.txt"), "--test-split", str(micro["splits"] / "test.txt"),
            "--seed", "0", "--n-b", "2", "--out", str(out), "--run", "micro", *extra]


def test_the_replay_writes_one_row_per_object_and_resumes(micro_ho3d, tmp_path):
    out = tmp_path / "incremental"
    assert main(_argv(micro_ho3d, out, "--steps", "2")) == 0
    first = read_incremental_csv(out / "incremental.csv")
    assert [row["step"] for row in first] == [0, 1]
    assert main(_argv(micro_ho3d, out)) == 0  # continues from the saved state
    rows = read_incremental_csv(out / "incremental.csv")
    assert rows[:2] == first
    header = (out / "incremental.csv").read_text().splitlines()[0].split(",")
    assert tuple(header) == INCREMENTAL_COLUMNS
    assert [row["step"] for row in rows] == list(range(len(rows))) and len(rows) >= 3
    for previous, row in zip(rows, rows[1:]):
        assert len(row["new_classes"]) == 1 and row["num_classes"] == previous["num_classes"] + 1
        assert row["images_seen"] == previous["images_seen"] + row["sequence_images"]
        assert row["quota"] <= previous["quota"]
    for row in rows:
        assert row["test_images"] >= 1 and row["update_s"] > row["after_acquisition_s"] > 0
        assert all(row[key] is not None and 0 <= row[key] <= 100
                   for key in ("mAP50_bbox", "mAP50_segm", "mAP70_bbox", "mAP70_segm"))
    assert final_gap(rows, {"mAP50_segm": rows[-1]["mAP50_segm"]}) == 0.0
    # One false-positive row per update after the first, each counted by the process that taught it
    # (the resumed run kept the first run's row of step 1).
    false = read_false_positive_csv(out / "false_positives.csv")
    assert [r["step"] for r in false] == list(range(1, len(rows)))
    for r, row in zip(false, rows[1:]):
        assert r["new_classes"] == row["new_classes"] and r["images"] >= 1
        assert r["old_classes"] == sorted(set(row["classes"]) - set(row["new_classes"]))
        assert all(isinstance(r[key], int) and r[key] >= 0 for key in COUNTS)
        assert r["objects"] >= r["images"] and r["mislabelled_before"] <= r["objects"]
    # The final model is an ordinary kernel_heads file: `fastsegm predict` scores it.
    predictions = tmp_path / "predictions.json"
    assert main(["-q", "predict", "--model", str(out / "model_incremental.pt"), "--dataset", "synth_ho3d",
                 "--root", str(micro_ho3d["root"]), "--split", str(micro_ho3d["splits"] / "test.txt"),
                 "--out", str(predictions)]) == 0
    assert predictions.is_file()


def test_a_state_taught_other_settings_is_refused(micro_ho3d, tmp_path, capsys):
    out = tmp_path / "incremental"
    assert main(_argv(micro_ho3d, out, "--steps", "1")) == 0
    argv = _argv(micro_ho3d, out, "--steps", "2")
    argv[argv.index("--n-b") + 1] = "3"
    assert main(argv) == 2
    assert "taught with other settings" in capsys.readouterr().err

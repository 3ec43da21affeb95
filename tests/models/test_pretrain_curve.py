"""pretrain_curve.csv: the model file's loss records as a long table, read back typed, and the fall of
the loss over the last quarter of the steps (worked out by hand in the comments)."""

from __future__ import annotations

import pytest

from fastsegm.models.pretrain_curve import CURVE_COLUMNS, curve_rows, plateau, read_curve_csv, write_curve_csv


def _components(loss: float) -> dict[str, float]:
    return {"loss_objectness": loss / 5, "loss_rpn_box_reg": loss / 5, "loss_classifier": loss / 5,
            "loss_box_reg": loss / 5, "loss_mask": loss / 5}


def _metadata() -> dict:
    # 40 training windows of 10 steps, window i (step 10 (i + 1)) at 2.0 - 0.02 i; validation at
    # steps 100, 200, 300, 400.
    losses = [{"iteration": 10 * (i + 1), "loss": 2.0 - 0.02 * i, **_components(2.0 - 0.02 * i)} for i in range(40)]
    val = [{"iteration": it, "loss": loss, **_components(loss)}
           for it, loss in ((100, 1.8), (200, 1.5), (300, 1.40), (400, 1.386))]
    return {"losses": losses, "val_curve": val}


def test_the_curve_round_trips_through_its_csv(tmp_path):
    path = tmp_path / "pretrain_curve.csv"
    write_curve_csv(path, _metadata())
    assert path.read_text().splitlines()[0] == ",".join(CURVE_COLUMNS)
    rows = read_curve_csv(path)
    assert [r["split"] for r in rows] == ["train"] * 40 + ["val"] * 4
    assert rows[0] == {"split": "train", "iteration": 10, "loss": 2.0, **_components(2.0)}
    assert rows == [{k: pytest.approx(v) if isinstance(v, float) else v for k, v in r.items()}
                    for r in curve_rows(_metadata())]
    # A model file from before the validation curve existed: the training windows alone.
    assert {r["split"] for r in curve_rows({"losses": _metadata()["losses"]})} == {"train"}


def test_the_fall_over_the_last_quarter(tmp_path):
    rows = curve_rows(_metadata())
    val = plateau(rows, "val")
    # The last quarter of 400 steps starts at step 300: 1.40 -> 1.386 is a 1 % fall, a plateau.
    assert (val.start_iteration, val.start_loss, val.end_iteration, val.end_loss) == (300, 1.40, 400, 1.386)
    assert val.fall == pytest.approx(0.01) and val.plateaued
    assert "1.400 at step 300 -> 1.386 at step 400 (+1.0 % fall" in val.sentence() and "plateaued" in val.sentence()
    # Training: means of 5 windows. From step 300 (windows 29-33, mean of window 31: 1.38) to the
    # last five (windows 35-39, mean of window 37: 1.26): a fall of 0.12 / 1.38 = 8.7 %.
    train = plateau(rows, "train")
    assert (train.start_iteration, train.end_iteration) == (300, 400)
    assert (train.start_loss, train.end_loss) == (pytest.approx(1.38), pytest.approx(1.26))
    assert train.fall == pytest.approx(0.12 / 1.38) and not train.plateaued
    assert "still falling" in train.sentence()
    # Too few records for two ends: no verdict.
    assert plateau(rows[:9], "train") is None
    assert plateau([r for r in rows if r["split"] == "train" or r["iteration"] == 400], "val") is None


@pytest.mark.parametrize("text, message", [
    ("split,iteration,loss\n", "pre-training curve header"),
    (",".join(CURVE_COLUMNS) + "\ntest,10,1,,,,,\n", "line 2: split must be train or val, got 'test'"),
    (",".join(CURVE_COLUMNS) + "\ntrain,ten,1,,,,,\n", "line 2: invalid literal"),
    (",".join(CURVE_COLUMNS) + "\ntrain,10,,,,,,\n", "line 2: no loss"),
])
def test_a_bad_curve_file_is_named(tmp_path, text, message):
    path = tmp_path / "bad_curve.csv"
    path.write_text(text)
    with pytest.raises(ValueError, match=f"bad_curve.csv.*{message}"):
        read_curve_csv(path)

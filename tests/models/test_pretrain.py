"""Pre-training: learns, is deterministic, resumes exactly, records what the model file needs."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from fastsegm.data import boxes_from_masks
from fastsegm.models import PretrainConfig, load_model_file, load_pretrained
from fastsegm.models.pretrain import checkpoint_path, learning_rate, pretrain
from fastsegm.models.pretrain_data import EpochOrder, training_pair

from model_fixtures import MICRO_OPTIONS

MICRO_RUN = dict(preset_options=MICRO_OPTIONS, batch_size=2, warmup_iterations=2, progress=False,
                 device="cpu")


class Interrupting(torch.utils.data.Dataset):
    """Serves `limit` items of `base`, then raises KeyboardInterrupt (a killed job)."""

    def __init__(self, base, limit):
        self.base, self.limit, self.calls = base, limit, 0

    def __len__(self):
        return len(self.base)

    def __getitem__(self, index):
        self.calls += 1
        if self.calls > self.limit:
            raise KeyboardInterrupt
        return self.base[index]


def test_micro_pretraining_decreases_the_loss_and_loads_back(shapes, tmp_path):
    out = pretrain("tiny_c4", shapes, 4, tmp_path / "micro.pt", iterations=40, log_every=5,
                   checkpoint_every=1000, **MICRO_RUN)
    saved = load_model_file(out, expected_kind="pretrained")
    losses = [entry["loss"] for entry in saved.metadata["losses"]]
    assert len(losses) == 8 and saved.metadata["losses"][-1]["iteration"] == 40
    assert losses[-1] < 0.6 * losses[0], losses
    assert saved.metadata["config"]["iterations"] == 40 and saved.metadata["seed"] == 0
    assert saved.metadata["preset"] == {"name": "tiny_c4", "num_classes": 4, "options": MICRO_OPTIONS}
    assert saved.metadata["provenance"]["versions"]["torch"]
    assert not any(name.startswith("optimizer/") for name in saved.tensors)
    model, taps, metadata = load_pretrained(out)
    assert not model.training and taps.num_anchor_types == 15 and metadata["iteration"] == 40
    for name, value in model.state_dict().items():
        assert torch.equal(value, saved.tensors["model/" + name])


def test_interrupted_run_resumes_from_its_checkpoint_and_matches_an_uninterrupted_one(shapes, tmp_path):
    run = dict(iterations=9, checkpoint_every=4, log_every=3, **MICRO_RUN)
    straight = load_model_file(pretrain("tiny_c4", shapes, 4, tmp_path / "a.pt", **run))
    out = tmp_path / "b.pt"
    with pytest.raises(KeyboardInterrupt):  # killed during step 6 (0-based 5): last checkpoint at 4
        pretrain("tiny_c4", Interrupting(shapes, 2 * 5 + 1), 4, out, **run)
    assert not out.exists()
    assert load_model_file(checkpoint_path(out)).metadata["iteration"] == 4
    resumed = load_model_file(pretrain("tiny_c4", shapes, 4, out, **run))
    assert resumed.metadata["resumed_from"] == [4]
    assert not checkpoint_path(out).exists()
    assert resumed.metadata["losses"] == straight.metadata["losses"]
    for name, value in straight.tensors.items():
        assert torch.equal(resumed.tensors[name], value), name


def test_the_validation_curve_leaves_training_as_it_is_and_survives_a_resume(shapes, tmp_path):
    run = dict(iterations=9, checkpoint_every=4, log_every=3, **MICRO_RUN)
    plain = load_model_file(pretrain("tiny_c4", shapes, 4, tmp_path / "plain.pt", **run))
    out = tmp_path / "curve.pt"
    with pytest.raises(KeyboardInterrupt):  # killed in step 6, after the checkpoint and validation at 4
        pretrain("tiny_c4", Interrupting(shapes, 2 * 5 + 1), 4, out, val_dataset=shapes,
                 val_every=2, **run)
    curved = load_model_file(pretrain("tiny_c4", shapes, 4, out, val_dataset=shapes, val_every=2, **run))
    assert curved.metadata["resumed_from"] == [4]
    # Validation every 2 steps and at the end, the end being the file's val_losses.
    curve = curved.metadata["val_curve"]
    assert [point["iteration"] for point in curve] == [2, 4, 6, 8, 9]
    assert curve[-1] == {"iteration": 9, **curved.metadata["val_losses"]}
    assert all(math.isfinite(point["loss"]) and "loss_mask" in point for point in curve)
    # Validation draws nothing the steps draw: the same losses and weights as without it.
    assert curved.metadata["losses"] == plain.metadata["losses"]
    for name, value in plain.tensors.items():
        assert torch.equal(curved.tensors[name], value), name
    with pytest.raises(ValueError, match="val_every must be >= 1 or null"):
        PretrainConfig(val_every=0)


def test_a_checkpoint_of_another_run_is_refused_unless_resume_is_off(shapes, tmp_path):
    out = tmp_path / "c.pt"
    with pytest.raises(KeyboardInterrupt):
        pretrain("tiny_c4", Interrupting(shapes, 2 * 3), 4, out, iterations=6, checkpoint_every=2,
                 **MICRO_RUN)
    with pytest.raises(ValueError, match=r"c.pt.ckpt: checkpoint of another run"):
        pretrain("tiny_c4", shapes, 4, out, iterations=6, checkpoint_every=2, **{**MICRO_RUN, "batch_size": 3})
    final = pretrain("tiny_c4", shapes, 4, out, iterations=2, checkpoint_every=2, resume=False, **MICRO_RUN)
    assert load_model_file(final).metadata["resumed_from"] == []


def test_the_seed_changes_the_weights_and_the_callers_generator_is_left_alone(shapes, tmp_path):
    torch.manual_seed(123)
    before = torch.random.get_rng_state()
    a = load_model_file(pretrain("tiny_c4", shapes, 4, tmp_path / "s0.pt", iterations=1, **MICRO_RUN))
    assert torch.equal(torch.random.get_rng_state(), before)
    b = load_model_file(pretrain("tiny_c4", shapes, 4, tmp_path / "s1.pt", iterations=1, seed=1, **MICRO_RUN))
    key = "model/backbone.stem.0.0.weight"
    assert not torch.equal(a.tensors[key], b.tensors[key])


def test_config_validation_schedule_and_epochs():
    config = PretrainConfig(lr=1e-2, iterations=100, warmup_iterations=10, warmup_start_factor=0.1,
                            final_lr_factor=0.05)
    assert learning_rate(config, 0) == pytest.approx(1e-3)
    assert learning_rate(config, 10) == pytest.approx(1e-2)
    assert learning_rate(config, 55) == pytest.approx(1e-2 * (0.05 + 0.95 * 0.5))
    assert learning_rate(config, 99) > learning_rate(config, 100) == pytest.approx(5e-4)
    assert PretrainConfig(epochs=2.5, batch_size=4).resolved(10).iterations == math.ceil(25 / 4)
    with pytest.raises(ValueError, match="unknown pretrain option.*'momentum'"):
        PretrainConfig.from_mapping({"momentum": 0.9}, "my.yaml")
    with pytest.raises(ValueError, match="batch_size must be >= 1"):
        PretrainConfig(batch_size=0)
    with pytest.raises(ValueError, match="epochs must be > 0"):
        PretrainConfig(epochs=0)


def test_epoch_order_is_a_permutation_per_epoch_and_depends_only_on_the_step():
    order = EpochOrder(7, seed=3)
    first_epoch = order.batch(0, 7)
    assert sorted(first_epoch) == list(range(7))
    stream = [i for step in range(5) for i in order.batch(step, 3)]
    assert stream[:7] == first_epoch and sorted(stream[7:14]) == list(range(7))
    assert EpochOrder(7, seed=3).batch(4, 3) == order.batch(4, 3)
    assert EpochOrder(7, seed=4).batch(0, 7) != first_epoch


def test_flipped_training_pair_matches_the_flipped_masks(shapes):
    sample = shapes[0]
    image, target = training_pair(sample, True, torch.device("cpu"))
    assert torch.equal(image, torch.from_numpy(sample.image[:, ::-1].copy()).permute(2, 0, 1).float() / 255)
    expected = boxes_from_masks(target["masks"].numpy())
    np.testing.assert_array_equal(target["boxes"].numpy(), expected)
    _, same = training_pair(sample, False, torch.device("cpu"))
    np.testing.assert_array_equal(same["boxes"].numpy(), sample.boxes)


def test_bad_datasets_are_refused(shapes, tmp_path):
    with pytest.raises(ValueError, match="empty"):
        pretrain("tiny_c4", [], 4, tmp_path / "e.pt", iterations=1, **MICRO_RUN)
    with pytest.raises(ValueError, match="must be fastsegm.data.Sample"):
        pretrain("tiny_c4", [(torch.zeros(3, 8, 8), {})] * 2, 4, tmp_path / "e.pt", iterations=1, **MICRO_RUN)
    flat = shapes[1]
    flat = type(flat)(**{**flat.__dict__, "boxes": flat.boxes.copy()})
    flat.boxes[0, 2] = flat.boxes[0, 0]
    with pytest.raises(ValueError, match="zero width or height"):
        training_pair(flat, False, torch.device("cpu"))

"""Micro-scale fine-tuning of each baseline: losses, frozen / trained parameters, outputs, order,
time budgets, resume, and store_features against output_layers."""

from __future__ import annotations

import csv
import json

import pytest
import torch

from baseline_fixtures import TARGET_CLASSES, model_tensors, train_split

BASELINES = ("full", "output_layers", "store_features")
#: lr well above the paper's: a few dozen steps must visibly move a randomly initialised network.
CONFIG = {"lr": 0.01, "warmup_iterations": 2, "epochs": 3, "checkpoint_every": 4}


def _config(**changes):
    from fastsegm.baselines import FinetuneConfig

    return FinetuneConfig(**{**CONFIG, **changes})


def _validator(micro_data):
    from fastsegm.baselines import SplitValidator
    from fastsegm.data import open_split

    return SplitValidator(open_split("synth_ycbv", micro_data["root"], micro_data["val"], progress=False))


@pytest.fixture(scope="module")
def runs(micro_data, pretrained, tmp_path_factory):
    """One 3-epoch run per baseline, with epoch selection on 4 validation images."""
    from fastsegm.baselines import finetune
    from fastsegm.provenance import RunMeta

    out = tmp_path_factory.mktemp("runs")
    results = {}
    for baseline in BASELINES:
        results[baseline] = finetune(
            baseline, pretrained, train_split(micro_data), out / baseline, TARGET_CLASSES,
            validator=_validator(micro_data), config=_config(), seed=0, progress=False,
            meta=RunMeta(run="micro", dataset="synth_ycbv", trial=0), one_epoch_snapshot=True)
    return results


def _initial_state(pretrained, baseline):
    from fastsegm.baselines import build_target_model, configure_trainable

    model, taps, _ = build_target_model(pretrained, TARGET_CLASSES, seed=0)
    trainable = configure_trainable(model, taps, baseline, seed=0)
    return dict(model.named_parameters()), trainable


@pytest.mark.parametrize("baseline", BASELINES)
def test_loss_decreases(runs, baseline):
    rows = runs[baseline].state.epoch_rows
    assert len(rows) == 3
    assert rows[-1]["loss"] < rows[0]["loss"] - 0.05, [r["loss"] for r in rows]


@pytest.mark.parametrize("baseline", BASELINES)
def test_frozen_parameters_unchanged_trained_ones_changed(runs, pretrained, baseline):
    initial, trainable = _initial_state(pretrained, baseline)
    final = model_tensors(runs[baseline].model_path)
    assert set(trainable.trainable) == set(runs[baseline].trainable.trainable)
    assert trainable.frozen and trainable.trainable
    for name in trainable.frozen:
        assert torch.equal(final[name], initial[name].detach()), f"frozen {name} changed"
    for name in trainable.trainable:
        assert not torch.equal(final[name], initial[name].detach()), f"trainable {name} did not change"


def test_reinitialised_layers_differ_from_the_pretrained_ones(runs, pretrained):
    before = model_tensors(pretrained)
    for baseline in ("output_layers", "store_features"):
        after = model_tensors(runs[baseline].model_path)
        for name in ("rpn.head.cls_logits.weight", "rpn.head.bbox_pred.weight"):
            assert not torch.allclose(after[name], before[name])
    # full warm-starts the RPN output layers but trains them: changed, yet close to the start
    after = model_tensors(runs["full"].model_path)
    start = before["rpn.head.cls_logits.weight"]
    moved = after["rpn.head.cls_logits.weight"]
    assert not torch.equal(moved, start)
    assert (moved - start).norm() < start.norm()


def test_store_features_first_step_equals_output_layers(runs):
    first_ol = runs["output_layers"].step_losses[0]
    first_sf = runs["store_features"].step_losses[0]
    assert first_ol["indices"] == first_sf["indices"]
    for key, value in first_ol.items():
        if key not in ("step", "indices"):
            assert first_sf[key] == pytest.approx(value, rel=1e-5, abs=1e-6), key
    assert runs["store_features"].state.store_seconds > 0


@pytest.mark.parametrize("baseline", BASELINES)
def test_predict_and_evaluate_run_on_the_result(runs, micro_data, baseline, tmp_path):
    from fastsegm.data import export_gt
    from fastsegm.evaluation import evaluate
    from fastsegm.predict import predict_split

    summary = predict_split(runs[baseline].model_path, "synth_ycbv", micro_data["root"],
                            micro_data["test"], tmp_path / "pred.json", device="cpu", progress=False)
    assert summary["kind"] == "finetuned" and summary["images"] == 6
    export_gt("synth_ycbv", micro_data["root"], micro_data["test"], tmp_path / "gt.json", progress=False)
    records = json.loads((tmp_path / "pred.json").read_text())
    assert len(records) == summary["detections"]
    assert {r["image_id"] for r in records} <= set(range(1, 7))
    metrics = evaluate(tmp_path / "gt.json", tmp_path / "pred.json", coco=False, progress=False)
    for key in ("mAP50_bbox", "mAP50_segm", "mAP70_bbox", "mAP70_segm"):
        assert 0.0 <= metrics[key] <= 100.0


@pytest.mark.parametrize("baseline", BASELINES)
def test_outputs_record_the_selected_epoch(runs, baseline):
    from fastsegm.models.model_file import load_model_file
    from fastsegm.timing import read_timing_csv

    result = runs[baseline]
    folder = result.model_path.parent
    with open(folder / "epochs.csv", newline="") as handle:
        epochs = list(csv.DictReader(handle))
    assert [int(r["epoch"]) for r in epochs] == [1, 2, 3]
    selected = [int(r["epoch"]) for r in epochs if r["selected"] == "1"]
    assert selected == [result.selected_epoch]
    best = max(float(r["mAP50_segm"]) for r in epochs)
    assert float(epochs[result.selected_epoch - 1]["mAP50_segm"]) == best
    metadata = load_model_file(result.model_path, "finetuned").metadata
    assert metadata["epoch"] == result.selected_epoch and metadata["seed"] == 0
    assert metadata["config"]["lr"] == CONFIG["lr"] and metadata["preset"]["num_classes"] == TARGET_CLASSES
    rows = read_timing_csv(folder / "timing.csv")
    main_rows = [r for r in rows if r["variant"] == ""]
    phases = [r["phase"] for r in main_rows]
    assert phases == (["store_features", "finetune"] if baseline == "store_features" else ["finetune"])
    finetune_row = main_rows[-1]
    assert float(finetune_row["seconds"]) == pytest.approx(result.train_seconds)
    assert finetune_row["method"] == baseline and finetune_row["budget_s"] == ""
    assert finetune_row["shuffle"] == "True" and finetune_row["run"] == "micro"
    # Each row shows its conditions: the steps' process CPU time (the selected epoch's) and threads.
    selected_clock = result.state.epoch_rows[result.selected_epoch - 1]
    for row in main_rows:
        assert float(row["cpu_seconds"]) > 0 and int(row["threads"]) == 1  # the tests run at one thread
    assert float(finetune_row["cpu_seconds"]) == pytest.approx(selected_clock["train_cpu_seconds"])
    meta = json.loads((folder / "meta.json").read_text())
    assert meta["method"] == baseline and meta["budget_s"] is None and meta["shuffle"] is True
    assert not (folder / "checkpoint.pt").exists()


def test_one_epoch_snapshot_is_the_one_epoch_run(runs, micro_data, pretrained, tmp_path):
    from fastsegm.baselines import finetune
    from fastsegm.timing import read_timing_csv

    one_epoch = finetune("output_layers", pretrained, train_split(micro_data), tmp_path, TARGET_CLASSES,
                         config=_config(epochs=1), seed=0, progress=False)
    folder = runs["output_layers"].model_path.parent
    snapshot, alone = model_tensors(folder / "one_epoch.pt"), model_tensors(one_epoch.model_path)
    assert all(torch.equal(snapshot[name], alone[name]) for name in alone)
    assert json.loads((folder / "one_epoch.meta.json").read_text())["variant"] == "one_epoch"
    rows = [r for r in read_timing_csv(folder / "timing.csv") if r["variant"] == "one_epoch"]
    assert [r["phase"] for r in rows] == ["finetune"]
    assert float(rows[0]["seconds"]) == pytest.approx(runs["output_layers"].state.epoch_rows[0]["train_seconds"])


@pytest.mark.parametrize("baseline", BASELINES)
def test_models_index_lists_the_selected_model_and_the_snapshot(runs, baseline):
    from fastsegm.model_index import read_models_index

    folder = runs[baseline].model_path.parent
    entries = read_models_index(folder / "models.json")
    assert [(e["name"], e["file"], e["model_kind"]) for e in entries] == \
        [("model", "model.pt", "finetuned"), ("one_epoch", "one_epoch.pt", "finetuned")]
    assert entries[0]["meta"] == json.loads((folder / "meta.json").read_text())
    assert entries[1]["meta"] == json.loads((folder / "one_epoch.meta.json").read_text())
    assert entries[0]["meta"]["method"] == baseline and entries[0]["meta"]["head"] is None


def test_shuffled_epochs_differ_and_repeat_with_the_seed(runs):
    steps = runs["output_layers"].step_losses
    first = [s["indices"][0] for s in steps[:10]]
    second = [s["indices"][0] for s in steps[10:20]]
    assert sorted(first) == list(range(10)) and first != list(range(10)) and first != second
    assert first == [s["indices"][0] for s in runs["full"].step_losses[:10]]


def test_no_shuffle_trains_in_stream_order(micro_data, pretrained, tmp_path):
    from fastsegm.baselines import finetune

    result = finetune("store_features", pretrained, train_split(micro_data), tmp_path, TARGET_CLASSES,
                      config=_config(epochs=1), shuffle=False, seed=3, progress=False)
    assert [s["indices"] for s in result.step_losses] == [[i] for i in range(10)]
    assert json.loads((tmp_path / "meta.json").read_text())["shuffle"] is False


def test_time_budgets_save_models_and_stop_at_the_last(micro_data, pretrained, tmp_path):
    from fastsegm.baselines import finetune
    from fastsegm.models.model_file import load_model_file
    from fastsegm.timing import read_timing_csv

    budgets = [0.15, 0.3]
    result = finetune("output_layers", pretrained, train_split(micro_data), tmp_path, TARGET_CLASSES,
                      config=_config(), budgets=budgets, seed=0, progress=False)
    iterations = []
    for budget in budgets:
        path = result.budget_paths[budget]
        metadata = load_model_file(path, "finetuned").metadata
        assert metadata["budget_s"] == budget and metadata["train_seconds"] >= budget
        assert metadata["meta"]["budget_s"] == budget
        iterations.append(metadata["iteration"])
        assert json.loads(path.with_name(path.stem + ".meta.json").read_text())["budget_s"] == budget
    assert iterations[0] < iterations[1] == result.state.step  # stopped right after the last budget
    rows = read_timing_csv(tmp_path / "timing.csv")
    assert sorted(float(r["budget_s"]) for r in rows) == budgets
    assert all(r["phase"] == "finetune" for r in rows)
    cpu = [float(r["cpu_seconds"]) for r in sorted(rows, key=lambda r: float(r["budget_s"]))]
    assert 0 < cpu[0] < cpu[1] == pytest.approx(result.state.train_cpu_seconds)
    metadata = load_model_file(tmp_path / "model.pt", "finetuned").metadata
    assert metadata["meta"]["budget_s"] == budgets[-1] and metadata["epoch"] is None
    from fastsegm.model_index import read_models_index

    entries = read_models_index(tmp_path / "models.json")
    assert [e["name"] for e in entries] == ["model", "budget_0.15s", "budget_0.3s"]
    assert [e["meta"]["budget_s"] for e in entries] == [0.3, 0.15, 0.3]


class _Interrupting:
    """A dataset that fails at its `fail_at`-th read (0-based), as a killed job would stop."""

    def __init__(self, dataset, fail_at):
        self.dataset, self.fail_at, self.reads = dataset, fail_at, 0

    def __len__(self):
        return len(self.dataset)

    def __getattr__(self, name):
        return getattr(self.dataset, name)

    def __getitem__(self, index):
        if self.reads == self.fail_at:
            raise RuntimeError("interrupted")
        self.reads += 1
        return self.dataset[index]


def test_resume_continues_from_the_checkpoint(runs, micro_data, pretrained, tmp_path):
    from fastsegm.baselines import finetune

    kwargs = dict(validator=_validator(micro_data), config=_config(), progress=False)
    with pytest.raises(RuntimeError, match="interrupted"):
        finetune("output_layers", pretrained, _Interrupting(train_split(micro_data), 14), tmp_path,
                 TARGET_CLASSES, seed=0, **kwargs)
    assert (tmp_path / "checkpoint.pt").exists() and not (tmp_path / "model.pt").exists()
    with pytest.raises(ValueError, match="checkpoint of another run"):
        finetune("output_layers", pretrained, train_split(micro_data), tmp_path, TARGET_CLASSES,
                 seed=1, **kwargs)
    resumed = finetune("output_layers", pretrained, train_split(micro_data), tmp_path, TARGET_CLASSES,
                       seed=0, **kwargs)
    assert resumed.state.resumed_from == [12]  # the checkpoint every 4 steps before the failure
    assert resumed.step_losses[0]["step"] == 12
    uninterrupted = runs["output_layers"]
    assert resumed.selected_epoch == uninterrupted.selected_epoch
    assert [r["mAP50_segm"] for r in resumed.state.epoch_rows] == \
        [r["mAP50_segm"] for r in uninterrupted.state.epoch_rows]
    ours, theirs = model_tensors(resumed.model_path), model_tensors(uninterrupted.model_path)
    assert all(torch.equal(ours[name], theirs[name]) for name in theirs)
    last = [s["loss"] for s in uninterrupted.step_losses[12:]]
    assert [s["loss"] for s in resumed.step_losses] == pytest.approx(last, rel=1e-6)


def test_a_lost_snapshot_makes_the_run_start_over(micro_data, pretrained, tmp_path):
    # A workflow removes a failed job's outputs before running it again: the one-epoch snapshot
    # written before the checkpoint is gone, and a resumed run would never write it again.
    from fastsegm.baselines import finetune

    kwargs = dict(validator=_validator(micro_data), config=_config(), progress=False, one_epoch_snapshot=True)
    with pytest.raises(RuntimeError, match="interrupted"):
        finetune("output_layers", pretrained, _Interrupting(train_split(micro_data), 14), tmp_path,
                 TARGET_CLASSES, seed=0, **kwargs)
    assert (tmp_path / "one_epoch.pt").exists() and (tmp_path / "checkpoint.pt").exists()
    (tmp_path / "one_epoch.pt").unlink()
    again = finetune("output_layers", pretrained, train_split(micro_data), tmp_path, TARGET_CLASSES,
                     seed=0, **kwargs)
    assert again.state.resumed_from == [] and (tmp_path / "one_epoch.pt").exists()
    assert (tmp_path / "models.json").exists()


def test_a_checkpoint_without_cpu_time_leaves_it_unknown():
    """A run resumed from a checkpoint written before CPU time was recorded cannot know it: None
    (an empty cell, never flagged), not the CPU time of the resumed part alone."""
    from fastsegm.baselines.outputs import timing_rows
    from fastsegm.baselines.run_state import RunState
    from fastsegm.provenance import RunMeta

    old = RunState.from_dict({"step": 5, "epoch": 0, "train_seconds": 2.0})
    assert old.train_cpu_seconds is None and old.threads is None
    assert RunState.from_dict({"step": 0, "train_seconds": 0.0}).train_cpu_seconds == 0.0
    rows = timing_rows(RunMeta(dataset="d", method="full"), 2.0, 5, None, None, "cpu",
                       finetune_cpu_seconds=old.train_cpu_seconds, threads=old.threads)
    assert [(r["phase"], r["cpu_seconds"], r["threads"]) for r in rows] == [("finetune", None, None)]

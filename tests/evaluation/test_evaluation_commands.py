"""`fastsegm evaluate` on the command line: METRICS.json contents, meta options, error exits, and
the folder mode (every model of a training folder, torch-free)."""

from __future__ import annotations

import json

import pytest

from evaluation_cases import det, make_gt
from fastsegm.cli import main

A, B = [0, 0, 10, 10], [20, 20, 30, 30]


@pytest.fixture
def files(tmp_path):
    gt = make_gt([(1, 1, A), (1, 2, B)])
    preds = [det(1, 1, A, 0.9), det(1, 2, B, 0.8), det(1, 2, A, 0.3)]
    (tmp_path / "gt.json").write_text(json.dumps(gt))
    (tmp_path / "pred.json").write_text(json.dumps(preds))
    return tmp_path


def test_writes_metrics_with_meta_and_coco(files, capsys):
    meta = files / "meta.json"
    meta.write_text(json.dumps({"run": "micro", "method": "ours", "trial": 1, "n_B": 5}))
    out = files / "out" / "metrics.json"
    code = main(["-q", "evaluate", "--gt", str(files / "gt.json"), "--pred", str(files / "pred.json"),
                 "--out", str(out), "--box-convention", "voc", "--meta-json", str(meta),
                 "--meta", "trial=2", "--meta", "shuffle=false", "--meta", "budget_s=60",
                 "--meta", "variant=null"])
    assert code == 0
    metrics = json.loads(out.read_text())
    assert metrics["mAP50_bbox"] == pytest.approx(100.0) and metrics["box_convention"] == "voc"
    assert metrics["meta"] == {"run": "micro", "dataset": None, "method": "ours", "head": None, "variant": None,
                               "trial": 2, "seed": None, "n_B": 5, "budget_s": 60.0,
                               "shuffle": False}
    assert set(metrics["coco"]) == {"AP50_bbox", "AP50_segm", "AP70_bbox", "AP70_segm"}
    assert set(metrics["per_class"]) == {"mug", "banana", "drill"}
    assert metrics["per_class"]["banana"]["category_id"] == 2
    assert json.loads(capsys.readouterr().out)["mAP50_segm"] == 100.0
    assert [p.name for p in out.parent.iterdir()] == ["metrics.json"]   # no temporary left


def test_no_coco_writes_null(files):
    out = files / "metrics.json"
    assert main(["-q", "evaluate", "--gt", str(files / "gt.json"), "--pred", str(files / "pred.json"),
                 "--out", str(out), "--no-coco"]) == 0
    assert json.loads(out.read_text())["coco"] is None


@pytest.mark.parametrize("extra, message", [
    (["--meta", "trial=first"], "--meta trial=first: expected int"),
    (["--meta", "colour=red"], "--meta colour: unknown field"),
    (["--meta", "shuffle=maybe"], "expected bool"),
    (["--meta", "trial"], "expected KEY=VALUE"),
])
def test_bad_meta_is_an_error_exit(files, capsys, extra, message):
    code = main(["evaluate", "--gt", str(files / "gt.json"), "--pred", str(files / "pred.json"),
                 "--out", str(files / "m.json"), *extra])
    assert code == 2
    assert message in capsys.readouterr().err
    assert not (files / "m.json").exists()


def test_bad_meta_json_and_bad_predictions_are_error_exits(files, capsys):
    meta = files / "meta.json"
    meta.write_text(json.dumps({"trial": "one"}))
    assert main(["evaluate", "--gt", str(files / "gt.json"), "--pred", str(files / "pred.json"),
                 "--out", str(files / "m.json"), "--meta-json", str(meta)]) == 2
    assert "meta field 'trial': expected int or null" in capsys.readouterr().err
    (files / "pred.json").write_text(json.dumps([{"image_id": 4}]))
    assert main(["evaluate", "--gt", str(files / "gt.json"), "--pred", str(files / "pred.json"),
                 "--out", str(files / "m.json")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("fastsegm evaluate: error: ") and "predictions[0]" in err
    assert "missing key(s)" in err


# --- folder mode: every model of a training folder -------------------------------------------------

META = {"run": "micro", "dataset": "synth_ycbv", "method": "ours", "head": "falkon", "variant": None,
        "trial": 0, "seed": 7, "n_B": 2, "budget_s": None, "shuffle": True}


def _folder(files, names=("ours_nB2", "ours_nB5"), preds=None, entries=None):
    """A training folder under `files`: models/models.json, predictions/{name}.json per name."""
    folder = files / "trial0"
    (folder / "models").mkdir(parents=True)
    (folder / "predictions").mkdir()
    good = [det(1, 1, A, 0.9), det(1, 2, B, 0.8)]
    for name in names:
        (folder / "predictions" / f"{name}.json").write_text(json.dumps((preds or {}).get(name, good)))
        (folder / "models" / f"{name}.pt").write_bytes(b"")   # the index lists existing files only
    if entries is None:
        entries = [{"name": name, "file": f"{name}.pt", "model_kind": "kernel_heads",
                    "meta": {**META, "n_B": 2 + 3 * k}} for k, name in enumerate(names)]
    (folder / "models" / "models.json").write_text(json.dumps(
        {"kind": "fastsegm.models_index", "version": 1, "models": entries}))
    return folder


def _folder_args(files, folder):
    return ["-q", "evaluate", "--gt", str(files / "gt.json"), "--models", str(folder / "models" / "models.json"),
            "--pred-dir", str(folder / "predictions"), "--out-dir", str(folder / "metrics")]


def test_folder_mode_scores_every_model_as_the_one_file_mode_does(files, capsys):
    folder = _folder(files, preds={"ours_nB5": [det(1, 1, A, 0.9)]})
    assert main(_folder_args(files, folder) + ["--no-coco"]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert set(printed) == {"ours_nB2", "ours_nB5"}
    first = json.loads((folder / "metrics" / "ours_nB2.json").read_text())
    second = json.loads((folder / "metrics" / "ours_nB5.json").read_text())
    assert first["meta"] == META and second["meta"]["n_B"] == 5
    assert first["mAP50_segm"] == pytest.approx(100.0) and second["mAP50_segm"] == pytest.approx(50.0)
    assert first["coco"] is None
    # The same numbers as the one-file command with the entry's meta.
    (files / "meta.json").write_text(json.dumps(META))
    single = files / "single.json"
    assert main(["-q", "evaluate", "--gt", str(files / "gt.json"), "--pred",
                 str(folder / "predictions" / "ours_nB2.json"), "--out", str(single), "--no-coco",
                 "--meta-json", str(files / "meta.json")]) == 0
    assert json.loads(single.read_text()) == first
    assert sorted(p.name for p in (folder / "metrics").iterdir()) == ["ours_nB2.json", "ours_nB5.json"]


def test_folder_mode_passes_the_conventions_and_the_bootstrap_to_every_model(files, capsys):
    folder = _folder(files)
    assert main(_folder_args(files, folder) + ["--no-coco", "--ap-convention", "authors", "--bootstrap", "20",
                                               "--bootstrap-seed", "5"]) == 0
    for name in ("ours_nB2", "ours_nB5"):
        metrics = json.loads((folder / "metrics" / f"{name}.json").read_text())
        assert (metrics["ap_convention"], metrics["box_convention"]) == ("authors", "authors")
        assert (metrics["bootstrap"]["resamples"], metrics["bootstrap"]["seed"]) == (20, 5)
    other = _folder(files / "other")
    assert main(_folder_args(files, other) + ["--ap-convention", "authors", "--box-convention", "continuous"]) == 2
    assert "box convention 'continuous' cannot go with it" in capsys.readouterr().err
    assert not (other / "metrics").exists()   # refused before anything is read


def test_folder_mode_reads_the_ground_truth_once(files, monkeypatch):
    import fastsegm.evaluation.ground_truth as ground_truth

    calls = []
    real = ground_truth.load_ground_truth
    monkeypatch.setattr(ground_truth, "load_ground_truth", lambda gt: calls.append(gt) or real(gt))
    folder = _folder(files, names=("a", "b", "c"))
    assert main(_folder_args(files, folder) + ["--no-coco"]) == 0
    assert len(calls) == 1 and len(list((folder / "metrics").iterdir())) == 3


def test_folder_mode_names_a_missing_prediction_file(files, capsys):
    folder = _folder(files)
    (folder / "predictions" / "ours_nB5.json").unlink()
    assert main(_folder_args(files, folder)) == 2
    err = capsys.readouterr().err
    assert "models.json: no prediction file for 1 model(s)" in err
    assert str(folder / "predictions" / "ours_nB5.json") in err
    assert not (folder / "metrics").exists()   # checked before scoring anything


@pytest.mark.parametrize("entry, message", [
    ({"name": "m", "file": "m.pt", "model_kind": "kernel_heads"}, "models[0]: missing key(s) ['meta']"),
    ({"name": "m", "file": "m.pt", "model_kind": "kernel_heads", "meta": None}, "models[0]: meta must be an object"),
    ({"name": "m", "file": "m.pt", "model_kind": "kernel_heads", "meta": {**META, "trial": "one"}},
     "models[0] (m): meta field 'trial': expected int or null"),
    ({"name": ".m", "file": "m.pt", "model_kind": "kernel_heads", "meta": META}, "must be a file stem"),
])
def test_folder_mode_names_a_bad_index_entry(files, capsys, entry, message):
    folder = _folder(files, names=("m",), entries=[entry])
    assert main(_folder_args(files, folder)) == 2
    err = capsys.readouterr().err
    assert str(folder / "models" / "models.json") in err and message in err
    assert not (folder / "metrics").exists()


def test_folder_mode_names_a_bad_prediction_file_and_a_bad_index(files, capsys):
    folder = _folder(files, preds={"ours_nB5": [{"image_id": 4}]})
    assert main(_folder_args(files, folder)) == 2
    err = capsys.readouterr().err
    assert "model ours_nB5: " in err and "predictions[0]" in err
    (folder / "models" / "models.json").write_text(json.dumps({"kind": "other", "version": 1, "models": []}))
    assert main(_folder_args(files, folder)) == 2
    assert "kind 'other'; expected 'fastsegm.models_index'" in capsys.readouterr().err


@pytest.mark.parametrize("args, message", [
    (["--models", "m.json"], "folder mode needs --models, --pred-dir and --out-dir; missing ['--pred-dir', '--out-dir']"),
    (["--models", "m.json", "--pred-dir", "p", "--out-dir", "o", "--pred", "x.json"], "do not mix"),
    ([], "give --pred and --out (one file) or --models"),
])
def test_modes_do_not_mix(files, capsys, args, message):
    assert main(["evaluate", "--gt", str(files / "gt.json"), *args]) == 2
    assert message in capsys.readouterr().err


def test_folder_mode_does_not_import_torch(files):
    """The DAG's evaluation jobs are torch-free: `fastsegm evaluate` in a fresh interpreter never loads it."""
    import subprocess
    import sys

    folder = _folder(files)
    code = ("import sys; from fastsegm.cli import main; rc = main(sys.argv[1:]); "
            "assert 'torch' not in sys.modules, 'torch was imported'; sys.exit(rc)")
    done = subprocess.run([sys.executable, "-c", code, *_folder_args(files, folder)],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert (folder / "metrics" / "ours_nB5.json").exists()

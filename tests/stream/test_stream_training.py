"""Extraction during the stream equals offline extraction; falling behind at an impossible rate;
training after the stream, its time from the last frame, and `fastsegm stream`."""

from __future__ import annotations

import json

import pytest
import torch

from fastsegm.cli import main


@pytest.fixture(scope="module")
def network(micro_ho3d):
    from fastsegm.models import load_pretrained

    model, taps, _ = load_pretrained(micro_ho3d["pretrained"])
    return model, taps


@pytest.fixture(scope="module")
def frames(micro_ho3d):
    from fastsegm.data import open_split

    return open_split("synth_ho3d", micro_ho3d["root"], micro_ho3d["splits"] / "train.txt", train=True,
                      progress=False)


@pytest.fixture(scope="module")
def settings(micro_ho3d):
    from fastsegm.stream import stream_settings

    return stream_settings(micro_ho3d["method_config"], "synth_ho3d", seed=5, n_B=2)


def test_stream_features_equal_offline_extraction(network, frames, settings, tmp_path):
    from fastsegm.features.cache import load_cache
    from fastsegm.features.extract import extract_features
    from fastsegm.stream import extract_stream

    model, taps = network
    tensors, report, _ = extract_stream(model, taps, frames, rate=None, n_B=settings.n_B, BS=settings.BS,
                                        seed=settings.seed, extraction=dict(settings.extraction))
    extract_features(model, taps, frames, tmp_path / "cache", n_B_max=settings.n_B, BS=settings.BS,
                     seed=settings.seed, progress=False, **dict(settings.extraction))
    _, offline = load_cache(tmp_path / "cache")
    assert sorted(tensors) == sorted(offline)
    for name in offline:
        assert torch.equal(tensors[name], offline[name]), name
    assert report.frames == len(frames) == 12 and len(report.extraction_s) == 12


def test_an_impossible_rate_falls_behind_and_a_slow_one_keeps_up(network, frames, settings):
    from fastsegm.stream import extract_stream

    model, taps = network
    common = dict(n_B=settings.n_B, BS=settings.BS, seed=settings.seed, extraction=dict(settings.extraction))
    _, fast, _ = extract_stream(model, taps, frames, rate=10000.0, queue_size=1, **common)
    assert fast.fell_behind and not fast.keeps_up and fast.behind_from is not None
    assert fast.backlog_at_end > 1 and fast.blocked_s > 0
    # Well under the measured extraction rate, with room for a loaded machine.
    rate = min(fast.extraction_fps / 4, 20.0)
    _, slow, _ = extract_stream(model, taps, frames, rate=rate, queue_size=4, **common)
    assert slow.keeps_up and slow.behind_from is None and slow.backlog_at_end <= 2
    assert slow.stream_s == pytest.approx(11 / rate, rel=0.2)


def test_stream_train_times_the_last_frame_to_the_model(network, frames, settings):
    from fastsegm.stream import stream_train
    from fastsegm.timing import ACQUISITION_PHASES, after_acquisition_time

    model, taps = network
    modules, report = stream_train(model, taps, frames, settings, rate=None, classes=[1, 2, 3, 4, 5])
    assert modules.detection is not None and sorted(modules.detection.classifiers)
    assert {"extraction", "cache_read", "stage2", "rpn", "detection", "segmentation"} <= set(report.phases)
    after = after_acquisition_time(report.phases)
    # From the last frame: its own extraction (and any backlog) plus everything after the stream.
    assert report.last_frame_to_model_s >= after
    assert report.last_frame_to_model_s <= after + report.last_frame_to_features_s + 1.0
    assert set(ACQUISITION_PHASES) & set(report.phases) == {"extraction"}


def test_stream_cli_writes_model_and_report(micro_ho3d, tmp_path, capsys):
    out = tmp_path / "stream"
    code = main(["-q", "stream", "--dataset", "synth_ho3d", "--root", str(micro_ho3d["root"]), "--model",
                 str(micro_ho3d["pretrained"]), "--config", str(micro_ho3d["method_config"]), "--train-split",
                 str(micro_ho3d["splits"] / "train.txt"), "--seed", "0", "--n-b", "2", "--rate", "max",
                 "--out", str(out), "--method", "ours", "--variant", "stream", "--head", "falkon"])
    assert code == 0
    assert "last frame to model" in capsys.readouterr().out
    from fastsegm.stream.run import read_stream_report
    from fastsegm.timing import read_timing_csv

    report = read_stream_report(out / "stream.json")
    assert report["frames"] == 12 and report["rate_fps"] is None and report["last_frame_to_model_s"] > 0
    # Whose stream it is, as tabulate joins it: the model's meta and file stem.
    meta = {"method": "ours", "variant": "stream", "head": "falkon", "n_B": 2, "seed": 0, "trial": 0}
    assert {k: report["meta"][k] for k in meta} == meta and report["model"] == "model_stream"
    assert read_stream_report(out / "stream.json", joined=True)["model"] == "model_stream"
    index = json.loads((out / "models.json").read_text())
    assert index["models"][0]["meta"]["variant"] == "stream"
    # Its timing rows are the stream's phases, the extraction during acquisition among them.
    rows = read_timing_csv(out / "timing.csv")
    assert {r["phase"] for r in rows} >= {"extraction", "stage2", "rpn", "detection", "segmentation"}
    assert {r["variant"] for r in rows} == {"stream"} and all(r["threads"] for r in rows)
    # `fastsegm predict` reads the model like any trained one.
    code = main(["-q", "predict", "--model", str(out / "model_stream.pt"), "--dataset", "synth_ho3d", "--root",
                 str(micro_ho3d["root"]), "--split", str(micro_ho3d["splits"] / "test.txt"), "--out",
                 str(tmp_path / "pred.json")])
    assert code == 0 and isinstance(json.loads((tmp_path / "pred.json").read_text()), list)


def test_stream_cli_bad_input(micro_ho3d, tmp_path):
    base = ["-q", "stream", "--dataset", "synth_ho3d", "--root", str(micro_ho3d["root"]), "--model",
            str(tmp_path / "missing.pt"), "--train-split", str(micro_ho3d["splits"] / "train.txt"), "--seed", "0",
            "--out", str(tmp_path / "o")]
    assert main(base + ["--rate", "3"]) == 2
    with pytest.raises(SystemExit):
        main(base + ["--rate", "-1"])

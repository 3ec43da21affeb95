"""`run_stream`: a split replayed as a stream at a rate, protocol Ours trained on it, the model and
the stream's measurements written (what `fastsegm stream` does; docs/robot.md#stream-based-training).

Outputs in OUT: `model_stream.pt` (a "kernel_heads" model file for `fastsegm predict`),
`models.json` (method `ours_stream` unless the workflow names the run), `timing.csv` (the timed
phases, as `fastsegm train` writes them) and `stream.json`: the `StreamReport` (rate, frames,
extraction per frame and its frames per second, whether and from which frame extraction fell
behind, the backlog, the time from the last frame to features and to a ready model, the phases)
with the run's identity (`meta`, the model's `RunMeta`, and `model`, its file stem: what
`fastsegm tabulate --streams` joins it to the model's metrics by).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

MODEL_NAME = "model_stream.pt"
REPORT_NAME = "stream.json"
TIMING_NAME = "timing.csv"
METHOD = "ours_stream"


def run_stream(pretrained_path: str | os.PathLike, dataset: str, root: str | os.PathLike,
               train_split: str | os.PathLike, config: Any, seed: int, out_dir: str | os.PathLike, *,
               rate: float | None, n_B: int | None = None, queue_size: int = 4, trial: int = 0,
               run: str | None = None, device: Any = None, progress: bool = True, method: str = METHOD,
               variant: str | None = None, head: str | None = None) -> dict[str, Any]:
    """Stream `train_split`'s frames at `rate` (None: as fast as they are read), train Ours, write
    OUT/model_stream.pt, OUT/models.json, OUT/timing.csv and OUT/stream.json; returns what
    stream.json holds. method / variant / head: the run's identity in the model's meta and timing
    rows (the workflow runs it as variant "stream" of its Ours method).
    Raises FileNotFoundError / ValueError naming the bad file or setting."""
    import torch

    from fastsegm.atomic import write_json
    from fastsegm.data import load_manifest, open_split
    from fastsegm.heads.serialization import MODEL_KIND
    from fastsegm.model_index import index_path, model_entry, write_models_index
    from fastsegm.models import load_pretrained
    from fastsegm.protocols.train import sha256_file
    from fastsegm.provenance import RunMeta
    from fastsegm.stream.training import stream_metadata, stream_settings, stream_train
    from fastsegm.timing import PhaseTimer, write_timing_csv

    manifest = load_manifest(dataset)
    for path, what in ((pretrained_path, "pre-trained model file"), (train_split, "training split file")):
        if not Path(path).is_file():
            raise FileNotFoundError(f"{what} {path} does not exist")
    settings = stream_settings(config, manifest.name, seed, n_B)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    index_path(out_dir).unlink(missing_ok=True)  # an index says the model is complete
    device = torch.device(device) if device is not None else torch.device(
        "cuda" if torch.cuda.is_available() else "cpu")
    model, taps, metadata = load_pretrained(pretrained_path)
    model.to(device)
    frames = open_split(manifest, root, train_split, train=True, progress=progress)
    timer = PhaseTimer(device)
    modules, report = stream_train(model, taps, frames, settings, rate=rate, classes=sorted(manifest.classes),
                                   queue_size=queue_size, device=device, timer=timer)
    pretrained = {"path": str(pretrained_path), "sha256": sha256_file(pretrained_path),
                  "preset": metadata.get("preset")}
    meta = RunMeta(run=run, dataset=manifest.name, method=method, head=head, variant=variant, trial=trial,
                   seed=seed, n_B=settings.n_B, shuffle=settings.shuffle)
    model_file = out_dir / MODEL_NAME
    modules.save(model_file, stream_metadata(settings, report, sorted(modules.detection.classifiers), pretrained,
                                             meta.to_dict()))
    summary = {"run": run, "dataset": manifest.name, "trial": trial, "seed": seed, "n_B": settings.n_B,
               "split": str(train_split), "device": str(device), "torch_threads": torch.get_num_threads(),
               **report.to_dict(), "meta": meta.to_dict(), "model": model_file.stem}
    write_timing_csv(out_dir / TIMING_NAME, timer.rows(meta, str(device)))
    write_json(out_dir / REPORT_NAME, summary)
    write_models_index(out_dir, [model_entry(out_dir, model_file, MODEL_KIND, meta)])
    return summary


def read_stream_report(path: str | os.PathLike, joined: bool = False) -> dict[str, Any]:
    """A stream.json back (the report's stream table; `fastsegm tabulate --streams`), torch-free.
    joined: also require the model's `meta` and `model` stem that tabulate joins it by. Raises
    FileNotFoundError / ValueError naming the file when it is missing or lacks the measured times."""
    from fastsegm.data.json_files import read_json

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"stream file {path} does not exist (written by `fastsegm stream`)")
    data = read_json(path, "stream file")
    needed = ("rate_fps", "frames", "extraction_fps", "fell_behind", "keeps_up", "last_frame_to_model_s")
    missing = [key for key in needed if not isinstance(data, dict) or key not in data]
    if missing:
        raise ValueError(f"{path}: not a stream file (no {missing}; `fastsegm stream` writes them)")
    if joined and (not isinstance(data.get("meta"), dict) or not isinstance(data.get("model"), str)):
        raise ValueError(f"{path}: the stream file does not say whose it is (meta object and model stem)")
    return data

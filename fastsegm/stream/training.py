"""Training from a stream (docs/robot.md#stream-based-training): protocol Ours fitted when the
last frame has been extracted, and the time from that frame to a ready model.

`stream_train` = `extract_stream` (features sampled while the frames arrive), then Stage 2 of
Alg. 1 on the joined records (`training_set_from_tensors`, the builder a batch fit and the
incremental learner use; phase "stage2") and the Minibootstrap and segmentation fits
(`fit_online_modules`: "statistics", "rpn", "detection", "segmentation"). With the stream's
seed, n_B and BS its training set is that of `fastsegm train --protocol ours` on the same frames
at that n_B: only when the features are extracted differs.
"""

from __future__ import annotations

import time
from typing import Any, Mapping, Sequence

from fastsegm.features.cache import CacheManifest
from fastsegm.features.extract import MODULES, negative_quota
from fastsegm.features.training_set_builder import training_set_from_tensors
from fastsegm.incremental.learner import IncrementalSettings
from fastsegm.stream.extraction import StreamReport, extract_stream
from fastsegm.timing import PhaseTimer, untimed

#: The settings of a stream run are those of one incremental update (n_B, BS, seed, heads,
#: extraction, shuffle): `fastsegm.incremental.learner.IncrementalSettings`.
StreamSettings = IncrementalSettings


def stream_settings(config: Any, dataset: str, seed: int, n_B: int | None = None) -> StreamSettings:
    """Protocol Ours' settings for the dataset named `dataset` (a manifest's name: the config's
    `datasets:` section of that name applies, else its defaults) from a method config (path,
    mapping, list, or None for the built-in defaults), n_B defaulting to the config's
    benchmark_n_B."""
    from fastsegm.heads.config import resolve_config
    from fastsegm.protocols.method_config import load_method_config, resolve_protocol_config

    protocol = resolve_protocol_config(load_method_config(config), dataset, "ours")
    return StreamSettings(n_B=int(n_B or protocol["benchmark_n_B"]), BS=int(protocol["BS"]), seed=int(seed),
                          heads=resolve_config(dict(protocol["heads"], seed=int(seed))),
                          extraction=dict(protocol["extraction"]))


def stream_train(model: Any, taps: Any, frames: Sequence[Any], settings: StreamSettings, *, rate: float | None,
                 classes: Sequence[int] | None = None, queue_size: int = 4, device: Any = None,
                 timer: PhaseTimer | None = None) -> tuple[Any, StreamReport]:
    """Learn protocol Ours from `frames` delivered at `rate` frames per second.

    timer: the PhaseTimer to time the phases with (default a new one; pass one to get its timing
    rows, CPU times included). Returns (the fitted `OnlineModules`, the `StreamReport` with
    last_frame_to_model_s and the phases set). Raises ValueError for an empty stream or a frame of
    an unknown class (named).
    """
    from fastsegm.heads import fit_online_modules

    timer = timer if timer is not None else PhaseTimer(device)
    tensors, report, last_arrival = extract_stream(
        model, taps, frames, rate=rate, n_B=settings.n_B, BS=settings.BS, seed=settings.seed,
        extraction=dict(settings.extraction), classes=classes, queue_size=queue_size, timer=timer)
    num_images = len(frames)
    with timer.phase("stage2", num_images):
        seen = sorted({int(c) for c in tensors["gt.label"].tolist()})
        description = CacheManifest(
            "the stream's records", {"modules": list(MODULES), "num_images": num_images, "n_B_max": settings.n_B, "BS": settings.BS,
                   "quota": negative_quota(settings.n_B, settings.BS, num_images)},
            tensors={name: {"shape": list(value.shape)} for name, value in tensors.items()},
            classes=seen, complete=True)
        training_set = training_set_from_tensors(description, tensors, settings.n_B, settings.BS,
                                                 seed=settings.seed, shuffle=settings.shuffle)
    modules = fit_online_modules(training_set, dict(settings.heads), timer, progress=False)
    ready = time.perf_counter()
    with untimed("the stream's report filled in"):
        report.last_frame_to_model_s = ready - last_arrival
        report.phases = dict(timer.seconds)
    return modules, report


def stream_metadata(settings: StreamSettings, report: StreamReport, classes: Sequence[int],
                    pretrained: Mapping[str, Any], meta: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """The metadata saved with a stream-trained model: enough for `fastsegm predict` (the network
    file and its sha256, the On-line RPN at test), the settings and the stream's report."""
    from fastsegm.timing import after_acquisition_time, train_time

    return {"protocol": "ours", "stream": report.to_dict(), "proposals_at_test": "online", "use_online_rpn": True,
            "pretrained_model": pretrained.get("path"), "pretrained_sha256": pretrained.get("sha256"),
            "pretrained_preset": pretrained.get("preset"), "classes": [int(c) for c in classes],
            "config": settings.to_dict(), "seed": settings.seed, "phases": dict(report.phases),
            "train_time_s": train_time(report.phases), "after_acquisition_s": after_acquisition_time(report.phases),
            **({"meta": dict(meta)} if meta else {})}

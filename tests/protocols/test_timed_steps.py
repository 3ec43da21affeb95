"""Train Time is complete: no step of a protocol runs outside a timed phase (docs/workflow.md, issue 10).

`sys.setprofile` sees every call into torch's C functions while a protocol trains (passes, cache
reads, Stage 2, fits, installing the On-line RPN). Each must happen inside a phase of
fastsegm.timing.PHASES or inside a block marked `untimed` with its reason; any other is work the
Train Time would miss, and fails the test with the line that made it. A step added to the runner
without a timer, or a timer dropped from a step, is caught here, whatever the step is.
"""

from __future__ import annotations

import sys
import traceback

import numpy as np
import pytest
import torch

from fastsegm.data.sample import Sample, boxes_from_masks
from fastsegm.models import presets
from fastsegm.protocols.method_config import resolve_protocol_config
from fastsegm.protocols.registry import get_protocol
from fastsegm.protocols.runner import ProtocolRunner
from fastsegm.timing import PHASES, PhaseTimer, active_phase, untimed

CLASSES = [1, 2, 3]
SMALL_TINY_C4 = {"width": 32, "head_width": 64, "bottleneck": 16, "mask_width": 16}
CONFIG = {"defaults": {"BS": 20, "n_B": [2, 3],
                       "heads": {name: {"M": 20, "maxiter": 3} for name in ("rpn", "detection", "segmentation")}}}


def _sample(index: int, rng: np.random.Generator, height: int = 120, width: int = 160) -> Sample:
    image = rng.integers(0, 256, size=(height, width, 3), dtype=np.uint8)
    masks = np.zeros((2, height, width), dtype=np.uint8)
    labels = np.array([1 + index % 3, 1 + (index + 1) % 3], dtype=np.int64)
    for g in range(2):
        y0, x0 = int(rng.integers(0, height - 40)), int(rng.integers(0, width - 50))
        masks[g, y0:y0 + 30 + 5 * g, x0:x0 + 40] = 1
        image[masks[g] > 0] = (70 * labels[g], 255 - 70 * labels[g], 128)
    return Sample(image=image, boxes=boxes_from_masks(masks), labels=labels, masks=masks,
                  image_id=index + 1, file_name=f"img{index}", source=f"memory/img{index}")


def _is_torch(function) -> bool:
    owner = getattr(function, "__self__", None)
    module = getattr(function, "__module__", None) or getattr(type(owner), "__module__", "") or ""
    return module.startswith("torch") or isinstance(owner, torch.Tensor)


def untimed_torch_calls(work) -> list[str]:
    """Run `work()`; return where it called a torch C function outside every phase and `untimed`
    block (a short stack of the project's frames, innermost last)."""
    found: list[str] = []

    def profile(frame, event, arg):
        if event == "c_call" and active_phase() is None and _is_torch(arg):
            stack = [f"{s.filename.rsplit('fastsegm/', 1)[-1]}:{s.lineno} {s.name}"
                     for s in traceback.extract_stack(frame) if "/fastsegm/" in s.filename]
            found.append(f"{getattr(arg, '__qualname__', arg)} at " + " <- ".join(reversed(stack[-4:])))

    sys.setprofile(profile)
    try:
        work()
    finally:
        sys.setprofile(None)
    return found


@pytest.fixture(scope="module")
def network():
    torch.manual_seed(0)
    model, taps = presets.build_preset("tiny_c4", num_classes=4, **SMALL_TINY_C4)
    return model.eval(), taps


@pytest.fixture(scope="module")
def dataset():
    rng = np.random.default_rng(0)
    return [_sample(i, rng) for i in range(4)]


def test_the_detector_sees_untimed_work_and_accepts_timed_work():
    timer = PhaseTimer()

    def work():
        torch.ones(3).sum()  # untimed: found
        with timer.phase("rpn"):
            torch.ones(3).sum()
        with untimed("a reason"):
            torch.ones(3).sum()

    found = untimed_torch_calls(work)
    assert found and all("ones" in f or "sum" in f for f in found) and len(found) == 2


@pytest.mark.parametrize("protocol", ["ours", "ours_serial", "oos"])
def test_every_protocol_step_runs_inside_a_timed_phase(protocol, network, dataset, tmp_path):
    model, taps = network
    settings = resolve_protocol_config(CONFIG, "synth_ycbv", protocol)
    runner = ProtocolRunner(get_protocol(protocol), model, taps, dataset, CLASSES, settings, seed=0,
                            cache_root=tmp_path, progress=False)
    results = []
    found = untimed_torch_calls(lambda: (runner.run_shared(3), results.extend(runner.run_n_B(n) for n in (2, 3))))
    assert not found, "torch work outside every timed phase:\n" + "\n".join(dict.fromkeys(found))
    for result in results:
        phases = set(result.timer.seconds) | {p.step.phase for p in (*runner.shared_passes, *result.passes)}
        assert phases <= set(PHASES)
        assert {"cache_read", "stage2", "statistics", "detection", "segmentation"} <= phases
        assert ("install_online_rpn" in phases) == (protocol == "ours_serial")
        assert all(result.timer.cpu_seconds[p] is not None and result.timer.threads[p] >= 1
                   for p in result.timer.seconds)
    for record in (*runner.shared_passes, *results[0].passes):
        assert record.seconds > 0 and record.cpu_seconds is not None and record.threads >= 1


def test_a_step_without_a_timer_is_caught(network, dataset, tmp_path, monkeypatch):
    """Remove Stage 2's timer: the same check fails and names the builder."""
    import fastsegm.features.training_set_builder as builder

    timed_build = builder.build_training_set

    def untimed_build(*args, timer=None, **kwargs):
        return timed_build(*args, **kwargs)

    monkeypatch.setattr(builder, "build_training_set", untimed_build)
    monkeypatch.setattr("fastsegm.features.build_training_set", untimed_build)
    model, taps = network
    settings = resolve_protocol_config(CONFIG, "synth_ycbv", "oos")
    runner = ProtocolRunner(get_protocol("oos"), model, taps, dataset, CLASSES, settings, seed=0,
                            cache_root=tmp_path, progress=False)
    runner.run_shared(2)
    found = untimed_torch_calls(lambda: runner.run_n_B(2))
    assert found and any("training_set_builder.py" in f for f in found)

"""Fixtures of the protocol tests: micro synthetic data, a micro pre-trained network, its random twin.

Everything goes through the real CLI (`fastsegm.cli.main`), once per test session.
"""

from __future__ import annotations

import contextlib
import dataclasses
from pathlib import Path

import pytest
import torch

from fastsegm.cli import main
from fastsegm.models.random_init import write_random_init

#: tiny_c4 at micro width: seconds per hundred steps on one core.
MICRO_PRESET_OPTIONS = {"width": 32, "head_width": 64, "bottleneck": 16, "mask_width": 16,
                        "rpn_post_nms_top_n_train": 100, "box_batch_size_per_image": 32}
#: Pre-training steps at micro scale: enough for features that transfer (at 80 steps Ours scored
#: 3.5 mAP50 segm against 0.7 for random features), about 40 s on one core.
MICRO_PRETRAIN_ITERATIONS = 800
#: Pre-training learning rate: half the tiny default (2e-3 at 4 images a step) for 2 images a step.
#: At 2e-3, 800 steps were a gamble (issue 14, benchmarks/micro_margins.py): pre-training seed 0
#: gave 13-21 mAP50 segm on the held-out frames, seed 1 gave 2-7, barely above random features
#: (0.1-2.5); at 1e-3 every protocol scored 8-35 over seeds 0, 1, 2 x torch threads 1, 2.
MICRO_PRETRAIN_LR = 1e-3
#: A method config for micro data: 10 training images, so BS and M shrink with them.
MICRO_METHOD_CONFIG = {
    "defaults": {
        "BS": 50, "n_B": [2, 3],
        "heads": {"rpn": {"M": 100}, "detection": {"M": 100}, "segmentation": {"M": 100}},
    },
}


@dataclasses.dataclass(frozen=True)
class MicroData:
    """Paths of the micro data sets, their splits, and the model files built from them."""

    root: Path
    splits: Path
    method_config: Path
    pretrain_config: Path
    pretrained: Path
    random_init: Path

    def data(self, name: str) -> Path:
        return self.root / name

    def split(self, name: str, which: str) -> Path:
        return self.splits / name / f"{which}.txt"


def run_cli(*argv: str) -> None:
    """`fastsegm ARGV...` in this process; fails the test on a non-zero exit code."""
    code = main(["-q", *map(str, argv)])
    assert code == 0, f"fastsegm {' '.join(map(str, argv))} exited with {code}"


def build_micro(base: Path, seed: int = 0) -> MicroData:
    """Write the micro data sets, their splits and both networks under `base`; returns their paths.

    `seed` seeds the pre-training and the random twin's weights (benchmarks/micro_margins.py
    varies it to measure the spread of the end-to-end margins). Runs at torch's current threads.
    """
    import yaml

    root, splits = base / "data", base / "splits"
    run_cli("synth", "--scale", "micro", "--out", root, "--only", "synth_feature,synth_ycbv")
    for name in ("synth_feature", "synth_ycbv"):
        run_cli("splits", "--dataset", name, "--root", root / name, "--out", splits / name)
    # test_val: the 6 keyframes and the 40 validation frames of the same test scenes, none of them
    # trained on; the end-to-end test scores on it, 6 images alone being too few (issue 14).
    held_out = [line for which in ("test", "val")
                for line in (splits / "synth_ycbv" / f"{which}.txt").read_text().splitlines() if line.strip()]
    (splits / "synth_ycbv" / "test_val.txt").write_text("".join(f"{line}\n" for line in held_out))
    pretrain_config = base / "pretrain.yaml"
    pretrain_config.write_text(yaml.safe_dump({
        "iterations": MICRO_PRETRAIN_ITERATIONS, "batch_size": 2, "lr": MICRO_PRETRAIN_LR, "warmup_iterations": 10,
        "checkpoint_every": 1000, "preset_options": MICRO_PRESET_OPTIONS}))
    pretrained = base / "pretrained.pt"
    run_cli("pretrain", "--dataset", "synth_feature", "--root", root / "synth_feature",
            "--train-split", splits / "synth_feature" / "train.txt", "--config", pretrain_config,
            "--out", pretrained, "--seed", seed)
    method_config = base / "method_micro.yaml"
    method_config.write_text(yaml.safe_dump(MICRO_METHOD_CONFIG))
    random_init = write_random_init(pretrained, base / "random_init.pt", seed=seed)
    return MicroData(root, splits, method_config, pretrain_config, pretrained, random_init)


@contextlib.contextmanager
def one_torch_thread():
    """Run the block at one torch thread, then restore the count.

    For session and module fixtures: they are set up before the autouse `_one_thread` below, so
    without this they would run at torch's default, the machine's core count, and their numbers
    would change from one machine to the next.
    """
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        yield
    finally:
        torch.set_num_threads(threads)


@pytest.fixture(scope="session")
def micro(tmp_path_factory) -> MicroData:
    with one_torch_thread():
        return build_micro(tmp_path_factory.mktemp("protocols_micro"))


@pytest.fixture(autouse=True)
def _one_thread():
    # Tests share two cores with other jobs; one thread also keeps results reproducible.
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)

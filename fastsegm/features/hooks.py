"""Reading F_r, F_d, F_s out of a torchvision Mask R-CNN with forward hooks (no subclassing).

`record_outputs` collects every output of a tapped module while a block runs (the RPN's shared
conv is called once per feature level). `run_to_tap` runs a chain of modules and stops as soon
as the tapped layer has produced its output, so layers after the tap (the per-class mask logits)
cost nothing.
"""

from __future__ import annotations

import contextlib
from typing import Any, Iterator, Sequence

import torch
from torch import nn


@contextlib.contextmanager
def record_outputs(module: nn.Module) -> Iterator[list[Any]]:
    """Yield a list that receives `module`'s output at every call inside the block."""
    outputs: list[Any] = []
    handle = module.register_forward_hook(lambda _m, _inputs, output: outputs.append(output))
    try:
        yield outputs
    finally:
        handle.remove()


class _TapReached(Exception):
    """Raised by the tap hook to leave the forward pass once the feature is in hand."""

    def __init__(self, output: torch.Tensor) -> None:
        super().__init__("tap reached")
        self.output = output


def run_to_tap(chain: Sequence[nn.Module], tap: nn.Module, x: torch.Tensor,
               tap_name: str = "tap") -> torch.Tensor:
    """Run `x` through `chain` in order and return the output of `tap` (a module inside it).

    Raises ValueError when the chain ends without calling `tap` (a tap path outside the chain).
    """
    def stop(_module: nn.Module, _inputs: Any, output: torch.Tensor) -> None:
        raise _TapReached(output)

    handle = tap.register_forward_hook(stop)
    try:
        for module in chain:
            x = module(x)
    except _TapReached as reached:
        return reached.output
    finally:
        handle.remove()
    raise ValueError(f"feature tap {tap_name!r} was not called by the modules it should follow")

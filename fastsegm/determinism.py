"""One place where a CLI step sets up torch: CPU threads, deterministic kernels, seeds.

Every step that trains or predicts (`pretrain`, `train`, `tune`, `finetune`, `predict`) calls
`configure_torch` before it builds a model, so two runs of the same step with the same inputs, seed
and thread count on one machine write the same numbers. Across machines (another CPU, another
thread count) floating-point sums are ordered differently and results still drift; the micro
end-to-end test sizes its margins on that spread (benchmarks/micro_margins.py).
"""

from __future__ import annotations

import os
import random

#: cuBLAS needs a fixed workspace to be deterministic; set before CUDA is first used (a value the
#: user already exported wins).
_CUBLAS_WORKSPACE = ":4096:8"


def configure_torch(threads: int | None = None, seed: int | None = None) -> None:
    """Set torch's CPU threads, ask for deterministic algorithms, and seed the global RNGs.

    threads: torch intra-op threads; None keeps torch's choice. seed: seeds Python's `random`,
    NumPy's legacy global RNG and torch (CPU and CUDA) when given; None leaves them as they are.
    Deterministic algorithms are requested with `warn_only=True`: an op without a deterministic
    implementation warns instead of failing the run. Raises ValueError for threads < 1 or a
    negative seed.
    """
    import numpy as np
    import torch

    if threads is not None:
        if int(threads) < 1:
            raise ValueError(f"--threads must be >= 1, got {threads}")
        torch.set_num_threads(int(threads))
    os.environ.setdefault("CUBLAS_WORKSPACE_CONFIG", _CUBLAS_WORKSPACE)
    torch.use_deterministic_algorithms(True, warn_only=True)
    # Deterministic mode also fills every torch.empty buffer with NaN, a write pass over the large
    # kernel blocks; correct code never reads memory it has not written, so that pass buys nothing.
    import torch.utils.deterministic

    torch.utils.deterministic.fill_uninitialized_memory = False
    # cuDNN's autotuner picks kernels by timing, which differs from run to run.
    torch.backends.cudnn.benchmark = False
    if seed is not None:
        if int(seed) < 0:
            raise ValueError(f"--seed must be >= 0, got {seed}")
        random.seed(int(seed))
        np.random.seed(int(seed) % 2**32)
        torch.manual_seed(int(seed))  # also seeds every CUDA device

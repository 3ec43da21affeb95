"""Runtime knobs of the kernel solvers (device, dtype, memory cap), kept apart from the statistics.

The statistical hyper-parameters (sigma, penalty, M, maxiter) live on the estimators; these options
only decide where and how fast the same numbers are computed, so changing them never changes a
result beyond floating-point rounding.
"""

from __future__ import annotations

import contextlib
import dataclasses
from typing import Any, Iterator

import torch

#: Diagonal jitter of the preconditioner's Cholesky factorisations, per data dtype
#: (docs/method.md#falkon).
PRECONDITIONER_EPSILON = {torch.float32: 1e-5, torch.float64: 1e-13}

_DTYPES = {"float32": torch.float32, "float64": torch.float64}


@dataclasses.dataclass
class FalkonOptions:
    """How a kernel solver runs.

    device: "cpu", "cuda", "cuda:1" ... or None for the device of the training data.
    dtype: "float32" / "float64" (or the torch dtype) for the kernel matrices, or None for the
        dtype of the training data. The M x M algebra is float64 whatever this says.
    max_memory_bytes: cap on the working memory of one fit or predict call (the M x M float64
        matrices plus one block of kernel rows); the block size is derived from it. The training
        data themselves are not counted: they belong to the caller.
    block_rows: force the number of rows per kernel block (still bounded by the memory cap);
        None picks `preferred_block_rows` or fewer.
    threads: CPU threads of torch and of the BLAS library (scipy's dsyrk) during fit / predict,
        restored afterwards; None leaves both as they are (torch.set_num_threads, threadpoolctl).
    cg_tolerance: CG stops when every column's residual norm falls below it (the method's 1e-7).
    check_finite: reject NaN / inf inputs (one cheap pass over the data).
    progress: show a tqdm bar over the kernel blocks (off by default: the Minibootstrap fits
        hundreds of small models).
    """

    device: str | None = None
    dtype: str | torch.dtype | None = None
    max_memory_bytes: int = 1 << 30
    block_rows: int | None = None
    preferred_block_rows: int = 8192
    threads: int | None = None
    cg_tolerance: float = 1e-7
    check_finite: bool = True
    progress: bool = False

    def resolve_device(self, data: torch.Tensor) -> torch.device:
        """The device to compute on: the option, else the data's device."""
        return torch.device(self.device) if self.device is not None else data.device

    def resolve_dtype(self, data: torch.Tensor) -> torch.dtype:
        """The dtype of the kernel blocks: the option, else the data's (float32 or float64)."""
        dtype = self.dtype if self.dtype is not None else data.dtype
        if isinstance(dtype, str):
            if dtype not in _DTYPES:
                raise ValueError(f"FalkonOptions.dtype must be one of {sorted(_DTYPES)}, got {dtype!r}")
            dtype = _DTYPES[dtype]
        if dtype not in (torch.float32, torch.float64):
            raise ValueError(
                f"kernel data must be float32 or float64, got {dtype} (convert the features or set "
                "FalkonOptions.dtype)")
        return dtype

    def block_rows_for(self, row_bytes: int, fixed_bytes: int, n_rows: int) -> int:
        """Rows per block so that `fixed_bytes + rows * row_bytes <= max_memory_bytes`.

        Takes: the bytes one block row needs, the bytes held for the whole call (M x M matrices),
        the number of rows to process. Returns at least 1 and at most `n_rows` (if > 0).
        Raises ValueError when not even one row fits under the cap.
        """
        room = int(self.max_memory_bytes) - int(fixed_bytes)
        if room < row_bytes:
            raise ValueError(
                f"FalkonOptions.max_memory_bytes={self.max_memory_bytes} is too small: the M x M "
                f"matrices need {fixed_bytes} bytes and one kernel row {row_bytes} more")
        rows = room // row_bytes
        wanted = self.block_rows if self.block_rows is not None else self.preferred_block_rows
        if wanted < 1:
            raise ValueError(f"FalkonOptions.block_rows must be >= 1, got {wanted}")
        return int(max(1, min(rows, wanted, max(n_rows, 1))))

    def to_dict(self) -> dict[str, Any]:
        """JSON-able form (dtype as its name)."""
        out = dataclasses.asdict(self)
        if isinstance(self.dtype, torch.dtype):
            out["dtype"] = str(self.dtype).replace("torch.", "")
        return out

    @classmethod
    def from_dict(cls, values: dict[str, Any] | None) -> "FalkonOptions":
        """Inverse of `to_dict`; unknown keys raise ValueError naming them."""
        values = dict(values or {})
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(values) - known)
        if unknown:
            raise ValueError(f"unknown FalkonOptions field(s) {unknown}; known: {sorted(known)}")
        return cls(**values)


@contextlib.contextmanager
def thread_limits(threads: int | None) -> Iterator[None]:
    """Run the block with `threads` torch and BLAS threads (None: unchanged), then restore them."""
    if threads is None:
        yield
        return
    if int(threads) < 1:
        raise ValueError(f"FalkonOptions.threads must be >= 1 or None, got {threads!r}")
    previous = torch.get_num_threads()
    torch.set_num_threads(int(threads))
    try:
        try:
            from threadpoolctl import threadpool_limits
        except ImportError:  # BLAS threads stay as they are; torch's are still set
            yield
        else:
            with threadpool_limits(limits=int(threads), user_api="blas"):
                yield
    finally:
        torch.set_num_threads(previous)


def preconditioner_epsilon(dtype: torch.dtype) -> float:
    """eps of T = chol(K_MM + eps M I) for data of `dtype` (1e-5 float32, 1e-13 float64)."""
    return PRECONDITIONER_EPSILON[dtype]

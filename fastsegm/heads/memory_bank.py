"""A training-free head: a memory of reference features, matched by cosine similarity.

After the reference-based segmentation methods that match a query's features against stored
reference features instead of training a classifier (PerSAM; "No time to train!"), on the same
frozen features as FALKON (docs/heads.md#memory-bank). Fitting stores L2-normalised positives and
negatives, class-balanced and subsampled to at most M rows (the centres FALKON would draw:
`BalancedCenters`); predicting scores a query by the mean of its top-k cosine similarities to the
positives against the same to the negatives:

    score(x) = tanh((topk_mean(x, P) - topk_mean(x, N)) / temperature)

The tanh keeps scores in (-1, 1), the scale of FALKON's ±1 regression targets that the pipeline
assumes: the Minibootstrap's thresholds (-0.9 easy, -0.7 hard), the -2 of a key without a model,
and the sigmoid that turns a segmentation score into a mask probability (docs/heads.md). The
similarities are computed block by block with one GEMM each, sized by the same `FalkonOptions`
memory cap as FALKON's predict, on the memory's device (CPU or CUDA).
"""

from __future__ import annotations

from typing import Any

import torch

from fastsegm.kernels.centers import BalancedCenters, make_generator
from fastsegm.kernels.estimator import Estimator, numpy_in_numpy_out
from fastsegm.kernels.falkon import resolve_options
from fastsegm.kernels.options import thread_limits
from fastsegm.kernels.validation import check_features, check_fitted, check_targets


#: Cosine similarity above which a query is taken for a stored row itself (float32 rounding).
_SELF_MATCH = 1.0 - 1e-5


def _unit_rows(X: torch.Tensor) -> torch.Tensor:
    # The clamp keeps an all-zero feature row (a padded pixel) at similarity 0 instead of NaN.
    return X / X.norm(dim=1, keepdim=True).clamp_min(1e-12)


class MemoryBankHead(Estimator):
    """Top-k cosine-similarity contrast to a class-balanced memory of training features.

    M: memory size (up to M/2 positives, the rest negatives; one side fills in when the other is
    short). top_k: similarities averaged per side (fewer when a side holds fewer). temperature:
    the contrast's scale before the tanh (smaller: sharper scores). seed: the subsample (None:
    random). minibootstrap: in the RPN and detection modules, mine the negatives with the
    Minibootstrap (n_B fits, the memory drawn from the hard ones) instead of one memory drawn from
    all the negatives (False, the default: training-free, one fit). options: FalkonOptions fields
    (device, dtype, max_memory_bytes, threads).

    Fitted attributes: positives_ (p, d) and negatives_ (q, d) unit rows on the compute device;
    n_features_in_.
    """

    def __init__(self, M: int = 1000, top_k: int = 10, temperature: float = 0.1, seed: int | None = None,
                 minibootstrap: bool = False, options: Any = None) -> None:
        self.M = M
        self.top_k = top_k
        self.temperature = temperature
        self.seed = seed
        self.minibootstrap = minibootstrap
        self.options = options

    def _check_hyperparameters(self) -> None:
        for name in ("M", "top_k"):
            value = getattr(self, name)
            if isinstance(value, bool) or int(value) != value or int(value) < 1:
                raise ValueError(f"MemoryBankHead: {name} must be a positive integer, got {value!r}")
        if not float(self.temperature) > 0:
            raise ValueError(f"MemoryBankHead: temperature must be positive, got {self.temperature!r}")

    @numpy_in_numpy_out
    def fit(self, X: torch.Tensor, Y: torch.Tensor) -> "MemoryBankHead":
        """Store the memory from X (n, d) and labels Y (n,) (> 0: positive). Returns self.

        Raises ValueError for bad shapes or hyper-parameters, or when there is no positive.
        """
        options = resolve_options(self.options)
        check_features(X, "MemoryBankHead.fit", check_finite=options.check_finite)
        labels = check_targets(Y, X.shape[0], "MemoryBankHead.fit")[:, 0]
        self._check_hyperparameters()
        if not bool((labels > 0).any()):
            raise ValueError("MemoryBankHead.fit: no positive sample; the memory needs at least one")
        keep = BalancedCenters().select(X, labels, int(self.M), make_generator(self.seed)).to(X.device)
        kept, kept_labels = X.detach()[keep], labels[keep].to(X.device)
        memory = _unit_rows(kept.to(device=options.resolve_device(X), dtype=options.resolve_dtype(X)))
        positive = (kept_labels > 0).to(memory.device)
        self.positives_ = memory[positive].contiguous()
        self.negatives_ = memory[~positive].contiguous()
        self.n_features_in_ = X.shape[1]
        return self

    def _top_k_mean(self, similarities: torch.Tensor) -> torch.Tensor:
        m = similarities.shape[1]
        k = min(int(self.top_k), m)
        if k == 0:  # an empty side (no negatives kept) counts as orthogonal to everything
            return similarities.new_zeros(similarities.shape[0])
        # A stored row does not vote for itself: the Minibootstrap scores its negative cache with
        # the model fitted on it, and with the self-match every stored hard negative would look
        # easy (below -0.9) and leave the cache. The self-match is the largest similarity, so one
        # more is taken and the first dropped where it is one (cheaper than masking the block).
        top = similarities.topk(min(k + 1, m), dim=1, sorted=True).values
        is_self = top[:, :1] > _SELF_MATCH
        if top.shape[1] == k:  # a side of at most k rows: the self-match counts as 0
            first = torch.where(is_self[:, 0], top.new_zeros(()), top[:, 0])
            return (first + top[:, 1:].sum(dim=1)) / k
        return torch.where(is_self, top[:, 1:], top[:, :k]).mean(dim=1)

    @numpy_in_numpy_out
    def predict(self, X: torch.Tensor) -> torch.Tensor:
        """Scores (n,) in (-1, 1) on the memory's device and dtype; n = 0 gives (0,).

        Raises NotFittedError before fit, ValueError for a wrong d.
        """
        check_fitted(self, "positives_")
        options = resolve_options(self.options)
        check_features(X, "MemoryBankHead.predict", allow_empty=True, n_features=self.n_features_in_,
                       check_finite=options.check_finite)
        positives, negatives = self.positives_, self.negatives_
        n, (m, d) = X.shape[0], (positives.shape[0] + negatives.shape[0], positives.shape[1])
        scores = torch.empty(n, dtype=positives.dtype, device=positives.device)
        if not n:
            return scores
        itemsize = positives.element_size()
        # Per row: the query, its similarities to the whole memory; held: the memory itself.
        rows = options.block_rows_for((d + m + 2) * itemsize, m * d * itemsize, n)
        scale = 1.0 / float(self.temperature)
        memory = torch.cat([positives, negatives])
        with thread_limits(options.threads), torch.no_grad():
            for start in range(0, n, rows):
                block = _unit_rows(X[start:start + rows].to(device=positives.device, dtype=positives.dtype))
                similarities = block @ memory.T  # one GEMM for both sides
                p = positives.shape[0]
                contrast = self._top_k_mean(similarities[:, :p]) - self._top_k_mean(similarities[:, p:])
                scores[start:start + rows] = torch.tanh(contrast * scale)
        return scores

    def state_dict(self) -> dict[str, torch.Tensor]:
        """The memory (on the CPU). Raises NotFittedError before fit."""
        check_fitted(self, "positives_")
        return {"positives": self.positives_.detach().cpu(), "negatives": self.negatives_.detach().cpu()}

    @classmethod
    def from_state(cls, params: dict[str, Any], state: dict[str, torch.Tensor]) -> "MemoryBankHead":
        """The fitted head from `get_params()` and `state_dict()`; the memory goes to options.device."""
        head = cls(**params)
        positives, negatives = state["positives"], state["negatives"]
        if positives.ndim != 2 or negatives.ndim != 2 or positives.shape[1] != negatives.shape[1]:
            raise ValueError(f"MemoryBankHead state: positives {tuple(positives.shape)} and negatives "
                             f"{tuple(negatives.shape)} must be (p, d) and (q, d)")
        device = resolve_options(head.options).device
        head.positives_ = positives if device is None else positives.to(device)
        head.negatives_ = negatives if device is None else negatives.to(device)
        head.n_features_in_ = positives.shape[1]
        return head

"""Feature normalisation (docs/method.md#normalisation): x' = (x - mu) * target_norm / m, fitted on
a sample."""

from __future__ import annotations

from typing import Any

import torch

from fastsegm.kernels.estimator import Estimator, numpy_in_numpy_out
from fastsegm.kernels.validation import check_features, check_fitted


class FeatureNormalizer(Estimator):
    """Centre by the sample mean mu and scale so that the mean norm becomes `target_norm` (20).

    centred=False (default, the authors' convention the sigma values were tuned with): m is the
    mean norm of the raw, uncentred vectors, so the normalised mean norm is not exactly 20.
    centred=True: m is the mean norm of x - mu. The transform fits on whatever sample it is given
    (the extraction step draws the 4000-sample mix of docs/method.md#normalisation).
    Fitted attributes: mu_ (d,) float64, mean_norm_ (float), n_features_in_.
    """

    def __init__(self, target_norm: float = 20.0, centred: bool = False) -> None:
        self.target_norm = target_norm
        self.centred = centred

    @numpy_in_numpy_out
    def fit(self, X: torch.Tensor) -> "FeatureNormalizer":
        """Fit mu and m on X (n, d), n >= 1. Returns self.

        Raises ValueError for bad shapes, NaN / inf, or a sample whose mean norm is 0.
        """
        check_features(X, "FeatureNormalizer.fit")
        x = X.to(torch.float64)
        mu = x.mean(dim=0)
        norms = torch.linalg.vector_norm(x - mu if self.centred else x, dim=1)
        mean_norm = float(norms.mean())
        if not mean_norm > 0:
            raise ValueError("FeatureNormalizer.fit: the sample's mean norm is 0, it cannot be scaled")
        self.mu_ = mu
        self.mean_norm_ = mean_norm
        self.n_features_in_ = X.shape[1]
        return self

    @numpy_in_numpy_out
    def transform(self, X: torch.Tensor) -> torch.Tensor:
        """(X - mu) * target_norm / m, same shape, dtype and device as X. Raises NotFittedError."""
        check_fitted(self, "mu_")
        check_features(X, "FeatureNormalizer.transform", allow_empty=True, n_features=self.n_features_in_,
                       check_finite=False)
        mu = self.mu_.to(device=X.device, dtype=X.dtype)
        return (X - mu).mul_(float(self.target_norm) / self.mean_norm_)

    @numpy_in_numpy_out
    def inverse_transform(self, X: torch.Tensor) -> torch.Tensor:
        """The raw features of normalised ones: X * m / target_norm + mu. Raises NotFittedError."""
        check_fitted(self, "mu_")
        check_features(X, "FeatureNormalizer.inverse_transform", allow_empty=True,
                       n_features=self.n_features_in_, check_finite=False)
        mu = self.mu_.to(device=X.device, dtype=X.dtype)
        return (X * (self.mean_norm_ / float(self.target_norm))).add_(mu)

    def fit_transform(self, X: torch.Tensor) -> torch.Tensor:
        """fit(X) then transform(X)."""
        return self.fit(X).transform(X)

    def state_dict(self) -> dict[str, torch.Tensor]:
        """mu (d,) and mean_norm (0-d), float64, on the CPU. Raises NotFittedError."""
        check_fitted(self, "mu_")
        return {"mu": self.mu_.detach().cpu(), "mean_norm": torch.tensor(self.mean_norm_, dtype=torch.float64)}

    @classmethod
    def from_state(cls, params: dict[str, Any], state: dict[str, torch.Tensor]) -> "FeatureNormalizer":
        """A fitted normaliser from `json_params()` / `state_dict()`. Raises ValueError if incomplete."""
        model = cls(**params)
        missing = sorted({"mu", "mean_norm"} - set(state))
        if missing:
            raise ValueError(f"FeatureNormalizer state is missing {missing}")
        if state["mu"].ndim != 1:
            raise ValueError(f"FeatureNormalizer state: mu must be (d,), got {tuple(state['mu'].shape)}")
        model.mu_ = state["mu"].to(torch.float64)
        model.mean_norm_ = float(state["mean_norm"])
        model.n_features_in_ = state["mu"].shape[0]
        return model

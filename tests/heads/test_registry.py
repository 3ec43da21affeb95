"""The classifier registry: built-in heads, a custom registered head, saving it."""

from __future__ import annotations

import pytest
import torch

from fastsegm.heads import (RidgeHead, classifier_names, fit_online_modules, make_classifier,
                            register_classifier, unregister_classifier)
from tiny_heads_setup import SMALL_CONFIG, make_training_set


class NearestMeanHead:
    """A toy head: score = distance to the negative mean minus distance to the positive mean."""

    def __init__(self, scale: float = 1.0) -> None:
        self.scale = scale

    def fit(self, X, Y):
        self.pos_ = X[Y > 0].mean(0)
        self.neg_ = X[Y <= 0].mean(0) if bool((Y <= 0).any()) else torch.zeros_like(self.pos_)
        return self

    def predict(self, X):
        return self.scale * ((X - self.neg_).norm(dim=1) - (X - self.pos_).norm(dim=1))

    def get_params(self):
        return {"scale": self.scale}

    def state_dict(self):
        return {"pos_": self.pos_, "neg_": self.neg_}

    @classmethod
    def from_state(cls, params, state):
        head = cls(**params)
        head.pos_, head.neg_ = state["pos_"], state["neg_"]
        return head


@pytest.fixture
def nearest_mean():
    @register_classifier("nearest_mean")
    def make(config):
        return NearestMeanHead(scale=config["classifier_options"].get("scale", 1.0))

    yield "nearest_mean"
    unregister_classifier("nearest_mean")


def test_builtins_are_registered():
    assert {"falkon", "ridge"} <= set(classifier_names())
    from fastsegm.kernels import Falkon

    falkon = make_classifier("falkon", dict(SMALL_CONFIG["detection"], sigma=3.0, **{"lambda": 1e-3},
                                            M=7, maxiter=4, center_selection="balanced",
                                            classifier_options={}, seed=5))
    assert isinstance(falkon, Falkon)
    assert (falkon.kernel.sigma, falkon.penalty, falkon.M, falkon.maxiter, falkon.seed) == (3.0, 1e-3, 7, 4, 5)
    assert falkon.center_selection == "balanced"
    assert isinstance(make_classifier("ridge", {"lambda": 0.5}), RidgeHead)
    with pytest.raises(ValueError, match="unknown classifier 'svm'.*falkon"):
        make_classifier("svm", {})


def test_ridge_head_solves_the_closed_form():
    generator = torch.Generator().manual_seed(0)
    X = torch.randn(40, 3, generator=generator, dtype=torch.float64)
    Y = X @ torch.tensor([1.0, -2.0, 0.5], dtype=torch.float64) + 3.0
    head = RidgeHead(penalty=0.0).fit(X, Y)
    torch.testing.assert_close(head.predict(X), Y)
    ridge = RidgeHead(penalty=0.1).fit(X, Y)
    xc, yc = X - X.mean(0), Y - Y.mean()
    w = torch.linalg.solve(xc.T @ xc + 40 * 0.1 * torch.eye(3, dtype=torch.float64), xc.T @ yc)
    torch.testing.assert_close(ridge.weight_[:, 0], w)
    again = RidgeHead.from_state(ridge.get_params(), ridge.state_dict())
    torch.testing.assert_close(again.predict(X), ridge.predict(X))
    with pytest.raises(RuntimeError, match="before fit"):
        RidgeHead().predict(X)


def test_a_custom_head_trains_predicts_and_saves(nearest_mean, tmp_path):
    from fastsegm.heads import load_online_modules

    config = {name: dict(SMALL_CONFIG[name], classifier=nearest_mean, classifier_options={"scale": 2.0})
              for name in ("rpn", "detection", "segmentation")}
    modules = fit_online_modules(make_training_set(), config, progress=False)
    assert all(isinstance(h, NearestMeanHead) and h.scale == 2.0 for h in modules.detection.classifiers.values())
    path = tmp_path / "heads.pt"
    modules.save(path)
    loaded = load_online_modules(path)
    x = torch.randn(6, 32)
    torch.testing.assert_close(loaded.detection.classifier_scores(loaded.detection.normalize(x), [1, 2]),
                               modules.detection.classifier_scores(modules.detection.normalize(x), [1, 2]))


def test_duplicate_names_are_refused(nearest_mean):
    with pytest.raises(ValueError, match="already registered"):
        register_classifier(nearest_mean)(lambda config: None)

"""The head contract: every built-in head passes `check_classifier`; the checks catch broken heads;
each head owns its parameters (validated by the head, listed by `fastsegm heads`)."""

from __future__ import annotations

import inspect
import json

import pytest
import torch

from fastsegm.heads import (MemoryBankHead, check_classifier, classifier_names, classifier_spec,
                            fit_online_modules, head_factory, load_online_modules, register_classifier,
                            resolve_config, unregister_classifier)
from tiny_heads_setup import SMALL_CONFIG, make_training_set

#: Small enough that each check runs in well under a second on one thread.
CHECK_CONFIG = {"falkon": {"M": 40, "maxiter": 8}, "falkon_library": {"M": 40, "maxiter": 8},
                "ridge": {}, "memory_bank": {"memory_bank": {"M": 60, "top_k": 5}}}


@pytest.mark.parametrize("name", sorted(CHECK_CONFIG))
def test_every_builtin_head_passes_the_contract(name):
    if name == "falkon_library":
        pytest.importorskip("falkon")
    check_classifier(name, config=CHECK_CONFIG[name])


def test_every_registered_builtin_is_checked():
    builtins = {n for n in classifier_names() if classifier_spec(n).source == "built-in"}
    assert builtins == set(CHECK_CONFIG)


@pytest.mark.parametrize("name", ["ridge", "memory_bank"])
def test_restated_defaults_are_the_classes_own(name):
    # registry.py restates them so that `fastsegm heads` imports no torch: they must not drift.
    spec = classifier_spec(name)
    signature = inspect.signature(spec.resolve_class().__init__).parameters
    assert spec.parameters == {key: signature[key].default for key in spec.parameters}
    assert set(spec.parameters) == set(signature) - {"self", "seed", "options"}


class _Broken:
    """A head breaking one rule at a time (`rule`), to show that check_classifier finds each."""

    def __init__(self, rule: str = "") -> None:
        self.rule = rule

    def fit(self, X, Y):
        self.mean_ = X[Y > 0].mean(0)
        self.noise_ = torch.rand(()) if self.rule == "random" else torch.zeros(())
        return None if self.rule == "fit_returns_none" else self

    def predict(self, X):
        if self.rule != "predicts_unfitted" and not hasattr(self, "mean_"):
            raise RuntimeError("not fitted")
        mean = getattr(self, "mean_", torch.zeros(X.shape[1]))
        scores = -(X - mean).norm(dim=1) + getattr(self, "noise_", 0.0)
        return scores[:, None].repeat(1, 2) if self.rule == "two_columns" else scores

    def get_params(self, deep=True):
        return {"rule": self.rule}

    def state_dict(self):
        return {"mean_": self.mean_, "noise_": self.noise_}

    @classmethod
    def from_state(cls, params, state):
        head = cls(**params)
        head.mean_ = state["mean_"] + (1.0 if params["rule"] == "bad_state" else 0.0)
        head.noise_ = state["noise_"]
        return head


@pytest.mark.parametrize("rule, check", [
    ("predicts_unfitted", "predict before fit"), ("fit_returns_none", "fit returns self"),
    ("two_columns", "scores shape"), ("bad_state", "save / load round trip"), ("random", "determinism"),
])
def test_check_classifier_names_the_broken_rule(rule, check):
    def factory(config):
        return _Broken(rule)

    with pytest.raises(AssertionError, match=f"check_classifier\\(factory\\): {check}"):
        check_classifier(factory)


def test_a_head_parameter_is_validated_by_its_head():
    config = resolve_config({"segmentation": {"classifier": "memory_bank", "memory_bank": {"top_k": 3}}})
    assert config["segmentation"]["memory_bank"] == {"M": 1000, "top_k": 3, "temperature": 0.1,
                                                     "minibootstrap": False}
    assert "memory_bank" not in config["detection"]  # falkon there: its parameters are the section's keys
    with pytest.raises(ValueError, match=r"segmentation.memory_bank: unknown parameter\(s\) \['topk'\] "
                                         r"of head 'memory_bank'; its parameters are \['M', 'minibootstrap', 'temperature', 'top_k'\]"):
        resolve_config({"segmentation": {"memory_bank": {"topk": 3}}})
    with pytest.raises(ValueError, match=r"rpn.memory_bank.top_k must be a int \(default 10\), got 2.5"):
        resolve_config({"rpn": {"memory_bank": {"top_k": 2.5}}})
    with pytest.raises(ValueError, match=r"unknown key\(s\) \['memory_bnk'\] in 'rpn'.*memory_bank"):
        resolve_config({"rpn": {"memory_bnk": {}}})
    with pytest.raises(ValueError, match=r"unknown key\(s\) \['falkon'\] in 'rpn'"):
        resolve_config({"rpn": {"falkon": {"sigma": 3.0}}})  # FALKON's parameters: the section's keys


def test_a_head_class_registered_by_head_factory_fits_saves_and_loads(tmp_path):
    class Scaled(MemoryBankHead):
        pass

    register_classifier("scaled_bank")(head_factory(Scaled))
    try:
        assert classifier_spec("scaled_bank").parameters == {"M": 1000, "top_k": 10, "temperature": 0.1,
                                                             "minibootstrap": False}
        config = json.loads(json.dumps(SMALL_CONFIG))
        for module in ("rpn", "detection", "segmentation"):
            config[module].update(classifier="scaled_bank", scaled_bank={"top_k": 2})
        modules = fit_online_modules(make_training_set(), config, progress=False)
        head = next(iter(modules.detection.classifiers.values()))
        assert type(head) is Scaled and head.top_k == 2 and head.M == 1000
        modules.save(tmp_path / "m.pt")
        loaded = load_online_modules(tmp_path / "m.pt")
        again = next(iter(loaded.detection.classifiers.values()))
        X = torch.randn(5, head.n_features_in_)
        torch.testing.assert_close(again.predict(X), head.predict(X))
    finally:
        unregister_classifier("scaled_bank")


def test_memory_bank_scores_stay_in_the_pipelines_scale():
    generator = torch.Generator().manual_seed(0)
    X = torch.randn(300, 8, generator=generator) * 20
    Y = torch.where(X[:, 0] > 0, 1.0, -1.0)
    head = MemoryBankHead(M=50, top_k=3, temperature=0.05, seed=0).fit(X, Y)
    # Class-balanced memory of M rows: M/2 positives, M/2 negatives, unit norm.
    assert head.positives_.shape == (25, 8) and head.negatives_.shape == (25, 8)
    torch.testing.assert_close(head.positives_.norm(dim=1), torch.ones(25))
    scores = head.predict(X)
    assert scores.abs().max() <= 1.0  # tanh: above -2 (no model) and inside the ±1 targets' range
    assert float((torch.sign(scores) == Y).float().mean()) > 0.8
    with pytest.raises(ValueError, match="no positive sample"):
        MemoryBankHead().fit(X, -torch.ones(300))
    with pytest.raises(ValueError, match="top_k must be a positive integer"):
        MemoryBankHead(top_k=0).fit(X, Y)


def test_a_stored_row_does_not_vote_for_itself():
    # The Minibootstrap scores its cache with the head fitted on it: a stored negative must be
    # scored by its neighbours, not by its own copy in the memory.
    X = torch.tensor([[1.0, 0.0], [0.0, 1.0], [0.6, 0.8]])
    head = MemoryBankHead(M=10, top_k=1, temperature=1.0).fit(X, torch.tensor([1.0, -1.0, -1.0]))
    stored, fresh = head.predict(X[2:]), head.predict(torch.tensor([[0.61, 0.79]]))
    # Without its copy, [0.6, 0.8] is 0.6 from the positive and 0.8 from the other negative.
    torch.testing.assert_close(stored, torch.tanh(torch.tensor([0.6 - 0.8])))
    assert float(fresh) < float(stored)  # the fresh query still has the stored one as a neighbour
    lone = MemoryBankHead(M=10, top_k=3, temperature=1.0).fit(X[:2], torch.tensor([1.0, -1.0]))
    torch.testing.assert_close(lone.predict(X[:1]), torch.tanh(torch.tensor([0.0 - 0.0])))


@pytest.mark.parametrize("mines", [False, True])
def test_the_memory_bank_mines_negatives_only_when_asked(mines):
    """Training-free by default: one memory from all the negatives; with minibootstrap=True, the
    Minibootstrap's n_B fits and the memory drawn from the hard negatives it kept."""
    config = json.loads(json.dumps(SMALL_CONFIG))
    for module in ("rpn", "detection", "segmentation"):
        config[module].update(classifier="memory_bank", memory_bank={"M": 60, "minibootstrap": mines})
    training_set = make_training_set()
    modules = fit_online_modules(training_set, config, progress=False)
    key, stats = next((k, s) for k, s in modules.detection.stats.items() if s["iterations"])
    batches = training_set.detection.classifiers[key].negative_batches
    assert len(stats["iterations"]) == (len(batches) if mines else 1)
    if not mines:
        assert stats["iterations"][0]["cache_size"] == sum(int(b.shape[0]) for b in batches)

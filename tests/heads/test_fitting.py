"""fit_online_modules: what gets a model, that the heads separate the classes, timing, config errors."""

from __future__ import annotations

import pytest
import torch

from fastsegm.heads import DEFAULT_CONFIG, fit_online_modules, resolve_config
from fastsegm.timing import PhaseTimer
from tiny_heads_setup import SMALL_CONFIG, _cluster, make_training_set


def test_keys_without_positives_get_no_model(fitted_modules):
    assert sorted(fitted_modules.rpn.classifiers) == list(range(12))
    assert sorted(fitted_modules.rpn.regressors) == list(range(12))
    assert fitted_modules.rpn.keys == list(range(13))
    assert sorted(fitted_modules.detection.classifiers) == [1, 2]
    assert fitted_modules.detection.keys == [1, 2, 3]
    assert sorted(fitted_modules.segmentation.classifiers) == [1, 2]
    assert fitted_modules.segmentation.regressors == {}
    scores = fitted_modules.detection.classifier_scores(torch.randn(5, 32), [1, 3, 9])
    assert torch.all(scores[:, 1:] == -2.0) and torch.all(scores[:, 0] != -2.0)
    deltas = fitted_modules.detection.regression_deltas(torch.randn(5, 32), None, [3])
    assert torch.all(deltas == 0)


def test_regressor_inputs_rpn_normalised_detection_raw(fitted_modules):
    assert fitted_modules.rpn.regress_on_normalized and not fitted_modules.detection.regress_on_normalized


def _held_out_margin(module, data, key, seed=1):
    """Scores of fresh positives of `key` (same cluster) vs fresh broad negatives."""
    generator = torch.Generator().manual_seed(seed)
    centre = data.classifiers[key].positives.mean(0)
    positives = _cluster(centre, 50, generator)
    negatives = torch.randn(50, centre.numel(), generator=generator)
    scores = module.classifier_scores(module.normalize(torch.cat([positives, negatives])), [key])[:, 0]
    return scores[:50], scores[50:]


@pytest.mark.parametrize("classifier", ["falkon", "ridge"])
def test_heads_separate_held_out_samples(classifier, training_set):
    config = {name: dict(SMALL_CONFIG[name], classifier=classifier)
              for name in ("rpn", "detection", "segmentation")}
    if classifier == "ridge":
        # On this perfectly separable toy data a linear head scores every negative below -0.9, the
        # Minibootstrap prunes them all and the last fit sees positives only (a constant): keep them.
        for name in ("rpn", "detection"):
            config[name]["easy_threshold"] = -10.0
    modules = fit_online_modules(training_set, config, progress=False)
    assert modules.detection.classifier_name == classifier
    for module, data in ((modules.detection, training_set.detection), (modules.rpn, training_set.rpn),
                         (modules.segmentation, training_set.segmentation)):
        for key in sorted(module.classifiers)[:3]:
            positives, negatives = _held_out_margin(module, data, key)
            # Ranking (AUC): far-away negatives score ~0 under a Gaussian kernel, not < 0.
            auc = (positives[:, None] > negatives[None, :]).float().mean()
            assert auc > 0.95, (classifier, module.name, key, float(auc))
            assert float(positives.mean()) > 0.5, (classifier, module.name, key)


def test_timer_records_the_four_phases_and_modules_can_be_absent():
    timer = PhaseTimer()
    training_set = make_training_set(with_rpn=False)
    modules = fit_online_modules(training_set, SMALL_CONFIG, timer=timer, progress=False)
    assert modules.rpn is None and modules.detection is not None
    assert set(timer.seconds) == {"statistics", "detection", "segmentation"}
    assert all(seconds >= 0 for seconds in timer.seconds.values())
    assert timer.n_images["detection"] == 5

    timer = PhaseTimer()
    fit_online_modules(make_training_set(), SMALL_CONFIG, timer=timer, progress=False)
    assert list(timer.seconds) == ["statistics", "rpn", "detection", "segmentation"]


def test_fitting_is_reproducible_from_the_seed(training_set):
    first = fit_online_modules(training_set, SMALL_CONFIG, progress=False)
    second = fit_online_modules(training_set, SMALL_CONFIG, progress=False)
    x = torch.randn(7, 32)
    torch.testing.assert_close(first.detection.classifier_scores(first.detection.normalize(x), [1, 2]),
                               second.detection.classifier_scores(second.detection.normalize(x), [1, 2]))


def test_config_defaults_and_errors():
    resolved = resolve_config({"detection": {"sigma": 7}})
    assert resolved["detection"]["sigma"] == 7 and resolved["detection"]["M"] == 1000
    assert resolved["segmentation"]["M"] == 500 and resolved["rpn"]["M"] == 1000
    assert resolved["rpn"]["reg_lambda"] == 0.01 and resolved["detection"]["reg_lambda"] == 1000
    assert resolved["rpn"]["center_selection"] == "balanced" and resolved["rpn"]["classifier"] == "falkon"
    assert resolved == resolve_config(resolved) and DEFAULT_CONFIG["detection"]["sigma"] == 15.0
    with pytest.raises(ValueError, match="unknown key.*'sigmaa'.*'detection'"):
        resolve_config({"detection": {"sigmaa": 3}})
    with pytest.raises(ValueError, match="unknown key.*'detecton'"):
        resolve_config({"detecton": {}})
    with pytest.raises(ValueError, match="rpn.sigma must be a positive"):
        resolve_config({"rpn": {"sigma": 0}})
    with pytest.raises(ValueError, match="unknown classifier 'nope'"):
        fit_online_modules(make_training_set(), {"detection": {"classifier": "nope"}}, progress=False)


def test_inconsistent_training_data_is_named():
    training_set = make_training_set()
    training_set.detection.classifiers[2].negative_batches[1] = torch.zeros(4, 31)
    with pytest.raises(ValueError, match=r"detection key 2: negative_batches\[1\] has shape \(4, 31\)"):
        fit_online_modules(training_set, SMALL_CONFIG, progress=False)

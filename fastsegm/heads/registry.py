"""Classifier registry: a head is looked up by name and built from its module's config.

A head is any estimator with `fit(X, Y) -> self` (X (n, d) features, Y (n,) in {+1, -1}) and
`predict(X) -> raw scores (n,)`; to be saved it also needs `get_params()` (JSON-serialisable),
`state_dict()` (tensors) and a classmethod `from_state(params, state)`. A team adds its own::

    @register_classifier("my_head")
    def make_my_head(config):          # config: the module's resolved section + "seed"
        return MyHead(width=config["classifier_options"].get("width", 64))

and sets `classifier: my_head` in the module's config.
"""

from __future__ import annotations

from typing import Any, Callable, Mapping

from fastsegm.heads.ridge import RidgeHead

ClassifierFactory = Callable[[Mapping[str, Any]], Any]

_REGISTRY: dict[str, ClassifierFactory] = {}


def register_classifier(name: str) -> Callable[[ClassifierFactory], ClassifierFactory]:
    """Decorator registering `factory(config) -> estimator` under `name`.

    Raises ValueError when `name` is already registered (two heads must not share a name).
    """
    if not isinstance(name, str) or not name:
        raise ValueError(f"classifier name must be a non-empty string, got {name!r}")

    def decorator(factory: ClassifierFactory) -> ClassifierFactory:
        if name in _REGISTRY and _REGISTRY[name] is not factory:
            raise ValueError(f"classifier {name!r} is already registered")
        _REGISTRY[name] = factory
        return factory

    return decorator


def unregister_classifier(name: str) -> None:
    """Remove a registered head (tests and notebooks that register temporary ones)."""
    _REGISTRY.pop(name, None)


def classifier_names() -> list[str]:
    """Registered head names, sorted."""
    return sorted(_REGISTRY)


def make_classifier(name: str, config: Mapping[str, Any]) -> Any:
    """Build an unfitted head.

    Takes: the registry name and the module's config section (with the classifier's own "seed").
    Raises: ValueError naming the known heads when `name` is not registered.
    """
    try:
        factory = _REGISTRY[name]
    except KeyError:
        raise ValueError(f"unknown classifier {name!r}; registered: {classifier_names()}") from None
    return factory(config)


@register_classifier("falkon")
def make_falkon(config: Mapping[str, Any]) -> Any:
    """FALKON with a Gaussian kernel (docs/method.md#falkon): sigma, lambda, M, maxiter,
    center_selection, seed; `classifier_options` are FalkonOptions fields (device, dtype,
    max_memory_bytes, ...)."""
    from fastsegm.kernels import Falkon, GaussianKernel

    options = dict(config.get("classifier_options") or {})
    return Falkon(GaussianKernel(float(config["sigma"])), penalty=float(config["lambda"]),
                  M=int(config["M"]), maxiter=int(config["maxiter"]),
                  center_selection=config["center_selection"], seed=config.get("seed"),
                  options=options or None)


@register_classifier("falkon_library")
def make_library_falkon(config: Mapping[str, Any]) -> Any:
    """FALKON solved by the `falkon` library (FalkonML/falkon) when installed (ImportError at fit
    otherwise); same settings and centres as `falkon`; a saved model loads without the library."""
    from fastsegm.kernels import GaussianKernel, LibraryFalkon

    options = dict(config.get("classifier_options") or {})
    return LibraryFalkon(GaussianKernel(float(config["sigma"])), penalty=float(config["lambda"]),
                         M=int(config["M"]), maxiter=int(config["maxiter"]),
                         center_selection=config["center_selection"], seed=config.get("seed"),
                         options=options or None)


@register_classifier("ridge")
def make_ridge(config: Mapping[str, Any]) -> RidgeHead:
    """Linear ridge regression on the normalised features, penalty = the module's lambda."""
    return RidgeHead(penalty=float(config["lambda"]))

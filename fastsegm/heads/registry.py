"""Classifier registry: a head is looked up by name, built from its module's config, and loaded
from a model file by its class (docs/heads.md).

The registry keeps, per name, a `HeadSpec`: the factory `factory(config) -> unfitted head`, the
head's class (so loading a model calls `cls.from_state` and builds nothing else) and the head's
own parameters with their defaults (the keys of its subsection of a module's config, validated
here). A team adds a head in its own package with an entry point of the group `fastsegm.heads`
(fastsegm.plugins), or in-process::

    @register_classifier("my_head", head_class=MyHead)
    def make_my_head(config):          # config: the module's section + "seed" + "params"
        return MyHead(**config["params"], seed=config["seed"])

`head_factory(MyHead)` is that factory for a class whose `__init__` takes the parameters.
"""

from __future__ import annotations

import dataclasses
import importlib
import inspect
import typing
from typing import Any, Callable, Mapping

from fastsegm import plugins

ClassifierFactory = Callable[[Mapping[str, Any]], Any]

#: FALKON's parameters are the module section's own keys (the paper's layout, which every config,
#: `fastsegm tune`'s best.yaml and the docs use); a "flat" head reads them there.
FALKON_PARAMETERS = ("sigma", "lambda", "M", "maxiter", "center_selection")
#: Init arguments that are not a head's own parameters: the factory's config has them already
#: ("options" takes the module's classifier_options, runtime knobs such as the device).
_RESERVED = ("params", "seed", "options")
BUILT_IN = "built-in"


@dataclasses.dataclass
class HeadSpec:
    """One registered head.

    name: its registry name. factory: `factory(config) -> unfitted head`. head_class: the class
    the factory builds, or "module:Class" (imported on first use), or None (found by building one).
    parameters: the head's own parameters -> default (its config subsection's keys). flat: its
    parameters are the module section's keys (FALKON). source: "built-in" or the plugin's
    distribution. description: one line for `fastsegm heads`.
    """

    name: str
    factory: ClassifierFactory
    head_class: Any = None
    parameters: dict[str, Any] = dataclasses.field(default_factory=dict)
    flat: bool = False
    source: str = "registered at runtime"
    description: str = ""

    def resolve_class(self, config: Mapping[str, Any] | None = None) -> type:
        """The head's class; a factory that declared none is called once to find it."""
        if isinstance(self.head_class, str):
            module, _, attribute = self.head_class.partition(":")
            self.head_class = getattr(importlib.import_module(module), attribute)
        if self.head_class is None:
            self.head_class = type(build(self, dict(config or {}, seed=0)))
        return self.head_class

    def resolve_params(self, given: Any, where: str) -> dict[str, Any]:
        """The head's own parameters: `given` (its config subsection) over the defaults.

        Raises ValueError naming the key for an unknown key or a value of the wrong type.
        """
        if self.flat:
            if given not in (None, {}):
                raise ValueError(f"{where}.{self.name}: {self.name}'s parameters are the section's own keys "
                                 f"{list(FALKON_PARAMETERS)}, not a subsection")
            return {}
        if given is None:
            given = {}
        if not isinstance(given, Mapping):
            raise ValueError(f"{where}.{self.name} must be a mapping of {self.name}'s parameters, "
                             f"got {type(given).__name__}")
        unknown = sorted(set(map(str, given)) - set(self.parameters))
        if unknown:
            raise ValueError(f"{where}.{self.name}: unknown parameter(s) {unknown} of head {self.name!r}; "
                             f"its parameters are {sorted(self.parameters)}")
        resolved = dict(self.parameters)
        for key, value in given.items():
            resolved[key] = _check_type(value, self.parameters[key], f"{where}.{self.name}.{key}")
        return resolved


def _check_type(value: Any, default: Any, where: str) -> Any:
    """`value` against its default's type (an int passes for a float; None defaults take anything)."""
    if default is None or value is None:
        return value
    if isinstance(default, bool):
        ok = isinstance(value, bool)
    elif isinstance(default, (int, float)):
        ok = isinstance(value, (int, float)) and not isinstance(value, bool)
        if ok and isinstance(default, int) and not isinstance(default, bool):
            ok = float(value).is_integer()
            value = int(value) if ok else value
        elif ok:
            value = float(value)
    else:
        ok = isinstance(value, type(default))
    if not ok:
        raise ValueError(f"{where} must be a {type(default).__name__} (default {default!r}), got {value!r}")
    return value


_REGISTRY: dict[str, HeadSpec] = {}


def _init_parameters(cls: Any) -> dict[str, Any]:
    """A class's parameters, scikit-learn's way: its `__init__` arguments with defaults, less seed."""
    if not isinstance(cls, type):
        return {}
    found = {}
    for name, parameter in inspect.signature(cls.__init__).parameters.items():
        if name in ("self", *_RESERVED) or parameter.kind in (parameter.VAR_POSITIONAL, parameter.VAR_KEYWORD):
            continue
        if parameter.default is not parameter.empty:
            found[name] = parameter.default
    return found


def _declared_class(factory: Any) -> Any:
    """The class a factory builds: its `head_class` attribute, else its return annotation."""
    declared = getattr(factory, "head_class", None)
    if declared is not None:
        return declared
    try:
        annotation = typing.get_type_hints(factory).get("return")
    except Exception:  # noqa: BLE001 - an unresolvable annotation: the class is found by building one
        return None
    return annotation if isinstance(annotation, type) else None


def spec_for(name: str, factory: ClassifierFactory, head_class: Any = None,
             parameters: Mapping[str, Any] | None = None, source: str = "registered at runtime") -> HeadSpec:
    """A HeadSpec for `factory`, its class and parameters declared or found (module doc)."""
    if not callable(factory):
        raise ValueError(f"head {name!r}: the factory must be callable, got {type(factory).__name__}")
    head_class = head_class if head_class is not None else _declared_class(factory)
    if parameters is None:
        parameters = getattr(factory, "parameters", None)
    if parameters is None:
        parameters = _init_parameters(head_class if not isinstance(head_class, str) else None)
    if not isinstance(parameters, Mapping) or any(key in _RESERVED for key in parameters):
        raise ValueError(f"head {name!r}: parameters must be a mapping name -> default, none of {list(_RESERVED)}")
    doc = inspect.getdoc(factory) or (inspect.getdoc(head_class) if isinstance(head_class, type) else None)
    return HeadSpec(name, factory, head_class, dict(parameters), source=source,
                    description=(doc or "").strip().splitlines()[0] if doc else "")


def register_classifier(name: str, head_class: Any = None, parameters: Mapping[str, Any] | None = None,
                        *, flat: bool = False, source: str = "registered at runtime",
                        ) -> Callable[[ClassifierFactory], ClassifierFactory]:
    """Decorator registering `factory(config) -> head` under `name`.

    head_class / parameters: as in `HeadSpec` (default: the factory's `head_class` attribute or
    return annotation; the class's `__init__` defaults). Raises ValueError when `name` is taken by
    another factory (two heads must not share a name) or is not a usable name.
    """
    if not isinstance(name, str) or not name or not name.isidentifier():
        raise ValueError(f"classifier name must be a non-empty identifier, got {name!r}")

    def decorator(factory: ClassifierFactory) -> ClassifierFactory:
        held = _REGISTRY.get(name)
        if held is not None and held.factory is not factory:
            raise ValueError(f"classifier {name!r} is already registered ({held.source})")
        spec = spec_for(name, factory, head_class, parameters, source)
        spec.flat = flat
        _REGISTRY[name] = spec
        return factory

    return decorator


def _register_plugin(name: str, factory: Any, source: str) -> None:
    register_classifier(name, source=source)(factory)


def unregister_classifier(name: str) -> None:
    """Remove a registered head (tests and notebooks that register temporary ones)."""
    _REGISTRY.pop(name, None)


def classifier_names() -> list[str]:
    """Registered head names (built-in and plugins), sorted."""
    plugins.load_group(plugins.HEADS_GROUP)
    return sorted(_REGISTRY)


def classifier_spec(name: str) -> HeadSpec:
    """The HeadSpec of `name`. Raises ValueError naming the known heads when it is not registered."""
    plugins.load_group(plugins.HEADS_GROUP)
    try:
        return _REGISTRY[name]
    except KeyError:
        raise ValueError(f"unknown classifier {name!r}; registered: {classifier_names()}") from None


def head_params(name: str, config: Mapping[str, Any], where: str = "heads config") -> dict[str, Any]:
    """The own parameters of head `name` in a module's config section (defaults filled)."""
    return classifier_spec(name).resolve_params(config.get(name), where)


def build(spec: HeadSpec, config: Mapping[str, Any]) -> Any:
    params = spec.resolve_params(config.get(spec.name), "heads config")
    return spec.factory(dict(config, params=params))


def make_classifier(name: str, config: Mapping[str, Any]) -> Any:
    """Build an unfitted head.

    Takes: the registry name and the module's config section (with the classifier's own "seed");
    the factory receives it with "params", the head's own parameters, added.
    Raises: ValueError naming the known heads when `name` is not registered, or naming the key
    of a bad parameter.
    """
    return build(classifier_spec(name), config)


def classifier_class(name: str, config: Mapping[str, Any] | None = None) -> type:
    """The class of head `name` (what a model file's entries are rebuilt with)."""
    return classifier_spec(name).resolve_class(config)


def head_factory(cls: type) -> ClassifierFactory:
    """A factory for a head class whose `__init__` takes its parameters (and `seed`, `options` if
    it has them: the classifier's seed, the module's classifier_options): the object an entry
    point can name (docs/heads.md#plugins)."""
    accepted = inspect.signature(cls.__init__).parameters

    def factory(config: Mapping[str, Any]) -> Any:
        kwargs = dict(config.get("params") or {})
        if "seed" in accepted:
            kwargs["seed"] = config.get("seed")
        if "options" in accepted:
            kwargs["options"] = dict(config.get("classifier_options") or {}) or None
        return cls(**kwargs)

    factory.head_class = cls  # type: ignore[attr-defined]
    factory.__doc__ = cls.__doc__
    return factory


# ------------------------------------------------------------------------------ built-in heads
@register_classifier("falkon", head_class="fastsegm.kernels.falkon:Falkon", flat=True, source=BUILT_IN)
def make_falkon(config: Mapping[str, Any]) -> Any:
    """FALKON with a Gaussian kernel (docs/method.md#falkon); runtime knobs in classifier_options."""
    from fastsegm.kernels import Falkon, GaussianKernel

    options = dict(config.get("classifier_options") or {})
    return Falkon(GaussianKernel(float(config["sigma"])), penalty=float(config["lambda"]),
                  M=int(config["M"]), maxiter=int(config["maxiter"]),
                  center_selection=config["center_selection"], seed=config.get("seed"),
                  options=options or None)


@register_classifier("falkon_library", head_class="fastsegm.kernels.falkon_library:LibraryFalkon", flat=True,
                     source=BUILT_IN)
def make_library_falkon(config: Mapping[str, Any]) -> Any:
    """FALKON solved by the `falkon` library when installed; a saved model loads without it."""
    from fastsegm.kernels import GaussianKernel, LibraryFalkon

    options = dict(config.get("classifier_options") or {})
    return LibraryFalkon(GaussianKernel(float(config["sigma"])), penalty=float(config["lambda"]),
                         M=int(config["M"]), maxiter=int(config["maxiter"]),
                         center_selection=config["center_selection"], seed=config.get("seed"),
                         options=options or None)


def _builtin(name: str, class_path: str, parameters: dict[str, Any]) -> None:
    """Register a built-in head whose class takes its parameters (imported when first built)."""
    def factory(config: Mapping[str, Any]) -> Any:
        return head_factory(classifier_class(name))(config)

    module, _, attribute = class_path.partition(":")
    factory.__doc__ = f"{attribute} ({module})"
    register_classifier(name, head_class=class_path, parameters=parameters, source=BUILT_IN)(factory)


# The defaults are restated here, not read from the classes, so that listing the heads imports no
# torch; tests/heads/test_contract.py checks that they equal the classes' own.
_builtin("ridge", "fastsegm.heads.ridge:RidgeHead", {"penalty": 1e-3})
_builtin("memory_bank", "fastsegm.heads.memory_bank:MemoryBankHead",
         {"M": 1000, "top_k": 10, "temperature": 0.1, "minibootstrap": False})
_REGISTRY["ridge"].description = "linear ridge regression, closed form (fastsegm/heads/ridge.py)"
_REGISTRY["memory_bank"].description = ("training-free: top-k cosine similarity to stored positives "
                                        "against negatives (fastsegm/heads/memory_bank.py)")
_REGISTRY["falkon"].description = "FALKON, Gaussian kernel, PyTorch (docs/method.md#falkon)"
_REGISTRY["falkon_library"].description = "FALKON solved by the falkon package, when installed"

plugins.set_registrar(plugins.HEADS_GROUP, _register_plugin)

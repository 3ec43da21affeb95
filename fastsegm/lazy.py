"""Lazy package exports (PEP 562): public names imported from their modules on first access.

The `__init__` of fastsegm.data, .data.synth, .kernels, .features, .models, .protocols and
.baselines use it so that `fastsegm --help` (which imports each `commands` module) does not pull
in torch, torchvision or pycocotools.
"""

from __future__ import annotations

import importlib
import types
from typing import Any, Callable, Mapping


def lazy_getattr(package: str, names: Mapping[str, str], namespace: dict[str, Any]) -> Callable[[str], Any]:
    """A module `__getattr__` for `package` that imports `names[name]` (a module path) on first
    access and caches the value in `namespace` (the package's globals)."""

    def __getattr__(name: str) -> Any:
        if name in names:
            module = importlib.import_module(names[name])
            value = getattr(module, name)
            namespace[name] = value
            # Importing a submodule binds it in the package under its own name, over a public
            # name it shares (fastsegm.baselines.finetune, the function, in the module of that
            # name): give the other names of the same module their values back.
            for other, path in names.items():
                if path == names[name] and isinstance(namespace.get(other), types.ModuleType):
                    namespace[other] = getattr(module, other)
            return value
        raise AttributeError(f"module {package!r} has no attribute {name!r}")

    return __getattr__

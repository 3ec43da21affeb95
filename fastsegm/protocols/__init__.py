"""Training protocols Ours, Ours Serial, O-OS (SPEC.md s6) as data, their runner, training and tuning.

A protocol is a sequence of steps (fastsegm.protocols.protocol: Extract, Fit, InstallOnlineRPN)
looked up by name (fastsegm.protocols.registry); `train_protocol` runs one trial over an n_B
sweep, `tune_protocol` cross-validates sigma / lambda on the validation split.
"""

import importlib

# Public names -> defining module, imported on first access (PEP 562) so that importing
# `fastsegm.protocols.commands` for `fastsegm --help` does not pull in torch.
_LAZY = {
    "Extract": "fastsegm.protocols.protocol",
    "Fit": "fastsegm.protocols.protocol",
    "InstallOnlineRPN": "fastsegm.protocols.protocol",
    "Protocol": "fastsegm.protocols.protocol",
    "register_protocol": "fastsegm.protocols.registry",
    "unregister_protocol": "fastsegm.protocols.registry",
    "get_protocol": "fastsegm.protocols.registry",
    "protocol_names": "fastsegm.protocols.registry",
    "load_method_config": "fastsegm.protocols.method_config",
    "resolve_protocol_config": "fastsegm.protocols.method_config",
    "ProtocolRunner": "fastsegm.protocols.runner",
    "train_protocol": "fastsegm.protocols.train",
    "tune_protocol": "fastsegm.protocols.tune",
}


def __getattr__(name):
    if name in _LAZY:
        value = getattr(importlib.import_module(_LAZY[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = list(_LAZY)

"""Training protocols Ours, Ours Serial, O-OS (docs/method.md#protocols) as data, their runner,
training and tuning.

A protocol is a sequence of steps (fastsegm.protocols.protocol: Extract, Fit, InstallOnlineRPN)
looked up by name (fastsegm.protocols.registry); `train_protocol` runs one trial over an n_B
sweep, `tune_protocol` cross-validates sigma / lambda on the validation split.
"""

from fastsegm.lazy import lazy_getattr

# Public names -> defining module, imported on first access (fastsegm.lazy).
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

__getattr__ = lazy_getattr(__name__, _LAZY, globals())


__all__ = list(_LAZY)

"""The method config: every hyper-parameter of the protocols, per dataset and protocol.

A method config is YAML (the workflow writes one per method and dataset from its config,
results/{run}/{dataset}/{method}/settings.yaml)::

    protocols: [ours, ours_serial, oos]      # which protocols the workflow runs
    defaults:                                # every dataset and protocol
      BS: 2000                               # Minibootstrap batch size
      n_B: [2, 5, 10]                        # the n_B sweep; one extraction at the largest
      benchmark_n_B: 10                      # the n_B of the benchmark tables (one of n_B)
      extraction: {r: 0.3, float16: true}    # fastsegm.features.extract_features settings
      heads: {rpn: {sigma: 50, lambda: 1.0e-3}, ...}   # fastsegm.heads config
    datasets:
      ycbv:
        all: {...}                           # every protocol on this dataset
        ours: {n_B: [10], heads: {...}}      # one protocol on this dataset

A section is resolved as built-in defaults < `defaults` < `datasets.D.all` < `datasets.D.P`;
mappings merge key by key, lists and values replace. Several files merge the same way, later
ones winning (`fastsegm tune` writes such a file with the chosen sigma / lambda).
"""

from __future__ import annotations

import copy
import os
from typing import Any, Iterable, Mapping, Optional

from fastsegm.config_files import check_values, read_yaml_mapping

TOP_LEVEL_KEYS = ("protocols", "defaults", "datasets")
SECTION_KEYS = ("BS", "n_B", "benchmark_n_B", "extraction", "heads")
#: `extract_features` keyword settings a config may set, with their types (its defaults are the
#: method's, docs/method.md#hyper-parameters).
EXTRACTION_TYPES: dict[str, Any] = {
    "r": float, "float16": bool, "shard_size": int, "batch_size": int, "rpn_pos_iou": float,
    "rpn_neg_iou": float, "rpn_reg_iou": Optional[float], "det_pos_iou": float, "det_neg_iou": float,
    "det_positives": str, "pre_nms_top_n": Optional[int], "post_nms_top_n": Optional[int], "nms_thresh": Optional[float],
}
EXTRACTION_KEYS = tuple(EXTRACTION_TYPES)
#: The paper's BS and n_B where the config says nothing (docs/method.md#hyper-parameters).
BUILTIN_SECTION: dict[str, Any] = {"BS": 2000, "n_B": [10], "benchmark_n_B": None, "extraction": {},
                                   "heads": {}}
ALL_PROTOCOLS_KEY = "all"


def merge(base: Mapping[str, Any], update: Mapping[str, Any]) -> dict[str, Any]:
    """`update` over `base`: nested mappings merge key by key, anything else replaces."""
    merged = copy.deepcopy(dict(base))
    for key, value in update.items():
        if isinstance(value, Mapping) and isinstance(merged.get(key), Mapping):
            merged[key] = merge(merged[key], value)
        else:
            merged[key] = copy.deepcopy(value)
    return merged


def _check_keys(mapping: Any, allowed: Iterable[str], where: str) -> dict[str, Any]:
    if mapping is None:
        return {}
    if not isinstance(mapping, Mapping):
        raise ValueError(f"{where}: expected a mapping, got {type(mapping).__name__}")
    unknown = sorted(set(map(str, mapping)) - set(allowed))
    if unknown:
        raise ValueError(f"{where}: unknown key(s) {unknown}; expected some of {sorted(allowed)}")
    return dict(mapping)


def check_method_config(config: Mapping[str, Any], source: str = "method config") -> dict[str, Any]:
    """Check the layout of a method config (keys only; values are checked when resolved).

    Returns it as a plain dict. Raises ValueError naming `source` and the offending key.
    """
    config = _check_keys(config, TOP_LEVEL_KEYS, source)
    protocols = config.get("protocols")
    if protocols is not None and (not isinstance(protocols, list) or not all(isinstance(p, str) for p in protocols)):
        raise ValueError(f"{source}: 'protocols' must be a list of protocol names, got {protocols!r}")
    _check_keys(config.get("defaults"), SECTION_KEYS, f"{source}: defaults")
    from fastsegm.protocols.registry import protocol_names

    datasets = _check_keys(config.get("datasets"), map(str, (config.get("datasets") or {})), f"{source}: datasets")
    for dataset, sections in datasets.items():
        # A misspelt protocol name would otherwise be ignored silently.
        sections = _check_keys(sections, [ALL_PROTOCOLS_KEY, *protocol_names()], f"{source}: datasets.{dataset}")
        for protocol, section in sections.items():
            _check_keys(section, SECTION_KEYS, f"{source}: datasets.{dataset}.{protocol}")
    return dict(config)


def read_method_config(path: str | os.PathLike) -> dict[str, Any]:
    """One method config file. Raises FileNotFoundError / ValueError naming the file."""
    return check_method_config(read_yaml_mapping(path, "method config"), str(path))


def load_method_config(sources: "Iterable[str | os.PathLike | Mapping[str, Any]] | str | os.PathLike | Mapping[str, Any] | None"
                       ) -> dict[str, Any]:
    """Merge method configs given as files or mappings, later ones winning. None: empty config."""
    if sources is None:
        return {}
    if isinstance(sources, (str, os.PathLike, Mapping)):
        sources = [sources]
    merged: dict[str, Any] = {}
    for source in sources:
        values = check_method_config(source) if isinstance(source, Mapping) else read_method_config(source)
        merged = merge(merged, values)
    return merged


def _n_B_list(value: Any, where: str) -> list[int]:
    values = value if isinstance(value, list) else [value]
    if not values or not all(isinstance(v, int) and not isinstance(v, bool) and v >= 1 for v in values):
        raise ValueError(f"{where}: n_B must be a positive integer or a list of them, got {value!r}")
    return sorted(set(values))


def resolve_protocol_config(method_config: Mapping[str, Any] | None, dataset: str,
                            protocol: str) -> dict[str, Any]:
    """The settings of `protocol` on `dataset`: {BS, n_B (sorted list), benchmark_n_B,
    extraction (EXTRACTION_KEYS given), heads (complete, fastsegm.heads.resolve_config)}.

    Raises ValueError naming the key for an unknown key or a bad value.
    """
    from fastsegm.heads.config import resolve_config

    config = check_method_config(method_config or {})
    where = f"method config for {protocol} on {dataset}"
    section = merge(BUILTIN_SECTION, config.get("defaults") or {})
    per_dataset = (config.get("datasets") or {}).get(dataset) or {}
    section = merge(section, per_dataset.get(ALL_PROTOCOLS_KEY) or {})
    section = merge(section, per_dataset.get(protocol) or {})
    BS = section["BS"]
    if not isinstance(BS, int) or isinstance(BS, bool) or BS < 1:
        raise ValueError(f"{where}: BS must be a positive integer, got {BS!r}")
    n_B = _n_B_list(section["n_B"], where)
    benchmark = section["benchmark_n_B"]
    if benchmark is None:
        benchmark = max(n_B)
    if benchmark not in n_B:
        raise ValueError(f"{where}: benchmark_n_B {benchmark!r} is not one of n_B {n_B}")
    extraction = check_values(_check_keys(section["extraction"], EXTRACTION_KEYS, f"{where}: extraction"),
                              EXTRACTION_TYPES, f"{where}: extraction")
    if "det_positives" in extraction:
        from fastsegm.features.rois import check_detection_positives

        try:
            check_detection_positives(extraction["det_positives"])
        except ValueError as exc:
            raise ValueError(f"{where}: extraction.{exc}") from None
    try:
        heads = resolve_config(section["heads"])
    except ValueError as exc:
        raise ValueError(f"{where}: {exc}") from None
    return {"BS": BS, "n_B": n_B, "benchmark_n_B": int(benchmark), "extraction": extraction, "heads": heads}
